"""The v1 study behind docs/BASELINES.md: baselines, learners, statistics, one JSON per id.

    python -m agents.results --set v1                  # run what is missing, then the report
    python -m agents.results --set v1 --report-only    # rebuild the data and report from the cache
    python -m agents.results --set v1 --estimate       # measure steps/s, print the plan's wall time
    python -m agents.results --set v1 --baselines-only # the baselines alone (what needs no training)

For each id: the baselines (random; the best constant of a grid over the action box, all
cells in one vector env, chosen on training episodes; on a goal-conditioned id the
per-target oracle constant too; an open-loop schedule optimised by CMA-ES on training
episodes, started from the best of those), then ``--seeds`` training runs of train.py per
learner (PPO, RecurrentPPO), and every policy scored by agents.evaluate on the same test
episodes (member e of seed s seeded 1 000 000 + 1000 s + e) with its times to target.

Work is cached under ``--cache`` (default runs/results/v1/): a baseline's result is a JSON,
a training run a train.py folder; a rerun skips what is finished and resumes a training
that was killed. ``--jobs`` runs that many tasks (each a subprocess, its output in
``<cache>/logs/``) at once. Everything the report shows is then written to
``docs/data/baselines/<id>.json`` (per-episode returns, per-segment times to target,
training times, binned learning curves, the command). ``--report-only`` runs nothing: it
rewrites those JSONs from the cache where there is one, and the report from the JSONs
(so without the cache it rebuilds the report from the JSONs alone).
"""
from __future__ import annotations

import argparse
import json
import math
import shlex
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "docs" / "data" / "baselines"
IDS = ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1")
LEARNERS = ("ppo", "recurrent-ppo")
OPEN_LOOP = ("best-constant", "oracle-constant", "open-loop-cma")  # what a learner must beat without feedback
CURVE_BINS = 20
QUENCH_PATIENCE = (25, 50, 100)  # the quench controller's patience candidates (steps)
QUENCH_EPISODES = 4  # training episodes that choose among them
SEARCH = ROOT / "runs" / "results" / "search"  # where agents.search writes <id>-<algo>.json


@dataclass
class Plan:
    """The study's knobs (the command line's), recorded in every JSON."""

    ids: tuple[str, ...] = IDS
    seeds: int = 5
    episodes: int = 8
    timesteps: int = 40960
    jobs: int = 2
    learners: tuple[str, ...] = LEARNERS
    grid: tuple[int, int] = (7, 10)
    grid_episodes: int = 2
    segments: int = 8
    cma_popsize: int = 12
    cma_episodes: int = 2
    cma_generations: int = 15
    # the step size in action units: the tongues are narrow (a step of 0.3 from the best
    # constant loses most of its return), so CMA-ES searches close to its start
    cma_sigma: float = 0.05
    env_kwargs: dict = field(default_factory=dict)
    cache: str = "runs/results/v1"  # relative paths are from the checkout's root
    timesteps_recurrent: int | None = None  # RecurrentPPO's budget per run (None: timesteps)

    def budget(self, algo: str) -> int:
        """Env steps per training run of ``algo``."""
        return self.timesteps_recurrent or self.timesteps if algo == "recurrent-ppo" else self.timesteps

    def argv(self) -> list[str]:
        """The command-line arguments that give this plan."""
        return ["--set", "v1", "--ids", *self.ids, "--seeds", str(self.seeds), "--episodes", str(self.episodes),
                "--timesteps", str(self.timesteps), "--jobs", str(self.jobs), "--learners", *self.learners,
                "--grid", f"{self.grid[0]}x{self.grid[1]}", "--grid-episodes", str(self.grid_episodes),
                "--segments", str(self.segments), "--cma-popsize", str(self.cma_popsize),
                "--cma-episodes", str(self.cma_episodes), "--cma-generations", str(self.cma_generations),
                "--cma-sigma", str(self.cma_sigma),
                "--env-kwargs", json.dumps(self.env_kwargs), "--cache", self.cache,
                "--timesteps-recurrent", str(self.timesteps_recurrent or 0)]

    @property
    def folder(self) -> Path:
        return ROOT / self.cache  # an absolute cache stays as it is

    def command(self) -> str:
        return "python -m agents.results " + " ".join(shlex.quote(a) for a in self.argv())


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def short(env_id: str) -> str:
    return env_id.split("/")[-1]


