"""References for the v2 ids: what constant forcing and its oracles earn, over seeds.

    python -m drop_env.envs.references [--id ID ...] [--seeds 16] [--map-seeds 2]
                                       [--oracle-seeds N] [--grid 25 19] [--out DIR] [--json]

A learner on a v2 id is read against these (docs/ENVIRONMENTS.md, v2):

- **The transition map** (``DropPolygon-v2`` and ``DropShape-v2``): from every start
  (the relaxed drop and each held shape, :mod:`drop_env.envs.starts`) every cell of a
  grid over the action box is held constant for an episode of DropPolygon-v2 with the
  nominal damping and stiffness (one vector env per start and seed, every lobe count's
  share read at once), and so is each holding constant (v2.HELD_CONSTANTS). A (start, target) pair is *reached* when some cell holds the
  target's share >= 0.5 over the episode's last quarter; the start-aware constant of a
  pair is the cell of the best mean reward (share less the control cost) per step.
- **DropPolygon-v2** (its target, damping and stiffness drawn per episode, random held
  starts): per reachable target lobe count, the best constant (the best of the map's
  candidates, averaged over the held starts, each run for ``--seeds`` episodes); and the
  start-aware oracle of the default target (the map's constant for the start it is told).
- **DropLocking-v2** (impulses, the relaxed start): per ratio, the best constant from a
  grid over the box (``--map-seeds`` episodes a cell), its candidates run for ``--seeds``.
- **DropShape-v2**: the best single constant, the per-target oracle (each goal's constant,
  switched when the goal switches, blind to the start: the better of the constants best
  from rest and best on average over the held starts) and the start-aware oracle (the
  map's constant for the (shape the drop holds when the goal is posed, goal) pair; the
  shape is the start at reset, later the held shape whose share over the last interval
  is >= 0.5, else the relaxed row), all on the same goal schedules and starts (the oracles
  on ``--oracle-seeds`` of them).
  ``start_aware_minus_per_target`` is the mean paired difference of their returns with a
  95 % percentile bootstrap interval over the seeds.

Every run is a chunk of :func:`drop_env.analysis.chunks.run_chunks`, cached under
``--out``/cache (checksummed, resumable: a killed run continues where it stopped), as is
the pool of held states (or in ``--pool-cache``). Nothing is written outside ``--out``
(nothing at all without it). The last line printed is JSON: per id its figures.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from . import rollout, v1, v2

REACHED = 0.5
IDS = ("drop_env/DropPolygon-v2", "drop_env/DropLocking-v2", "drop_env/DropShape-v2")
POLYGON, LOCKING, SHAPE = IDS
STARTS = ("relaxed",) + tuple(f"held:{n}" for n in v2.HELD_LOBES)
N_LOBES = 12  # lobe counts of the outer ring
RATIOS = (1, 2, 4, 8)
CANDIDATES = 4  # cells per target run for --seeds episodes
SINGLE_CANDIDATES = 8  # DropShape-v2: single constants run for --seeds episodes
LEVEL, REPS = 0.95, 10_000
MAP_SEED, EVAL_SEED = 1_000_000, 2_000_000  # the member seeds of the map and of the evaluations
# Part of every chunk's key: raise it when a chunk's computation changes.
VERSION = 1


def _key(tag: str, *parts) -> str:
    """A chunk's cache key: where the held pool is cached does not change a result."""
    from ..analysis.chunks import chunk_key

    parts = [{k: v for k, v in p.items() if k != "cache_dir"} if isinstance(p, dict) else p for p in parts]
    return f"{tag}-" + chunk_key(VERSION, tag, *parts)


def grid_actions(na: int, nf: int) -> np.ndarray:
    ua, uf = np.meshgrid(np.linspace(-1, 1, na), np.linspace(-1, 1, nf), indexing="ij")
    return np.stack([ua.ravel(), uf.ravel()], axis=-1).astype(np.float32)


def to_forcing(u) -> tuple[np.ndarray, np.ndarray]:
    """(a′, f′) of actions in the v1/v2 box."""
    u = np.asarray(u, float)
    (a_lo, a_hi), (f_lo, f_hi) = v1.A_RANGE, v1.F_RANGE
    return a_lo + (u[..., 0] + 1) / 2 * (a_hi - a_lo), f_lo + (u[..., 1] + 1) / 2 * (f_hi - f_lo)


