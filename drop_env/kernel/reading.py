"""Sums over a call's samples of one ring, accumulated where the samples are made.

A task reads a control interval through a few sums over its T samples (every
``record_every`` substeps) of one ring's n masses, with d_i = r_i − r_i^ref the radial
deviation of mass i from its reference radius:

- ``power`` (B, K): Σ_t A_k(t)², the lobe powers, A_k = 2 |c_k| (|c_k| at the Nyquist
  count n/2), c_k = (1/n) Σ_i d_i e^{−ikθ_i} with θ_i the mass's actual angle
  (:mod:`drop_env.physics.modes`, as :func:`drop_env.observables.polygon_modes`);
- ``power_sin``, ``power_cos`` (B, K): Σ_t sin φ_t A_k(t)², Σ_t cos φ_t A_k(t)², and
  ``basis`` (B, 5): Σ_t sin φ_t, Σ_t cos φ_t, Σ_t sin² φ_t, Σ_t sin φ_t cos φ_t,
  Σ_t cos² φ_t, with ``turned`` (B,): Σ over consecutive samples of (φ_t − φ_{t−1}) mod
  2π: the normal equations of a least-squares fit of A_k² against 1, sin φ, cos φ;
- with ``strobes``: ``dev_sum``, ``dev_sq`` (B, n): Σ_t d_i, Σ_t d_i², and the
  stroboscopic radii (B, S, n) where the forcing phase wraps past 2π between two
  consecutive samples (the call's start state counting as the sample before the first),
  interpolated linearly in φ, ``n_strobes`` (B,) of them.

The numba kernel accumulates them as it stores a sample, so nothing of size T·N leaves
it; :meth:`RingReading.reduce_samples` is their numpy reference, computed from recorded positions and
phases, and what the other backends return.
"""
from __future__ import annotations

import numpy as np

from ..physics.modes import lobe_amplitudes, ring_coefficients

TWO_PI = 2.0 * np.pi
BASIS_SUMS = 5  # Σ sin, Σ cos, Σ sin², Σ sin cos, Σ cos²


# The sums of a member, in this order, down one column of the flat (W, B) buffer, the
# members innermost so that the kernel's loops over a chunk's members vectorise (the numba
# kernel reads the same offsets, :func:`offsets`): the lobe powers and their sin and cos
# sums (K each), the five basis sums, the turn, the last sample's phase, then, with
# strobes, the deviation sums, their squares and the last sample's radii (w each) and
# the strobes (S·w).
def offsets(K: int, w: int, S: int) -> tuple[int, ...]:
    """Where each sum of a member's column starts: power, power_sin, power_cos, basis,
    turned, last_phase, dev_sum, dev_sq, last_r, strobes, and the column's height W."""
    power, power_sin, power_cos, basis = 0, K, 2 * K, 3 * K
    turned = basis + BASIS_SUMS
    last_phase = turned + 1
    dev_sum = last_phase + 1
    dev_sq, last_r, strobes = dev_sum + w, dev_sum + 2 * w, dev_sum + 3 * w
    return power, power_sin, power_cos, basis, turned, last_phase, dev_sum, dev_sq, last_r, strobes, strobes + S * w


def sum_views(flat: np.ndarray, K: int, w: int, S: int) -> dict:
    """The named sums of a flat (W, B) buffer, as views into it with the members first."""
    o = offsets(K, w, S)
    B = flat.shape[1]
    return {"flat": flat, "power": flat[o[0]:o[1]].T, "power_sin": flat[o[1]:o[2]].T,
            "power_cos": flat[o[2]:o[3]].T, "basis": flat[o[3]:o[4]].T, "turned": flat[o[4]],
            "last_phase": flat[o[5]], "dev_sum": flat[o[6]:o[7]].T, "dev_sq": flat[o[7]:o[8]].T,
            "last_r": flat[o[8]:o[9]].T, "strobes": flat[o[9]:o[10]].T.reshape(B, S, w)}


