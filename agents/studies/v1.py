"""The v1 study behind docs/BASELINES.md: baselines, learners, statistics, one JSON per id.

    python -m agents.results --set v1                  # run what is missing, then the report
    python -m agents.results --set v1 --report-only    # rebuild the data and report from the cache
    python -m agents.results --set v1 --estimate       # measure steps/s, print the plan's wall time
    python -m agents.results --set v1 --baselines-only # the baselines alone (what needs no training)
    python -m agents.results --set v1 --out docs       # the same, written into docs/ on purpose

For each id: the baselines (random; the best constant of a grid over the action box, all
cells in one vector env, chosen on training episodes; on a goal-conditioned id the
per-target oracle constant too; an open-loop schedule optimised by CMA-ES on training
episodes, started from the best of those; quench and re-enter), then ``--seeds``
training runs per learner (PPO, RecurrentPPO), and every policy scored on the same test
episodes (member e of seed s seeded 1 000 000 + 1000 s + e) with its times to target.

Work is cached under ``--cache`` (default runs/results/v1/): a baseline's result is a JSON,
a training run a train.py folder; a rerun skips what is finished and resumes a training
that was killed. ``--jobs`` runs that many tasks (each a subprocess, its output in
``<cache>/logs/``) at once. Everything the report shows is then written to
``OUT/data/baselines/<id>.json`` (per-episode returns, per-segment times to target,
training times, binned learning curves, the command). ``--report-only`` runs nothing: it
rewrites those JSONs from the cache where there is one, and the report from the JSONs
(so without the cache it rebuilds the report from the JSONs alone).
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from agents.studies.cache import cached, log, short
from agents.studies.scheduler import Task, train_argv, work_command
from agents.studies.v1_plan import (QUENCH_EPISODES, QUENCH_PATIENCE, Plan, add_arguments, baseline_keys,
                                    plan_from_args, run_dir)

# what the driver and the work runner use of an id set
__all__ = ["Plan", "add_arguments", "plan_from_args", "stages", "work", "write"]


def baselines(plan: Plan, env_id: str, progress: bool = True) -> None:
    """Grid, constants, oracle, CMA-ES schedule and random, each scored on the test episodes."""
    import numpy as np

    from agents import policies as B
    from agents.evaluation.scoring import evaluate
    from agents.policies.openloop import optimise

    d = plan.folder / short(env_id)
    kw = plan.env_kwargs
    key = baseline_keys(plan)
    test = lambda pol: evaluate(env_id, [pol] * plan.seeds, plan.episodes, kw, progress,  # noqa: E731
                                time_to_target=True)
    log(f"{env_id}: grid of constant forcings on training episodes")

    def grid():
        g = B.grid_search(env_id, kw, *plan.grid, episodes=plan.grid_episodes, progress=progress)
        return {"actions": g.actions.tolist(), "forcing": g.forcing.tolist(), "a": g.a.tolist(), "f": g.f.tolist(),
                "returns": g.episode_returns.tolist(), "goals_seen": list(g.goals_seen),
                "goal_scores": {str(k): v.tolist() for k, v in g.goal_scores.items()}}

    g = cached(d / "grid.json", grid, key["grid"])
    mean = np.mean(g["returns"], axis=1)
    best = int(np.argmax(mean))
    constant = B.SchedulePolicy.constant(g["actions"][best], "best-constant", tuple(g["forcing"][best]))
    log(f"{env_id}: best constant a′ = {g['forcing'][best][0]:.2f}, f′ = {g['forcing'][best][1]:.2f}")
    cached(d / "eval-best-constant.json", lambda: {**test(constant), "training_return": float(mean[best])}, key["test"])
    start = constant
    if g["goals_seen"]:
        choice = {int(k): int(np.argmax(g["goal_scores"][str(k)])) for k in g["goals_seen"]}
        oracle = B.SchedulePolicy.per_goal({k: tuple(g["actions"][c]) for k, c in choice.items()})
        log(f"{env_id}: the oracle constant of each target " + ", ".join(
            f"{k}: a′ = {g['forcing'][c][0]:.2f}, f′ = {g['forcing'][c][1]:.2f}" for k, c in choice.items()))
        cached(d / "eval-oracle-constant.json",
               lambda: {**test(oracle), "per_goal": {str(k): g["forcing"][c] for k, c in choice.items()}}, key["test"])
        start = oracle
    log(f"{env_id}: CMA-ES over {plan.segments}-segment schedules")

    def cma():
        r = optimise(env_id, start, plan.segments, kw, plan.cma_popsize, plan.cma_episodes, plan.cma_generations,
                     plan.cma_sigma, progress=progress)
        return {"table": r.policy.table[0].tolist(), "goals": list(r.policy.goals),
                "segment_steps": r.policy.segment_steps, "best_return": r.best_return,
                "start": start.name, "start_return": r.start_return, "history": r.history,
                "episodes_simulated": r.evaluations}

    c = cached(d / "cma.json", cma, key["cma"])
    schedule = B.SchedulePolicy(np.asarray(c["table"])[None], tuple(c["goals"]), c["segment_steps"], "open-loop-cma")
    cached(d / "eval-open-loop-cma.json", lambda: {**test(schedule), "training_return": c["best_return"]}, key["cma-test"])
    log(f"{env_id}: quench and re-enter (feedback on the task score)")
    per_goal = ({int(k): tuple(g["actions"][c]) for k, c in choice.items()} if g["goals_seen"]
                else {-1: tuple(g["actions"][best])})

    def quench():
        # its patience (steps before it gives up on a constant) chosen on training episodes
        from agents.evaluation.rollouts import run_episodes

        scores = {p: float(np.mean(run_episodes(env_id, B.QuenchController(per_goal, patience=p), QUENCH_EPISODES,
                                                0, kw).returns)) for p in QUENCH_PATIENCE}
        chosen = max(scores, key=scores.get)
        return {**test(B.QuenchController(per_goal, patience=chosen)), "patience": chosen,
                "training_returns": {str(k): v for k, v in scores.items()}}

    cached(d / "eval-quench-reenter.json", quench, key["quench"])
    log(f"{env_id}: random")
    cached(d / "eval-random.json", lambda: test(B.RandomPolicy()), key["test"])


# -- the learners -----------------------------------------------------------------------
def train_command(plan: Plan, env_id: str, algo: str, seed: int) -> list[str] | None:
    """The command of a training run (a resume where it started), None when it finished."""
    # the study scores every run itself: the run's own test evaluation is skipped
    start = ["--env", env_id, "--seed", str(seed), "--timesteps", str(plan.budget(algo)), "--eval-episodes", "0",
             *(["--env-kwargs", json.dumps(plan.env_kwargs)] if plan.env_kwargs else []),
             *(["--algo", algo] if algo != "ppo" else [])]
    return train_argv(run_dir(plan, env_id, algo, seed), start, ("--timesteps", str(plan.budget(algo))))


def evaluate_learner(plan: Plan, env_id: str, algo: str, progress: bool = True) -> None:
    from agents.evaluation.scoring import evaluate
    from agents.training.trained_policy import load_policy

    dirs = [run_dir(plan, env_id, algo, s) for s in range(plan.seeds)]
    models = [x / "best" if (x / "best" / "model.zip").exists() else x for x in dirs]

    def run():
        r = evaluate(env_id, [load_policy(m) for m in models], plan.episodes, plan.env_kwargs, progress,
                     time_to_target=True)
        r["policy"], r["models"] = algo, [str(m.relative_to(plan.folder)) for m in models]
        return r

    cached(plan.folder / short(env_id) / f"eval-{algo}.json", run,
           {"seeds": plan.seeds, "episodes": plan.episodes, "timesteps": plan.budget(algo), "env_kwargs": plan.env_kwargs})


# -- the tasks --------------------------------------------------------------------------
def tasks(plan: Plan) -> list[Task]:
    """Every unit of work of the plan: a subprocess each, with what it waits for."""
    work = lambda *what: work_command("v1", asdict(plan), *what)  # noqa: E731
    out = [Task(f"baselines {short(i)}", work("baselines", i)) for i in plan.ids]
    for i in plan.ids:
        for a in plan.learners:
            names = []
            for s in range(plan.seeds):
                cmd = train_command(plan, i, a, s)
                if cmd is not None:
                    out.append(Task(f"train {short(i)} {a} s{s}", cmd))
                    names.append(out[-1].name)
            out.append(Task(f"evaluate {short(i)} {a}", work("learner", i, a), tuple(names)))
    return out


def stages(plan: Plan) -> list:
    """The study's tasks, all in one stage (what each needs is known from the start)."""
    return [lambda: tasks(plan)]


def work(plan: Plan, what: list[str]) -> None:
    """One unit of work (:mod:`agents.studies.work`): ``baselines ID`` or ``learner ID ALGO``."""
    if what[0] == "baselines":
        baselines(plan, what[1])
    else:
        evaluate_learner(plan, what[1], what[2])


def write(plan: Plan, doc: Path, data: Path, load: float | None, notes: str | None = None) -> None:
    """The per-id data from the cache where there is one (else the JSONs stay as they are),
    then the report from the data: the v1 part of ``doc``, its figures in figures/ beside it."""
    from agents.studies import report_v1
    from agents.studies.v1_data import collect

    data.mkdir(parents=True, exist_ok=True)
    for env_id in plan.ids:
        if (plan.folder / short(env_id)).is_dir():
            (data / f"{short(env_id)}.json").write_text(json.dumps(collect(plan, env_id, load), indent=1))
    report_v1.write(data, plan.ids, doc, doc.parent / "figures")
    log(f"wrote {doc}")
