"""The transition map: which held shape each controller steers into which, how often, how soon.

A pair (from, to) starts DropPolygon-v2 (nominal damping and stiffness, no impulses) from
a drop held in ``from`` lobes (``reset`` start ``held:from``, the pool drawing the phase
from the seed) or from the round drop (``from`` = 0, start ``relaxed``), and rewards
``to``'s share. ``to`` is *built* in an episode when its share is >= 0.5 at two
consecutive steps (:mod:`agents.evaluation.time_to_target`); the time to target is the
simulated time to the end of the second of them. A controller *reaches* a pair when it
builds ``to`` in at least half of the seeds, i.e. where the median time to target over
the seeds is finite.

Everything is a chunk of :func:`drop_env.analysis.chunks.run_chunks` (checksummed,
resumable): the constant-forcing map of :func:`drop_env.envs.references.transition_map`
(its summary one chunk, run here), one CMA-ES search per pair, and one episode per
(pair, policy, seed). The searches and the episodes go through the executor asked for.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass

import numpy as np

from drop_env.analysis.chunks import Chunk, chunk_key, run_chunks
from drop_env.envs import references, v1, v2

from agents.evaluation.time_to_target import quantile, segments, summarize
from agents.studies.transition_controllers import CONTROLLERS, PLANNER, episode_run, search_run, timed

ENV_ID = references.POLYGON
RELAXED = 0  # the round drop's "lobe count", as env info's start_lobes
FROMS = (RELAXED,) + v2.HELD_LOBES
TOS = v2.HELD_LOBES
PAIRS = tuple((f, t) for f in FROMS for t in TOS if f != t)
TEST_SEED, SEARCH_SEED = 3_000_000, 4_000_000  # apart from the map's (references.MAP_SEED) and each other
SUBSTEPS = round(v1.CONTROL_INTERVAL / v1.DT)  # kernel substeps per env step
# The cost model of the estimate printed first, in CPU time: member-substeps per CPU second
# of a batched run and CPU seconds per env step of a one-member env (its Python overhead
# dominates), as the full map's chunks took them on the shared 2-core dev machine
# (docs/TRANSITIONS.md, its cost; an idle machine runs the batched part several times faster).
BATCHED_RATE, SINGLE_STEP_SECONDS = 2.0e5, 2.0e-3
# Part of every chunk's key: raise it when a chunk's computation changes.
VERSION = 1


@dataclass(frozen=True)
class Settings:
    """What the map's figures depend on: seeds per (pair, controller), steps per episode,
    the constant map's grid and seeds, and the CMA-ES budget per pair."""

    seeds: int = 4
    steps: int = v2.MAX_EPISODE_STEPS["polygon"]
    grid: tuple[int, int] = (25, 19)
    map_seeds: int = 2
    segments: int = 8
    popsize: int = 8
    episodes: int = 4
    generations: int = 12
    sigma0: float = 0.3

    def __post_init__(self):
        for name in ("seeds", "steps", "map_seeds", "segments", "episodes", "generations"):
            value = getattr(self, name)
            low = 0 if name == "generations" else 1
            if not isinstance(value, int) or value < low:
                raise ValueError(f"--{name.replace('_', '-')}={value!r} must be an integer >= {low}")
        if not isinstance(self.popsize, int) or self.popsize < 2:
            raise ValueError(f"--popsize={self.popsize!r} must be an integer >= 2 (CMA-ES candidates a generation)")
        if len(self.grid) != 2 or min(self.grid) < 2:
            raise ValueError(f"--grid {' '.join(map(str, self.grid))} needs two counts of at least 2 points")
        if not 0 < self.sigma0 <= 2:
            raise ValueError(f"--sigma0={self.sigma0!r} must lie in (0, 2] (action units)")

    @property
    def budget(self) -> dict:
        """openloop.optimise's budget per pair."""
        return {"segments": self.segments, "popsize": self.popsize, "episodes": self.episodes,
                "generations": self.generations, "sigma0": self.sigma0}