def vector_env(env_id: str, n: int, steps: int, kwargs: dict):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=steps,
                        **kwargs)


class Constant:
    """Each member holds its own action: ``actions`` (B, 2)."""

    def __init__(self, actions):
        self.actions = np.asarray(actions, np.float32)

    def start(self, n, env):
        pass

    def act(self, obs, info):
        return self.actions


class StartConstant:
    """Each member holds the constant of the start it was told: ``table`` (B, starts, 2)
    over STARTS."""

    def __init__(self, table):
        self.table = np.asarray(table, np.float32)

    def start(self, n, env):
        self.row = start_rows(env.unwrapped.core.start_lobes)

    def act(self, obs, info):
        return self.table[np.arange(len(self.table)), self.row]


class PerTarget:
    """The goal's constant, switched when the goal switches: ``table`` (B, goals, 2)."""

    def __init__(self, table):
        self.table = np.asarray(table, np.float32)

    def start(self, n, env):
        pass

    def act(self, obs, info):
        return self.table[np.arange(len(self.table)), np.argmax(obs["desired_goal"], axis=1)]


class StartAware:
    """The constant of the pair (shape the drop holds when the goal is posed, goal):
    ``table`` (B, starts, goals, 2) over STARTS. The shape at reset is the start the env
    drew; when the goal switches, the held shape whose share over the last interval is
    >= REACHED (the relaxed row if none is)."""

    def __init__(self, table):
        self.table = np.asarray(table, np.float32)

    def start(self, n, env):
        self.row = start_rows(env.unwrapped.core.start_lobes)
        self.goal = None

    def act(self, obs, info):
        goal = np.argmax(obs["desired_goal"], axis=1)
        if self.goal is not None:
            shares = obs["observation"][:, 30:30 + N_LOBES]  # the last interval's lobe shares
            held = shares[:, np.array(v2.HELD_LOBES) - 1]
            now = np.where(held.max(axis=1) >= REACHED, 1 + np.argmax(held, axis=1), 0)
            self.row = np.where(goal != self.goal, now, self.row)
        self.goal = goal
        return self.table[np.arange(len(self.table)), self.row, goal]


def start_rows(start_lobes) -> np.ndarray:
    """The rows of STARTS of the members' start shapes (0: relaxed)."""
    return np.array([STARTS.index(f"held:{n}") if n else 0 for n in start_lobes])


