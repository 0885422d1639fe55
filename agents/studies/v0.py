"""The v0 study (history): PPO against random, the best constant and sweep-hold on the v0 ids.

    python -m agents.results                  # run what is missing, then write the report
    python -m agents.results --report-only    # rewrite the report from the cache
    python -m agents.results --out docs       # the same, into docs/BASELINES.md on purpose

Its part of BASELINES.md follows the v1 part, which rewriting it leaves as it is.

For each env id at its default target: the best constant forcing by grid search (on
training seeds), then random, best constant, sweep-hold and PPO (``--seeds`` training
runs, one per seed) scored on the same evaluation episodes; then a small tuning sweep of
PPO on each id (one seed per variant), and the variant that trains best run on the other
seeds. Every result is a JSON (or a train.py run folder) under ``--cache``; a rerun skips
what exists and resumes an interrupted training, so the whole job can be stopped and
restarted.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import yaml

from agents.studies.cache import cached, log, short
from agents.studies.scheduler import Task, train_argv, work_command
from agents.studies.v0_plan import (BASELINES, IDS, SWEEP, Plan, add_arguments, plan_from_args, selected_variant,
                                    tuned_dirs)
from agents.training.hyperparams import DEFAULT_FILE

# what the driver and the work runner use of an id set
__all__ = ["Plan", "add_arguments", "plan_from_args", "stages", "work", "write"]

def _train(plan: Plan, name: str, run_dir: Path, env_id: str, seed: int, config: Path) -> Task | None:
    start = ["--env", env_id, "--seed", str(seed), "--config", str(config), "--eval-episodes", str(plan.episodes),
             *(["--timesteps", str(plan.timesteps)] if plan.timesteps else [])]
    cmd = train_argv(run_dir, start)
    return None if cmd is None else Task(name, cmd)


def _evaluate(plan: Plan, name: str, env_id: str, path: Path, dirs: list[Path], after: list[Task | None]) -> Task:
    """Score the runs ``dirs`` (one per seed) into ``path``, once their trainings are done."""
    return Task(name, work_command("v0", asdict(plan), "evaluate", env_id, str(path), *map(str, dirs)),
                tuple(t.name for t in after if t is not None))


def main_tasks(plan: Plan) -> list[Task]:
    """The baselines, PPO's seeds and the tuning sweep's runs of every id."""
    # PPO's initial hyperparameters are the file's default block for every id (its
    # per-id blocks hold the sweep's winners, which the tuned runs reproduce)
    base = yaml.safe_load(DEFAULT_FILE.read_text())["default"]
    initial = plan.folder / "initial.yml"
    initial.parent.mkdir(parents=True, exist_ok=True)
    initial.write_text(yaml.safe_dump({env_id: base for env_id in IDS}, sort_keys=False))
    out = [Task(f"baselines {short(i)}", work_command("v0", asdict(plan), "baselines", i)) for i in IDS]
    for env_id in IDS:
        d = plan.folder / short(env_id)
        dirs = [d / f"ppo-s{s}" for s in range(plan.seeds)]
        runs = [_train(plan, f"train {short(env_id)} ppo s{s}", x, env_id, s, initial) for s, x in enumerate(dirs)]
        out += [t for t in runs if t] + [_evaluate(plan, f"evaluate {short(env_id)} ppo", env_id, d / "eval-ppo.json",
                                                   dirs, runs)]
        if not plan.sweep:
            continue
        sd = plan.folder / "sweep" / short(env_id)
        sd.mkdir(parents=True, exist_ok=True)
        for name, change in SWEEP.items():
            tag = name.replace(" ", "-")
            (sd / f"{tag}.yml").write_text(yaml.safe_dump({env_id: {**base, **change}}, sort_keys=False))
            run = _train(plan, f"train {short(env_id)} sweep {tag}", sd / tag, env_id, 0, sd / f"{tag}.yml")
            out += [t for t in [run] if t] + [_evaluate(plan, f"evaluate {short(env_id)} sweep {tag}", env_id,
                                                        sd / f"eval-{tag}.json", [sd / tag], [run])]
    return out


def tuned_tasks(plan: Plan) -> list[Task]:
    """The selected variant of each id over all seeds, scored like the default (chosen on
    the training returns of the sweep, so after it)."""
    out = []
    for env_id in IDS:
        variant = selected_variant(plan.folder, env_id)
        d = plan.folder / short(env_id)
        (d / "tuned.json").write_text(json.dumps({"variant": variant}))
        if variant is None:
            log(f"{env_id}: the default hyperparameters train best; no tuned runs")
            continue
        dirs = tuned_dirs(plan.folder, env_id, variant, plan.seeds)
        cfg = plan.folder / "sweep" / short(env_id) / f"{variant.replace(' ', '-')}.yml"
        runs = [_train(plan, f"train {short(env_id)} tuned s{s}", x, env_id, s, cfg) for s, x in enumerate(dirs)
                if s > 0]
        out += [t for t in runs if t] + [_evaluate(plan, f"evaluate {short(env_id)} tuned", env_id,
                                                   d / "eval-ppo-tuned.json", dirs, runs)]
    return out


def stages(plan: Plan) -> list:
    """The tasks in the order their plans become known: the tuned runs wait for the sweep."""
    return [lambda: main_tasks(plan)] + ([lambda: tuned_tasks(plan)] if plan.sweep else [])


def work(plan: Plan, what: list[str]) -> None:
    """One unit of work (:mod:`agents.studies.work`): ``baselines ID`` or
    ``evaluate ID JSON RUN...`` (the runs, one per seed, scored into JSON)."""
    from agents.evaluation.scoring import evaluate

    if what[0] == "evaluate":
        from agents.training.trained_policy import load_policy

        env_id, path, dirs = what[1], Path(what[2]), what[3:]
        cached(path, lambda: evaluate(env_id, [load_policy(x) for x in dirs], plan.episodes))
        return
    from agents import policies as B

    env_id = what[1]
    d = plan.folder / short(env_id)
    log(f"{env_id}: grid search")
    grid = cached(d / "grid.json", lambda: _grid(env_id))
    for name in BASELINES:
        log(f"{env_id}: {name}")
        pol = {"random": B.RandomPolicy, "sweep-hold": B.SweepHoldController,
               "sweep-hold-down": B.SweepHoldController.strong_first,
               "best-constant": lambda: B.ConstantPolicy(tuple(grid["best_action"]), name="best-constant")}[name]()
        cached(d / f"eval-{name}.json", lambda: evaluate(env_id, [pol] * plan.seeds, plan.episodes))
    log(f"{env_id}: task score under the best constant forcing, step by step")
    cached(d / "onset.json", lambda: _onset(env_id, grid["best_action"]))


def _grid(env_id: str) -> dict:
    from agents.policies.grid import grid_search

    g = grid_search(env_id, progress=True)
    return {"a": g.a.tolist(), "f": g.f.tolist(), "returns": g.returns.tolist(), "best_a": g.best_a,
            "best_f": g.best_f, "best_return": g.best_return, "best_action": list(g.policy.action)}


def _onset(env_id: str, action) -> dict:
    """The task score of every step of one episode (evaluation seed) under a constant
    action: how long the response takes to earn anything after the forcing switches on."""
    import numpy as np

    from agents.evaluation.rollouts import run_episodes
    from agents.evaluation.scoring import EVAL_SEED
    from agents.policies import ConstantPolicy

    trace = run_episodes(env_id, ConstantPolicy(tuple(action)), 1, EVAL_SEED, trace=True).trace["score"][0]
    s = trace[np.isfinite(trace)]
    first = lambda level: int(np.argmax(s > level)) + 1 if (s > level).any() else None  # noqa: E731
    return {"scores": [float(v) for v in s], "first_above_0.01": first(0.01), "first_above_0.5": first(0.5)}


def write(plan: Plan, doc: Path, data: Path, load: float | None, notes: str | None = None) -> None:
    """The v0 part of ``doc`` from the cache (its figures in figures/ beside it), the notes
    appended; a cache without v0 runs leaves the document as it is."""
    from agents.studies.document import write_part
    from agents.studies.report_v0 import report

    if not any((plan.folder / short(i) / "grid.json").exists() for i in IDS):
        log(f"no v0 runs in {plan.folder}: the v0 part of {doc} is left as it is")
        return
    text = report(plan.folder, plan.seeds, Path(doc).parent / "figures")
    if notes and Path(notes).exists():
        text += "\n" + Path(notes).read_text()
    write_part(doc, "v0", text)
    log(f"wrote {doc}")
