"""Kernel scaling: the numba kernel's cost against network size and against batch size.

    python benchmarks/bench_scaling.py [--quick] [--out docs/figures/scaling.png]

1. Network size: triangulated networks 1-8-16-...-8k for k = 1..12 (N = 9 to 625 masses,
   E = 16 to 1,776 springs), default scene otherwise (axial damping, forcing, RK4, dt 1e-3),
   at B = 1 on one thread and B = 64 on all cores. The cost (wall ns per member-substep)
   is fitted as c0 + c1 E by least squares, and its log-log slope against E is taken over
   the larger networks (k >= 6), where c0 no longer matters: the kernel should be linear
   in the number of springs.
2. Chunk width: B = 64 with chunks of 8, 16 and 32 members at sizes up to k = 20
   (N = 1,681), since a chunk's working set grows with N and leaves the L2 cache.
3. Batch size: the default network (1-8-16-24), B = 1, 2, 4, ..., 4096 on all cores.

Each figure is the best of three timed calls after a warm-up call (numba compiles on the
first call; the compiled kernel is cached on disk), each call ~0.5 s (--quick: ~0.1 s).
The 2 cores are shared, so every best call says how undisturbed it was: "cpu" is its CPU
time over its wall time and busy threads (well below 1: another process had a core), and
"other" the cores other processes used meanwhile; disturbed cases get up to three more
calls. Prints tables, then a JSON line with every figure, and draws the plot.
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

from drop_env import NetworkSpec, Scene, build_kernel

A, F = 4.8, 1.38
SIZES = range(1, 13)  # k rings of 8, 16, ..., 8k masses
LARGE_K = 6  # the log-log slope is taken over k >= LARGE_K (E >= 456)
FIT_BATCHES = (1, 64)
CHUNKS = (8, 16, 32)
CHUNK_SIZES = (3, 6, 8, 9, 10, 12, 14, 17, 20)  # k at which chunk widths are compared; past 12 to find where 8 wins
BATCHES = tuple(2**p for p in range(13))  # 1 .. 4096


def spec(k: int) -> NetworkSpec:
    return NetworkSpec(rule="triangulated", layers=(1,) + tuple(8 * i for i in range(1, k + 1)))


def busy_seconds() -> float:
    """CPU seconds the whole machine has been busy (Linux /proc/stat; NaN elsewhere)."""
    try:
        with open("/proc/stat") as f:
            user, nice, system, idle, iowait, irq, softirq, steal = map(int, f.readline().split()[1:9])
    except (OSError, ValueError):
        return float("nan")
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


class Timing:
    """One case: a kernel, a batch, and the size of its timed calls; keeps its best rate."""

    def __init__(self, kernel, batch: int, seconds: float):
        self.kernel, self.batch = kernel, batch
        self.state = kernel.initial_state(batch, perturbation=0.01, rng=0)
        kernel.advance(self.state, 2, A, F)  # compiles (or loads the cache) and warms up
        # Size the calls from a probe long enough to be timed, not from a guess: the cost
        # per substep spans four decades over the cases here.
        n = 2
        while True:
            t = time.perf_counter()
            kernel.advance(self.state, n, A, F)
            dt = time.perf_counter() - t
            if dt > 0.02 or n > 10**7:
                break
            n *= 4
        self.n = max(2, int(n * seconds / dt))
        self.best, self.share, self.others = np.inf, 0.0, float("nan")

    def time_call(self):
        wall, cpu, busy = time.perf_counter(), time.process_time(), busy_seconds()
        out = self.kernel.advance(self.state, self.n, A, F).state
        wall, cpu, busy = time.perf_counter() - wall, time.process_time() - cpu, busy_seconds() - busy
        if wall < self.best:
            # Two signs that the machine was shared during the call: our threads got less
            # CPU time than the wall time of those that should be busy (another process
            # took a core), or other processes ran beside us (they share the caches, the
            # memory and the host's cores with a single thread).
            busy_threads = min(self.kernel.threads or numba.get_num_threads(), self.batch)
            self.best, self.share = wall, cpu / (wall * busy_threads)
            self.others = max(0.0, busy - cpu) / wall
        # A stopped member is skipped by the kernel: its time would flatter the rate.
        if not out.alive.all():
            raise RuntimeError(f"members stopped during timing ({out.reasons()[0]}); the rate would be wrong")

    @property
    def rate(self) -> float:
        """Member-substeps per second of the best call."""
        return self.n * self.batch / self.best

    @property
    def disturbed(self) -> bool:
        """Whether the best call shared the machine: under 95 % of its cores, or other
        processes using more than a quarter of a core beside it."""
        return self.share < 0.95 or self.others > 0.25

    @property
    def quality(self) -> dict:
        return {"cpu_share": self.share, "others_cores": self.others, "disturbed": bool(self.disturbed)}


def time_all(cases, repeats: int = 3, extra: int = 3):
    """Best of ``repeats`` calls per case, the repeats taken in rounds over all cases: the
    2 cores are shared, and a burst of someone else's work then spoils one call of many
    cases instead of every call of one. Cases whose best call was still disturbed get up
    to ``extra`` more rounds."""
    for _ in range(repeats):
        for case in cases:
            case.time_call()
    for _ in range(extra):
        starved = [case for case in cases if case.disturbed]
        if not starved:
            break
        time.sleep(1.0)  # let a burst of someone else's work pass
        for case in starved:
            case.time_call()


def working_set_kib(n_masses: int, chunk: int, stages: int = 4) -> float:
    """KiB of doubles one chunk of L members works on in every substep, as ``_run_chunk``
    allocates them: the current and previous states and the stage states 1..S-1 (4 N L
    each; stage 0 is the current state) and the S stages' accelerations (2 N L each)."""
    return 8 * n_masses * chunk * (4 * (stages + 1) + 2 * stages) / 1024


