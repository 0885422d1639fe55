"""Which targets can forcing reach? Grid-search constant forcing and run a random policy.

    python -m drop_env.envs.achievability [--na 13] [--nf 21] [--random 32] [--out docs]
                                          [--kw damping=relative --kw b=0.5 ...]
    python -m drop_env.envs.achievability --id drop_env/DropShape-v1 --json   # a v1 id

For each id, every cell of a grid over (a′, f′) (the whole action box) is one member of
ONE vector env, held at its constant action for a full episode; the per-step reward of
every target is read from ``info`` (``lobe_shares`` / ``lock_scores`` hold the task score
of every target, so one run serves all targets). A random policy (uniform actions each
step) runs as another batch. With ``--out DIR`` the table replaces the marked section of
``DIR/ENVIRONMENTS.md`` (``--out docs``: docs/ENVIRONMENTS.md, on purpose). A target is
*reachable* when its best constant forcing earns a mean task reward >= 0.5 per step; the
suggested default is the reachable target where control matters most (largest gap
between the best constant forcing and random).

The v1 ids (``--id``; v1 grids default to steps of 0.25 in a′ and 0.025 in f′ over the v1
box, episodes of the registered length) are read more strictly: a target is reachable
when some constant *holds* its share (lock score) >= 0.5 over the last quarter of the
episode, after its build-up. Their rows add that figure, the mean reward per step with
the control cost and the instability penalty (and whether the best cell of that reward
lies inside the box or on its edge). For ``DropShape-v1`` the survey runs policies on
the goal-conditioned env, all with the same seeds (so the same goal schedules): every
grid cell as a single constant, the per-goal oracle (each goal's best constant from the
``DropPolygon-v1`` grid, switched when the goal switches) and a random policy;
``single_constant_over_oracle`` is the best single constant's return over the oracle's.
The last line is JSON: per id its suggested default, and ``reachable_polygon_targets``,
``reachable_locking_targets``, ``single_constant_over_oracle`` where surveyed (with
``--json`` every figure as well).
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

from . import MAX_EPISODE_STEPS, rollout, v1
from .locking_task import CANDIDATE_RATIOS

REACHABLE = 0.5
DOC = "ENVIRONMENTS.md"  # the document in --out whose marked section the v0 table is
BEGIN, END = "<!-- achievability:begin -->", "<!-- achievability:end -->"

TASKS = {
    # id: (info key of every target's score, the targets, their names)
    "drop_env/DropPolygon-v0": ("lobe_shares", tuple(range(1, 13)), "target_lobes"),
    "drop_env/DropLocking-v0": ("lock_scores", CANDIDATE_RATIOS, "target_ratio"),
    "drop_env/DropPolygon-v1": ("lobe_shares", tuple(range(1, 13)), "target_lobes"),
    "drop_env/DropLocking-v1": ("lock_scores", CANDIDATE_RATIOS, "target_ratio"),
}
# the shape survey takes each goal's constant from the polygon survey
POLYGON_V1, SHAPE_V1 = "drop_env/DropPolygon-v1", "drop_env/DropShape-v1"
V1_IDS = (POLYGON_V1, "drop_env/DropLocking-v1", SHAPE_V1)
V1_GRID = (25, 19)  # steps of 0.25 in a′ and 0.025 in f′ over the v1 box: narrow tongues show
SHAPE_GRID = (7, 10)  # a′ steps of 1, f′ of 0.05; the per-goal best cells are added to it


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
    key, targets, _ = TASKS[env_id]
    total = np.zeros((env.num_envs, len(targets)))

    def observe(step) -> None:
        total[:] += np.where(step.running[:, None], np.asarray(step.info[key])[:, : len(targets)], 0.0)

    ep = _run(env, lambda t, obs: actions_of(t), seed, observe, steps, desc)
    return total / steps, ep.terminated


def _run(env, actions_of, seed, observe, steps: int, desc: str):
    """The episode loop (:func:`drop_env.envs.rollout.run`) with a progress bar; closes ``env``."""
    from tqdm import tqdm

    with tqdm(total=steps, desc=desc, leave=False, file=sys.stderr, mininterval=5.0) as bar:
        ep = rollout.run(env, rollout.Scripted(actions_of), seed, observe, bar)
    env.close()
    return ep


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


def _grid(na: int, nf: int) -> np.ndarray:
    ua, uf = np.meshgrid(np.linspace(-1, 1, na), np.linspace(-1, 1, nf), indexing="ij")
    return np.stack([ua.ravel(), uf.ravel()], axis=-1).astype(np.float32)


def v1_episode(env, actions_of, steps: int, seeds, key: str | None, desc: str) -> dict:
    """One episode of every member of the vector env ``env`` (reset with ``seeds``, one per
    member), counting only steps before a member's episode ends: the per-step scores of
    every target under ``key`` (the step a member ends gets none), the returns, the
    blow-up flags, and ``other``, the reward less the task score (control cost, penalty).
    ``actions_of(t, obs)`` gives the actions of step t."""
    scores, other = [], np.zeros((steps, env.num_envs))

    def observe(step) -> None:
        other[step.t] = np.where(step.running, step.reward - step.info["reward_task"], 0.0)  # control cost and penalty
        if key is not None:
            scores.append(np.where((step.running & ~step.terminated)[:, None], np.asarray(step.info[key], float), 0.0))

    ep = _run(env, actions_of, list(seeds), observe, steps, desc)
    if key is not None:  # the steps after every member ended score nothing
        scores += [np.zeros_like(scores[0])] * (steps - len(scores))
    return {"scores": np.array(scores) if key is not None else None, "returns": ep.returns, "other": other,
            "blew_up": ep.terminated}


def _on_edge(u: np.ndarray) -> bool:
    return bool(np.any(np.isclose(np.abs(u), 1.0)))


def survey_v1(env_id: str, na: int, nf: int, n_random: int, steps: int, seed: int, kwargs: dict) -> dict:
    """The v1 reading of one task id: constant cells and a random policy, the target
    scores over the whole episode and over its last quarter, and every target's reward
    with the control cost and the penalty."""
    key, targets, name = TASKS[env_id]
    grid = _grid(na, nf)
    env = vector_env(env_id, len(grid), steps, kwargs)
    core = env.unwrapped.core
    a_vals, f_vals = core.map_actions(grid)
    seeds = [seed + i for i in range(len(grid))]
    const = v1_episode(env, lambda t, o: grid, steps, seeds, key, f"{env_id} grid")
    rng = np.random.default_rng(seed + 1)
    rand_actions = rng.uniform(-1, 1, (steps, n_random, 2)).astype(np.float32)
    rand = v1_episode(vector_env(env_id, n_random, steps, kwargs), lambda t, o: rand_actions[t], steps,
                      [seed + 10_000 + i for i in range(n_random)], key, f"{env_id} random")
    quarter = slice(steps - steps // 4, steps)
    c_mean = const["scores"].mean(axis=0)[:, : len(targets)]
    c_last = const["scores"][quarter].mean(axis=0)[:, : len(targets)]
    r_mean = rand["scores"].mean(axis=0)[:, : len(targets)]
    # reward of target k = its score minus the control cost and the penalty (the same for all)
    c_other, r_other = const["other"].sum(axis=0) / steps, rand["other"].sum(axis=0) / steps
    rows = []
    for k, target in enumerate(targets):
        best = int(np.argmax(c_mean[:, k]))
        held = int(np.argmax(c_last[:, k]))
        reward = c_mean[:, k] + c_other
        best_r = int(np.argmax(reward))
        rows.append({
            name: target,
            "best_a": float(a_vals[best]), "best_f": float(f_vals[best]),
            "best_constant": float(c_mean[best, k]),
            "held_a": float(a_vals[held]), "held_f": float(f_vals[held]),
            "best_last_quarter": float(c_last[held, k]),
            "cells_reaching": int(np.sum(c_last[:, k] >= REACHABLE)),
            "best_reward": float(reward[best_r]), "best_reward_a": float(a_vals[best_r]),
            "best_reward_f": float(f_vals[best_r]), "best_reward_on_edge": _on_edge(grid[best_r]),
            "random_mean": float(r_mean[:, k].mean()), "random_std": float(r_mean[:, k].std()),
            "random_reward": float((r_mean[:, k] + r_other).mean()),
        })
    reachable = [r for r in rows if r["best_last_quarter"] >= REACHABLE]
    default = max(reachable, key=lambda r: r["best_reward"] - r["random_reward"])[name] if reachable else None
    return {"id": env_id, "target_name": name, "kwargs": kwargs, "rows": rows, "suggested_default": default,
            "reachable": [r[name] for r in reachable], "grid": [na, nf], "cells": len(grid),
            "random_episodes": n_random, "steps": steps, "time_units": steps * core.config.n_substeps * core.config.dt,
            "control_cost": core.config.control_cost,
            "constant_blow_ups": int(const["blew_up"].sum()), "random_blow_ups": int(rand["blew_up"].sum())}


def survey_shape(polygon: dict, na: int, nf: int, n_seeds: int, n_random: int, steps: int, seed: int,
                 kwargs: dict) -> dict:
    """DropShape-v1 under single constants (a grid plus every goal's best cells), the
    per-goal oracle and a random policy, each over the same ``n_seeds`` goal schedules."""
    env_id = SHAPE_V1
    probe = vector_env(env_id, 1, steps, kwargs)
    goals = tuple(int(g) for g in probe.unwrapped.core.task.goals)
    core = probe.unwrapped.core
    probe.close()
    by_lobes = {r["target_lobes"]: r for r in polygon["rows"]}
    missing = [g for g in goals if g not in by_lobes]
    if missing:
        raise ValueError(f"goals {missing} are not in the DropPolygon-v1 survey's targets")

    def action_of(a, f):
        (a_lo, a_hi), (f_lo, f_hi) = core.config.a_range, core.config.f_range
        return [2 * (a - a_lo) / (a_hi - a_lo) - 1, 2 * (f - f_lo) / (f_hi - f_lo) - 1]

    # Each goal's constant from the DropPolygon-v1 grid, two readings of "best": the best
    # mean reward over an episode from rest ("episode") and the best share held over its
    # last quarter ("held"). The oracle is the better of the two per-goal policies.
    sets = {"episode": np.array([action_of(by_lobes[g]["best_reward_a"], by_lobes[g]["best_reward_f"])
                                 for g in goals], np.float32),
            "held": np.array([action_of(by_lobes[g]["held_a"], by_lobes[g]["held_f"]) for g in goals], np.float32)}
    n_grid = na * nf
    cells = np.concatenate([_grid(na, nf), sets["episode"], sets["held"]])
    seeds = [seed + j for j in range(n_seeds)]
    members = np.repeat(cells, n_seeds, axis=0)
    env = vector_env(env_id, len(members), steps, kwargs)
    a_vals, f_vals = (x[::n_seeds] for x in env.unwrapped.core.map_actions(members))
    const = v1_episode(env, lambda t, o: members, steps, seeds * len(cells), None, f"{env_id} constants")
    per_seed = const["returns"].reshape(len(cells), n_seeds)
    returns = per_seed.mean(axis=1)
    best = int(np.argmax(returns))

    table = np.concatenate([np.repeat(sets["episode"][None], n_seeds, 0), np.repeat(sets["held"][None], n_seeds, 0)])

    def oracle(t, obs):  # members 0..n-1 follow the "episode" constants, n..2n-1 the "held" ones
        return table[np.arange(len(table)), np.argmax(obs["desired_goal"], axis=1)]

    orc = v1_episode(vector_env(env_id, 2 * n_seeds, steps, kwargs), oracle, steps, seeds * 2, None,
                     f"{env_id} oracle")
    by_set = {"episode": orc["returns"][:n_seeds], "held": orc["returns"][n_seeds:]}
    chosen = max(by_set, key=lambda k: by_set[k].mean())
    offset = n_grid + (0 if chosen == "episode" else len(goals))
    orc_returns = by_set[chosen]
    rng = np.random.default_rng(seed + 1)
    rand_actions = rng.uniform(-1, 1, (steps, n_random, 2)).astype(np.float32)
    rnd = v1_episode(vector_env(env_id, n_random, steps, kwargs), lambda t, o: rand_actions[t], steps,
                     [seed + j for j in range(n_random)], None, f"{env_id} random")
    oracle_return = float(orc_returns.mean())
    return {
        "id": env_id, "goals": list(goals), "steps": steps, "seeds": n_seeds, "grid": [na, nf],
        "cells": len(cells), "time_units": steps * core.config.n_substeps * core.config.dt,
        "oracle_constants": {str(g): [float(a_vals[offset + i]), float(f_vals[offset + i])]
                             for i, g in enumerate(goals)},
        "oracle_reading": chosen,
        "oracle_returns_by_reading": {k: float(v.mean()) for k, v in by_set.items()},
        "oracle_return": oracle_return, "oracle_return_std": float(orc_returns.std()),
        "best_single_constant": [float(a_vals[best]), float(f_vals[best])],
        "best_single_constant_return": float(returns[best]),
        "random_return": float(rnd["returns"].mean()),
        # the spread over goal schedules: each seed's best-single-constant return and oracle return
        "best_single_constant_return_per_seed": per_seed[best].tolist(),
        "oracle_return_per_seed": orc_returns.tolist(),
        "single_constant_over_oracle": float(returns[best] / oracle_return) if oracle_return > 0 else None,
        "blow_ups": {"constants": int(const["blew_up"].sum()), "oracle": int(orc["blew_up"].sum()),
                     "random": int(rnd["blew_up"].sum())},
    }


def markdown_v1(res: dict) -> str:
    name = res["target_name"]
    lines = [f"### {res['id']}", "",
             f"`python -m drop_env.envs.achievability --id {res['id']}`: constant forcing on a "
             f"{res['grid'][0]} × {res['grid'][1]} grid over the box ({res['cells']} cells, one seed each; "
             f"{res['constant_blow_ups']} folded or blew up), random policy: {res['random_episodes']} episodes "
             f"({res['random_blow_ups']} folded or blew up); episodes of {res['steps']} steps "
             f"({res['time_units']:g} time units), control cost {res['control_cost']:g}. Reachable: "
             f"some cell holds >= {REACHABLE} over the last quarter.", "",
             f"| {name} | held best (a′, f′) | last quarter | cells | episode mean: best (a′, f′) | best | "
             f"best reward (a′, f′) | reward | random score | random reward |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        edge = " (edge)" if r["best_reward_on_edge"] else ""
        lines.append(
            f"| {r[name]} | ({r['held_a']:.2f}, {r['held_f']:.3f}) | {r['best_last_quarter']:.3f} | "
            f"{r['cells_reaching']} | ({r['best_a']:.2f}, {r['best_f']:.3f}) | {r['best_constant']:.3f} | "
            f"({r['best_reward_a']:.2f}, {r['best_reward_f']:.3f}){edge} | {r['best_reward']:.3f} | "
            f"{r['random_mean']:.3f} ± {r['random_std']:.3f} | {r['random_reward']:.3f} |")
    lines += ["", f"Reachable {name}: {res['reachable']}; suggested default (largest gap of best reward "
              f"over the random policy's): **{res['suggested_default']}**", ""]
    return "\n".join(lines)


def markdown_shape(res: dict) -> str:
    oc = ", ".join(f"{g}: ({a:.2f}, {f:.3f})" for g, (a, f) in res["oracle_constants"].items())
    return "\n".join([
        f"### {res['id']}", "",
        f"`python -m drop_env.envs.achievability --id {res['id']}`: goals {res['goals']}, episodes of "
        f"{res['steps']} steps ({res['time_units']:g} time units), {res['seeds']} seeds (the same goal "
        f"schedules for every policy); single constants: a {res['grid'][0]} × {res['grid'][1]} grid plus the "
        f"oracle's cells ({res['cells']}).", "",
        "| policy | return per episode |", "|---|---|",
        f"| per-goal oracle, the better of its readings {res['oracle_returns_by_reading']}: "
        f"{res['oracle_reading']} ({oc}) | {res['oracle_return']:.1f} ± {res['oracle_return_std']:.1f} |",
        f"| best single constant ({res['best_single_constant'][0]:.2f}, {res['best_single_constant'][1]:.3f}) | "
        f"{res['best_single_constant_return']:.1f} |",
        f"| random policy | {res['random_return']:.1f} |", "",
        f"Best single constant / oracle: **{res['single_constant_over_oracle']:.3f}** "
        f"(blow-ups: {res['blow_ups']})", ""])


def markdown(results: list[dict], seconds: float, out: str = "docs") -> str:
    kw = results[0]["kwargs"]
    kw_text = ", ".join(f"{k}={v!r}" for k, v in kw.items()) if kw else "default keywords"
    lines = [BEGIN, "",
             f"Measured by `python -m drop_env.envs.achievability --out {out}` in {seconds:.0f} s "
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


def write_doc(section: str, out: str | Path) -> Path:
    """Replace the marked section of ``out/ENVIRONMENTS.md`` (append it where there is none)."""
    doc = Path(out) / DOC
    text = doc.read_text() if doc.exists() else ""
    if BEGIN in text and END in text:
        text = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: section, text, flags=re.S)
    else:
        text = text + "\n## Achievability\n\n" + section + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    return doc


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--na", type=int, default=None, help="grid points over a′ (v0: 13, v1: 25)")
    p.add_argument("--nf", type=int, default=None, help="grid points over f′ (v0: 21, v1: 19)")
    p.add_argument("--random", type=int, default=32, help="random-policy episodes")
    p.add_argument("--steps", type=int, default=None, help="steps per episode (default: the id's registered limit)")
    p.add_argument("--seeds", type=int, default=8, help="DropShape-v1: goal schedules every policy runs")
    p.add_argument("--shape-grid", type=int, nargs=2, default=SHAPE_GRID, metavar=("NA", "NF"),
                   help="DropShape-v1: the single constants' grid (the oracle's cells are added)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ids", nargs="*", default=None, help="env ids to survey (default: the v0 ids)")
    p.add_argument("--id", action="append", default=[], help="an env id to survey (repeatable)")
    p.add_argument("--kw", action="append", default=[], help="an env keyword as key=value (repeatable)")
    p.add_argument("--out", default=None, help="write the v0 table into OUT/ENVIRONMENTS.md (--out docs: docs/)")
    p.add_argument("--json", action="store_true", help="put every figure into the last line's JSON")
    args = p.parse_args(argv)
    ids = list(args.id) + list(args.ids or [])
    if not ids:
        ids = [i for i in TASKS if i.endswith("-v0")]
    unknown = [i for i in ids if i not in TASKS and i not in V1_IDS]
    if unknown:
        raise SystemExit(f"unknown id(s) {unknown}; use some of {list(TASKS) + ['drop_env/DropShape-v1']}")
    t0 = time.perf_counter()
    kwargs = parse_kw(args.kw)
    v0_ids = [i for i in ids if i.endswith("-v0")]
    results = [survey(i, args.na or 13, args.nf or 21, args.random, args.steps or MAX_EPISODE_STEPS, args.seed,
                      kwargs) for i in v0_ids]
    if results:
        section = markdown(results, time.perf_counter() - t0, args.out or "docs")
        print(section)
        if args.out:
            write_doc(section, args.out)
    summary = {"ids": {r["id"]: {"suggested_default": r["suggested_default"]} for r in results}}
    full = {"v0": results}
    v1_results = {}

    def steps_of(env_id):
        return args.steps or gym.spec(env_id).max_episode_steps

    for env_id in [i for i in V1_IDS if i in ids or (i == POLYGON_V1 and SHAPE_V1 in ids)]:
        if env_id == SHAPE_V1:
            continue
        res = survey_v1(env_id, args.na or V1_GRID[0], args.nf or V1_GRID[1], args.random, steps_of(env_id),
                        args.seed, kwargs)
        v1_results[env_id] = res
        print(markdown_v1(res))
        summary["ids"][env_id] = {"suggested_default": res["suggested_default"]}
        key = "reachable_polygon_targets" if res["target_name"] == "target_lobes" else "reachable_locking_targets"
        summary[key] = res["reachable"]
    if SHAPE_V1 in ids:
        polygon = v1_results[POLYGON_V1]
        res = survey_shape(polygon, args.shape_grid[0], args.shape_grid[1], args.seeds, args.random,
                           steps_of(SHAPE_V1), args.seed, kwargs)
        v1_results[res["id"]] = res
        print(markdown_shape(res))
        summary["single_constant_over_oracle"] = res["single_constant_over_oracle"]
        summary["shape_oracle_return"] = res["oracle_return"]
        summary["shape_best_single_constant_return"] = res["best_single_constant_return"]
    if not v1_results and not args.json:  # v0 alone: its line as it always was
        print(json.dumps([{"id": r["id"], "suggested_default": r["suggested_default"]} for r in results]))
        return
    summary["seconds"] = round(time.perf_counter() - t0, 1)
    if args.json:
        full["v1"] = v1_results
        summary["results"] = full
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