def cached(path: Path, compute, key: dict | None = None):
    """The JSON at ``path``, computed (and timed: ``seconds``) when missing or made with
    other settings than ``key`` (the knobs it depends on, stored with it)."""
    key = None if key is None else json.loads(json.dumps(key))  # as it reads back: lists, not tuples
    if path.exists():
        value = json.loads(path.read_text())
        if key is None or value.get("key") == key:
            return value
        log(f"{path.name} was made with {value.get('key')}; recomputing it for {key}")
    import os

    t0, load = time.perf_counter(), os.getloadavg()[0]
    value = compute()
    value["seconds"] = time.perf_counter() - t0
    value["load"] = [load, os.getloadavg()[0]]  # the machine's load average (1 min) before and after
    value["key"] = key
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=1))
    tmp.replace(path)
    return value


def baseline_keys(plan: Plan) -> dict[str, dict]:
    """The knobs each baseline result depends on: ``grid`` (the grid search), ``test``
    (a test evaluation), ``cma`` (the CMA-ES search), ``cma-test`` (its evaluation)."""
    grid = {"grid": list(plan.grid), "grid_episodes": plan.grid_episodes, "env_kwargs": plan.env_kwargs}
    test = {**grid, "seeds": plan.seeds, "episodes": plan.episodes}
    cma = {**grid, "segments": plan.segments, "cma_popsize": plan.cma_popsize, "cma_episodes": plan.cma_episodes,
           "cma_generations": plan.cma_generations, "cma_sigma": plan.cma_sigma}
    return {"grid": grid, "test": test, "cma": cma, "cma-test": {**cma, **test},
            "quench": {**test, "patience": list(QUENCH_PATIENCE), "quench_episodes": QUENCH_EPISODES}}


# -- the baselines of one id ------------------------------------------------------------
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
def train_supports_algo() -> bool:
    import dataclasses

    sys.path.insert(0, str(ROOT))
    from agents.training import train

    return any(f.name == "algo" for f in dataclasses.fields(train.Args))


def run_dir(plan: Plan, env_id: str, algo: str, seed: int) -> Path:
    return plan.folder / short(env_id) / f"{algo}-s{seed}"


def train_command(plan: Plan, env_id: str, algo: str, seed: int) -> list[str] | None:
    """The train.py command of a run (a resume where it started), None when it finished."""
    d = run_dir(plan, env_id, algo, seed)
    if (d / "train.json").exists():
        return None
    cmd = [sys.executable, "-m", "agents.training.train", "--no-progress"]
    if (d / "config.yaml").exists():
        return cmd + ["--resume", str(d), "--timesteps", str(plan.budget(algo))]
    # the study scores every run itself; a train.py with --algo may skip its own test evaluation
    cmd += ["--env", env_id, "--seed", str(seed), "--out", str(d), "--timesteps", str(plan.budget(algo)),
            "--eval-episodes", "0" if train_supports_algo() else "1"]
    if plan.env_kwargs:
        cmd += ["--env-kwargs", json.dumps(plan.env_kwargs)]
    if algo != "ppo":
        cmd += ["--algo", algo]
    return cmd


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


# -- the task runner --------------------------------------------------------------------
@dataclass
class Task:
    name: str
    command: list[str]
    after: tuple[str, ...] = ()


