"""Kernel speed: RK4 substeps per second for the default scene (1-8-16-24 triangulated,
axial damping, radial forcing), numba and numpy, against the dense-matrix baseline.

    python benchmarks/bench_kernel.py [--quick]

B = 1 runs on one thread, larger batches on all cores. Each figure is the best of
three timed calls after a warm-up call (which also compiles). The cost of the fold test
(``Stability.detect_folding``) is measured at B = 64 by timing the default scene with
the test on and off in alternation. Prints a table, then a JSON line with every figure.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dense_baseline import DenseEq7  # noqa: E402

from drop_env import Scene, Stability, build_kernel  # noqa: E402

A, F = 4.8, 1.38


def best_rate(run, n_steps, repeats=3):
    """Best substeps per second over ``repeats`` calls of run(n_steps)."""
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        run(n_steps)
        best = min(best, time.perf_counter() - t)
    return n_steps / best


def kernel_rate(backend, batch, threads, seconds):
    numba.set_num_threads(threads)
    kernel = build_kernel(Scene(), backend)
    state = kernel.initial_state(batch, perturbation=0.01, rng=0)
    kernel.advance(state, 10, A, F)  # compile / warm up
    t = time.perf_counter()
    kernel.advance(state, 50, A, F)
    per_step = (time.perf_counter() - t) / 50
    n = max(50, int(seconds / per_step))
    return best_rate(lambda n: kernel.advance(state, n, A, F), n)


def fold_test_cost(batch, seconds, rounds=5):
    """Member-substeps per second at ``batch`` with the fold test on and off, each the
    best of ``rounds`` calls taken in alternation (so that a change of load hits both
    alike), and the relative cost of the test."""
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    runs = {}
    for on in (True, False):
        kernel = build_kernel(Scene(stability=Stability(detect_folding=on)))
        state = kernel.initial_state(batch, perturbation=0.01, rng=0)
        kernel.advance(state, 10, A, F)
        runs[on] = (kernel, state)
    t = time.perf_counter()
    runs[True][0].advance(runs[True][1], 50, A, F)
    n = max(50, int(seconds / ((time.perf_counter() - t) / 50)))
    best = {True: np.inf, False: np.inf}
    for _ in range(rounds):
        for on, (kernel, state) in runs.items():
            t = time.perf_counter()
            kernel.advance(state, n, A, F)
            best[on] = min(best[on], time.perf_counter() - t)
    on, off = (n * batch / best[k] for k in (True, False))
    return on, off, 1.0 - on / off


def dense_rate(seconds):
    kernel = build_kernel(Scene(), "numpy")
    state = kernel.initial_state(1, perturbation=0.01, rng=0)
    dense = DenseEq7(kernel.network)
    x, v = state.positions[0], state.velocities[0]
    # The baseline must compute the same physics as the kernel it is compared with.
    xd, _ = dense.run(x, v, 200, kernel.scene.dt, A, F)
    err = np.abs(xd - kernel.advance(state, 200, A, F).state.positions[0]).max()
    assert err < 1e-10, f"dense baseline disagrees with the reference kernel by {err:.2e}"
    t = time.perf_counter()
    dense.run(x, v, 20, kernel.scene.dt, A, F)
    n = max(20, int(seconds / ((time.perf_counter() - t) / 20)))
    return best_rate(lambda n: dense.run(x, v, n, kernel.scene.dt, A, F), n), err


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter timings (about 0.2 s each instead of 1 s)")
    args = parser.parse_args(argv)
    seconds = 0.2 if args.quick else 1.0
    cores = numba.config.NUMBA_NUM_THREADS
    rows, out = [], {}
    for backend, batches in (("numba", (1, 8, 64, 512)), ("numpy", (1, 8, 64))):
        for batch in batches:
            threads = 1 if batch == 1 else cores
            rate = kernel_rate(backend, batch, threads, seconds if backend == "numba" else seconds / 2)
            rows.append((f"{backend}", batch, threads, rate, rate * batch))
            out[f"{backend}_b{batch}_substeps_per_s"] = rate
            out[f"{backend}_b{batch}_env_substeps_per_s"] = rate * batch
    fold_on, fold_off, fold_cost = fold_test_cost(64, seconds)
    out["numba_b64_fold_test_on_env_substeps_per_s"] = fold_on
    out["numba_b64_fold_test_off_env_substeps_per_s"] = fold_off
    out["numba_b64_fold_test_cost"] = fold_cost
    dense, err = dense_rate(seconds / 2)
    rows.append(("dense numpy (eq. 7, N×N)", 1, 1, dense, dense))
    out["dense_numpy_substeps_per_s"] = dense
    out["numba_b1_over_dense"] = out["numba_b1_substeps_per_s"] / dense
    out["dense_vs_reference_max_abs_diff"] = err
    out["machine"] = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"

    print(f"RK4 dt=1e-3, default scene, a'={A}, f'={F}; {cores} cores")
    print(f"{'kernel':28s} {'B':>5s} {'threads':>7s} {'substeps/s':>14s} {'member-substeps/s':>18s}")
    for name, batch, threads, rate, env_rate in rows:
        print(f"{name:28s} {batch:5d} {threads:7d} {rate:14,.0f} {env_rate:18,.0f}")
    print(f"numba B=1 / dense baseline: {out['numba_b1_over_dense']:.0f}x")
    print(f"fold test at B=64 (alternating on/off, best of 5 each): {fold_on:,.0f} on, {fold_off:,.0f} off "
          f"member-substeps/s: costs {100 * fold_cost:.1f} %")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
