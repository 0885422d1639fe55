"""The buffers of a chunk: three flat arrays allocated in numpy (numbers, counts, flags),
cut into the named views of a :class:`.layout.Work` by the compiled code.

The compiled code only reads and writes arrays it is given and runs without numba's
reference counting (:data:`.jit.INNER`), which would cost two atomic operations for
every array view a step loop makes (a quarter of a single member's time). Three arrays
instead of twenty-five keep the call from Python short, and the code that unpacks them.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .jit import INNER
from .layout import Lanes, Work

# Per-member numbers of a Work (its Lanes' four, then the driver's twelve) and flags.
_PER_MEMBER, _FLAGS = 16, 5


def work_buffers(S: int, N: int, L: int, E: int):
    """Flat buffers for chunks of up to L members, N masses, E springs and S stages."""
    size = 4 * N * L
    floats = 4 * size + S * size + S * size // 2 + 4 * E + _PER_MEMBER * L
    return np.empty(floats), np.zeros(L, np.int64), np.zeros(_FLAGS * L, np.bool_)


@njit(inline="always", **INNER)
def carve(floats, counts, flags, S, N, L, E):
    """The Work of a chunk of L members, as views into the buffers of
    :func:`work_buffers`."""
    size = 4 * N * L
    o = 0
    cur = floats[o:o + size].reshape((4, N, L))
    o += size
    prev = floats[o:o + size].reshape((4, N, L))
    o += size
    trial = floats[o:o + size].reshape((4, N, L))
    o += size
    err = floats[o:o + size].reshape((4, N, L))
    o += size
    stages = floats[o:o + S * size].reshape((S, 4, N, L))
    o += S * size
    acc = floats[o:o + S * size // 2].reshape((S, 2, N, L))
    o += S * size // 2
    springs = floats[o:o + 4 * E].reshape((4, E))
    o += 4 * E
    m = floats[o:o + _PER_MEMBER * L].reshape((_PER_MEMBER, L))
    f = flags[:_FLAGS * L].reshape((_FLAGS, L))
    return Work(cur, prev, stages, acc, trial, err, Lanes(m[0], m[1], m[2], m[3], springs),
                m[4], m[5], m[6], m[7], m[8], m[9], m[10], f[0],
                m[11], m[12], m[13], m[14], m[15], counts[:L], f[1], f[2], f[3], f[4])