def episodes(env_id: str, policy, seeds, steps: int, kwargs: dict, key: str | None = None) -> dict:
    """One episode of ``steps`` steps per seed under ``policy`` (the episode loop,
    :func:`drop_env.envs.rollout.run`): per member the return, the mean of the reward
    less the task score per step (control cost, penalty), whether it blew up and, with
    ``key``, the mean and the last-quarter mean of that info entry (every target's
    score; the step a member ends in brings none)."""
    env = vector_env(env_id, len(seeds), steps, kwargs)
    n = len(seeds)
    quarter = steps - max(1, steps // 4)  # the last quarter: at least the last step
    acc = {"other": np.zeros(n)}
    if key is not None:
        acc.update(mean=0.0, last_quarter=0.0)

    def observe(step):
        acc["other"] += np.where(step.running, step.reward - step.info["reward_task"], 0.0)
        if key is not None:
            scores = np.where((step.running & ~step.terminated)[:, None], np.asarray(step.info[key], float), 0.0)
            acc["mean"] = acc["mean"] + scores
            if step.t >= quarter:
                acc["last_quarter"] = acc["last_quarter"] + scores

    ep = rollout.run(env, policy, [int(s) for s in seeds], observe)
    env.close()
    out = {"returns": ep.returns, "other": acc["other"] / steps, "blew_up": ep.terminated}
    if key is not None:
        out.update(mean=acc["mean"] / steps, last_quarter=acc["last_quarter"] / (steps - quarter))
    return out


def map_chunk(env_id: str, start: str | None, seed: int, grid: np.ndarray, steps: int, kwargs: dict, key: str) -> dict:
    """A chunk of a map: every cell of ``grid`` held for one episode from ``start`` (None:
    the id's own start)."""
    seeds = MAP_SEED + 10_000 * seed + np.arange(len(grid))
    out = episodes(env_id, Constant(grid), seeds, steps, kwargs if start is None else dict(kwargs, start=start), key)
    return {k: np.asarray(v) for k, v in out.items()}


def run_map(env_id, starts, n_seeds, grid, steps, kwargs, key, cache, tag) -> dict:
    """The map's chunks (one per start and seed, cached), averaged over the seeds:
    ``mean``, ``last_quarter`` (starts, cells, targets), ``other`` (starts, cells)."""
    from ..analysis.chunks import Chunk, run_chunks

    chunks = [Chunk(_key(tag, env_id, s, seed, grid.tolist(), steps, kwargs, key),
                    map_chunk, (env_id, s, seed, grid, steps, kwargs, key), cost=len(grid))
              for s in starts for seed in range(n_seeds)]
    parts = run_chunks(chunks, cache_dir=cache, desc=f"{env_id} map", unit="cell")
    shaped = {k: np.array([p[k] for p in parts]).reshape((len(starts), n_seeds) + parts[0][k].shape)
              for k in ("mean", "last_quarter", "other", "blew_up")}
    return {k: v.mean(axis=1) for k, v in shaped.items()}


def run_seeds(env_id, policy_of, members, seeds, steps, kwargs, cache, tag):
    """Returns (members, seeds) of ``len(members)`` policies over the same ``seeds``,
    one vector env for all, cached as one chunk."""
    from ..analysis.chunks import Chunk, run_chunks

    key = _key(tag, env_id, np.asarray(members).tolist(), list(seeds), steps, kwargs)
    chunk = Chunk(key, eval_chunk, (env_id, policy_of, np.asarray(members), list(seeds), steps, kwargs))
    out = run_chunks([chunk], cache_dir=cache, desc=f"{env_id} {tag}", unit="run", progress=False)[0]
    return out["returns"].reshape(len(members), len(seeds)), out["blew_up"].reshape(len(members), len(seeds))


def eval_chunk(env_id, policy_of, members, seeds, steps, kwargs) -> dict:
    policy = policy_of(members, len(seeds))
    out = episodes(env_id, policy, np.tile(seeds, len(members)), steps, kwargs)
    return {"returns": out["returns"], "blew_up": out["blew_up"]}


# The policies of eval_chunk, module level so that a chunk pickles: member m of ``members``
# (a table of constants each) runs every seed, member-major.
def constants_policy(members, n_seeds):
    return Constant(np.repeat(members, n_seeds, axis=0))


def start_constant_policy(members, n_seeds):
    return StartConstant(np.repeat(members, n_seeds, axis=0))


def per_target_policy(members, n_seeds):
    return PerTarget(np.repeat(members, n_seeds, axis=0))


def start_aware_policy(members, n_seeds):
    return StartAware(np.repeat(members, n_seeds, axis=0))


def bootstrap_mean(values, rng, level=LEVEL, reps=REPS) -> list[float]:
    """A percentile bootstrap interval of the mean of ``values`` (resampled with replacement)."""
    values = np.asarray(values, float)
    means = values[rng.integers(0, len(values), (reps, len(values)))].mean(axis=1)
    return [float(np.quantile(means, (1 - level) / 2)), float(np.quantile(means, (1 + level) / 2))]


def spread(returns) -> dict:
    r = np.asarray(returns, float)
    return {"mean": float(r.mean()), "std": float(r.std(ddof=1)) if len(r) > 1 else 0.0,
            "min": float(r.min()), "max": float(r.max()), "per_seed": r.round(4).tolist()}


def cell(u) -> list[float]:
    a, f = to_forcing(u)
    return [round(float(a), 4), round(float(f), 4)]


def held_actions() -> np.ndarray:
    """The actions of the holding constants (v2.HELD_CONSTANTS), most of them between grid points."""
    (a_lo, a_hi), (f_lo, f_hi) = v1.A_RANGE, v1.F_RANGE
    return np.array([[2 * (a - a_lo) / (a_hi - a_lo) - 1, 2 * (f - f_lo) / (f_hi - f_lo) - 1]
                     for _, a, f in v2.HELD_CONSTANTS], np.float32)


def transition_map(grid, n_seeds, steps, cache, pool_kw) -> dict:
    """The map from every start on DropPolygon-v2 at nominal dynamics, over ``grid`` and
    the holding constants (``cells``: the grid's, then theirs)."""
    kw = dict(pool_kw, b_range=None, stiffness_range=None)
    parts = [run_map(POLYGON, STARTS, n_seeds, cells, steps, kw, "lobe_shares", cache, tag)
             for cells, tag in ((grid, "transition"), (held_actions(), "transition-held"))]
    m = {k: np.concatenate([p[k] for p in parts], axis=1) for k in parts[0]}
    reward = m["mean"] + m["other"][..., None]  # (starts, cells, lobes): mean reward per step
    best = np.argmax(reward, axis=1)  # (starts, lobes)
    reached = m["last_quarter"].max(axis=1) >= REACHED
    return {"cells": np.concatenate([grid, held_actions()]), "reward": reward, "last_quarter": m["last_quarter"],
            "best": best, "reached": reached, "blew_up": m["blew_up"]}


def polygon_refs(tmap, seeds, steps, cache, pool_kw) -> dict:
    grid = tmap["cells"]
    held = np.arange(1, len(STARTS))
    avg = tmap["reward"][held].mean(axis=0)  # (cells, lobes): over the held starts
    targets = [n for n in range(1, N_LOBES + 1) if tmap["reached"][held, n - 1].any()]
    cands = {t: np.argsort(avg[:, t - 1])[::-1][:CANDIDATES] for t in targets}
    out = {"targets": {}}
    for t in targets:
        kw = dict(pool_kw, target_lobes=t)
        returns, blew = run_seeds(POLYGON, constants_policy, grid[cands[t]], seeds, steps, kw, cache, f"polygon{t}")
        k = int(np.argmax(returns.mean(axis=1)))
        out["targets"][str(t)] = {"constant": cell(grid[cands[t][k]]), **spread(returns[k]),
                                  "blow_ups": int(blew[k].sum()),
                                  "candidates": [cell(grid[c]) for c in cands[t]],
                                  "candidate_means": returns.mean(axis=1).round(3).tolist()}
    target = v2.POLYGON["target_lobes"]
    table = grid[tmap["best"][:, target - 1]]  # (starts, 2)
    kw = dict(pool_kw, target_lobes=target)
    aware, blew = run_seeds(POLYGON, start_constant_policy, table[None], seeds, steps, kw, cache,
                            f"polygon{target}-aware")
    best = np.array(out["targets"][str(target)]["per_seed"])
    diff = aware[0] - best
    out["default_target"] = target
    out["best_constant"] = out["targets"][str(target)]
    out["start_aware"] = {"constants": {s: cell(table[i]) for i, s in enumerate(STARTS)}, **spread(aware[0]),
                          "blow_ups": int(blew[0].sum())}
    out["start_aware_minus_best_constant"] = {"mean": float(diff.mean()),
                                              "interval": bootstrap_mean(diff, np.random.default_rng(0))}
    return out


def locking_refs(grid, n_map, seeds, steps, cache, pool_kw) -> dict:
    m = run_map(LOCKING, (None,), n_map, grid, steps, pool_kw, "lock_scores", cache, "locking")
    reward = (m["mean"] + m["other"][..., None])[0]  # (cells, ratios)
    out = {"targets": {}, "map_blow_ups": float(m["blew_up"].sum())}
    for k, q in enumerate(RATIOS):
        if m["last_quarter"][0, :, k].max() < REACHED:
            continue
        cands = np.argsort(reward[:, k])[::-1][:CANDIDATES]
        kw = dict(pool_kw, target_ratio=q)
        returns, blew = run_seeds(LOCKING, constants_policy, grid[cands], seeds, steps, kw, cache, f"locking{q}")
        j = int(np.argmax(returns.mean(axis=1)))
        out["targets"][str(q)] = {"constant": cell(grid[cands[j]]), **spread(returns[j]),
                                  "blow_ups": int(blew[j].sum()), "candidates": [cell(grid[c]) for c in cands],
                                  "candidate_means": returns.mean(axis=1).round(3).tolist()}
    out["default_target"] = v2.LOCKING["target_ratio"]
    out["best_constant"] = out["targets"].get(str(out["default_target"]))
    return out


def shape_refs(tmap, seeds, oracle_seeds, steps, cache, pool_kw) -> dict:
    grid = tmap["cells"]
    goals = list(v2.SHAPE["goals"])
    cols = [g - 1 for g in goals]
    held = np.arange(1, len(STARTS))
    reward = tmap["reward"][:, :, cols]  # (starts, cells, goals)
    from_rest = grid[np.argmax(reward[0], axis=0)]  # (goals, 2)
    on_average = grid[np.argmax(reward[held].mean(axis=0), axis=0)]
    aware = grid[np.argmax(reward, axis=1)]  # (starts, goals, 2)
    tables = np.stack([from_rest, on_average])
    per_target, pt_blew = run_seeds(SHAPE, per_target_policy, tables, oracle_seeds, steps, pool_kw, cache,
                                    "shape-target")
    reading = int(np.argmax(per_target.mean(axis=1)))
    sa, sa_blew = run_seeds(SHAPE, start_aware_policy, aware[None], oracle_seeds, steps, pool_kw, cache,
                            "shape-aware")
    # single constants: the cells best on average over the starts and the goals, by the map
    single = np.argsort(reward[held].mean(axis=(0, 2)))[::-1][:SINGLE_CANDIDATES]
    singles, s_blew = run_seeds(SHAPE, constants_policy, grid[single], seeds, steps, pool_kw, cache, "shape-single")
    j = int(np.argmax(singles.mean(axis=1)))
    diff = sa[0] - per_target[reading]
    return {
        "goals": goals,
        "best_single_constant": {"constant": cell(grid[single[j]]), **spread(singles[j]),
                                 "blow_ups": int(s_blew[j].sum()),
                                 "candidates": [cell(grid[c]) for c in single],
                                 "candidate_means": singles.mean(axis=1).round(2).tolist()},
        "per_target": {"reading": ("from_rest", "on_average")[reading],
                       "constants": {str(g): cell(tables[reading][i]) for i, g in enumerate(goals)},
                       **spread(per_target[reading]), "blow_ups": int(pt_blew[reading].sum()),
                       "readings": {"from_rest": float(per_target[0].mean()), "on_average": float(per_target[1].mean())}},
        "start_aware": {"constants": {s: {str(g): cell(aware[i, k]) for k, g in enumerate(goals)}
                                      for i, s in enumerate(STARTS)},
                        **spread(sa[0]), "blow_ups": int(sa_blew[0].sum())},
        "start_aware_minus_per_target": {"mean": float(diff.mean()), "std": float(diff.std(ddof=1)),
                                         "interval": bootstrap_mean(diff, np.random.default_rng(0)),
                                         "level": LEVEL, "seeds": len(oracle_seeds),
                                         "positive_seeds": int((diff > 0).sum())},
    }


def map_summary(tmap) -> dict:
    """Which (start, target) pairs some constant reaches, and the start-aware constants."""
    grid = tmap["cells"]
    return {
        "reached": {s: [n for n in range(1, N_LOBES + 1) if tmap["reached"][i, n - 1]] for i, s in enumerate(STARTS)},
        "best_last_quarter": {s: {str(n): round(float(tmap["last_quarter"][i, :, n - 1].max()), 3)
                                  for n in v2.HELD_LOBES} for i, s in enumerate(STARTS)},
        "best_reward": {s: {str(n): {"constant": cell(grid[tmap["best"][i, n - 1]]),
                                     "reward_per_step": round(float(tmap["reward"][i, tmap["best"][i, n - 1], n - 1]),
                                                              3)}
                            for n in v2.HELD_LOBES} for i, s in enumerate(STARTS)},
        "blow_ups": {s: float(tmap["blew_up"][i].sum()) for i, s in enumerate(STARTS)},
    }


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--id", action="append", default=[], help=f"a v2 id (repeatable; default all of {IDS})")
    p.add_argument("--seeds", type=int, default=16, help="episodes (seeds) each reference runs for (>= 8 for the docs)")
    p.add_argument("--oracle-seeds", type=int, default=None,
                   help="DropShape-v2: goal schedules the two oracles run (default: --seeds)")
    p.add_argument("--map-seeds", type=int, default=2, help="episodes per start and cell of the maps")
    p.add_argument("--grid", type=int, nargs=2, default=(25, 19), metavar=("NA", "NF"),
                   help="the maps' grid over the box (25 x 19: steps of 0.25 in a′ and 0.025 in f′)")
    p.add_argument("--steps", type=int, default=None, help="steps per episode (default: the id's registered limit)")
    p.add_argument("--out", type=Path, default=None, help="folder for the cache and references.json")
    p.add_argument("--pool-cache", type=Path, default=None, help="the held pool's cache (default: --out/cache)")
    p.add_argument("--json", action="store_true", help="put every figure into the last line's JSON")
    args = p.parse_args(argv)
    ids = args.id or list(IDS)
    unknown = [i for i in ids if i not in IDS]
    if unknown:
        print(f"references: unknown id(s) {unknown}; use some of {list(IDS)}", file=sys.stderr)
        raise SystemExit(2)
    if args.oracle_seeds is None:
        args.oracle_seeds = args.seeds
    for name in ("seeds", "oracle_seeds", "map_seeds"):
        if getattr(args, name) < 1:
            print(f"references: --{name.replace('_', '-')}={getattr(args, name)} must be >= 1", file=sys.stderr)
            raise SystemExit(2)
    if min(args.grid) < 2:
        print(f"references: --grid {args.grid[0]} {args.grid[1]} needs at least 2 points each way", file=sys.stderr)
        raise SystemExit(2)
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        print(f"references: --out {args.out} is a file; give a folder", file=sys.stderr)
        raise SystemExit(2)
    t0 = time.perf_counter()
    cache = None if args.out is None else args.out / "cache"
    pool = args.pool_cache if args.pool_cache is not None else cache
    pool_kw = {} if pool is None else {"cache_dir": str(pool)}
    grid = grid_actions(*args.grid)
    seeds = [EVAL_SEED + s for s in range(args.seeds)]
    oracle_seeds = [EVAL_SEED + s for s in range(args.oracle_seeds)]  # the first --seeds of them are seeds'

    def steps_of(env_id):
        return args.steps or gym.spec(env_id).max_episode_steps

    results = {"grid": list(args.grid), "seeds": args.seeds, "oracle_seeds": args.oracle_seeds,
               "map_seeds": args.map_seeds}
    if POLYGON in ids or SHAPE in ids:
        tmap = transition_map(grid, args.map_seeds, steps_of(POLYGON), cache, pool_kw)
        results["transition_map"] = map_summary(tmap)
    if POLYGON in ids:
        results[POLYGON] = polygon_refs(tmap, seeds, steps_of(POLYGON), cache, pool_kw)
    if LOCKING in ids:
        results[LOCKING] = locking_refs(grid, args.map_seeds, seeds, steps_of(LOCKING), cache, pool_kw)
    if SHAPE in ids:
        results[SHAPE] = shape_refs(tmap, seeds, oracle_seeds, steps_of(SHAPE), cache, pool_kw)
    results["seconds"] = round(time.perf_counter() - t0, 1)
    summary = {"seconds": results["seconds"]}
    if POLYGON in results:
        r = results[POLYGON]
        summary[POLYGON] = {"best_constant": r["best_constant"]["constant"], "return": r["best_constant"]["mean"],
                            "start_aware_return": r["start_aware"]["mean"]}
    if LOCKING in results and results[LOCKING]["best_constant"]:
        r = results[LOCKING]["best_constant"]
        summary[LOCKING] = {"best_constant": r["constant"], "return": r["mean"]}
    if SHAPE in results:
        r = results[SHAPE]
        summary[SHAPE] = {"best_single_constant_return": r["best_single_constant"]["mean"],
                          "per_target_return": r["per_target"]["mean"], "start_aware_return": r["start_aware"]["mean"],
                          "start_aware_minus_per_target": r["start_aware_minus_per_target"]}
    if "transition_map" in results:
        summary["reached"] = results["transition_map"]["reached"]
    if args.out is not None:
        from ..atomic import write_text

        args.out.mkdir(parents=True, exist_ok=True)
        write_text(args.out / "references.json", json.dumps(results, indent=1) + "\n")
    print(json.dumps(results if args.json else summary))


if __name__ == "__main__":
    main()
