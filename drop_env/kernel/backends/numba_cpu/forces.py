"""The accelerations of a chunk of members and the checks of the state they are taken at.

Everything a scene switches off is skipped: the damping law is a compile-time constant
(only its branch of :func:`drop_env.physics.forces.spring_force` is used), the check is
one too, and the forcing is a branch outside the loops. A single member (L = 1) has no
batch to vectorise over: its springs vectorise over springs instead, in a function of
its own, so that a scene stepped one member at a time compiles only that one.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import INNER, INNER_NOALIAS, mass_kinetic_energy, radial_forcing, spring_energy, spring_force, twice_signed_area


@njit(inline="always", **INNER)
def _radial(q, n, l, s):
    """Radial forcing s ĉ on mass n of member l."""
    return radial_forcing(q[0, n, l], q[1, n, l], s, math.sqrt)


@njit(inline="always", **INNER)
def _spring(law, q, i, j, l, ir0, r02, b, k):
    """Force (fx, fy) of one spring of member l (damping b, stiffness k) on its first
    mass i, with d·d and 1/Δ."""
    dx = q[0, j, l] - q[0, i, l]
    dy = q[1, j, l] - q[1, i, l]
    d2 = dx * dx + dy * dy
    inv_d = 1.0 / math.sqrt(d2)
    fx, fy = spring_force(law, dx, dy, q[2, j, l] - q[2, i, l], q[3, j, l] - q[3, i, l], inv_d, ir0, r02, b, k)
    return fx, fy, d2, inv_d


@njit(inline="always", **INNER)
def _start(check, L, ph, amp, forcing, lane):
    """a′ sin φ of every member, and the check's minima and sums reset."""
    for l in range(L):
        lane.sin_amp[l] = amp[l] * math.sin(ph[l]) if forcing else 0.0
    if check:
        for l in range(L):
            lane.min_lam[l] = np.inf
            lane.pot[l] = 0.0
            lane.min_area[l] = np.inf


@njit(**INNER_NOALIAS)
def derivative_single(law, check, q, acc, ph, amp, net, damp, stiff, forcing, lane):
    """Accelerations acc (2, N, 1) of one member at state q (4, N, 1), forcing phase ph,
    damping ``damp`` and spring stiffness ``stiff`` (1,); with ``check`` also its
    smallest stretch, potential energy and smallest
    element area, into ``lane``. The springs vectorise over springs (gathers), their
    forces parked in ``lane.springs`` and added to the masses in a second, serial pass.
    ``check`` is a plain flag here, not a constant: every stage parks each spring's d·d
    and 1/Δ too (two stores), and the stretches, energies and the fold test wait for
    it in loops of their own, so one compiled function serves both kinds of stage. No array
    written here may share memory with another argument (compiled with noalias)."""
    ei, ej, rest, irest, fixed, corners = net.ei, net.ej, net.rest, net.irest, net.fixed, net.corners
    sin_amp, min_lam, pot, min_area, springs = lane.sin_amp, lane.min_lam, lane.pot, lane.min_area, lane.springs
    N = q.shape[1]
    _start(check, 1, ph, amp, forcing, lane)
    # The forcing starts the accelerations (one pass over the masses instead of a zero
    # fill and a forcing pass).
    if forcing:
        for n in range(N):
            acc[0, n, 0], acc[1, n, 0] = _radial(q, n, 0, sin_amp[0])
    else:
        for n in range(N):
            acc[0, n, 0] = 0.0
            acc[1, n, 0] = 0.0
    E = ei.shape[0]
    for e in range(E):
        r0 = rest[e]
        ir0 = irest[e]
        fx, fy, d2, inv_d = _spring(law, q, ei[e], ej[e], 0, ir0, r0 * r0, damp[0], stiff[0])
        springs[0, e] = fx
        springs[1, e] = fy
        springs[2, e] = d2
        springs[3, e] = inv_d
    for e in range(E):
        i = ei[e]
        j = ej[e]
        acc[0, i, 0] += springs[0, e]
        acc[1, i, 0] += springs[1, e]
        acc[0, j, 0] -= springs[0, e]
        acc[1, j, 0] -= springs[1, e]
    if check:
        for e in range(E):
            lam, u = spring_energy(springs[2, e], springs[3, e], rest[e], irest[e])
            min_lam[0] = min(min_lam[0], lam)
            pot[0] += u
        pot[0] *= stiff[0]
        for t in range(corners.shape[1]):
            i, j, k = corners[0, t], corners[1, t], corners[2, t]
            min_area[0] = min(min_area[0], twice_signed_area(q[0, i, 0], q[1, i, 0], q[0, j, 0], q[1, j, 0],
                                                             q[0, k, 0], q[1, k, 0]))
    for m in range(fixed.shape[0]):
        acc[0, fixed[m], 0] = 0.0
        acc[1, fixed[m], 0] = 0.0


