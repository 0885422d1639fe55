"""Which targets can forcing reach? Grid-search constant forcing and run a random policy.

    python -m drop_env.envs.achievability [--na 13] [--nf 21] [--random 32] [--write]
                                          [--kw damping=relative --kw b=0.5 ...]

For each id, every cell of a grid over (a′, f′) (the whole action box) is one member of
ONE vector env, held at its constant action for a full episode; the per-step reward of
every target is read from ``info`` (``lobe_shares`` / ``lock_scores`` hold the task score
of every target, so one run serves all targets). A random policy (uniform actions each
step) runs as another batch. With ``--write`` the table replaces the marked section of
docs/ENVIRONMENTS.md. A target is *reachable* when its best constant forcing earns a
mean task reward >= 0.5 per step; the suggested default is the reachable target where
control matters most (largest gap between the best constant forcing and random).
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from . import MAX_EPISODE_STEPS
from .locking_task import CANDIDATE_RATIOS

REACHABLE = 0.5
DOC = Path(__file__).resolve().parents[2] / "docs" / "ENVIRONMENTS.md"
BEGIN, END = "<!-- achievability:begin -->", "<!-- achievability:end -->"

TASKS = {
    # id: (info key of every target's score, the targets, their names)
    "drop_env/DropPolygon-v0": ("lobe_shares", tuple(range(1, 13)), "target_lobes"),
    "drop_env/DropLocking-v0": ("lock_scores", CANDIDATE_RATIOS, "target_ratio"),
}


def vector_env(env_id: str, batch: int, steps: int, kwargs: dict):
    return gym.make_vec(env_id, num_envs=batch, vectorization_mode="vector_entry_point",
                        max_episode_steps=steps, **kwargs)


def parse_kw(items: list[str]) -> dict:
    """``key=value`` pairs; values read as Python literals where they parse as one."""
    import ast

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--kw {item!r}: write key=value, e.g. damping=relative")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def episode_scores(env, env_id: str, actions_of, steps: int, seed: int, desc: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean per-step task score of every target for the members of ``env`` over one
    episode of ``steps`` steps, counting only steps before a member's episode ends
    (blow-up), and the blow-up flags. ``actions_of(t)`` gives the actions of step t."""
    from tqdm import tqdm

    key, targets, _ = TASKS[env_id]
    batch = env.num_envs
    env.reset(seed=seed)
    total = np.zeros((batch, len(targets)))
    running = np.ones(batch, bool)
    blew_up = np.zeros(batch, bool)
    for t in tqdm(range(steps), desc=desc, leave=False, file=sys.stderr, mininterval=5.0):
        _, _, terminated, _, info = env.step(actions_of(t))
        scores = np.asarray(info[key])[:, : len(targets)]
        total += np.where(running[:, None], scores, 0.0)
        blew_up |= running & terminated
        running &= ~terminated
    env.close()
    return total / steps, blew_up


def survey(env_id: str, na: int, nf: int, n_random: int, steps: int, seed: int, kwargs: dict) -> dict:
    _, targets, name = TASKS[env_id]
    ua, uf = np.meshgrid(np.linspace(-1, 1, na), np.linspace(-1, 1, nf), indexing="ij")
    grid = np.stack([ua.ravel(), uf.ravel()], axis=-1).astype(np.float32)
    env = vector_env(env_id, len(grid), steps, kwargs)
    a_vals, f_vals = env.unwrapped.core.map_actions(grid)
    const, const_blow = episode_scores(env, env_id, lambda t: grid, steps, seed, f"{env_id} grid")
    rng = np.random.default_rng(seed + 1)
    rand_actions = rng.uniform(-1, 1, (steps, n_random, 2)).astype(np.float32)
    rand, rand_blow = episode_scores(vector_env(env_id, n_random, steps, kwargs), env_id, lambda t: rand_actions[t],
                                     steps, seed + 10_000, f"{env_id} random")
    rows = []
    for k, target in enumerate(targets):
        best = int(np.argmax(const[:, k]))
        rows.append({
            name: target,
            "best_a": float(a_vals[best]), "best_f": float(f_vals[best]),
            "best_constant": float(const[best, k]),
            "cells_reaching": int(np.sum(const[:, k] >= REACHABLE)),
            "random_mean": float(rand[:, k].mean()), "random_std": float(rand[:, k].std()),
        })
    reachable = [r for r in rows if r["best_constant"] >= REACHABLE]
    default = max(reachable, key=lambda r: r["best_constant"] - r["random_mean"])[name] if reachable else None
    return {"id": env_id, "target_name": name, "kwargs": kwargs, "rows": rows, "suggested_default": default,
            "grid": [na, nf], "cells": len(grid), "random_episodes": n_random, "steps": steps,
            "constant_blow_ups": int(const_blow.sum()), "random_blow_ups": int(rand_blow.sum())}


