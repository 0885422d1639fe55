"""Speed against error: every tableau at several steps, on one forced, damped case.

    python benchmarks/bench_accuracy.py [--t 10] [--out docs/figures/speed_vs_error.png]

The error is the largest position error at time t against a DOP853 solution with
rtol = atol = 1e-12 (scipy), from the same perturbed start; the cost is the numba
kernel's wall time per unit of simulated time for one member on one thread. Prints
a table and a JSON line, and draws error against cost.
"""
from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

from drop_env import Scene, build_kernel
from drop_env.physics.forces import accelerations
from drop_env.physics.tableaus import TABLEAUS

A, F = 4.8, 1.38
STEPS = (0.02, 0.01, 0.005, 0.002, 0.001, 0.0005)


def reference(kernel, state, t_end):
    net, sc = kernel.network, kernel.scene
    n = net.n_masses

    def rhs(t, y):
        x = y[: 2 * n].reshape(1, n, 2)
        v = y[2 * n :].reshape(1, n, 2)
        acc = accelerations(x, v, np.array([2 * np.pi * F * t]), np.array([A]), net.edges,
                            net.rest_lengths, net.fixed, sc.damping, sc.b, sc.forcing)
        return np.concatenate([v.ravel(), acc.ravel()])

    y0 = np.concatenate([state.positions[0].ravel(), state.velocities[0].ravel()])
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[: 2 * n, -1].reshape(n, 2)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--t", type=float, default=10.0, help="simulated time of each run")
    parser.add_argument("--out", default="docs/figures/speed_vs_error.png", help="where the plot goes")
    args = parser.parse_args(argv)
    numba.set_num_threads(1)
    probe = build_kernel(Scene(), "numba")
    start = probe.initial_state(1, perturbation=0.05, rng=0)
    x_ref = reference(probe, start, args.t)

    rows = []
    for name in TABLEAUS:
        for dt in STEPS:
            kernel = build_kernel(Scene(integrator=name, dt=dt, stability=probe.scene.stability), "numba")
            state = kernel.initial_state(1, positions=start.positions)
            n = int(round(args.t / dt))
            kernel.advance(state, 2, A, F)  # compile
            t0 = time.perf_counter()
            out = kernel.advance(state, n, A, F).state
            wall = time.perf_counter() - t0
            err = float(np.abs(out.positions[0] - x_ref).max()) if out.status[0] == 0 else float("inf")
            rows.append({"integrator": name, "dt": dt, "error": err, "seconds_per_time_unit": wall / args.t,
                         "status": out.reasons()[0]})

    print(f"position error at t={args.t} against DOP853 (rtol 1e-12); cost = wall s per unit time, B=1, 1 thread")
    print(f"{'integrator':10s} {'dt':>8s} {'max |error|':>12s} {'s / time unit':>14s}")
    for r in rows:
        print(f"{r['integrator']:10s} {r['dt']:8.4f} {r['error']:12.3e} {r['seconds_per_time_unit']:14.2e}  {r['status'] if r['status'] != 'ok' else ''}")
    _plot(rows, args.out)
    print(json.dumps({"t": args.t, "a": A, "f": F, "rows": rows}))


def _plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for name in TABLEAUS:
        pts = [(r["seconds_per_time_unit"], r["error"]) for r in rows if r["integrator"] == name and np.isfinite(r["error"])]
        if pts:
            ax.loglog(*zip(*pts), "o-", label=name)
    ax.set_xlabel("wall seconds per unit of simulated time (numba, B = 1, one thread)")
    ax.set_ylabel("max position error at t = 10")
    ax.set_title(f"speed against error, a′ = {A}, f′ = {F}, axial damping")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