class RingReading:
    """What to accumulate over a call's samples: the ring ``ring`` of ``network``, its
    deviations from ``reference`` radii (n,); with ``modes`` the lobe powers and their
    sums (K = n // 2 lobe counts; without, K = 0), with ``strobes`` the stroboscopic
    radii and the deviation sums."""

    def __init__(self, network, ring: int, reference, strobes: bool = False, modes: bool = True):
        if not 1 <= ring < len(network.layers):
            raise ValueError(f"ring={ring} is not a ring of layers={network.layers}; give 1 .. {len(network.layers) - 1}")
        self.network, self.ring, self.strobes = network, ring, bool(strobes)
        sl = network.layer_slices[ring]
        self.masses = np.arange(sl.start, sl.stop, dtype=np.uint64)
        self.reference = np.array(reference, dtype=float)
        if self.reference.shape != (len(self.masses),):
            raise ValueError(f"reference has shape {self.reference.shape}; ring {ring} has {len(self.masses)} masses")
        self.lobes = len(self.masses) // 2 if modes else 0

    def max_strobes(self, n_samples: int, n_steps: int, dt: float, f: np.ndarray) -> int:
        """The most strobes a call can bring: one per forcing period begun, at most one per
        sample (0 without strobes)."""
        if not self.strobes:
            return 0
        return int(min(n_samples, np.floor(n_steps * dt * float(np.max(f, initial=0.0))) + 1))

    def buffers(self, B: int, n_strobes: int, positions: np.ndarray, phase: np.ndarray) -> dict:
        """Zeroed sums for B members, and the start state's radii and phase (the sample
        before the first, for the strobes and the turn): views of one (W, B) float array,
        ``"flat"``, that a kernel fills in one piece, and the strobe count ``"n_strobes"``."""
        K, w = self.lobes, len(self.masses) if self.strobes else 0
        flat = np.zeros((offsets(K, w, n_strobes)[-1], B))
        sums = sum_views(flat, K, w, n_strobes)
        sums["n_strobes"] = np.zeros(B, np.int64)
        if w:
            start = positions[:, self.masses.astype(np.int64)]
            sums["last_r"][:] = np.hypot(start[..., 0], start[..., 1])
        sums["last_phase"][:] = phase
        return sums

    @staticmethod
    def collect(sums: dict) -> dict:
        """The sums a call returns: each a C-ordered array of its own, members first (a
        view of the members-innermost buffer would make numpy sum a member's entries in
        an order that depends on the batch size, and a member's figures with it)."""
        return {name: np.ascontiguousarray(value) for name, value in sums.items() if name != "flat"}

    def reduce_samples(self, sums: dict, positions: np.ndarray, phases: np.ndarray) -> None:
        """Add the samples ``positions`` (B, T, N, 2) and ``phases`` (B, T) to ``sums``
        (from :meth:`buffers`) in place: the numpy reference of the kernel's accumulation."""
        c, r = ring_coefficients(positions[:, :, self.masses.astype(np.int64)], self.reference)  # r: (B, T, n)
        amp = lobe_amplitudes(c, len(self.masses))[..., :self.lobes]
        for name, value in power_sums(amp**2, phases).items():
            sums[name] += value
        last_phase = sums["last_phase"].copy()
        sums["last_phase"][:] = phases[:, -1]
        if not self.strobes:
            return
        d = r - self.reference
        sums["dev_sum"] += d.sum(axis=1)
        sums["dev_sq"] += (d * d).sum(axis=1)
        ph = np.concatenate([last_phase[:, None], phases], axis=1)
        x = np.concatenate([sums["last_r"][:, None], r], axis=1)
        b, t = np.nonzero(ph[:, 1:] < ph[:, :-1])  # φ kept in [0, 2π): it drops where it passes 2π
        p0, p1 = ph[b, t], ph[b, t + 1]
        w = (TWO_PI - p0) / (p1 + TWO_PI - p0)
        new = np.bincount(b, minlength=len(ph))
        slot = sums["n_strobes"][b] + np.arange(len(b)) - (np.cumsum(new) - new)[b]
        sums["strobes"][b, slot] = x[b, t] + w[:, None] * (x[b, t + 1] - x[b, t])
        sums["n_strobes"] += new
        sums["last_r"][:] = r[:, -1]

    def of_samples(self, positions: np.ndarray, phases: np.ndarray, start_positions: np.ndarray,
                   start_phase: np.ndarray) -> dict:
        """The sums of samples given as arrays, positions (B, T, N, 2) and phases (B, T),
        after a start state (``start_positions`` (B, N, 2), ``start_phase`` (B,)): what a
        kernel call from that state with this reading returns for them."""
        positions, phases = np.asarray(positions, dtype=float), np.asarray(phases, dtype=float)
        T = positions.shape[1]
        sums = self.buffers(len(positions), T if self.strobes else 0, np.asarray(start_positions, dtype=float),
                            start_phase)
        self.reduce_samples(sums, positions, phases)
        return self.collect(sums)


def power_sums(p2: np.ndarray, phases: np.ndarray) -> dict:
    """The sums of the lobe powers ``p2`` (B, T, K) of T samples at forcing phases
    ``phases`` (B, T): ``power``, ``power_sin``, ``power_cos``, ``basis`` and ``turned``."""
    s, c = np.sin(phases), np.cos(phases)
    return {
        "power": p2.sum(axis=1),
        "power_sin": np.einsum("bt,btk->bk", s, p2),
        "power_cos": np.einsum("bt,btk->bk", c, p2),
        "basis": np.stack([s.sum(1), c.sum(1), (s * s).sum(1), (s * c).sum(1), (c * c).sum(1)], axis=1),
        "turned": np.sum(np.mod(np.diff(phases, axis=1), TWO_PI), axis=1),
    }
