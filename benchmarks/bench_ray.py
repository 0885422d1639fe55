"""One regime map on the local executor and on a local Ray cluster, in the same run.

    python benchmarks/bench_ray.py [--n 8] [--chunk 8] [--cpus 2] [--cores-per-node 16]

The map is the reproduction study's (default scene at dt = 0.01, transient 150, window 100,
perturbation 0.01) on an n × n grid over its range (a′ 0.25–8, f′ 0.1–2), ``--chunk``
points per chunk. Measured, in this order:

1. local: the map on the local executor (this process, numba on every core), after a
   warm-up chunk that loads the compiled kernel from numba's disk cache;
2. one chunk on one numba thread, alone: the work a 1-CPU task does, and the yardstick of
   how much parallel work the two runs got out of the machine;
3. the Ray cluster's start (``ray.init(num_cpus=--cpus)``, as ``executor="ray"`` does);
4. the map on Ray, one 1-CPU task per chunk, twice: cold (fresh workers load the kernel
   from the disk cache, what a sweep sees first) and warm (the workers are kept);
5. the scheduler's cost per task: ``--noop`` chunks that return at once, through the same
   ``run_chunks`` path (submit, ``ray.wait``, fetch, hand to the driver);
6. what a task carries: the pickled function and arguments, and the pickled result.

Then it projects a 1000 × 1000 map over 10 and 100 nodes of ``--cores-per-node`` cores
from these figures, and ends with a JSON line (``ray_over_local_wall``, ``ray_startup_s``,
``tasks``, ``identical_results``, and the rest).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numba
import numpy as np

from drop_env import Scene
from drop_env.analysis.chunks import Chunk, run_chunks
from drop_env.analysis.regime_map import FIELDS, Sweep, regime_chunks, sweep_regimes

BIG = 1000 * 1000  # cells of the projected map
BIG_CHUNK = 450  # Sweep's default chunk


def _noop() -> dict:
    return {"x": np.zeros(1)}


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _same(m, ref) -> bool:
    return all(np.array_equal(m.data[k], ref.data[k], equal_nan=True) and m.data[k].dtype == ref.data[k].dtype
               for k in FIELDS)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, default=8, help="grid points per axis (default 8: 64 points)")
    p.add_argument("--chunk", type=int, default=8, help="points per chunk, i.e. per task (default 8)")
    p.add_argument("--cpus", type=int, default=2, help="CPUs of the local Ray cluster (default 2)")
    p.add_argument("--noop", type=int, default=500, help="empty tasks timed for the per-task cost (default 500)")
    p.add_argument("--cores-per-node", type=int, default=16, help="cores of a node in the projection (default 16)")
    args = p.parse_args(argv)

    import ray

    scene = Scene(dt=0.01)
    sweep = Sweep(a=(0.25, 8.0, args.n), f=(0.1, 2.0, args.n), transient=150.0, window=100.0, chunk=args.chunk)
    chunks = regime_chunks(scene, sweep)
    load0 = os.getloadavg()
    print(f"{_cpu_name()}, {os.cpu_count()} cores, load {load0[0]:.2f} (1 min); numba {numba.__version__}, "
          f"ray {ray.__version__}")
    print(f"map {args.n}x{args.n} = {args.n ** 2} points in {len(chunks)} chunks of {args.chunk}, dt {scene.dt}, "
          f"transient {sweep.transient:g}, window {sweep.window:g}")

    warm = Sweep(a=(1.0, 1.0, 1), f=(1.0, 1.0, 1), transient=1.0, window=1.0, chunk=1)
    sweep_regimes(scene, warm, progress=False)  # load the kernel from the disk cache
    t0 = time.perf_counter()
    local = sweep_regimes(scene, sweep, progress=False)
    local_wall = time.perf_counter() - t0
    print(f"local executor ({numba.get_num_threads()} numba threads): {local_wall:.2f} s")

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    c = chunks[0]
    t0 = time.perf_counter()
    result = c.fn(*c.args)
    chunk_1cpu = time.perf_counter() - t0
    numba.set_num_threads(threads)
    per_point = chunk_1cpu / c.cost
    print(f"one chunk of {c.cost:g} points on 1 thread: {chunk_1cpu:.2f} s ({per_point * 1e3:.0f} ms per point)")

    t0 = time.perf_counter()
    ray.init(num_cpus=args.cpus, include_dashboard=False)
    startup = time.perf_counter() - t0
    print(f"ray.init(num_cpus={args.cpus}): {startup:.2f} s")
    walls = []
    for label in ("cold", "warm"):
        t0 = time.perf_counter()
        on_ray = sweep_regimes(scene, sweep, progress=False, executor="ray")
        walls.append(time.perf_counter() - t0)
        print(f"ray executor, {label} workers: {walls[-1]:.2f} s, identical to local: {_same(on_ray, local)}")
    identical = _same(on_ray, local)
    # how many lone threads' worth of work each run did: the chunks' work on one thread
    # (measured alone) over the run's wall time
    work = len(chunks) * chunk_1cpu
    local_speedup, ray_speedup = work / local_wall, work / walls[1]
    print(f"  the {len(chunks)} chunks' work on one thread alone: {work:.2f} s, so the local run did "
          f"{local_speedup:.2f}x and the warm Ray run {ray_speedup:.2f}x the work of one lone thread")

    noop = [Chunk(f"noop{i}", _noop, ()) for i in range(args.noop)]
    run_chunks(noop[:args.cpus * 4], executor="ray", progress=False)  # workers of this function up
    t0 = time.perf_counter()
    run_chunks(noop, executor="ray", progress=False)
    per_task = (time.perf_counter() - t0) / args.noop
    print(f"{args.noop} empty tasks: {per_task * 1e3:.2f} ms per task (wall, {args.cpus} CPUs)")

    args_bytes = len(ray.cloudpickle.dumps((c.fn, c.args)))
    result_bytes = len(ray.cloudpickle.dumps(result))
    print(f"a task carries {args_bytes} B (function by reference, scene, sweep) and returns {result_bytes} B "
          f"for {c.cost:g} points ({result_bytes / c.cost:.0f} B per point)")
    ray.shutdown()
    load1 = os.getloadavg()

    # A 1000 x 1000 map: its chunks' work spread over the nodes' cores; the driver handles
    # each task once (per_task, serial); every point's result comes back to the driver.
    tasks = math.ceil(BIG / BIG_CHUNK)
    work = BIG_CHUNK * per_point
    bytes_per_point = result_bytes / c.cost
    rows = []
    print(f"\n1000 x 1000 map, chunks of {BIG_CHUNK}: {tasks} tasks of {work:.0f} s of one CPU each, "
          f"{BIG * per_point / 3600:.0f} CPU-hours, {BIG * bytes_per_point / 1e6:.0f} MB of results in all")
    print("| nodes | cores | rounds of tasks | compute wall | driver time for the tasks | wall (estimate) |")
    print("|---|---|---|---|---|---|")
    for nodes in (1, 10, 100):
        cores = nodes * args.cores_per_node
        rounds = math.ceil(tasks / cores)
        compute = rounds * work
        driver = tasks * per_task
        wall = max(compute, driver) + startup
        rows.append({"nodes": nodes, "cores": cores, "rounds": rounds, "compute_s": compute, "driver_s": driver,
                     "wall_s": wall})
        print(f"| {nodes} | {cores} | {rounds} | {compute / 60:.1f} min | {driver:.1f} s | {wall / 60:.1f} min |")

    out = {
        "machine": f"{_cpu_name()}, {os.cpu_count()} cores", "loadavg_before": load0[0], "loadavg_after": load1[0],
        "points": args.n ** 2, "chunk": args.chunk, "tasks": len(chunks), "ray_cpus": args.cpus,
        "local_wall_s": local_wall, "ray_startup_s": startup, "ray_cold_wall_s": walls[0], "ray_warm_wall_s": walls[1],
        "ray_over_local_wall": walls[0] / local_wall, "ray_warm_over_local_wall": walls[1] / local_wall,
        "chunk_1cpu_s": chunk_1cpu, "per_point_1cpu_s": per_point, "per_task_overhead_s": per_task,
        "local_speedup_over_1_thread": local_speedup, "ray_warm_speedup_over_1_thread": ray_speedup,
        "task_args_bytes": args_bytes, "task_result_bytes": result_bytes, "identical_results": identical,
        "projection_1000x1000": {"chunk": BIG_CHUNK, "tasks": tasks, "work_per_task_s": work,
                                 "cores_per_node": args.cores_per_node, "rows": rows},
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
