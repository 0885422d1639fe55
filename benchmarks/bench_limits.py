"""What this machine can do per core, measured the way the kernel computes: numba loops
over contiguous float64 arrays, compiled with the kernel's options.

    python benchmarks/bench_limits.py

Prints ns per element of 1/sqrt(x) (the divider: one square root and one division per
spring and per forced mass) and of a chain-free multiply-add, on arrays that stay in L1,
and the implied floor for one RK4 substep of the default scene. Last a JSON line.
"""
from __future__ import annotations

import json
import math
import time

import numba
import numpy as np
from numba import njit

_jit = dict(error_model="numpy", fastmath={"contract"}, nogil=True)


@njit(**_jit)
def _rsqrt(x, y, reps):
    for _ in range(reps):
        for k in range(x.shape[0]):
            y[k] = 1.0 / math.sqrt(x[k])


@njit(**_jit)
def _fma(x, y, reps):
    for _ in range(reps):
        for k in range(x.shape[0]):
            y[k] = y[k] * 0.999 + x[k]  # 2 flops an element, independent across k


def per_element(fn, n=2048, reps=20000):
    x = np.random.default_rng(0).uniform(0.5, 2.0, n)
    y = np.ones(n)
    fn(x, y, 1)
    best = np.inf
    for _ in range(5):
        t = time.process_time()
        fn(x, y, reps)
        best = min(best, time.process_time() - t)
    return best / (n * reps) * 1e9


def main():
    numba.set_num_threads(1)
    rsqrt_ns = per_element(_rsqrt)
    fma_ns = per_element(_fma)
    # Default scene, RK4: per stage 120 springs and 49 forced masses each take one 1/sqrt;
    # about 17,900 flops per substep (docs/PERFORMANCE.md counts them).
    divider_floor = 4 * (120 + 49) * rsqrt_ns
    flop_floor = 17_900 / 2 * fma_ns
    out = {"rsqrt_ns_per_element": rsqrt_ns, "fma_ns_per_element": fma_ns,
           "substep_floor_divider_ns": divider_floor, "substep_floor_flops_ns": flop_floor}
    print(f"1/sqrt(x), vectorised:            {rsqrt_ns:6.3f} ns per element")
    print(f"y = 0.999 y + x (2 flops):         {fma_ns:6.3f} ns per element ({2 / fma_ns:.1f} GFLOP/s)")
    print(f"floor of one substep per member: divider {divider_floor:6.0f} ns, flops {flop_floor:6.0f} ns")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
