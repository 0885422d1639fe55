"""Cold start: how long the first step of an env and the first kernel call take when
numba has nothing cached (a fresh install, a new machine, a cleared cache), and when it
has (every later process).

    python benchmarks/bench_cold_start.py [--repeats 1]

Every case runs in a fresh Python process with its own empty ``NUMBA_CACHE_DIR`` (a
temporary folder); a warm case runs again in a fresh process on the folder a cold case
filled. What is timed is the call alone (the import, ``gym.make`` and ``reset`` are
reported apart), in wall-clock seconds and in the process's CPU seconds (which a loaded
machine inflates less). With ``--repeats n`` each case runs n times and the figures are the
fastest. Prints a table, then a JSON line with every figure.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap

HERE = os.path.dirname(os.path.abspath(__file__))

# Each case prints one JSON line: the timed call and what came before it.
ENV_CASE = """
import json, time
t0 = time.perf_counter()
import gymnasium as gym
import drop_env
env = gym.make({env_id!r})
env.reset(seed=0)
t1, c1 = time.perf_counter(), time.process_time()
env.step(env.action_space.sample())
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({{"before_s": t1 - t0, "call_s": t2 - t1, "call_cpu_s": c2 - c1}}))
"""

KERNEL_CASE = """
import json, time
t0 = time.perf_counter()
from drop_env import Scene, build_kernel
kernel = build_kernel(Scene({scene}))
state = kernel.initial_state(1)
t1, c1 = time.perf_counter(), time.process_time()
kernel.advance(state, 10, 4.8, 1.38)
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({{"before_s": t1 - t0, "call_s": t2 - t1, "call_cpu_s": c2 - c1}}))
"""

CASES = {
    # name: (code, the case whose cache it reuses, or None for an empty one)
    "default_env_first_step_s": (ENV_CASE.format(env_id="drop_env/DropLocking-v0"), None),
    "warm_first_step_s": (ENV_CASE.format(env_id="drop_env/DropLocking-v0"), "default_env_first_step_s"),
    "default_kernel_first_advance_s": (KERNEL_CASE.format(scene=""), None),
    "warm_kernel_first_advance_s": (KERNEL_CASE.format(scene=""), "default_kernel_first_advance_s"),
    "polygon_env_first_step_s": (ENV_CASE.format(env_id="drop_env/DropPolygon-v0"), None),
    # The v1 configuration: RK4 at dt = 0.04 with the fold test, 100 substeps a step.
    "v1_polygon_env_first_step_s": (ENV_CASE.format(env_id="drop_env/DropPolygon-v1"), None),
    # A fixed-step explicit tableau at a larger step with the fold test on (its default).
    "rk4_dt0.02_first_advance_s": (KERNEL_CASE.format(scene="integrator='rk4', dt=0.02"), None),
}


def run_case(code: str, cache_dir: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, PYTHONPATH=os.pathsep.join(
        [os.path.dirname(HERE)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True,
                         check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["said_compiling"] = "compiling the numba kernel" in out.stderr
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=1, help="runs of every case; the fastest is reported")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats={args.repeats} must be >= 1")
    best: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="drop_env-cold-") as root:
        for r in range(args.repeats):
            dirs = {}
            for name, (code, reuse) in CASES.items():
                dirs[name] = dirs[reuse] if reuse else os.path.join(root, f"{r}-{len(dirs)}")
                res = run_case(code, dirs[name])
                if name not in best or res["call_s"] < best[name]["call_s"]:
                    best[name] = res
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    print(f"first call from an empty numba cache (cold) and from a filled one (warm); {machine}, load {load:.2f}")
    print(f"{'case':34s} {'call s':>8s} {'CPU s':>7s} {'before s':>9s}  says it compiles")
    for name, res in best.items():
        print(f"{name:34s} {res['call_s']:8.2f} {res['call_cpu_s']:7.2f} {res['before_s']:9.2f}  {res['said_compiling']}")
    out = {name: res["call_s"] for name, res in best.items()}
    out.update({name.removesuffix("_s") + "_cpu_s": res["call_cpu_s"] for name, res in best.items()})
    out.update({"import_make_reset_s": best["default_env_first_step_s"]["before_s"], "repeats": args.repeats,
                "load_average": load, "machine": machine})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