@njit(**INNER_NOALIAS)
def derivative_lanes(law, check, q, acc, ph, amp, net, damp, stiff, forcing, lane):
    """:func:`derivative_single` for a chunk of L members. The check is a constant of
    the function each branch calls: a branch on it in the loops over members cost a
    fifth of the chunk's speed."""
    if check:
        _derivative_lanes(law, True, q, acc, ph, amp, net, damp, stiff, forcing, lane)
    else:
        _derivative_lanes(law, False, q, acc, ph, amp, net, damp, stiff, forcing, lane)


@njit(**INNER_NOALIAS)
def _derivative_lanes(law, check, q, acc, ph, amp, net, damp, stiff, forcing, lane):
    """The force pass of :func:`derivative_lanes`, every per-spring operation a loop over
    the L contiguous members (which vectorises); ``check`` a compile-time constant."""
    ei, ej, rest, irest, fixed, corners = net.ei, net.ej, net.rest, net.irest, net.fixed, net.corners
    sin_amp, min_lam, pot, min_area = lane.sin_amp, lane.min_lam, lane.pot, lane.min_area
    _, N, L = q.shape
    _start(check, L, ph, amp, forcing, lane)
    if forcing:
        for n in range(N):
            for l in range(L):
                acc[0, n, l], acc[1, n, l] = _radial(q, n, l, sin_amp[l])
    else:
        for c in range(2):
            for n in range(N):
                for l in range(L):
                    acc[c, n, l] = 0.0
    for e in range(ei.shape[0]):
        i = ei[e]
        j = ej[e]
        r0 = rest[e]
        ir0 = irest[e]
        r02 = r0 * r0
        for l in range(L):
            fx, fy, d2, inv_d = _spring(law, q, i, j, l, ir0, r02, damp[l], stiff[l])
            if check:
                lam, u = spring_energy(d2, inv_d, r0, ir0)
                min_lam[l] = min(min_lam[l], lam)
                pot[l] += u
            acc[0, i, l] += fx
            acc[1, i, l] += fy
            acc[0, j, l] -= fx
            acc[1, j, l] -= fy
    if check:
        for l in range(L):
            pot[l] *= stiff[l]
        for t in range(corners.shape[1]):
            i, j, k = corners[0, t], corners[1, t], corners[2, t]
            for l in range(L):
                min_area[l] = min(min_area[l], twice_signed_area(q[0, i, l], q[1, i, l], q[0, j, l], q[1, j, l],
                                                                 q[0, k, l], q[1, k, l]))
    for m in range(fixed.shape[0]):
        for l in range(L):
            acc[0, fixed[m], l] = 0.0
            acc[1, fixed[m], l] = 0.0


@njit(**INNER)
def kinetic(cur, kin):
    """Kinetic energy of every member of state cur (4, N, L) into kin (L,)."""
    _, N, L = cur.shape
    if L == 1:
        # A sum in a register: kin may share memory with cur as far as numba knows.
        total = 0.0
        for n in range(N):
            total += mass_kinetic_energy(cur[2, n, 0], cur[3, n, 0])
        kin[0] = total
        return
    for l in range(L):
        kin[l] = 0.0
    for n in range(N):
        for l in range(L):
            kin[l] += mass_kinetic_energy(cur[2, n, l], cur[3, n, l])
