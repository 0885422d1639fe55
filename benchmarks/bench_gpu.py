"""Torch kernel speed: member-substeps per second (B members × substeps / second) of the
default scene (1-8-16-24 triangulated, axial damping, radial forcing, RK4, dt 1e-3) for
B = 1, 64, 1024, 8192, 65536, per execution mode and dtype, with the float32 error.

    python benchmarks/bench_gpu.py [--device cuda|cpu] [--dtype float64|float32] [--quick]
                                   [--max-batch 65536] [--modes eager,graph,...] [--budget 420]
                                   [--threads N] [--scatter auto|index_add|matmul|segment]

Modes: ``eager`` (plain torch operations), ``graph`` (blocks of 16 substeps captured as
CUDA graphs), ``compile`` (torch.compile of a substep), ``compile+graph`` (both). On CUDA
all four run; on the CPU only eager unless --modes asks (compile is slow to start there).
The CPU default stops at B = 4096 with short runs (about 1-2 minutes in all).

Before timing, every mode is checked against the numpy reference on a small batch with
records and a member that blows up (the GPU paths cannot be tested on a CPU-only CI).
Each timed figure is the best of a few calls after a warm-up call (which captures the
graphs and compiles); a call uploads the state, runs every substep on the device and
downloads once, as a rollout does. All configurations at one B run the same substeps
from the same start, so each end state is compared with the first float64 one: the
float32 position error, and in float64 the gap between modes (rounding only). --budget
(seconds) skips what is left once it is spent, so one command stays within a time limit.
Prints a table, then a JSON line with every figure.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from drop_env import Scene, build_kernel  # noqa: E402

A, F = 4.8, 1.38
BATCHES = (1, 64, 1024, 8192, 65536)
# compile+graph before compile: they share the compiled substep, and under a time
# budget the figure that matters more comes first.
ALL_MODES = ("eager", "graph", "compile+graph", "compile")


def device_name(device: str) -> str:
    if device.startswith("cuda"):
        return torch.cuda.get_device_name(torch.device(device))
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return f"{line.split(':', 1)[1].strip()} ({os.cpu_count()} cores, {torch.get_num_threads()} torch threads)"
    except OSError:
        pass
    return platform.processor() or platform.machine()


def check_against_numpy(device, modes, dtypes):
    """Max difference of each mode's states and records from the numpy reference: B = 8
    members with different forcing, one of them blown up, records every 10 substeps."""
    sc = Scene(record=("positions", "energy"), record_every=10)
    rng = np.random.default_rng(1)
    a, f = rng.uniform(0.0, 10.0, 8), rng.uniform(0.2, 4.0, 8)
    a[3] = 1e5  # blows up within the first few substeps
    ref_k = build_kernel(sc, backend="numpy")
    st = ref_k.initial_state(8, perturbation=0.05, rng=2)
    with np.errstate(all="ignore"):
        ref = ref_k.advance(st, 200, a, f)
    out = {}
    for mode in modes:
        for dtype in dtypes:
            k = build_kernel(sc, backend="torch", device=device, dtype=dtype, compile=mode)
            t = time.perf_counter()
            roll = k.advance(st, 200, a, f)
            same = (np.array_equal(roll.state.status, ref.state.status)
                    and np.array_equal(roll.state.fail_step, ref.state.fail_step)
                    and np.array_equal(roll.state.step, ref.state.step)
                    and np.array_equal(roll.state.rhs_evals, ref.state.rhs_evals)
                    and np.array_equal(roll.sample_steps, ref.sample_steps))
            gap = max(np.abs(roll.state.positions - ref.state.positions).max(),
                      np.abs(roll.record["positions"] - ref.record["positions"]).max())
            out[f"{mode}/{dtype}"] = {"max_position_gap": float(gap), "counts_equal": bool(same),
                                      "first_call_s": round(time.perf_counter() - t, 2)}
    return out


def timed(kernel, state, n, repeats):
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        roll = kernel.advance(state, n, A, F)  # ends with the download: the device is done
        best = min(best, time.perf_counter() - t)
    return best, roll


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    p.add_argument("--dtype", choices=("float64", "float32"), help="only this dtype (default: both)")
    p.add_argument("--quick", action="store_true", help="short runs and batches up to 1024")
    p.add_argument("--max-batch", type=int, help="largest batch (default 65536 on CUDA, 4096 on the CPU)")
    p.add_argument("--modes", help=f"comma-separated, from {ALL_MODES} (default: all on CUDA, eager on the CPU)")
    p.add_argument("--scatter", default="auto", help="the kernel's scatter method (default auto)")
    p.add_argument("--budget", type=float, default=420.0, help="seconds after which what is left is skipped")
    p.add_argument("--threads", type=int, help="torch CPU threads (default torch's: all cores); 1 is steadier "
                   "on a shared machine, where a descheduled OpenMP thread stalls every operation")
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    cuda = args.device.startswith("cuda")
    modes = tuple(args.modes.split(",")) if args.modes else (ALL_MODES if cuda else ("eager",))
    unknown = [m for m in modes if m not in ALL_MODES]
    if unknown:
        p.error(f"unknown mode {unknown[0]!r}; use {ALL_MODES}")
    dtypes = (args.dtype,) if args.dtype else ("float64", "float32")
    max_batch = args.max_batch or (65536 if cuda else 4096)
    if args.quick:
        max_batch = min(max_batch, 1024)
    batches = [b for b in BATCHES if b < max_batch] + [max_batch]
    target = (0.15 if args.quick else 0.6) if cuda else (0.1 if args.quick else 0.5)
    repeats = 2 if args.quick else 3
    start = time.perf_counter()

    name = device_name(args.device)
    print(f"device: {name}; torch {torch.__version__}; modes {', '.join(modes)}; dtypes {', '.join(dtypes)}")
    check = check_against_numpy(args.device, modes, dtypes)
    print("agreement with the numpy reference (B=8, 200 substeps, one member blown up, records):")
    for key, c in check.items():
        print(f"  {key:22s} max position gap {c['max_position_gap']:.2e}  status/steps/evals equal: "
              f"{c['counts_equal']}  first call {c['first_call_s']} s")

    sc = Scene()
    n_for, x_ref = {}, {}  # per batch size: the substeps of every timed call, the first float64 end state
    rows, skipped = [], []
    print(f"\n{'mode':14s} {'dtype':8s} {'B':>6s} {'substeps':>8s} {'member-substeps/s':>18s} {'ms/substep':>10s} "
          f"{'f32 pos err':>11s} {'gap f64':>8s}")
    for mode in modes:
        kernels = {dt: build_kernel(sc, backend="torch", device=args.device, dtype=dt, compile=mode,
                                    scatter=args.scatter) for dt in dtypes}
        for B in batches:
            for dtype in dtypes:
                if time.perf_counter() - start > args.budget:
                    skipped.append(f"{mode}/{dtype}/B={B}")
                    continue
                k = kernels[dtype]
                st = k.initial_state(B, perturbation=0.01, rng=0)
                k.advance(st, 32, A, F)  # warm-up: graphs captured, substep compiled
                if B not in n_for:
                    # The first configuration at this B sets the substeps for all others,
                    # so that every end state can be compared with the first one.
                    t = time.perf_counter()
                    k.advance(st, 32, A, F)
                    per = (time.perf_counter() - t) / 32
                    n_for[B] = int(min(max(target / per, 32), 20000)) // 16 * 16
                n = n_for[B]
                secs, roll = timed(k, st, n, repeats)
                row = {"mode": mode, "dtype": dtype, "batch": B, "substeps": n, "seconds": round(secs, 4),
                       "member_substeps_per_s": B * n / secs, "all_running": bool(np.all(roll.state.status == 0))}
                x = roll.state.positions
                if "float64" not in dtypes and B not in x_ref:
                    # Only float32 asked: the float64 end state from the same mode, untimed.
                    ref = build_kernel(sc, backend="torch", device=args.device, dtype="float64", compile=mode,
                                       scatter=args.scatter)
                    x_ref[B] = ref.advance(st, n, A, F).state.positions
                    del ref
                if dtype == "float64" and B not in x_ref:
                    x_ref[B] = x
                elif B in x_ref:
                    # Against the first float64 end state of this B: the float32 error, or
                    # in float64 the gap between modes (rounding only).
                    gap = float(np.abs(x - x_ref[B]).max())
                    row["f32_position_error" if dtype == "float32" else "gap_to_first_float64"] = gap
                rows.append(row)
                err = f"{row['f32_position_error']:.2e}" if "f32_position_error" in row else "-"
                vs = f"{row['gap_to_first_float64']:.1e}" if "gap_to_first_float64" in row else "-"
                print(f"{mode:14s} {dtype:8s} {B:6d} {n:8d} {row['member_substeps_per_s']:18.4g} "
                      f"{secs / n * 1e3:10.4f} {err:>11s} {vs:>8s}" + ("" if row["all_running"] else "  (a member stopped!)"),
                      flush=True)
        del kernels
        if cuda:
            torch.cuda.empty_cache()
    if skipped:
        print(f"skipped (budget {args.budget:.0f} s spent): {', '.join(skipped)}")
    print(f"total {time.perf_counter() - start:.0f} s")
    print(json.dumps({"device": name, "torch": torch.__version__, "scene": "default (RK4, dt 1e-3, axial, forcing, N=49)",
                      "agreement_with_numpy": check, "results": rows, "skipped": skipped,
                      "total_s": round(time.perf_counter() - start, 1)}))


if __name__ == "__main__":
    main()