def tasks(plan: Plan) -> list[Task]:
    """Every unit of work of the plan: a subprocess each, with what it waits for."""
    me = [sys.executable, "-m", "agents.studies.v0", *plan.argv()]
    out = [Task(f"baselines {short(i)}", me + ["--task", f"baselines:{i}"]) for i in plan.ids]
    learners = [a for a in plan.learners if a == "ppo" or train_supports_algo()]
    for a in set(plan.learners) - set(learners):
        log(f"train.py has no --algo: {a} is left out")
    for i in plan.ids:
        for a in learners:
            names = []
            for s in range(plan.seeds):
                cmd = train_command(plan, i, a, s)
                if cmd is not None:
                    out.append(Task(f"train {short(i)} {a} s{s}", cmd))
                    names.append(out[-1].name)
            out.append(Task(f"evaluate {short(i)} {a}", me + ["--task", f"learner:{i}:{a}"], tuple(names)))
    return out


def run_tasks(todo: list[Task], jobs: int, logs: Path) -> list[str]:
    """Run the tasks, ``jobs`` at a time, each when what it waits for is done; the names
    of those that failed (and of those that waited on them). Ctrl-C or SIGTERM stops
    starting tasks and passes SIGTERM to the running ones (train.py then keeps its last
    checkpoint, which the next run resumes from), and raises KeyboardInterrupt."""
    import signal

    from tqdm import tqdm

    logs.mkdir(parents=True, exist_ok=True)
    done, failed, started = set(), set(), set()
    running: set[subprocess.Popen] = set()
    stop = threading.Event()
    lock = threading.Condition()
    bar = tqdm(total=len(todo), desc="v1 study", unit="task", file=sys.stderr)

    def next_task():
        with lock:
            while not stop.is_set():
                pending = [t for t in todo if t.name not in started]
                if not pending:
                    return None
                for t in pending:
                    if set(t.after) & failed:  # what it needs failed: so does it
                        started.add(t.name)
                        failed.add(t.name)
                        bar.update()
                ready = [t for t in pending if t.name not in started and set(t.after) <= done]
                if ready:
                    started.add(ready[0].name)
                    return ready[0]
                lock.wait(1.0)
        return None

    def worker():
        while (task := next_task()) is not None:
            bar.set_postfix_str(task.name, refresh=True)
            path = logs / (task.name.replace(" ", "_").replace(":", "_") + ".log")
            with open(path, "w") as fh:
                # its own process group: a Ctrl-C reaches it once, from here, as SIGTERM
                proc = subprocess.Popen(task.command, cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT,
                                        start_new_session=True)
                with lock:
                    running.add(proc)
                rc = proc.wait()
            with lock:
                running.discard(proc)
                (done if rc == 0 else failed).add(task.name)
                if rc != 0 and not stop.is_set():
                    log(f"{task.name} failed (exit {rc}); its output: {path}")
                bar.update()
                lock.notify_all()

    def interrupt(signum=None, frame=None):
        stop.set()
        with lock:
            for proc in running:
                proc.terminate()

    previous = signal.signal(signal.SIGTERM, lambda s, f: interrupt()) \
        if threading.current_thread() is threading.main_thread() else None
    threads = [threading.Thread(target=worker, daemon=True) for _ in range(max(1, jobs))]
    try:
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            for t in threads:
                t.join(0.5)
            if stop.is_set():
                break
    except KeyboardInterrupt:
        interrupt()
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if stop.is_set():
        for t in threads:
            t.join()
        bar.close()
        raise KeyboardInterrupt
    bar.close()
    return sorted(failed)


# -- the data of one id -----------------------------------------------------------------
def machine(load_at_start: float | None = None) -> dict:
    """What the times were measured on: the CPU count and the load averages (1 min) at the
    start of the run and now (other jobs share the machine)."""
    import os
    import platform

    return {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "load_at_start": load_at_start, "load_at_end": os.getloadavg()[0]}


