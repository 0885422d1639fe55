"""What the v1 study writes beside its report: the per-id JSON (every number the report
shows, from the cache) and the measured cost of its plan."""
from __future__ import annotations

import json
import math
import os
import subprocess
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from agents.studies.cache import machine, short
from agents.studies.v1_plan import Plan, run_dir
from agents.training.launch import child_env, train_command

CURVE_BINS = 20
SEARCH = Path("runs/results/search")  # where agents.search writes <id>-<algo>.json (its default --out)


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
            search[algo] = {"file": str(p),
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

    t_max = max((e["timesteps"] for run in runs for e in run), default=1)
    edges = np.linspace(0, t_max, bins + 1)
    return {"edges": edges.tolist(),
            "returns": [[None if not np.isfinite(v) else float(v) for v in binned(run, edges)] for run in runs]}


def estimate(plan: Plan, probe_steps: int = 10, probe_rollouts: int = 1) -> dict:
    """Wall time of the plan on this machine: env steps/s measured now at the batch sizes
    the plan uses, and each learner's training steps/s (env and updates) from a train.py
    run of ``probe_rollouts`` rollouts (its wall time in train.json, which counts the
    rollouts, updates and validations, plus the process's start and its evaluations)."""
    import tempfile

    from agents import policies as B
    from agents.evaluation.env_factory import episode_steps
    from agents.evaluation.rollouts import run_episodes

    out = {}
    learners = plan.learners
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
                cmd = train_command("--no-progress", "--env", env_id, "--out", tmp + "/r",
                                    "--timesteps", str(probe_rollouts * 2048), "--eval-episodes", "1")
                cmd += ["--env-kwargs", json.dumps(plan.env_kwargs)] if plan.env_kwargs else []
                cmd += ["--algo", algo] if algo != "ppo" else []
                t0 = time.perf_counter()
                subprocess.run(cmd, env=child_env(), check=True, capture_output=True)
                wall = time.perf_counter() - t0
                run = json.loads(Path(tmp, "r", "train.json").read_text())
                train_rate[algo], startup[algo] = run["env_steps_per_s"], wall - run["wall_s"]
        train = sum(plan.seeds * (plan.budget(a) / train_rate[a] + startup[a]) for a in learners)
        out[env_id] = {"steps_per_episode": T, "member_steps_per_s": {str(k): v for k, v in rate.items()},
                       "train_steps_per_s": train_rate, "train_startup_s": startup, "grid_s": grid, "cma_s": cma,
                       "eval_s": evals, "train_s": train}
    return out


def write_estimate(plan: Plan, data: Path) -> str:
    """Measure the plan's cost (:func:`estimate`), write it to ``data/estimate.json`` for
    the report, and return its text."""
    from agents.studies.report_v1 import estimate_text

    load = os.getloadavg()[0]
    est = estimate(plan)
    text = estimate_text(plan, est)
    data.mkdir(parents=True, exist_ok=True)
    (data / "estimate.json").write_text(json.dumps(
        {"command": plan.command() + " --estimate", "plan": asdict(plan), "measured": est, "text": text,
         "machine": machine(load), "written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, indent=1))
    return json.dumps(est, indent=1) + "\n" + text