def linear_fit(E, cost):
    """Least-squares c0 + c1 E; the largest relative deviation of a point from it.

    The residuals are taken relative to the cost (weights 1/cost): the costs span two
    decades, and an absolute fit would be set by the three largest networks alone."""
    c1, c0 = np.polyfit(E, cost, 1, w=1.0 / cost)
    fit = c0 + c1 * E
    return float(c0), float(c1), float(np.max(np.abs(cost - fit) / fit))


def loglog_slope(E, cost):
    return float(np.polyfit(np.log(E), np.log(cost), 1)[0])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter timings (~0.1 s per call instead of 0.5 s)")
    parser.add_argument("--out", default="docs/figures/scaling.png", help="where the plot goes")
    args = parser.parse_args(argv)
    seconds = 0.1 if args.quick else 0.5
    cores = numba.config.NUMBA_NUM_THREADS
    load = os.getloadavg()[0]
    t_start = time.perf_counter()

    net_cases = []
    for k in SIZES:
        scene = Scene(network=spec(k))
        for batch in FIT_BATCHES:
            threads = 1 if batch == 1 else cores
            net_cases.append((k, threads, Timing(build_kernel(scene, "numba", threads=threads), batch, seconds)))
    time_all([c for _, _, c in net_cases])
    net_rows = []
    for k, threads, case in net_cases:
        E, rate = len(case.kernel.network.edges), case.rate
        net_rows.append({"k": k, "N": case.kernel.network.n_masses, "E": E, "B": case.batch, "threads": threads,
                         "member_substeps_per_s": rate, "ns_per_member_substep": 1e9 / rate,
                         "ns_per_spring": 1e9 / rate / E, **case.quality})

    fits = {}
    for batch in FIT_BATCHES:
        rows = [r for r in net_rows if r["B"] == batch]
        E = np.array([r["E"] for r in rows], float)
        cost = np.array([r["ns_per_member_substep"] for r in rows])
        c0, c1, dev = linear_fit(E, cost)
        large = np.array([r["k"] >= LARGE_K for r in rows])
        worst = rows[int(np.argmax(np.abs(cost - (c0 + c1 * E)) / (c0 + c1 * E)))]
        fits[f"B={batch}"] = {"c0_ns": c0, "c1_ns_per_spring": c1, "max_rel_dev": dev,
                              "max_rel_dev_at_E": worst["E"], "loglog_slope": loglog_slope(E[large], cost[large]),
                              "loglog_slope_E_range": [int(E[large].min()), int(E[large].max())]}

    chunk_cases = [(k, chunk, Timing(build_kernel(Scene(network=spec(k)), "numba", threads=cores, chunk=chunk),
                                     64, seconds)) for k in CHUNK_SIZES for chunk in CHUNKS]
    time_all([c for _, _, c in chunk_cases])
    chunk_rows = []
    for k, chunk, case in chunk_cases:
        N, E, rate = case.kernel.network.n_masses, len(case.kernel.network.edges), case.rate
        chunk_rows.append({"k": k, "N": N, "E": E, "B": 64, "chunk": chunk,
                           "working_set_kib": working_set_kib(N, chunk),
                           "member_substeps_per_s": rate, "ns_per_spring": 1e9 / rate / E, **case.quality})

    kernel = build_kernel(Scene(), "numba", threads=cores)
    batch_cases = [Timing(kernel, batch, seconds) for batch in BATCHES]
    time_all(batch_cases)
    batch_rows = [{"B": c.batch, "member_substeps_per_s": c.rate, "ns_per_member_substep": 1e9 / c.rate,
                   **c.quality} for c in batch_cases]
    runtime = time.perf_counter() - t_start

    print(f"numba kernel, triangulated 1-8-...-8k, axial damping, forcing a'={A} f'={F}, RK4 dt=1e-3; "
          f"{cores} cores, load {load:.2f} at start")
    print(f"\n{'k':>3s} {'N':>5s} {'E':>6s} {'B':>4s} {'thr':>4s} {'member-substeps/s':>18s} "
          f"{'ns/member-substep':>18s} {'ns/spring':>10s} {'cpu':>5s} {'other':>5s}")
    for r in net_rows:
        print(f"{r['k']:3d} {r['N']:5d} {r['E']:6d} {r['B']:4d} {r['threads']:4d} {r['member_substeps_per_s']:18,.0f} "
              f"{r['ns_per_member_substep']:18,.1f} {r['ns_per_spring']:10.3f} {r['cpu_share']:5.2f} "
              f"{r['others_cores']:5.2f}")
    print()
    for name, f in fits.items():
        print(f"{name}: cost = {f['c0_ns']:.1f} ns + {f['c1_ns_per_spring']:.3f} ns x E; "
              f"largest deviation from the fit "
              f"{100 * f['max_rel_dev']:.1f} % (E = {f['max_rel_dev_at_E']}); log-log slope over "
              f"E = {f['loglog_slope_E_range'][0]}..{f['loglog_slope_E_range'][1]}: {f['loglog_slope']:.3f}")
    print(f"\nchunk width at B=64, {cores} threads (working set of one chunk per substep; L2 is per core)")
    print(f"{'N':>5s} {'E':>6s} {'chunk':>6s} {'KiB/chunk':>10s} {'member-substeps/s':>18s} {'ns/spring':>10s} "
          f"{'cpu':>5s} {'other':>5s}")
    for r in chunk_rows:
        best = max((c for c in chunk_rows if c["N"] == r["N"]), key=lambda c: c["member_substeps_per_s"])
        print(f"{r['N']:5d} {r['E']:6d} {r['chunk']:6d} {r['working_set_kib']:10,.0f} "
              f"{r['member_substeps_per_s']:18,.0f} "
              f"{r['ns_per_spring']:10.3f} {r['cpu_share']:5.2f} {r['others_cores']:5.2f}"
              f"{'  best' if r is best else ''}")
    print(f"\ndefault network (N=49, E=120), {cores} threads")
    print(f"{'B':>5s} {'member-substeps/s':>18s} {'ns/member-substep':>18s} {'cpu':>5s} {'other':>5s}")
    for r in batch_rows:
        print(f"{r['B']:5d} {r['member_substeps_per_s']:18,.0f} {r['ns_per_member_substep']:18,.1f} "
              f"{r['cpu_share']:5.2f} {r['others_cores']:5.2f}")
    disturbed = sum(r["disturbed"] for r in net_rows + chunk_rows + batch_rows)
    print(f"\ncpu: CPU time of the best call over its wall time and busy threads; other: cores other processes used "
          f"during it.\n{disturbed} case(s) disturbed (cpu < 0.95 or other > 0.25): "
          f"rerun on a quieter machine if not 0")
    print(f"runtime {runtime:.0f} s")

    _plot(net_rows, fits, chunk_rows, batch_rows, args.out)
    print(json.dumps({"fit": fits, "network": net_rows, "chunk": chunk_rows, "batch": batch_rows,
                      "quick": args.quick, "load_at_start": load, "runtime_s": runtime,
                      "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}))


def _plot(net_rows, fits, chunk_rows, batch_rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.3))
    E_line = np.geomspace(min(r["E"] for r in net_rows), max(r["E"] for r in net_rows), 100)
    for batch, colour in zip(FIT_BATCHES, ("C0", "C1")):
        rows = [r for r in net_rows if r["B"] == batch]
        E = np.array([r["E"] for r in rows])
        cost = np.array([r["ns_per_member_substep"] for r in rows])
        f = fits[f"B={batch}"]
        threads = rows[0]["threads"]
        left.loglog(E, cost, "o", color=colour, label=f"B = {batch} ({threads} thread{'s' * (threads > 1)})")
        left.loglog(E_line, f["c0_ns"] + f["c1_ns_per_spring"] * E_line, "-", color=colour, lw=1,
                    label=f"fit {f['c0_ns']:.0f} + {f['c1_ns_per_spring']:.2f} E ns")
    # Where chunks of 32 leave the L2 cache, chunks of 16 stay on the line: drawn to show it.
    c16 = [r for r in chunk_rows if r["chunk"] == 16 and r["k"] <= max(SIZES)]
    left.loglog([r["E"] for r in c16], [1e9 / r["member_substeps_per_s"] for r in c16], "s", mfc="none",
                color="C1", label="B = 64, chunks of 16")
    # Slope-1 guide through the largest B=64 network, drawn a factor below it.
    ref = [r for r in net_rows if r["B"] == FIT_BATCHES[-1]][-1]
    left.loglog(E_line, 0.5 * ref["ns_per_member_substep"] * E_line / ref["E"], "k--", lw=0.8, label="slope 1")
    left.set_xlabel("springs E")
    left.set_ylabel("wall ns per member-substep")
    left.set_title("cost against network size (triangulated 1-8-...-8k)")
    left.legend(fontsize=8)
    left.grid(True, which="both", alpha=0.3)

    B = [r["B"] for r in batch_rows]
    right.semilogx(B, [r["member_substeps_per_s"] / 1e6 for r in batch_rows], "o-", color="C2")
    right.set_xscale("log", base=2)
    right.set_xticks(B, [str(b) for b in B], fontsize=7)
    right.set_xlabel("batch size B")
    right.set_ylabel("million member-substeps / s")
    right.set_title("throughput against batch (N = 49, E = 120, all cores)")
    right.set_ylim(bottom=0)
    right.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