def collect(plan: Plan, env_id: str, load_at_start: float | None = None) -> dict:
    """Everything the report of ``env_id`` shows, from the cache, as one JSON-able dict."""
    from agents.training.ppo import read_episodes

    d = plan.folder / short(env_id)
    policies = {}
    for name in ("random", "best-constant", "oracle-constant", "open-loop-cma", "quench-reenter", *plan.learners):
        p = d / f"eval-{name}.json"
        if p.exists():
            r = json.loads(p.read_text())
            policies[name] = {k: r[k] for k in ("returns", "segments", "seconds", "load", "forcing", "per_goal",
                                                "training_return", "training_returns", "patience", "models",
                                                "blow_ups") if k in r}
    training, curves = {}, {}
    for algo in plan.learners:
        runs = [run_dir(plan, env_id, algo, s) for s in range(plan.seeds)]
        runs = [r for r in runs if (r / "train.json").exists()]
        training[algo] = [{k: json.loads((r / "train.json").read_text()).get(k)
                           for k in ("seed", "timesteps", "wall_s", "env_steps_per_s", "device")} for r in runs]
        if runs:
            curves[algo] = binned_curves([read_episodes(r / "episodes.csv") for r in runs])
    extra = {n: json.loads((d / f"{n}.json").read_text()) for n in ("grid", "cma") if (d / f"{n}.json").exists()}
    search = {}
    for algo in plan.learners:  # agents.search's summary, where a search of this id was run
        p = SEARCH / f"{short(env_id)}-{algo}.json"
        if p.exists():
            s = json.loads(p.read_text())
            done = [t for t in s.get("trials", []) if t.get("state") == "COMPLETE"]
            search[algo] = {"file": str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p),
                            "trials": len(done), "timesteps": s.get("timesteps"), "winner": s.get("winner"),
                            "scores": [t["score"] for t in done],
                            "wall_s": sum(t.get("wall_s") or 0.0 for t in done)}
    return {"env": env_id, "command": plan.command(), "plan": asdict(plan),
            "test_seeds": "member e of seed s: 1000000 + 1000 s + e", "policies": policies,
            "training": training, "curves": curves, "search": search,
            "grid": {k: extra["grid"][k] for k in ("a", "f", "returns", "goals_seen", "seconds", "load")
                     if k in extra["grid"]} if "grid" in extra
            else None,
            "cma": {k: v for k, v in extra["cma"].items() if k != "table"} if "cma" in extra else None,
            "written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": machine(load_at_start)}


def binned_curves(runs: list[list[dict]], bins: int = CURVE_BINS) -> dict:
    """Each run's mean training return in ``bins`` equal bins of env steps (None: no episode)."""
    from agents.training.curves import binned
    import numpy as np

    t_max = max((e["timesteps"] for run in runs for e in run), default=1)
    edges = np.linspace(0, t_max, bins + 1)
    return {"edges": edges.tolist(),
            "returns": [[None if not np.isfinite(v) else float(v) for v in binned(run, edges)] for run in runs]}