def start_name(frm: int) -> str:
    return "relaxed" if frm == RELAXED else f"held:{frm}"


def pair_name(pair) -> str:
    return f"{'relaxed' if pair[0] == RELAXED else pair[0]}->{pair[1]}"


def parse_pair(text: str) -> tuple[int, int]:
    """``FROM:TO`` (FROM a held lobe count or ``relaxed``) as a pair; a ValueError names a
    count no constant holds."""
    frm, sep, to = str(text).partition(":")
    try:
        pair = (RELAXED if frm == "relaxed" else int(frm), int(to))
    except ValueError:
        pair = None
    if not sep or pair is None:
        raise ValueError(f"--pairs {text!r} is not FROM:TO; write e.g. 8:4 or relaxed:4")
    bad = [n for n, known in ((pair[0], FROMS), (pair[1], TOS)) if n not in known]
    if bad:
        raise ValueError(f"--pairs {text!r}: no constant in the box holds {bad[0]} lobes; use lobe counts of "
                         f"{TOS} (FROM may also be relaxed)")
    if pair[0] == pair[1]:
        raise ValueError(f"--pairs {text!r} goes nowhere; give two different lobe counts")
    return pair


def env_kwargs(pair, steps: int, pool: str | None) -> dict:
    """DropPolygon-v2 from the pair's start towards its target, at nominal dynamics."""
    kw = dict(start=start_name(pair[0]), target_lobes=pair[1], b_range=None, stiffness_range=None,
              max_episode_steps=steps)
    return kw if pool is None else dict(kw, cache_dir=pool)


def _key(tag: str, *parts) -> str:
    """A chunk's key: where the held pool is cached does not change a result."""
    parts = [{k: v for k, v in p.items() if k != "cache_dir"} if isinstance(p, dict) else p for p in parts]
    return f"{tag}-" + chunk_key(VERSION, tag, *parts)


def map_run(grid, map_seeds: int, steps: int, cache, pool: str | None) -> dict:
    """The constant-forcing map from every start (references.transition_map, its own
    chunks under ``cache``), reduced to what the pairs read: per start and lobe count the
    best cell, its reward per step, whether some cell holds the count and the best
    last-quarter share; and its cost (:func:`~agents.studies.transition_controllers.timed`)."""
    return timed(_map, grid, map_seeds, steps, cache, pool)


def _map(grid, map_seeds, steps, cache, pool) -> dict:
    pool_kw = {} if pool is None else {"cache_dir": pool}
    m = references.transition_map(references.grid_actions(*grid), map_seeds, steps, cache, pool_kw)
    rows = np.arange(len(references.STARTS))[:, None]
    lobes = np.arange(references.N_LOBES)[None, :]
    return {"cells": m["cells"], "best": m["best"], "reward": m["reward"][rows, m["best"], lobes],
            "reached": m["reached"], "last_quarter": m["last_quarter"].max(axis=1),
            "blew_up": m["blew_up"].sum(axis=1)}


def _row(frm: int) -> int:
    return references.STARTS.index(start_name(frm))


def tables(tmap: dict, searches: dict) -> dict:
    """The constants and schedules the controllers' inputs read: ``from_rest[to]`` and
    ``searched[pair]`` (actions in [-1, 1]², from the map), ``schedules[pair]`` (the
    searches')."""
    cells, best = tmap["cells"], tmap["best"]
    return {
        "from_rest": {t: cells[best[_row(RELAXED), t - 1]].tolist() for t in TOS},
        "searched": {p: cells[best[_row(p[0]), p[1] - 1]].tolist() for p in PAIRS},
        "schedules": {p: {"table": s["table"].tolist(), "segment_steps": int(s["segment_steps"])}
                      for p, s in searches.items()},
    }


