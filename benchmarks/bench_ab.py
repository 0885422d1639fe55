"""Kernel speed of two source trees against each other, in one run: an A/B test.

    git archive REV | tar -x -C /tmp/base        # the tree to compare with
    python benchmarks/bench_ab.py --base /tmp/base --new . [--rounds 60] [--cases b1,b64]

Each tree gets a worker process of its own (its own numba cache, ``TREE/.cache/numba``)
that builds the default RK4 scene's kernels once; the driver then asks the two workers
for timed calls in alternation, swapping the order every round, so a neighbour's load on
a shared machine biases neither tree. Cases: ``b1`` (one member, one thread), ``b64``
(64 members, all threads), ``adaptive_b1``, ``adaptive_b64`` (dopri5, rtol 1e-8). Prints
the best and median member-substeps/s of each tree, per wall second and per CPU second,
and new/base ratios; the last line is JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

A, F = 4.8, 1.38
# name: (scene keywords, members, all threads?, substeps per call)
CASES = {"b1": ({}, 1, False, 15000), "b64": ({}, 64, True, 300),
         "adaptive_b1": (dict(integrator="dopri5", adaptive=True, dt=0.05, rtol=1e-8, atol=1e-10), 1, False, 5000),
         "adaptive_b64": (dict(integrator="dopri5", adaptive=True, dt=0.05, rtol=1e-8, atol=1e-10), 64, True, 200)}


def worker(tree: str, names: list[str]) -> None:
    """Build the cases' kernels from ``tree``, then time one call per line read (a case
    name), answering with a JSON line of rates."""
    import numba

    import drop_env
    from drop_env import Scene, build_kernel

    assert drop_env.__file__.startswith(os.path.abspath(tree)), drop_env.__file__
    cores = numba.config.NUMBA_NUM_THREADS
    built = {}
    for name in names:
        kwargs, batch, all_threads, n = CASES[name]
        numba.set_num_threads(cores if all_threads else 1)
        kernel = build_kernel(Scene(**kwargs))
        state = kernel.initial_state(batch, perturbation=0.01, rng=0)
        kernel.advance(state, 10, A, F)  # compiles (or loads) before any timing
        built[name] = (kernel, state, batch, cores if all_threads else 1, n)
    print("ready", flush=True)
    for line in sys.stdin:
        kernel, state, batch, threads, n = built[line.strip()]
        numba.set_num_threads(threads)
        c0, t0 = time.process_time(), time.perf_counter()
        kernel.advance(state, n, A, F)
        t1, c1 = time.perf_counter(), time.process_time()
        print(json.dumps({"rate": n * batch / (t1 - t0), "cpu_rate": n * batch / (c1 - c0)}), flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--base", required=True, help="source tree to compare with (a folder holding drop_env/)")
    p.add_argument("--new", required=True, help="source tree under test")
    p.add_argument("--rounds", type=int, default=60, help="timed calls of each case and tree")
    p.add_argument("--cases", default="b1,b64", help=f"comma-separated, of {', '.join(CASES)}")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    names = args.cases.split(",")
    unknown = [c for c in names if c not in CASES]
    if unknown:
        p.error(f"unknown case(s) {unknown}; use some of {list(CASES)}")
    if args.worker:
        worker(args.worker, names)
        return 0
    trees = {"base": os.path.abspath(args.base), "new": os.path.abspath(args.new)}
    procs = {}
    for tag, tree in trees.items():
        env = dict(os.environ, PYTHONPATH=tree, NUMBA_CACHE_DIR=os.path.join(tree, ".cache", "numba"))
        procs[tag] = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--base", tree, "--new", tree,
                                       "--cases", args.cases, "--worker", tree], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True, env=env, cwd=tree)
        if procs[tag].stdout.readline().strip() != "ready":
            raise SystemExit(f"the {tag} worker ({tree}) did not start")
    from tqdm import tqdm

    runs = {(t, c): [] for t in trees for c in names}
    for r in tqdm(range(args.rounds), desc="rounds", file=sys.stderr):
        for case in names:
            for tag in (("base", "new") if r % 2 == 0 else ("new", "base")):
                procs[tag].stdin.write(case + "\n")
                procs[tag].stdin.flush()
                runs[(tag, case)].append(json.loads(procs[tag].stdout.readline()))
    for proc in procs.values():
        proc.stdin.close()
        proc.wait()
    out = {"load_average": os.getloadavg()[0], "rounds": args.rounds}
    print("| case | base best | new best | ratio best | ratio median | ratio CPU best | ratio CPU median |")
    print("|---|---|---|---|---|---|---|")
    for case in names:
        stats = {t: {k: (max(v), statistics.median(v)) for k in ("rate", "cpu_rate")
                     for v in [[x[k] for x in runs[(t, case)]]]} for t in trees}
        ratio = {f"{k}_{which}": stats["new"][k][i] / stats["base"][k][i]
                 for k in ("rate", "cpu_rate") for i, which in enumerate(("best", "median"))}
        out[case] = {"base_best": stats["base"]["rate"][0], "new_best": stats["new"]["rate"][0], **ratio}
        print(f"| {case} | {stats['base']['rate'][0]:,.0f} | {stats['new']['rate'][0]:,.0f} | "
              f"{ratio['rate_best']:.3f} | {ratio['rate_median']:.3f} | {ratio['cpu_rate_best']:.3f} | "
              f"{ratio['cpu_rate_median']:.3f} |")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
