"""Copies between the batch and a chunk, between a chunk's lanes, and into the record
buffers. Written as loops: numba compiles a slice assignment through its broadcasting
machinery, seconds of compile time for what a loop does in a fraction of one."""
from __future__ import annotations

import math

from numba import njit

from .jit import INNER

TWO_PI = 2.0 * math.pi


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
    if records.ring.shape[0] > 0:
        read_ring(records, m, col, cur, l, phase)


@njit(**INNER)
def read_ring(rd, m, col, cur, l, phase):
    """Add sample m of member column col (lane l of cur, at forcing phase ``phase``) to the
    ring reading's sums (row col of ``rd.sums``, laid out at the offsets ``rd.dims`` of
    :func:`drop_env.kernel.reading.offsets`): the numpy reference's
    :meth:`drop_env.kernel.reading.RingReading.reduce_samples`, one sample at a time."""
    n = rd.ring.shape[0]
    row = rd.sums[col]
    o = rd.dims  # where each sum starts in the row: drop_env.kernel.reading.offsets
    o_sin, o_cos, o_basis, o_turned, o_phase, o_re = o[1], o[2], o[3], o[4], o[5], o[6]
    o_dev, o_sq, o_last, o_strobes = o[7], o[8], o[9], o[10]
    K = o_sin
    o_im = o_re + K
    w = o_sq - o_dev
    strobes = w > 0
    last_phase = row[o_phase]
    wrapped = strobes and phase < last_phase  # φ kept in [0, 2π): it drops where it passes 2π
    weight = 0.0
    slot = o_strobes + rd.n_strobes[col] * w
    if wrapped:
        weight = (TWO_PI - last_phase) / (phase + TWO_PI - last_phase)
        rd.n_strobes[col] += 1
    for k in range(K):
        row[o_re + k] = 0.0
        row[o_im + k] = 0.0
    for i in range(n):
        j = rd.ring[i]
        x = cur[0, j, l]
        y = cur[1, j, l]
        r = math.hypot(x, y)
        d = r - rd.ref[i]
        if strobes:
            row[o_dev + i] += d
            row[o_sq + i] += d * d
            if wrapped:
                row[slot + i] = row[o_last + i] + weight * (r - row[o_last + i])
            row[o_last + i] = r
        # e^{-ikθ} as powers of the unit phasor (x - iy)/r, as the reference makes them
        rr = r if r > 0 else 1.0
        ux = x / rr
        uy = -y / rr
        pr = ux
        pi = uy
        for k in range(K):
            row[o_re + k] += d * pr
            row[o_im + k] += d * pi
            pr, pi = pr * ux - pi * uy, pr * uy + pi * ux
    s = math.sin(phase)
    c = math.cos(phase)
    for k in range(K):
        a = 2.0 * math.hypot(row[o_re + k] / n, row[o_im + k] / n)
        if n % 2 == 0 and k == K - 1:
            a *= 0.5  # the Nyquist lobe count n/2 has no conjugate partner
        p2 = a * a
        row[k] += p2
        row[o_sin + k] += s * p2
        row[o_cos + k] += c * p2
    row[o_basis] += s
    row[o_basis + 1] += c
    row[o_basis + 2] += s * s
    row[o_basis + 3] += s * c
    row[o_basis + 4] += c * c
    if m > 0:
        row[o_turned] += (phase - last_phase) % TWO_PI
    row[o_phase] = phase