# -- the plan's cost --------------------------------------------------------------------
def estimate(plan: Plan, probe_steps: int = 10, probe_rollouts: int = 1) -> dict:
    """Wall time of the plan on this machine: env steps/s measured now at the batch sizes
    the plan uses, and each learner's training steps/s (env and updates) from a train.py
    run of ``probe_rollouts`` rollouts (its wall time in train.json, which counts the
    rollouts, updates and validations, plus the process's start and its evaluations)."""
    import tempfile

    import numpy as np  # noqa: F401

    from agents import policies as B
    from agents.evaluation.env_factory import episode_steps
    from agents.evaluation.rollouts import run_episodes

    out = {}
    learners = [a for a in plan.learners if a == "ppo" or train_supports_algo()]
    for env_id in plan.ids:
        T = episode_steps(env_id, plan.env_kwargs)
        n_grid = plan.grid[0] * plan.grid[1] * plan.grid_episodes
        rate = {}
        for n in sorted({16, plan.cma_popsize * plan.cma_episodes, n_grid}):
            kw = {**plan.env_kwargs, "max_episode_steps": probe_steps}
            run_episodes(env_id, B.RandomPolicy(), n, 0, kw)  # compiles, warms up
            best = math.inf
            for _ in range(2):  # the faster of two: other jobs share the machine
                t0 = time.perf_counter()
                run_episodes(env_id, B.ConstantPolicy((0.0, 0.0)), n, 0, kw)
                best = min(best, time.perf_counter() - t0)
            rate[n] = n * probe_steps / best
        n_cma = plan.cma_popsize * plan.cma_episodes
        grid = n_grid * T / rate[n_grid]
        cma = (plan.cma_episodes + plan.cma_generations * n_cma) * T / rate[n_cma]
        goal = "DropShape" in env_id
        evals = (4 + goal + len(learners)) * plan.seeds * plan.episodes * T / rate[16]
        train_rate, startup = {}, {}
        for algo in learners:
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [sys.executable, "-m", "agents.training.train", "--no-progress", "--env", env_id, "--out", tmp + "/r",
                       "--timesteps", str(probe_rollouts * 2048), "--eval-episodes", "1"]
                cmd += ["--env-kwargs", json.dumps(plan.env_kwargs)] if plan.env_kwargs else []
                cmd += ["--algo", algo] if algo != "ppo" else []
                t0 = time.perf_counter()
                subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
                wall = time.perf_counter() - t0
                run = json.loads(Path(tmp, "r", "train.json").read_text())
                train_rate[algo], startup[algo] = run["env_steps_per_s"], wall - run["wall_s"]
        train = sum(plan.seeds * (plan.budget(a) / train_rate[a] + startup[a]) for a in learners)
        out[env_id] = {"steps_per_episode": T, "member_steps_per_s": {str(k): v for k, v in rate.items()},
                       "train_steps_per_s": train_rate, "train_startup_s": startup, "grid_s": grid, "cma_s": cma, "eval_s": evals,
                       "train_s": train}
    return out


# -- the command ------------------------------------------------------------------------
def plan_from_args(args) -> Plan:
    from agents.evaluation.env_factory import UserError, parse_env_kwargs

    try:
        na, nf = (int(v) for v in args.grid.lower().split("x"))
    except ValueError:
        raise UserError(f"--grid {args.grid!r}: write NAxNF, e.g. 7x10") from None
    for name in ("seeds", "episodes", "timesteps", "jobs", "grid_episodes", "segments", "cma_popsize",
                 "cma_episodes"):
        if getattr(args, name) < 1:
            raise UserError(f"--{name.replace('_', '-')} {getattr(args, name)} must be >= 1")
    unknown = set(args.learners) - set(LEARNERS)
    if unknown:
        raise UserError(f"--learners {sorted(unknown)}: choose from {LEARNERS}")
    if args.timesteps_recurrent < 0:
        raise UserError(f"--timesteps-recurrent {args.timesteps_recurrent} must be >= 0 (0: as --timesteps)")
    if not 0 < args.cma_sigma <= 2:
        raise UserError(f"--cma-sigma {args.cma_sigma} must lie in (0, 2] (action units)")
    return Plan(ids=tuple(args.ids), seeds=args.seeds, episodes=args.episodes, timesteps=args.timesteps,
                jobs=args.jobs, learners=tuple(args.learners), grid=(na, nf), grid_episodes=args.grid_episodes,
                segments=args.segments, cma_popsize=args.cma_popsize, cma_episodes=args.cma_episodes,
                cma_generations=args.cma_generations, cma_sigma=args.cma_sigma,
                env_kwargs=parse_env_kwargs(args.env_kwargs), cache=_relative(Path(args.cache)),
                timesteps_recurrent=args.timesteps_recurrent or None)


