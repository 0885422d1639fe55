"""Does the v1 step (RK4 at dt = 0.04) give the rewards of dt = 0.001?

    python benchmarks/v1_step_check.py [--cells 24] [--random 8] [--steps 150] [--dts 0.04 0.001]

For each v1 id, the same members run at every dt of ``--dts`` (the first is the one
checked, the last the reference): ``--cells`` constant actions spread over the action box
(a Latin-hypercube draw from ``--seed``) and ``--random`` sequences of uniform random
actions, every member with its own seed, identical across the dts. ``sample_every`` is
scaled with dt so the rewards are read at the same times. Per member the mean reward per
step over the episode (``--steps``; the shape task with holds of ``--holds`` time units so
that its targets switch within it) is compared between the checked dt and the reference:
printed per id is max and mean |Δ mean reward|, the largest |Δ reward| of one step, and
how many members ended (blew up or folded) at one dt and not the other, and at both but
at different steps. Last line: JSON.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import gymnasium as gym
import numpy as np

import drop_env  # noqa: F401  (registers the ids)
from drop_env.envs import v1

IDS = ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1")


def actions(n_cells: int, n_random: int, steps: int, seed: int) -> np.ndarray:
    """(steps, members, 2) in [-1, 1]: constant cells first, then random sequences."""
    rng = np.random.default_rng(seed)
    strata = (np.arange(n_cells)[:, None] + rng.uniform(size=(n_cells, 2))) / n_cells
    cells = np.stack([rng.permutation(strata[:, 0]), rng.permutation(strata[:, 1])], -1) * 2 - 1
    constant = np.broadcast_to(cells, (steps, n_cells, 2))
    random = rng.uniform(-1, 1, (steps, n_random, 2))
    return np.concatenate([constant, random], axis=1).astype(np.float32)


def run(env_id: str, dt: float, u: np.ndarray, seed: int, extra: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per-step rewards (steps, members) until each member's episode ends, and the step
    at which it ended early (-1: ran to the end)."""
    from tqdm import tqdm

    steps, n, _ = u.shape
    base = {"drop_env/DropPolygon-v1": v1.POLYGON, "drop_env/DropLocking-v1": v1.LOCKING,
            "drop_env/DropShape-v1": v1.SHAPE}[env_id]
    sample_every = round(base["sample_every"] * base["dt"] / dt)
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=None,
                       dt=dt, sample_every=sample_every, **extra)
    env.reset(seed=seed)
    core = env.unwrapped.core  # stepped directly: a member that ended stays frozen, uncounted
    rewards = np.zeros((steps, n))
    ended = np.full(n, -1)
    for t in tqdm(range(steps), desc=f"{env_id} dt={dt}", leave=False, file=sys.stderr, mininterval=10.0):
        running = ended < 0
        _, r, terminated, _ = core.step(u[t])
        rewards[t] = np.where(running, r, 0.0)
        ended[running & terminated] = t
        if not (ended < 0).any():
            break
    env.close()
    return rewards, ended


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ids", nargs="*", default=list(IDS))
    p.add_argument("--cells", type=int, default=24, help="constant actions (Latin hypercube over the box)")
    p.add_argument("--random", type=int, default=8, help="random action sequences")
    p.add_argument("--steps", type=int, default=v1.MAX_EPISODE_STEPS["polygon"], help="steps per episode")
    p.add_argument("--dts", type=float, nargs="+", default=[v1.DT, 0.001], help="checked dt(s), reference last")
    p.add_argument("--holds", type=float, nargs=2, default=(100.0, 300.0), help="shape task hold_range")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    u = actions(args.cells, args.random, args.steps, args.seed)
    out = {"steps": args.steps, "cells": args.cells, "random": args.random, "reference_dt": args.dts[-1], "ids": {}}
    t0 = time.perf_counter()
    for env_id in args.ids:
        extra = {"hold_range": tuple(args.holds)} if "Shape" in env_id else {}
        runs = {dt: run(env_id, dt, u, args.seed, extra) for dt in args.dts}
        ref_r, ref_end = runs[args.dts[-1]]
        for dt in args.dts[:-1]:
            r, end = runs[dt]
            both = (end < 0) & (ref_end < 0)  # members that ran the whole episode at both steps
            d_mean = np.abs(r.mean(axis=0) - ref_r.mean(axis=0))
            d_step = np.abs(r - ref_r)[:, both]
            row = {
                "max_abs_d_mean_reward": float(d_mean.max()),
                "mean_abs_d_mean_reward": float(d_mean.mean()),
                "max_abs_d_mean_reward_constant": float(d_mean[: args.cells].max()),
                "max_abs_d_mean_reward_random": float(d_mean[args.cells:].max()) if args.random else None,
                "max_abs_d_step_reward": float(d_step.max()) if d_step.size else None,
                "ended_at_one_dt_only": int(np.sum((end < 0) != (ref_end < 0))),
                "ended_at_both": int(np.sum((end >= 0) & (ref_end >= 0))),
                "ended_at_both_different_step": int(np.sum((end >= 0) & (ref_end >= 0) & (end != ref_end))),
                "max_abs_d_mean_reward_both_ran": float(d_mean[both].max()) if both.any() else None,
                "mean_reward_range": [float(ref_r.mean(axis=0).min()), float(ref_r.mean(axis=0).max())],
            }
            out["ids"].setdefault(env_id, {})[str(dt)] = row
            print(f"{env_id} dt={dt} vs {args.dts[-1]}: max |Δ mean reward| {row['max_abs_d_mean_reward']:.4f} "
                  f"(constant {row['max_abs_d_mean_reward_constant']:.4f}, random "
                  f"{row['max_abs_d_mean_reward_random']}), mean {row['mean_abs_d_mean_reward']:.4f}, "
                  f"max |Δ step reward| {row['max_abs_d_step_reward']}, ended at one dt only "
                  f"{row['ended_at_one_dt_only']}, at both {row['ended_at_both']} "
                  f"({row['ended_at_both_different_step']} at different steps), max |Δ mean reward| of the members "
                  f"that ran through at both {row['max_abs_d_mean_reward_both_ran']}; reference mean rewards "
                  f"{row['mean_reward_range'][0]:.3f}..{row['mean_reward_range'][1]:.3f}", flush=True)
    out["seconds"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
