"""One transition between held shapes, planned and traced: what the planner does that a
constant cannot.

    python -m agents.studies.planner_trace --out DIR [--pair 8:9] [--seed 3000000]
                                           [--batch 32] [--horizon 20] [--every 5] [--steps 150]

From the held ``FROM`` state of DropPolygon-v2 (nominal damping and stiffness, no
impulses: the transition map's env, :mod:`agents.studies.transitions`) towards ``TO``
lobes, one episode of the CEM planner (:class:`agents.policies.planner.CEMPlanner`) and,
on the same start, one of the target's best constant from rest (the map's, read from
``--map`` when given, else the planner alone). Per step it keeps the forcing applied
(a′, f′), the shares of the old and the new lobe count and the phase of each one's power
against the forcing (the observation's in-phase and quadrature parts,
:mod:`drop_env.envs.interval`: the angle says whether the forcing pumps that mode or
brakes it, the length how fully its power swings at f′). Writes
``DIR/planner_trace-FROM-TO.json`` and ``.png`` (a′, f′; the two shares; the two
phases); the last line printed is JSON: per policy its return and time to target.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from drop_env.atomic import write_text
from drop_env.envs import rollout

from agents.evaluation.env_factory import make_eval_env
from agents.evaluation.time_to_target import segments
from agents.policies.basic import ConstantPolicy
from agents.policies.planner import CEMPlanner
from agents.studies.transitions import ENV_ID, env_kwargs, pair_name, parse_pair


def trace_episode(policy, pair, seed: int, steps: int) -> dict:
    """One episode of ``policy`` on ``pair``, traced step by step."""
    env = make_eval_env(ENV_ID, 1, env_kwargs(pair, steps, None))
    K = env.core.task.interval_size // 3  # the observation ends with the shares, in-phase and quadrature parts
    old, new = pair
    rows = {"a": [], "f": [], "time": [], "share_to": [], "share_from": [], "phase_to": [], "swing_to": [],
            "phase_from": [], "swing_from": []}

    def observe(step) -> None:
        if not step.running[0]:
            return
        info, tail = step.info, np.asarray(step.obs)[0, -3 * K:]
        shares, inphase, quad = tail[:K], tail[K:2 * K], tail[2 * K:]
        rows["a"].append(float(info["a"][0]))
        rows["f"].append(float(info["f"][0]))
        rows["time"].append(float(info["time"][0]))
        for tag, n in (("to", new), ("from", old)):
            if not n:  # the round drop has no old lobe count
                rows[f"share_{tag}"].append(math.nan)
                rows[f"phase_{tag}"].append(math.nan)
                rows[f"swing_{tag}"].append(math.nan)
                continue
            rows[f"share_{tag}"].append(float(shares[n - 1]))
            rows[f"phase_{tag}"].append(float(np.arctan2(inphase[n - 1], quad[n - 1])))
            rows[f"swing_{tag}"].append(float(np.hypot(inphase[n - 1], quad[n - 1])))

    try:
        ep = rollout.run(env, policy, seed, observe)
    finally:
        env.close()
    score = np.array([rows["share_to"]])
    trace = {"score": score, "time": np.array([rows["time"]]), "switched": np.zeros(score.shape, bool),
             "goal": np.full(score.shape, new)}
    built = segments(trace)[0]["time"]
    return {"return": float(ep.returns[0]), "time_to_target": None if math.isinf(built) else built, **rows}


def plot(traces: dict, pair, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    old, new = pair
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    for (name, tr), style in zip(traces.items(), ("-", "--")):
        t = np.array(tr["time"])
        axes[0].plot(t, tr["a"], style, label=f"{name}")
        axes[1].plot(t, tr["f"], style, label=f"{name}")
        axes[2].plot(t, tr["share_to"], style, color="C2", label=f"{name}: {new} lobes")
        if old:
            axes[2].plot(t, tr["share_from"], style, color="C3", label=f"{name}: {old} lobes")
        for tag, n, colour in (("to", new, "C2"), ("from", old, "C3")):
            if not n:
                continue
            swing = np.array(tr[f"swing_{tag}"])
            phase = np.where(swing > 0.2, tr[f"phase_{tag}"], np.nan)  # a phase only where the power swings
            axes[3].plot(t, phase, style, color=colour, label=f"{name}: {n} lobes")
    axes[0].set_ylabel("a′")
    axes[1].set_ylabel("f′")
    axes[2].set_ylabel("share")
    axes[2].axhline(0.5, color="grey", lw=0.5)
    axes[3].set_ylabel("phase of the power\nagainst the forcing (rad)")
    axes[3].set_xlabel("time")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper right")
    start = f"held {old}" if old else "the round drop"
    fig.suptitle(f"DropPolygon-v2 from {start} to {new} lobes")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="folder for the JSON and the PNG")
    p.add_argument("--pair", default="8:9", help="FROM:TO lobe counts (FROM 'relaxed' for the round drop)")
    p.add_argument("--seed", type=int, default=3_000_000)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--horizon", type=int, default=20)
    p.add_argument("--every", type=int, default=5)
    p.add_argument("--steps", type=int, default=150, help="episode length in env steps")
    p.add_argument("--map", default=None, help="a transitions.json whose best constant from rest is traced beside")
    args = p.parse_args(argv)
    try:
        pair = parse_pair(args.pair)
        planner = CEMPlanner(batch=args.batch, horizon=args.horizon, every=args.every, seed=0)
        if args.steps < 1:
            raise ValueError(f"--steps {args.steps} must be a positive number of env steps, e.g. 150")
    except ValueError as e:
        print(f"planner_trace: {e}", file=sys.stderr)
        raise SystemExit(2)
    policies = {f"planner B={args.batch} H={args.horizon} k={args.every}": planner}
    if args.map:
        entry = json.loads(Path(args.map).read_text())["results"].get(pair_name(pair))
        if entry is None:
            print(f"planner_trace: --map {args.map} has no pair {args.pair}", file=sys.stderr)
            raise SystemExit(2)
        a, f = entry["best-constant"]["constant"]
        policies[f"constant from rest ({a:g}, {f:g})"] = ConstantPolicy.from_forcing(ENV_ID, a, f)
    traces = {name: trace_episode(policy, pair, args.seed, args.steps) for name, policy in policies.items()}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "planner_trace-" + pair_name(pair).replace("->", "-")
    write_text(out / f"{stem}.json", json.dumps({"pair": args.pair, "seed": args.seed, "traces": traces}) + "\n")
    plot(traces, pair, out / f"{stem}.png")
    print(json.dumps({name: {"return": round(tr["return"], 3), "time_to_target": tr["time_to_target"]}
                      for name, tr in traces.items()}))


if __name__ == "__main__":
    main()
