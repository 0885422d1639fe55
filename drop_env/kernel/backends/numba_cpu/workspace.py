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

# The rows of the per-member numbers (L each) of a Work, by name: its Lanes' four, then the
# drivers'; and the rows of its per-member flags. A new per-member number is a new name
# here and a field of Lanes or Work; nothing else counts rows.
(SIN_AMP, MIN_LAM, POT, MIN_AREA, PH, PREV_PH, AMP, OMEGA, DAMP, STIFF, SPH, KIN, LAST_E, H, HI, TAU, ERRSUM,
 KEPT_E, PER_MEMBER) = range(19)
ALIVE, LANDS, TAKE, BACK, LANDED, FLAGS = range(6)


def work_buffers(S: int, N: int, L: int, E: int):
    """Flat buffers for chunks of up to L members, N masses, E springs and S stages."""
    size = 4 * N * L
    floats = 4 * size + S * size + S * size // 2 + 4 * E + PER_MEMBER * L
    return np.empty(floats), np.zeros(L, np.int64), np.zeros(FLAGS * L, np.bool_)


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
    m = floats[o:o + PER_MEMBER * L].reshape((PER_MEMBER, L))
    f = flags[:FLAGS * L].reshape((FLAGS, L))
    lane = Lanes(sin_amp=m[SIN_AMP], min_lam=m[MIN_LAM], pot=m[POT], min_area=m[MIN_AREA], springs=springs)
    return Work(cur=cur, prev=prev, stages=stages, acc=acc, trial=trial, err=err, lane=lane,
                ph=m[PH], prev_ph=m[PREV_PH], amp=m[AMP], omega=m[OMEGA], damp=m[DAMP], stiff=m[STIFF], sph=m[SPH],
                kin=m[KIN], last_e=m[LAST_E],
                alive=f[ALIVE], h=m[H], hi=m[HI], tau=m[TAU], errsum=m[ERRSUM], kept_e=m[KEPT_E], done=counts[:L],
                lands=f[LANDS], take=f[TAKE], back=f[BACK], landed=f[LANDED])
