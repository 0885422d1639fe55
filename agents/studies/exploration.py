"""Which exploration keeps PPO out of the locking trap: a measured comparison.

    python -m agents.studies.exploration --out runs/exploration [--seeds 5] [--jobs 2]
                                         [--ids ID ...] [--variants NAME ...] [--timesteps N]

On each id (default DropLocking-v1 and -v2) PPO trains ``--seeds`` runs per exploration
variant (:data:`VARIANTS`: changes to the id's block of ``--config``, by default
:data:`BASE`, the blocks the locking ids had in agents/training/hyperparams.yml before the
comparison chose theirs), at the block's budget unless ``--timesteps`` says otherwise; each run's best validated model (else its final one) is then scored on the
id's score-table test episodes (:func:`agents.evaluation.score_tables.score`) against
the table's best constant, and so is its final model. A run *escapes the trap* where its mean return is at
least 90 % of the best constant's on the same episodes; both models are counted, since a
run whose training falls into the trap can still have validated well early on.

Every training run is a train.py folder under ``--out`` (a killed run resumes from its
last checkpoint), every score a cached JSON; ``--jobs`` runs at once, logs in
``--out``/logs. Writes ``--out``/exploration.json and exploration.md; the last line
printed is JSON: per id and variant the runs that escape.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np
import yaml

from agents.studies.cache import cached, log, machine, short
from agents.studies.scheduler import Task, run_tasks, train_argv

IDS = ("drop_env/DropLocking-v1", "drop_env/DropLocking-v2")
FRACTION = 0.9  # of the best constant's return: what escaping the trap means
BASE = Path(__file__).with_name("exploration_base.yml")
# The spread of Locking-v1's previous gSDE block (log_std_init -1.78), given to the
# Gaussian variants so that they differ from it in how the noise moves, not in its size.
LOG_STD = -1.78
SLOW = {"gamma": 0.99, "clip_range": 0.1, "n_epochs": 4, "batch_size": 1024, "learning_rate": 0.000194}
VARIANTS = {
    "previous": {},  # the block as it was
    "fresh": {"use_sde": False, "log_std_init": LOG_STD},  # a new draw every step
    "held-25": {"use_sde": False, "log_std_init": LOG_STD, "noise_hold": 25},
    "held-rollout": {"use_sde": False, "log_std_init": LOG_STD, "noise_hold": 128},  # one draw a rollout
    # a spread of 0.05 (log 0.05 = -3.0): jitter of that size held for an episode keeps most
    # of a lock, drawn afresh every step it destroys it
    "fresh-small": {"use_sde": False, "log_std_init": -3.0},
    "held-rollout-small": {"use_sde": False, "log_std_init": -3.0, "noise_hold": 128},
    # RecurrentPPO's Locking-v1 optimisation (the learner that holds the lock in
    # docs/BASELINES.md): a longer horizon and smaller, fewer updates
    "previous-slow": dict(SLOW),
    "held-rollout-slow": {"use_sde": False, "log_std_init": LOG_STD, "noise_hold": 128, **SLOW},
}
VERSION = 3  # part of every score's cache key


def variant_block(env_id: str, changes: dict, config: Path) -> dict:
    """The id's PPO block in ``config`` (its own, else ``default``) with ``changes``;
    ``log_std_init`` goes into its policy_kwargs."""
    data = yaml.safe_load(Path(config).read_text())
    block = dict(data.get(env_id) or data["default"])
    changes = dict(changes)
    if "log_std_init" in changes:
        block["policy_kwargs"] = {**block.get("policy_kwargs", {}), "log_std_init": changes.pop("log_std_init")}
    block.update(changes)
    if not block.get("use_sde"):
        block.pop("sde_sample_freq", None)
    return block


def run_dir(out: Path, env_id: str, variant: str, seed: int) -> Path:
    return out / short(env_id) / f"{variant}-s{seed}"


def tasks(out: Path, ids, variants, seeds: int, timesteps: int | None, config: Path) -> list[Task]:
    todo = []
    for env_id in ids:
        for v in variants:
            path = out / "configs" / f"{short(env_id)}-{v}.yml"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(yaml.safe_dump({env_id: variant_block(env_id, VARIANTS[v], config)}))
            for s in range(seeds):
                budget = ["--timesteps", str(timesteps)] if timesteps else []
                cmd = train_argv(run_dir(out, env_id, v, s), ["--env", env_id, "--seed", str(s), "--config", str(path),
                                                              "--eval-episodes", "0", *budget], tuple(budget))
                if cmd is not None:
                    todo.append(Task(f"{short(env_id)} {v} s{s}", cmd))
    return todo


def score_run(run: Path, env_id: str) -> dict:
    """The run's best validated model (else its final one) and its final model on the
    score table's test episodes, against the table's best constant."""
    from agents.evaluation.score_tables import read_table, score
    from agents.policies.timed import TimedPolicy
    from agents.training.trained_policy import load_policy

    model = run / "best" if (run / "best" / "model.zip").exists() else run
    table = read_table(env_id)
    policy = TimedPolicy(load_policy(model))
    r = score(policy, table)
    final = score(load_policy(run), table)["mean"]["value"]
    best = r["references"]["best-constant"]
    train = json.loads((run / "train.json").read_text())
    return {"mean": r["mean"]["value"], "best_constant": best["mean"], "fraction": r["mean"]["value"] / best["mean"],
            "final_mean": final, "final_fraction": final / best["mean"],
            "difference": best["difference"], "episodes": r["episodes"], "model": str(model.relative_to(run.parent)),
            "timesteps": train["timesteps"], "train_wall_s": train["wall_s"],
            "inference_seconds_per_decision": policy.seconds_per_decision}


def validation_curve(run: Path) -> tuple[list[int], list[float]]:
    """The steps and mean returns of a run's validations (train.py's validation.csv)."""
    import csv

    with open(run / "validation.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [int(r["steps"]) for r in rows], [float(r["mean_return"]) for r in rows]


def summary(out: Path, ids, variants, seeds: int) -> dict:
    result = {"fraction": FRACTION, "seeds": seeds, "ids": {}, "machine": machine(os.getloadavg()[0])}
    for env_id in ids:
        result["ids"][env_id] = {}
        for v in variants:
            runs = []
            for s in range(seeds):
                run = run_dir(out, env_id, v, s)
                if (run / "train.json").exists():
                    runs.append(cached(out / "scores" / short(env_id) / f"{v}-s{s}.json",
                                       lambda run=run: score_run(run, env_id), {"version": VERSION, "run": str(run)}))
            fractions = [r["fraction"] for r in runs]
            finals = [r["final_fraction"] for r in runs]
            curves = [validation_curve(run_dir(out, env_id, v, s)) for s in range(seeds)
                      if (run_dir(out, env_id, v, s) / "validation.csv").exists()]
            result["ids"][env_id][v] = {
                "changes": VARIANTS[v], "runs": len(runs), "fractions": fractions, "final_fractions": finals,
                "escaped": int(sum(f >= FRACTION for f in fractions)),
                "final_escaped": int(sum(f >= FRACTION for f in finals)),
                # the mean over runs of the validations' mean return, at each validation's step
                "validation": ({"steps": curves[0][0], "mean_return": np.mean([c[1] for c in curves], axis=0).tolist()}
                               if curves and all(c[0] == curves[0][0] for c in curves) else None),
                "mean_return": float(np.mean([r["mean"] for r in runs])) if runs else None,
                "best_constant": runs[0]["best_constant"] if runs else None,
                "timesteps": runs[0]["timesteps"] if runs else None,
                "train_wall_s": float(np.mean([r["train_wall_s"] for r in runs])) if runs else None,
                "inference_seconds_per_decision": float(np.median([r["inference_seconds_per_decision"]
                                                                   for r in runs])) if runs else None}
    return result


def markdown(result: dict) -> str:
    lines = ["| id | exploration | changes to the block | runs ≥ 90 % of the best constant: best validated "
             "(final) model | return per run, best validated | final | validations, mean over runs | best constant | "
             "env steps | train s / run | inference ms / decision |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for env_id, by in result["ids"].items():
        for v, r in by.items():
            if not r["runs"]:
                continue
            changes = ", ".join(f"{k} {val}" for k, val in r["changes"].items()) or "none"
            per_run = ", ".join(f"{f * r['best_constant']:.1f}" for f in r["fractions"])
            final = ", ".join(f"{f * r['best_constant']:.1f}" for f in r["final_fractions"])
            c = r["validation"]
            curve = "—" if c is None else ", ".join(f"{m:.1f}" for m in c["mean_return"])
            lines.append(f"| {short(env_id)} | {v} | {changes} | {r['escaped']} / {r['runs']} "
                         f"({r['final_escaped']} / {r['runs']}) | {per_run} | {final} | {curve} | "
                         f"{r['best_constant']:.1f} | {r['timesteps']} | "
                         f"{r['train_wall_s']:.0f} | {1e3 * r['inference_seconds_per_decision']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.studies.exploration", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=Path("runs", "exploration"))
    p.add_argument("--ids", nargs="+", default=list(IDS))
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), help=f"some of {', '.join(VARIANTS)}")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--timesteps", type=int, default=None, help="env steps a run (default: the block's n_timesteps)")
    p.add_argument("--config", type=Path, default=BASE, help=f"the blocks the variants change (default {BASE.name})")
    args = p.parse_args(argv)
    unknown = [v for v in args.variants if v not in VARIANTS]
    bad = [f"--{n} {getattr(args, n)}" for n in ("seeds", "jobs") if getattr(args, n) < 1]
    if unknown or bad or (args.timesteps is not None and args.timesteps < 1):
        what = f"unknown variant(s) {', '.join(unknown)}; use some of {', '.join(VARIANTS)}" if unknown else \
            f"{(bad or [f'--timesteps {args.timesteps}'])[0]} must be >= 1"
        print(f"exploration: {what}", file=sys.stderr)
        return 2
    todo = tasks(args.out, args.ids, args.variants, args.seeds, args.timesteps, args.config)
    log(f"exploration: {len(todo)} training runs to go, {args.jobs} at a time")
    failed = run_tasks(todo, args.jobs, args.out / "logs", desc="exploration")
    result = summary(args.out, args.ids, args.variants, args.seeds)
    (args.out / "exploration.json").write_text(json.dumps(result, indent=1))
    (args.out / "exploration.md").write_text(markdown(result))
    print(markdown(result))
    print(json.dumps({i: {v: {"best": f"{r['escaped']}/{r['runs']}", "final": f"{r['final_escaped']}/{r['runs']}"}
                          for v, r in by.items()} for i, by in result["ids"].items()}))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
