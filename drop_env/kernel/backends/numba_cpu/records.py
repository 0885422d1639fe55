"""Copies between the batch and a chunk, between a chunk's lanes, and into the record
buffers. Written as loops: numba compiles a slice assignment through its broadcasting
machinery, seconds of compile time for what a loop does in a fraction of one."""
from __future__ import annotations

import math

from numba import njit

from .jit import INNER

TWO_PI = 2.0 * math.pi
# Scratch rows of a ring reading besides the 2K coefficients: d, ux, uy, pr, pi, r, sin φ, cos φ
SCRATCH_ROWS = 8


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


@njit(**INNER)
def store_lanes(records, m, b0, cur, l0, l1, energy, phase):
    """Sample m of lanes l0..l1-1 of a chunk whose first member is b0: :func:`store` for
    each, then the ring reading of them all (:func:`read_ring`)."""
    for l in range(l0, l1):
        store(records, m, b0 + l, cur, l, energy[l], phase[l])
    if records.ring.shape[0] > 0:
        read_ring(records, m, b0, cur, l0, l1, phase)


@njit(**INNER)
def read_ring(rd, m, b0, cur, l0, l1, phase):
    """Add sample m of lanes l0..l1-1 of cur (members b0 + l, at forcing phases ``phase``)
    to the ring reading's sums (column b0 + l of ``rd.sums``, laid out at the offsets
    ``rd.offsets`` of :func:`drop_env.kernel.reading.offsets`): the numpy reference's
    :meth:`drop_env.kernel.reading.RingReading.reduce_samples`, one sample at a time.
    Every loop over members is innermost and runs over the chunk's contiguous members,
    so that it vectorises."""
    n = rd.ring.shape[0]
    o = rd.offsets  # where each sum starts in a column: drop_env.kernel.reading.offsets
    o_sin, o_cos, o_basis, o_turned, o_phase = o[1], o[2], o[3], o[4], o[5]
    o_dev, o_sq, o_last, o_strobes = o[6], o[7], o[8], o[9]
    K = o_sin
    w = o_sq - o_dev
    sums, sc = rd.sums, rd.scratch
    # scratch rows: re (K), im (K), then the member's d, ux, uy, the running power pr, pi,
    # r, and sin φ and cos φ
    D, UX, UY, PR, PI, R, SIN, COS = 2 * K, 2 * K + 1, 2 * K + 2, 2 * K + 3, 2 * K + 4, 2 * K + 5, 2 * K + 6, 2 * K + 7
    c0, c1 = b0 + l0, b0 + l1
    for k in range(2 * K):
        for c in range(c0, c1):
            sc[k, c] = 0.0
    for c in range(c0, c1):
        sc[SIN, c] = math.sin(phase[c - b0])
        sc[COS, c] = math.cos(phase[c - b0])
    for i in range(n):
        j = rd.ring[i]
        ref = rd.ref[i]
        for c in range(c0, c1):
            x = cur[0, j, c - b0]
            y = cur[1, j, c - b0]
            r = math.hypot(x, y)  # as the reference's radii: a ring at its reference radii deviates by exactly 0
            inv = 1.0 / r if r > 0 else 1.0
            # e^{-ikθ} as powers of the unit phasor (x - iy)/r, as the reference makes them
            sc[R, c] = r
            sc[D, c] = r - ref
            sc[UX, c] = x * inv
            sc[UY, c] = -y * inv
            sc[PR, c] = sc[UX, c]
            sc[PI, c] = sc[UY, c]
        for k in range(K):
            for c in range(c0, c1):
                d, pr, pi, ux, uy = sc[D, c], sc[PR, c], sc[PI, c], sc[UX, c], sc[UY, c]
                sc[k, c] += d * pr
                sc[K + k, c] += d * pi
                sc[PR, c] = pr * ux - pi * uy
                sc[PI, c] = pr * uy + pi * ux
        if w > 0:
            for c in range(c0, c1):
                d, r = sc[D, c], sc[R, c]
                sums[o_dev + i, c] += d
                sums[o_sq + i, c] += d * d
                last_phase = sums[o_phase, c]
                ph = phase[c - b0]
                if ph < last_phase:  # φ kept in [0, 2π): it drops where it passes 2π
                    weight = (TWO_PI - last_phase) / (ph + TWO_PI - last_phase)
                    last = sums[o_last + i, c]
                    sums[o_strobes + rd.n_strobes[c] * w + i, c] = last + weight * (r - last)
                sums[o_last + i, c] = r
    for k in range(K):
        for c in range(c0, c1):
            re, im = sc[k, c] / n, sc[K + k, c] / n
            p2 = 4.0 * (re * re + im * im)
            if n % 2 == 0 and k == K - 1:
                p2 *= 0.25  # the Nyquist lobe count n/2 has no conjugate partner
            sums[k, c] += p2
            sums[o_sin + k, c] += sc[SIN, c] * p2
            sums[o_cos + k, c] += sc[COS, c] * p2
    for c in range(c0, c1):
        ph = phase[c - b0]
        last_phase = sums[o_phase, c]
        if w > 0 and ph < last_phase:
            rd.n_strobes[c] += 1
        s, co = sc[SIN, c], sc[COS, c]
        sums[o_basis, c] += s
        sums[o_basis + 1, c] += co
        sums[o_basis + 2, c] += s * s
        sums[o_basis + 3, c] += s * co
        sums[o_basis + 4, c] += co * co
        if m > 0:
            sums[o_turned, c] += (ph - last_phase) % TWO_PI
        sums[o_phase, c] = ph