def _estimate(settings: Settings, map_cached: bool, searches_todo: int, episodes_todo: int,
              planned_todo: int) -> dict:
    """Episodes, member-substeps and CPU seconds of what is left to compute; ``planned_todo``
    of the ``episodes_todo`` are the planner's, whose every step also rolls its candidates."""
    per_episode = settings.steps * SUBSTEPS
    map_eps = 0 if map_cached else len(references.STARTS) * settings.map_seeds * (
        settings.grid[0] * settings.grid[1] + len(v2.HELD_CONSTANTS))
    search_eps = searches_todo * settings.episodes * (1 + settings.popsize * settings.generations)
    planned_eps = planned_todo * PLANNER["iterations"] * PLANNER["horizon"] * PLANNER["batch"] / PLANNER["every"]
    seconds = ((map_eps + search_eps + planned_eps) * per_episode / BATCHED_RATE
               + episodes_todo * settings.steps * SINGLE_STEP_SECONDS)
    return {"map_episodes": map_eps, "searches": searches_todo, "search_episodes": search_eps,
            "single_episodes": episodes_todo, "planned_episodes": planned_todo,
            "member_substeps": (map_eps + search_eps + planned_eps + episodes_todo) * per_episode,
            "seconds": round(seconds)}


def _cached(cache, key: str) -> bool:
    return cache is not None and (cache / f"{key}.npz").exists()


def _times(run: dict) -> float:
    """The time to target of one episode's run (inf: not built)."""
    trace = {"score": run["score"][None], "time": run["time"][None],
             "switched": np.zeros((1, len(run["score"])), bool), "goal": np.full((1, len(run["score"])), -1)}
    return segments(trace)[0]["time"]


def _forcing(inputs: dict) -> dict:
    """A policy's inputs in the env's units (a′, f′)."""
    if "action" in inputs:
        return {"constant": references.cell(inputs["action"])}
    if "table" in inputs:
        return {"schedule": [references.cell(u) for u in inputs["table"]], "segment_steps": inputs["segment_steps"]}
    return {}


def _finite(v):
    return float(v) if v is not None and math.isfinite(v) else None


def pair_result(runs: list[dict], inputs: dict) -> dict:
    """One (pair, controller) over its seeds."""
    times = [_times(r) for r in runs]
    stats = summarize([[{"episode": 0, "time": t}] for t in times], reps=1000, seed=0)
    median = quantile(times, 0.5)
    built = int(np.isfinite(times).sum())
    return {**_forcing(inputs), "seeds": len(runs), "built": built, "success_rate": built / len(runs),
            "times": [_finite(t) for t in times],
            "steps": [None if not math.isfinite(t) else round(t / v1.CONTROL_INTERVAL) for t in times],
            "median_time": _finite(median),
            "median_steps": None if not math.isfinite(median) else round(median / v1.CONTROL_INTERVAL),
            "median_interval": [stats["median"]["lo"], stats["median"]["hi"]],
            "reached": bool(math.isfinite(median)),
            "mean_return": float(np.mean([float(r["returns"][0]) for r in runs])),
            "blow_ups": int(sum(bool(r["blew_up"][0]) for r in runs))}


def summary(pairs, controllers: list[str], results: dict) -> dict:
    """The command's last line: pairs reached per controller (None: not run) and each
    controller's median, over the pairs every run controller reaches, of its median time
    to target."""
    out = {"pairs": len(pairs)}
    for name in CONTROLLERS:
        key = f"pairs_reached_by_{name.replace('-', '_')}"
        out[key] = (sum(results[pair_name(p)][name]["reached"] for p in pairs) if name in controllers else None)
    common = [p for p in pairs if controllers and all(results[pair_name(p)][c]["reached"] for c in controllers)]
    out["pairs_reached_by_all"] = len(common)
    out["median_time_to_target"] = {
        c: (float(np.median([results[pair_name(p)][c]["median_time"] for p in common])) if common else None)
        for c in controllers}
    out["median_steps_to_target"] = {
        c: (None if v is None else round(v / v1.CONTROL_INTERVAL, 1)) for c, v in out["median_time_to_target"].items()}
    return out


