"""Env steps per second, single and vector (n = 16, 64), against the raw kernel.

    python benchmarks/bench_env.py [--steps 40] [--repeats 3] [--id drop_env/DropPolygon-v0]
    python benchmarks/bench_env.py --id drop_env/DropPolygon-v1   # and its v0 in the same run
    python benchmarks/bench_env.py --id drop_env/DropShape-v2 --info-keys reward_task is_success

For each batch size the env is stepped ``--steps`` times with random actions, and the
raw kernel (the env's own scene and kernel, so the same substeps) advances the same
batch over the same simulated time with the same (a′, f′), one call per control
interval, twice: with the task's ring reading (what the env needs of an interval,
accumulated in the kernel: "kernel") and without it (the bare kernel). The env layer's
overhead is t_env / t_kernel − 1; ``over_bare`` is the env's member-substeps/s over the
bare kernel's, t_bare / t_env. Runs of env and kernels alternate; rates are the fastest
of ``--repeats``, ratios the median over the repeats of each repeat's own, so that a
neighbour's load on a shared machine biases no side. Every
row also gives simulated time units per second (member steps/s times the control
interval). ``--info-keys`` makes the env with those info keys only (its lean mode). For
a v1 id the v0 id of its task (DropPolygon-v0 for DropShape-v1) is timed in the same run
at n = 1 and 64, and the JSON adds ``v1_over_v0_sim_time_rate`` (n = 64) and
``v1_over_v0_sim_time_rate_single``. Last line: JSON with the headline figures,
``vector64_over_bare_kernel`` and ``single_over_bare_kernel`` among them.
"""
from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import drop_env  # noqa: F401  (registers the ids)


def time_env(env, actions, vector: bool) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for u in actions:
        env.step(u if vector else u[0])
    return time.perf_counter() - t0


def time_kernel(core, actions, reading: bool) -> float:
    kernel, n_sub = core.kernel, core.config.n_substeps
    state = kernel.initial_state(core.batch, perturbation=core.config.perturbation, rng=0, positions=core.equilibrium)
    a_f = [core.map_actions(u) for u in actions]  # mapping is env work; done before the clock
    task_reading = core.task.reading if reading else None
    t0 = time.perf_counter()
    for a, f in a_f:
        state = kernel.advance(state, n_sub, a, f, reading=task_reading).state
    return time.perf_counter() - t0


def bench(env_id: str, n: int, steps: int, repeats: int, env_kwargs: dict) -> dict:
    if n == 1:
        env = gym.make(env_id, **env_kwargs)
    else:
        env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **env_kwargs)
    core = env.unwrapped.core
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    time_env(env, actions[:1], n > 1)  # compile / warm caches
    time_kernel(core, actions[:1], True)
    t_env, t_kernel, t_bare = [], [], []
    for _ in range(repeats):
        t_env.append(time_env(env, actions, n > 1))
        t_kernel.append(time_kernel(core, actions, True))
        t_bare.append(time_kernel(core, actions, False))
    te, tk, tb = min(t_env), min(t_kernel), min(t_bare)
    interval = core.config.n_substeps * core.config.dt
    n_sub = core.config.n_substeps
    # the ratios as medians over the repeats of each repeat's own: runs side by side share
    # a neighbour's load, which the fastest of each side need not
    return {"n": n, "env_steps_per_s": n * steps / te, "kernel_steps_per_s": n * steps / tk,
            "substeps_per_s": n * steps * n_sub / te, "bare_substeps_per_s": n * steps * n_sub / tb,
            "sim_time_per_s": n * steps * interval / te, "interval": interval, "n_substeps": n_sub,
            "overhead_fraction": float(np.median(np.array(t_env) / np.array(t_kernel))) - 1.0,
            "over_bare": float(np.median(np.array(t_bare) / np.array(t_env)))}


V0_OF = {"drop_env/DropPolygon-v1": "drop_env/DropPolygon-v0", "drop_env/DropLocking-v1": "drop_env/DropLocking-v0",
         "drop_env/DropShape-v1": "drop_env/DropPolygon-v0"}


def table(env_id: str, rows: list[dict], steps: int, repeats: int) -> None:
    r0 = rows[0]
    print(f"\n{env_id} (control interval {r0['interval']:g} = {r0['n_substeps']} substeps), "
          f"{steps} steps, best of {repeats}\n")
    print("| n | env steps/s | sim time units/s | kernel intervals/s | member-substeps/s (env) | "
          "member-substeps/s (bare kernel) | env / bare | env overhead over kernel with reading |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['n']} | {r['env_steps_per_s']:.1f} | {r['sim_time_per_s']:.1f} | {r['kernel_steps_per_s']:.1f} | "
              f"{r['substeps_per_s']:.3g} | {r['bare_substeps_per_s']:.3g} | {r['over_bare']:.2f} | "
              f"{100 * r['overhead_fraction']:+.1f} % |")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--id", default="drop_env/DropPolygon-v0")
    p.add_argument("--steps", type=int, default=40, help="env steps per timed run")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--info-keys", nargs="+", default=None, metavar="KEY",
                   help="make the env with only these info keys (its lean mode)")
    args = p.parse_args(argv)
    env_kwargs = {} if args.info_keys is None else {"info_keys": tuple(args.info_keys)}
    from tqdm import tqdm

    baseline = V0_OF.get(args.id)
    cases = [(args.id, n) for n in (1, 16, 64)] + ([(baseline, n) for n in (1, 64)] if baseline else [])
    rows = {}
    for env_id, n in tqdm(cases, desc="cases"):
        rows.setdefault(env_id, []).append(bench(env_id, n, args.steps, args.repeats,
                                                 env_kwargs if env_id == args.id else {}))
    for env_id, found in rows.items():
        table(env_id, found, args.steps, args.repeats)
    by_n = {r["n"]: r for r in rows[args.id]}
    out = {
        "id": args.id,
        "single_env_steps_per_s": round(by_n[1]["env_steps_per_s"], 2),
        "single_overhead_fraction": round(by_n[1]["overhead_fraction"], 4),
        "vector16_env_steps_per_s": round(by_n[16]["env_steps_per_s"], 2),
        "vector16_overhead_fraction": round(by_n[16]["overhead_fraction"], 4),
        "vector64_env_steps_per_s": round(by_n[64]["env_steps_per_s"], 2),
        "vector64_overhead_fraction": round(by_n[64]["overhead_fraction"], 4),
        "single_sim_time_per_s": round(by_n[1]["sim_time_per_s"], 2),
        "vector64_sim_time_per_s": round(by_n[64]["sim_time_per_s"], 2),
        "vector64_over_bare_kernel": round(by_n[64]["over_bare"], 3),
        "single_over_bare_kernel": round(by_n[1]["over_bare"], 3),
        "bare_kernel_vector64_substeps_per_s": round(by_n[64]["bare_substeps_per_s"], 1),
        "info_keys": args.info_keys,
    }
    if baseline:
        base = {r["n"]: r for r in rows[baseline]}
        out.update({
            "v0_id": baseline,
            "v0_single_sim_time_per_s": round(base[1]["sim_time_per_s"], 2),
            "v0_vector64_sim_time_per_s": round(base[64]["sim_time_per_s"], 2),
            "v1_over_v0_sim_time_rate": round(by_n[64]["sim_time_per_s"] / base[64]["sim_time_per_s"], 2),
            "v1_over_v0_sim_time_rate_single": round(by_n[1]["sim_time_per_s"] / base[1]["sim_time_per_s"], 2),
        })
    import os

    out["load_average"] = os.getloadavg()[0]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