def _relative(path: Path) -> str:
    """The cache as the command should name it: relative to the checkout when inside it."""
    path = path.resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def add_arguments(p: argparse.ArgumentParser) -> None:
    plan = Plan()
    p.add_argument("--ids", nargs="+", default=list(IDS), help="env ids of the v1 study")
    p.add_argument("--learners", nargs="+", default=list(LEARNERS), help="ppo and/or recurrent-ppo")
    p.add_argument("--jobs", type=int, default=plan.jobs, help="tasks (processes) at once")
    p.add_argument("--timesteps-recurrent", type=int, default=plan.timesteps_recurrent or 0,
                   help="RecurrentPPO's env steps per run (default 0: as --timesteps)")
    p.add_argument("--grid", default="x".join(map(str, plan.grid)), help="NAxNF constant forcings")
    p.add_argument("--grid-episodes", type=int, default=plan.grid_episodes, help="training episodes per grid cell")
    p.add_argument("--segments", type=int, default=plan.segments, help="segments of an open-loop schedule")
    p.add_argument("--cma-popsize", type=int, default=plan.cma_popsize, help="CMA-ES population")
    p.add_argument("--cma-episodes", type=int, default=plan.cma_episodes, help="training episodes per candidate")
    p.add_argument("--cma-generations", type=int, default=plan.cma_generations, help="CMA-ES generations")
    p.add_argument("--cma-sigma", type=float, default=plan.cma_sigma, help="CMA-ES initial step (action units)")
    p.add_argument("--env-kwargs", default="", help="env keyword arguments for every id (JSON or key=value)")
    p.add_argument("--task", default=None, help=argparse.SUPPRESS)  # one unit of work, run by the study itself
    p.add_argument("--estimate", action="store_true", help="measure steps/s and print the plan's wall time")
    p.add_argument("--baselines-only", action="store_true", help="run the baselines' tasks only (no training)")
    p.add_argument("--data", default=str(DATA), help="folder of the per-id JSONs")
    p.add_argument("--doc", default=str(ROOT / "docs" / "BASELINES.md"),
                   help="the report (its figures go to figures/ beside it)")


def main(args) -> int:
    from agents.evaluation.env_factory import UserError
    from agents.studies import report_v1

    try:
        plan = plan_from_args(args)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    data = Path(args.data)
    if args.task:
        kind, _, rest = args.task.partition(":")
        if kind == "baselines":
            baselines(plan, rest)
        else:
            env_id, _, algo = rest.rpartition(":")
            evaluate_learner(plan, env_id, algo)
        return 0
    if args.estimate:
        import os

        load = os.getloadavg()[0]
        est = estimate(plan)
        text = report_v1.estimate_text(plan, est)
        print(json.dumps(est, indent=1))
        print(text)
        data.mkdir(parents=True, exist_ok=True)
        (data / "estimate.json").write_text(json.dumps(
            {"command": plan.command() + " --estimate", "plan": asdict(plan), "measured": est, "text": text,
             "machine": machine(load), "written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, indent=1))
        return 0
    if not args.report_only:
        import os

        load = os.getloadavg()[0]
        todo = [t for t in tasks(plan) if not args.baselines_only or t.name.startswith("baselines")]
        try:
            failed = run_tasks(todo, plan.jobs, plan.folder / "logs")
        except KeyboardInterrupt:
            log("stopped; the same command continues where this one stopped (finished work is cached, "
                "a training resumes from its last checkpoint)")
            return 130
        if failed:
            log(f"failed: {', '.join(failed)} (rerun the same command to retry them)")
    else:
        load, failed = None, []
    # the per-id data from the cache where there is one (else the JSONs stay as they are)
    data.mkdir(parents=True, exist_ok=True)
    for env_id in plan.ids:
        if (plan.folder / short(env_id)).is_dir():
            (data / f"{short(env_id)}.json").write_text(json.dumps(collect(plan, env_id, load), indent=1))
    doc = Path(args.doc)
    report_v1.write(data, plan.ids, doc, doc.parent / "figures")
    log(f"wrote {doc}")
    return 1 if failed else 0
