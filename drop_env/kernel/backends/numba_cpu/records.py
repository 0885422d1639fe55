"""Copies between the batch and a chunk, between a chunk's lanes, and into the record
buffers. Written as loops: numba compiles a slice assignment through its broadcasting
machinery, seconds of compile time for what a loop does in a fraction of one."""
from __future__ import annotations

from numba import njit

from .jit import INNER


@njit(**INNER)
def get_chunk(cur, Q, b0):
    """The chunk's state cur (4, N, L) takes members b0.. of the batch Q (4, N, B)."""
    C, N, L = cur.shape
    for c in range(C):
        for n in range(N):
            for l in range(L):
                cur[c, n, l] = Q[c, n, b0 + l]


@njit(**INNER)
def put_chunk(Q, cur, b0):
    """Members b0.. of the batch Q take the chunk's state cur (4, N, L)."""
    C, N, L = cur.shape
    for c in range(C):
        for n in range(N):
            for l in range(L):
                Q[c, n, b0 + l] = cur[c, n, l]


@njit(**INNER)
def copy_lane(dst, src, l):
    """Lane l of dst (4, N, L) takes lane l of src."""
    C, N, _ = src.shape
    for c in range(C):
        for n in range(N):
            dst[c, n, l] = src[c, n, l]


@njit(**INNER)
def copy_flat(dst, src):
    """dst[:] = src for flat arrays."""
    for z in range(src.shape[0]):
        dst[z] = src[z]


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
