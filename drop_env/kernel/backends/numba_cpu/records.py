"""Copies between the batch and a chunk, between a chunk's lanes, and into the record
buffers. Written as loops: numba compiles a slice assignment through its broadcasting
machinery, seconds of compile time for what a loop does in a fraction of one."""
from __future__ import annotations

from numba import njit

from .jit import INNER


@njit(**INNER)
def copy_members(dst, d0, src, s0, L):
    """Members d0..d0+L-1 of dst (C, N, ·) take members s0..s0+L-1 of src: a chunk from
    the batch and back, a member's lane from another state, one stage's accelerations."""
    C, N, _ = src.shape
    for c in range(C):
        for n in range(N):
            for l in range(L):
                dst[c, n, d0 + l] = src[c, n, s0 + l]


@njit(**INNER)
def store(records, m, col, cur, l, energy, phase):
    """Sample m of member column col: lane l of cur (4, N, L) (x, y, vx, vy), its energy
    and phase, each into its buffer of :class:`.layout.Records` if it is recorded (a
    quantity not recorded has a buffer of no samples)."""
    N = cur.shape[1]
    if records.positions.shape[0] > 0:
        for c in range(2):
            for n in range(N):
                records.positions[m, c, n, col] = cur[c, n, l]
    if records.velocities.shape[0] > 0:
        for c in range(2):
            for n in range(N):
                records.velocities[m, c, n, col] = cur[2 + c, n, l]
    if records.energy.shape[0] > 0:
        records.energy[m, col] = energy
    if records.phase.shape[0] > 0:
        records.phase[m, col] = phase
