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
    """Sample m of member column col: lane l of cur (4, N, L), its energy and phase."""
    rec, states, energies, phases = records
    N = cur.shape[1]
    for c in range(4):
        if rec[c // 2]:
            for n in range(N):
                states[m, c, n, col] = cur[c, n, l]
    if rec[2]:
        energies[m, col] = energy
    if rec[3]:
        phases[m, col] = phase