def _search_chunks(pairs, controllers, settings: Settings, base: dict, pool) -> dict:
    """The CMA-ES search of every pair a controller needs it for, started from the pair's
    searched constant."""
    if not any(CONTROLLERS[c].search for c in controllers):
        return {}
    out = {}
    for p in pairs:
        start = base["searched"][p]
        key = _key("transitions-search", ENV_ID, env_kwargs(p, settings.steps, None), settings.budget, SEARCH_SEED,
                   start)
        out[p] = Chunk(key, search_run, (ENV_ID, env_kwargs(p, settings.steps, pool), start, settings.budget,
                                         SEARCH_SEED))
    return out


def _episode_chunks(pairs, controllers, settings: Settings, tab: dict, pool) -> tuple[dict, dict]:
    """The episodes of every (pair, controller, seed) whose inputs are known (a controller
    that needs its search, for the pairs searched): the distinct chunks by key (controllers
    that reduce to the same policy share them) and per (pair, controller) its inputs and
    keys."""
    plan, chunks = {}, {}
    for p in pairs:
        kw = env_kwargs(p, settings.steps, pool)
        for c in controllers:
            ctl = CONTROLLERS[c]
            if ctl.search and p not in tab["schedules"]:
                continue
            inputs = ctl.inputs(p, tab)
            keys = []
            for seed in range(TEST_SEED, TEST_SEED + settings.seeds):
                key = _key("transitions-episode", ENV_ID, kw, ctl.policy, inputs, seed)
                chunks.setdefault(key, Chunk(key, episode_run, (ENV_ID, kw, ctl.policy, inputs, seed)))
                keys.append(key)
            plan[p, c] = (inputs, keys)
    return chunks, plan


def _read(chunks: list, cache) -> list:
    """The cached results of ``chunks`` (all cached: nothing is computed)."""
    return run_chunks(chunks, cache_dir=cache, progress=False)


def _cost(tmap: dict, searches: list, episodes: list) -> dict:
    """CPU seconds the chunks took when they were computed (whenever that was: read back
    from the cache, they still say) and the load averages they ran at."""
    parts = {"map": [tmap], "searches": searches, "episodes": episodes}
    loads = [float(c["load"]) for c in [tmap] + searches + episodes]
    return {**{k: round(sum(float(c["seconds"]) for c in v), 1) for k, v in parts.items()},
            "wall": round(sum(float(c["wall"]) for v in parts.values() for c in v), 1),
            "load": [round(min(loads), 2), round(max(loads), 2)]}