def markdown(results: list[dict], seconds: float) -> str:
    kw = results[0]["kwargs"]
    kw_text = ", ".join(f"{k}={v!r}" for k, v in kw.items()) if kw else "default keywords"
    lines = [BEGIN, "",
             f"Measured by `python -m drop_env.envs.achievability --write` in {seconds:.0f} s "
             f"({kw_text}; rewards are the mean task reward per step over one episode of "
             f"{results[0]['steps']} steps, control cost 0).", ""]
    for res in results:
        name = res["target_name"]
        lines += [f"### {res['id']}", "",
                  f"Constant forcing on a {res['grid'][0]} × {res['grid'][1]} grid over (a′, f′) "
                  f"({res['cells']} cells, one seed each; {res['constant_blow_ups']} blew up), "
                  f"random policy: {res['random_episodes']} episodes ({res['random_blow_ups']} blew up). "
                  f"Reachable: best constant >= {REACHABLE}.", "",
                  f"| {name} | best a′ | best f′ | best constant | cells >= {REACHABLE} | random policy |",
                  "|---|---|---|---|---|---|"]
        for r in res["rows"]:
            lines.append(f"| {r[name]} | {r['best_a']:.2f} | {r['best_f']:.2f} | {r['best_constant']:.3f} | "
                         f"{r['cells_reaching']} | {r['random_mean']:.3f} ± {r['random_std']:.3f} |")
        d = res["suggested_default"]
        lines += ["", f"Suggested default {name}: **{d}**" if d is not None else
                  f"No {name} is reachable by constant forcing.", ""]
    lines.append(END)
    return "\n".join(lines)


def write_doc(section: str) -> None:
    text = DOC.read_text() if DOC.exists() else ""
    if BEGIN in text and END in text:
        text = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: section, text, flags=re.S)
    else:
        text = text + "\n## Achievability\n\n" + section + "\n"
    DOC.write_text(text)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--na", type=int, default=13, help="grid points over a′ (the action's full range)")
    p.add_argument("--nf", type=int, default=21, help="grid points over f′")
    p.add_argument("--random", type=int, default=32, help="random-policy episodes")
    p.add_argument("--steps", type=int, default=MAX_EPISODE_STEPS, help="steps per episode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ids", nargs="*", default=list(TASKS), help="env ids to survey")
    p.add_argument("--kw", action="append", default=[], help="an env keyword as key=value (repeatable)")
    p.add_argument("--write", action="store_true", help="write the table into docs/ENVIRONMENTS.md")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    kwargs = parse_kw(args.kw)
    results = [survey(i, args.na, args.nf, args.random, args.steps, args.seed, kwargs) for i in args.ids]
    seconds = time.perf_counter() - t0
    section = markdown(results, seconds)
    print(section)
    if args.write:
        write_doc(section)
    print(json.dumps([{"id": r["id"], "suggested_default": r["suggested_default"]} for r in results]))


if __name__ == "__main__":
    main()
