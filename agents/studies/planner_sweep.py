"""The sampling planner (:mod:`agents.policies.planner`) on DropShape-v1 and -v2: what its
batch B, horizon H and decision interval k buy in return and time to target, at what cost.

    python -m agents.studies.planner_sweep --out DIR [--seeds 2] [--steps 120] [--jobs 1]
    python -m agents.studies.planner_sweep --out DIR --headline B H K [--seeds 8]

The sweep varies one knob at a time around a centre (``--centre``, default B = 64,
H = 10, k = 5): B over ``--batches``, H over ``--horizons``, k over ``--everies``, one
episode of ``--steps`` steps per (id, setting, seed). ``--headline B H K`` runs full
episodes (the id's time limit) of that setting on ``--seeds`` seeds, and the per-target
oracle constant on the same seeds: per id the planner's mean return with a 95 %
bootstrap interval over seeds, the median time to target of all segments and the
fraction of the switched segments (those that start at a goal switch) in which the
target is reached, with their intervals (:mod:`agents.evaluation.time_to_target`).

Every episode is a JSON file under ``--out``/cache (:func:`agents.studies.cache.cached`):
a rerun reads what is there and runs the rest, so a killed run resumes. The tables go to
``--out``/planner_sweep.md (or planner_headline-B…-H…-k….md); the last line printed is JSON.
Episode s is seeded 3_000_000 + s.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from agents.studies.cache import cached, log, machine, short

IDS = ("drop_env/DropShape-v1", "drop_env/DropShape-v2")
SEED0 = 3_000_000
CENTRE = (64, 10, 5)
BATCHES, HORIZONS, EVERIES = (32, 64, 128, 256), (5, 10, 20), (2, 5, 10)
ITERATIONS = 3
SWEEP_STEPS = 120  # 480 time units: a goal's build-up, at a sixth of an episode's cost
VERSION = 1  # part of every cache key: raise it when an episode's computation changes

# The per-target oracle constants (a′, f′) per goal: v1 the baselines study's
# (docs/data/baselines/DropShape-v1.json, each goal's best constant of the DropPolygon-v1
# grid), v2 the references' (docs/ENVIRONMENTS.md, the per-target oracle of DropShape-v2).
ORACLE = {
    "drop_env/DropShape-v1": {4: (1.0, 0.75), 5: (2.0, 0.95), 7: (2.0, 0.85), 8: (3.0, 0.75), 9: (2.0, 0.70),
                              10: (2.0, 0.60)},
    "drop_env/DropShape-v2": {4: (3.5, 0.9), 5: (1.0, 0.8), 7: (0.5, 0.55), 8: (2.75, 0.75), 9: (3.25, 0.725),
                              10: (1.0, 0.59)},
}


def settings(centre, batches, horizons, everies) -> list[tuple[int, int, int]]:
    """The centre and every setting that differs from it in one knob, in a fixed order."""
    b0, h0, k0 = centre
    out = [tuple(centre)]
    out += [(b, h0, k0) for b in batches] + [(b0, h, k0) for h in horizons] + [(b0, h0, k) for k in everies]
    seen, unique = set(), []
    for s in out:
        if s not in seen:
            seen.add(s)
            unique.append(s)
    return unique


def episode(env_id: str, policy: str, setting, seed: int, steps: int | None) -> dict:
    """One episode of the planner (``policy="planner"``, ``setting`` (B, H, k)) or of the
    per-target oracle constant (``"oracle"``), from seed ``SEED0 + seed``."""
    from agents.evaluation.rollouts import run_episodes
    from agents.evaluation.time_to_target import segments
    from agents.policies.basic import forcing_to_action
    from agents.policies.planner import CEMPlanner
    from agents.policies.schedule import SchedulePolicy

    kwargs = {} if steps is None else {"max_episode_steps": steps}
    if policy == "planner":
        b, h, k = setting
        pol = CEMPlanner(batch=b, horizon=h, every=k, iterations=ITERATIONS, seed=seed)
    else:
        pol = SchedulePolicy.per_goal({g: tuple(float(x) for x in forcing_to_action(env_id, a, f))
                                       for g, (a, f) in ORACLE[env_id].items()})
    t0, cpu0 = time.perf_counter(), time.process_time()
    ep = run_episodes(env_id, pol, 1, SEED0 + seed, kwargs, trace=True)
    out = {"return": float(ep.returns[0]), "steps": int(ep.lengths[0]), "blew_up": bool(ep.blew_up[0]),
           "segments": segments(ep.trace), "episode_seconds": time.perf_counter() - t0,
           "cpu_seconds": time.process_time() - cpu0}  # this process's, its kernel threads included
    if policy == "planner":
        d = np.asarray(pol.decision_seconds)
        out.update(decisions=len(d), decision_seconds=float(d.mean()), planning_seconds=float(d.sum()),
                   member_steps=int(pol.member_steps))
    return out


def _name(env_id, policy, setting, seed, steps) -> str:
    tag = "oracle" if policy == "oracle" else "B{}-H{}-k{}".format(*setting)
    return f"{short(env_id)}-{tag}-s{seed}-T{steps or 'full'}.json"


def run_all(jobs_list, cache_dir: Path, n_jobs: int) -> list[dict]:
    """Every (env_id, policy, setting, seed, steps) episode, cached; in ``n_jobs`` processes."""
    from tqdm import tqdm

    args = [(j, str(cache_dir)) for j in jobs_list]
    if n_jobs == 1:
        return [_one_job(a) for a in tqdm(args, desc="episodes", file=sys.stderr)]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(n_jobs) as pool:
        return list(tqdm(pool.map(_one_job, args), total=len(args), desc="episodes", file=sys.stderr))


def _one_job(arg):
    job, cache_dir = arg
    env_id, policy, setting, seed, steps = job
    key = {"version": VERSION, "env": env_id, "policy": policy, "setting": setting, "seed": seed, "steps": steps,
           "iterations": ITERATIONS}
    return cached(Path(cache_dir) / _name(*job), lambda: episode(*job), key)


def _reached(segs) -> float:
    return float(np.mean([math.isfinite(s["time"]) if s["time"] is not None else False for s in segs])) \
        if segs else math.nan


def _boot_mean(values, reps=10_000, seed=0) -> list[float]:
    x = np.asarray(values, float)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (reps, len(x)))].mean(axis=1)
    return [float(v) for v in np.percentile(means, [2.5, 97.5])]


def _fmt(v, digits=1):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}f}"


def sweep_table(results) -> tuple[str, dict]:
    from agents.evaluation.time_to_target import summarize

    rows, summary = [], {}
    for env_id, by_setting in results.items():
        summary[env_id] = {}
        for setting, eps in by_setting.items():
            segs = [e["segments"] for e in eps]
            ttt = summarize(segs, reps=200)
            s = {"return": float(np.mean([e["return"] for e in eps])),
                 "median_time_to_target": ttt["median"]["value"] if ttt["median"] else None,
                 "reached": _reached([x for sg in segs for x in sg]),
                 "decision_seconds": float(np.mean([e["decision_seconds"] for e in eps])),
                 "episode_seconds": float(np.mean([e["episode_seconds"] for e in eps])),
                 "member_steps_per_decision": float(np.mean([e["member_steps"] / e["decisions"] for e in eps])),
                 "episodes": len(eps)}
            summary[env_id]["B{}-H{}-k{}".format(*setting)] = s
            rows.append(f"| {short(env_id)} | {setting[0]} | {setting[1]} | {setting[2]} | {_fmt(s['return'])} | "
                        f"{_fmt(s['median_time_to_target'], 0)} | {s['reached']:.2f} | "
                        f"{s['member_steps_per_decision']:.0f} | {s['decision_seconds']:.2f} | "
                        f"{s['episode_seconds']:.0f} |")
    head = ("| id | B | H | k | return | median time to target | segments reached | member-steps / decision "
            "| s / decision | s / episode |\n|---|---|---|---|---|---|---|---|---|---|")
    return head + "\n" + "\n".join(rows) + "\n", summary


def headline_table(planner, oracle) -> tuple[str, dict]:
    from agents.evaluation.time_to_target import reached_share, summarize

    rows, summary = [], {}
    for env_id in planner:
        s = {}
        for name, eps in (("planner", planner[env_id]), ("oracle", oracle[env_id])):
            segs = [e["segments"] for e in eps]
            switched = [[x for x in sg if x["step"] > 0] for sg in segs]
            ttt = summarize(segs, reps=2000)
            sw = summarize([sg for sg in switched if sg], reps=2000)
            returns = [e["return"] for e in eps]
            s[name] = {"return": float(np.mean(returns)), "return_interval": _boot_mean(returns),
                       "median_time_to_target": ttt["median"],
                       "switched_segments": sw["segments"],
                       "switched_reached": reached_share(sw["never"]),
                       "blow_ups": int(sum(e["blew_up"] for e in eps)), "episodes": len(eps)}
            if name == "planner":
                s[name]["decision_seconds"] = float(np.mean([e["decision_seconds"] for e in eps]))
                s[name]["episode_seconds"] = float(np.mean([e["episode_seconds"] for e in eps]))
            m = s[name]["median_time_to_target"]
            r = s[name]["switched_reached"]
            rows.append(f"| {short(env_id)} | {name} | {s[name]['return']:.1f} "
                        f"[{s[name]['return_interval'][0]:.1f}, {s[name]['return_interval'][1]:.1f}] | "
                        f"{_fmt(m['value'], 0)} [{_fmt(m['lo'], 0)}, {_fmt(m['hi'], 0)}] | "
                        f"{'—' if r is None else '{:.2f} [{:.2f}, {:.2f}]'.format(r['value'], r['lo'], r['hi'])} "
                        f"({s[name]['switched_segments']}) | {s[name]['blow_ups']} |")
        summary[env_id] = s
    head = ("| id | policy | return per episode [95 %] | median time to target [95 %] | switched segments reached "
            "[95 %] (segments) | folded |\n|---|---|---|---|---|---|")
    return head + "\n" + "\n".join(rows) + "\n", summary


def _positive(name, value):
    if value < 1:
        print(f"planner_sweep: {name}={value} must be >= 1", file=sys.stderr)
        raise SystemExit(2)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True, help="folder for the cache and the tables")
    p.add_argument("--id", action="append", default=[], help=f"an id (repeatable; default {list(IDS)})")
    p.add_argument("--seeds", type=int, default=2, help="episodes (seeds) per setting (the headline: >= 8)")
    p.add_argument("--steps", type=int, default=None,
                   help="steps per episode (default: 120 in the sweep, the id's time limit in the headline)")
    p.add_argument("--centre", type=int, nargs=3, default=CENTRE, metavar=("B", "H", "K"))
    p.add_argument("--batches", type=int, nargs="+", default=BATCHES)
    p.add_argument("--horizons", type=int, nargs="+", default=HORIZONS)
    p.add_argument("--everies", type=int, nargs="+", default=EVERIES)
    p.add_argument("--headline", type=int, nargs=3, default=None, metavar=("B", "H", "K"),
                   help="run full episodes of this setting and the oracle instead of the sweep")
    p.add_argument("--jobs", type=int, default=1, help="processes (the machine is shared: 1)")
    args = p.parse_args(argv)
    ids = args.id or list(IDS)
    unknown = [i for i in ids if i not in ORACLE]
    if unknown:
        print(f"planner_sweep: unknown id(s) {unknown}; use some of {list(IDS)}", file=sys.stderr)
        raise SystemExit(2)
    for name in ("seeds", "jobs") + (("steps",) if args.steps is not None else ()):
        _positive(f"--{name}", getattr(args, name))
    for v in [*args.centre, *args.batches, *args.horizons, *args.everies, *(args.headline or ())]:
        _positive("every B, H and k", v)
    if args.out.exists() and not args.out.is_dir():
        print(f"planner_sweep: --out {args.out} is a file; give a folder", file=sys.stderr)
        raise SystemExit(2)
    cache_dir = args.out / "cache"
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    seeds = range(args.seeds)
    if args.headline:
        setting = tuple(args.headline)
        jobs = [(i, "planner", setting, s, args.steps) for i in ids for s in seeds]
        jobs += [(i, "oracle", None, s, args.steps) for i in ids for s in seeds]
        done = run_all(jobs, cache_dir, args.jobs)
        planner = {i: [r for j, r in zip(jobs, done) if j[0] == i and j[1] == "planner"] for i in ids}
        oracle = {i: [r for j, r in zip(jobs, done) if j[0] == i and j[1] == "oracle"] for i in ids}
        table, summary = headline_table(planner, oracle)
        summary = {"setting": {"batch": setting[0], "horizon": setting[1], "every": setting[2],
                               "iterations": ITERATIONS}, **summary}
        name = "planner_headline-B{}-H{}-k{}".format(*setting)
    else:
        chosen = settings(args.centre, args.batches, args.horizons, args.everies)
        steps = args.steps or SWEEP_STEPS
        jobs = [(i, "planner", s, seed, steps) for i in ids for s in chosen for seed in seeds]
        done = run_all(jobs, cache_dir, args.jobs)
        results = {i: {s: [r for j, r in zip(jobs, done) if j[0] == i and j[2] == s] for s in chosen} for i in ids}
        table, summary = sweep_table(results)
        summary = {"steps": steps, "seeds": args.seeds, "iterations": ITERATIONS, **summary}
        name = "planner_sweep"
    summary["machine"] = machine(load0)
    summary["seconds"] = round(time.perf_counter() - t0, 1)
    summary["episode_seconds_total"] = round(sum(r["seconds"] for r in done), 1)  # as each was first computed
    args.out.mkdir(parents=True, exist_ok=True)
    from drop_env.atomic import write_text

    write_text(args.out / f"{name}.md", table)
    write_text(args.out / f"{name}.json", json.dumps(summary, indent=1) + "\n")
    log(f"{name}: {args.out / (name + '.md')}")
    print(table, file=sys.stderr)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