def run(settings: Settings, pairs, controllers: list[str], cache=None, pool: str | None = None,
        executor: str = "local", address: str | None = None, progress: bool = True, log=print) -> dict:
    """The map for ``pairs`` and ``controllers`` (names of CONTROLLERS that can run):
    every figure, per pair and controller, and the summary. ``cache``: the chunk folder
    (None: nothing cached); ``pool``: where the held pool is cached. ``log`` gets the
    estimate of what is left to compute, before anything is."""
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    ex = {"executor": executor} if executor == "local" else {"executor": executor, "address": address}
    map_chunk = Chunk(_key("transitions-map", references.VERSION, list(settings.grid), settings.map_seeds,
                           settings.steps), map_run, (settings.grid, settings.map_seeds, settings.steps, cache, pool))

    # the estimate: what the cache holds decides what is left (the map's constants decide the
    # searches' and the episodes' keys; without them every search and episode counts)
    map_cached = _cached(cache, map_chunk.key)
    n_search = len(pairs) if any(CONTROLLERS[c].search for c in controllers) else 0
    n_episodes = len(pairs) * len(controllers) * settings.seeds
    n_planned = len(pairs) * settings.seeds * ("planner" in controllers)
    if map_cached:
        tmap = _read([map_chunk], cache)[0]
        found = {p: c for p, c in _search_chunks(pairs, controllers, settings, tables(tmap, {}), pool).items()
                 if _cached(cache, c.key)}
        n_search -= len(found)
        tab = tables(tmap, dict(zip(found, _read(list(found.values()), cache))))
        chunks, plan = _episode_chunks(pairs, controllers, settings, tab, pool)
        n_episodes = sum(not _cached(cache, k) for k in chunks) + settings.seeds * sum(
            CONTROLLERS[c].search and p not in tab["schedules"] for p in pairs for c in controllers)
        n_planned = sum(not _cached(cache, k) for (p, c), (_, keys) in plan.items() if c == "planner" for k in keys)
    estimate = _estimate(settings, map_cached, n_search, n_episodes, n_planned)
    log(f"transitions: {len(pairs)} pairs x {len(controllers)} controllers ({', '.join(controllers)}) x "
        f"{settings.seeds} seeds, {settings.steps} steps an episode; left to compute"
        f"{'' if map_cached else ' at most'}: {estimate['map_episodes']} map episodes, {estimate['searches']} "
        f"CMA-ES searches ({estimate['search_episodes']} episodes), {estimate['single_episodes']} single episodes "
        f"({estimate['planned_episodes']} of them planned) = {estimate['member_substeps'] / 1e6:.0f} M member-substeps, about {estimate['seconds'] / 60:.1f} min "
        f"of CPU time (at {BATCHED_RATE / 1e6:g} M member-substeps a CPU second batched, "
        f"{SINGLE_STEP_SECONDS * 1e3:g} ms a one-member step)")

    tmap = run_chunks([map_chunk], cache_dir=cache, progress=False)[0]
    search_chunks = _search_chunks(pairs, controllers, settings, tables(tmap, {}), pool)
    found = run_chunks(list(search_chunks.values()), cache_dir=cache, progress=progress, desc="CMA-ES searches",
                       unit="pair", **ex)
    searches = dict(zip(search_chunks, found))
    tab = tables(tmap, searches)
    chunks, plan = _episode_chunks(pairs, controllers, settings, tab, pool)
    keys = list(chunks)
    done = dict(zip(keys, run_chunks([chunks[k] for k in keys], cache_dir=cache, progress=progress,
                                     desc="transition episodes", unit="episode", **ex)))

    results = {}
    for p in pairs:
        row = _row(p[0])
        entry = {"from": start_name(p[0]), "to": p[1],
                 "map_reached": bool(tmap["reached"][row, p[1] - 1]),
                 "map_best_last_quarter": round(float(tmap["last_quarter"][row, p[1] - 1]), 3),
                 "map_best_reward_per_step": round(float(tmap["reward"][row, p[1] - 1]), 3)}
        for c in controllers:
            inputs, ks = plan[p, c]
            entry[c] = pair_result([done[k] for k in ks], inputs)
        if p in searches:
            s = searches[p]
            entry["cmaes_search"] = {"best_return": float(s["best_return"]), "start_return": float(s["start_return"]),
                                     "evaluations": int(s["evaluations"]),
                                     "history": np.round(s["history"], 4).tolist()}
        results[pair_name(p)] = entry
    return {"env_id": ENV_ID, "settings": asdict(settings), "controllers": controllers,
            "labels": {c: CONTROLLERS[c].label for c in controllers},
            "pairs": [pair_name(p) for p in pairs], "results": results,
            "summary": summary(pairs, controllers, results),
            "map": {"grid": list(settings.grid), "map_seeds": settings.map_seeds,
                    "blow_ups": {s: float(b) for s, b in zip(references.STARTS, tmap["blew_up"])}},
            "estimate": estimate, "seconds": round(time.perf_counter() - t0, 1),
            "cost": _cost(tmap, list(searches.values()), list(done.values())),
            "machine": {"cpus": os.cpu_count(), "load_at_start": load0, "load_at_end": os.getloadavg()[0]}}
