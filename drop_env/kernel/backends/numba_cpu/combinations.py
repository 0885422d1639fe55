"""The Runge-Kutta combinations: a stage state, or the new state, from the state it
starts at and the derivatives of the stages before it, with the tableau's weights.

Row s < S of the weight tables combines the s stages before stage s (and, for a
partitioned method, its own velocities); the last row S gives the step. The derivative
of a position is the stage's own velocity, so it is read where it is instead of being
copied into a derivative array. The weights come as a whole table and a row: a row view
per call would cost a reference count, which a single member notices. A partitioned
tableau (positions weighted apart, velocity Verlet) has its own function: the two kinds
of combination vectorise best apart, and a scene compiles only the one it uses.
"""
from __future__ import annotations

from numba import njit

from .jit import INNER, INNER_NOALIAS


@njit(**INNER)
def combine(out, base, flat_states, flat_acc, wv, wx, row, h):
    """out = base + h Σ_{r < row} wv[row, r] (v_r, a_r), v_r the velocities of stage
    state r (state 0 is base itself) and a_r its accelerations; the copy fused with the
    first term. Flat (4·N·L,) arrays: one member, or a common step h. (``wx`` is the
    same table as ``wv`` for a classical method.)"""
    half = out.shape[0] // 2
    fresh = True
    for r in range(row):
        c = h * wv[row, r]
        if c == 0.0:
            continue
        v = base if r == 0 else flat_states[r]
        a = flat_acc[r]
        if fresh:
            for z in range(half):
                out[z] = base[z] + c * v[half + z]
                out[half + z] = base[half + z] + c * a[z]
            fresh = False
        else:
            for z in range(half):
                out[z] += c * v[half + z]
                out[half + z] += c * a[z]
    if fresh:
        for z in range(out.shape[0]):
            out[z] = base[z]


@njit(**INNER)
def combine_partitioned(out, base, flat_states, flat_acc, wv, wx, row, h):
    """:func:`combine` for a partitioned method: velocities weighted by wv, positions by
    wx, which for a stage may weight its own velocities (made first)."""
    half = out.shape[0] // 2
    own = 1 if row < wv.shape[0] - 1 else 0
    for z in range(half):
        out[half + z] = base[half + z]
    for r in range(row):
        c = h * wv[row, r]
        if c != 0.0:
            a = flat_acc[r]
            for z in range(half):
                out[half + z] += c * a[z]
    for z in range(half):
        out[z] = base[z]
    for r in range(row + own):
        c = h * wx[row, r]
        if c != 0.0:
            u = out if r == row else (base if r == 0 else flat_states[r])
            for z in range(half):
                out[z] += c * u[half + z]


@njit(**INNER_NOALIAS)
def combine_lanes(out, base, states, accs, wv, wx, row, h):
    """The combination of row ``row`` with a step h[l] of its own for every member l, on
    (4, N, L) arrays (written for any tableau, partitioned or not). Compiled apart with
    noalias: out is a stage of ``states`` but never one that is read through it (the
    loops over members would otherwise carry run-time overlap checks, costly for short
    chunks)."""
    _, N, L = out.shape
    own = 1 if row < wv.shape[0] - 1 else 0
    for c in range(2):
        for n in range(N):
            for l in range(L):
                out[2 + c, n, l] = base[2 + c, n, l]
                out[c, n, l] = base[c, n, l]
    for r in range(row):
        if wv[row, r] != 0.0:
            for c in range(2):
                for n in range(N):
                    for l in range(L):
                        out[2 + c, n, l] += h[l] * wv[row, r] * accs[r, c, n, l]
    for r in range(row + own):
        if wx[row, r] != 0.0:
            v = out if r == row else (base if r == 0 else states[r])
            for c in range(2):
                for n in range(N):
                    for l in range(L):
                        out[c, n, l] += h[l] * wx[row, r] * v[2 + c, n, l]
