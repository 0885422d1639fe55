"""Dynamics that vary: per-episode damping b′ and spring stiffness, and radial impulses.

Both are off unless asked for (v0 and v1 have neither):

- ``b_range=(lo, hi)``, ``stiffness_range=(lo, hi)``: at reset every member draws its
  damping coefficient b′ and its spring stiffness k (every spring's force and energy
  times k; k = 1 is the model) uniformly from the range, from its own RNG, and keeps them
  for the episode. The kernel takes them per member (``advance(..., b=, stiffness=)``),
  as it takes a′ and f′. The relaxed equilibrium does not depend on either (at rest only
  the springs act, all scaled alike), but the modes' frequencies go as √k, and with
  them the tongues: the forcing that holds a shape at k = 1 may miss it at k = 1.05.
- ``impulse_rate`` (impulses per time unit) and ``impulse_size=(lo, hi)``: at the start
  of a step a member is kicked with probability 1 − exp(−rate · control_interval) (at
  most one impulse a step, so the times are a Bernoulli process on the steps): every
  free mass's velocity changes by s ξ_i ĉ_i, ĉ_i its radial direction, s drawn
  uniformly from ``impulse_size`` and ξ_i from N(0, 1), scaled so that the rms of ξ over
  the free masses is 1 (s is the rms radial velocity change). The kicks come from a
  generator seeded from the member's RNG at reset, so ``reset(seed)`` reproduces them,
  and a step that an autoreset discards does not shift them. A kick the network cannot
  take (it folds, a spring collapses, the energy grows past the stability bound, or the
  velocities overflow) ends the episode as any blow-up does, the reason in
  ``info["instability"]`` followed by ``after an impulse of size s``, and the member is
  frozen at its last finite state (a kick that would make the velocities overflow is
  not applied: the member stops before it, its state non-finite): never NaN.
"""
from __future__ import annotations

import math

import numpy as np

from ..physics.energy import kinetic_energy, potential_energy
from ..physics.forces import radial_forcing
from ..physics.stability import NONFINITE
from ..checks import real


def value_range(name: str, value, *, positive: bool, hint: str) -> tuple[float, float] | None:
    """A randomisation range: None (off) or (lo, hi), finite, lo <= hi, >= 0 (> 0 with
    ``positive``)."""
    if value is None:
        return None
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a pair (lo, hi) or None (off); {hint}") from None
    bound = dict(low=0.0, low_open=positive, hint=hint)
    lo, hi = real(f"{name}[0]", lo, **bound), real(f"{name}[1]", hi, **bound)
    if hi < lo:
        raise ValueError(f"{name}={value!r} is empty (lo > hi); give lo <= hi, {hint}")
    return (lo, hi)


class Dynamics:
    """The per-member physical parameters and impulse schedules of B members."""

    def __init__(self, config, batch: int, network):
        self.b_range, self.stiffness_range = config.b_range, config.stiffness_range
        self.rate, self.size = config.impulse_rate, config.impulse_size
        self.network = network
        self.free = ~network.fixed
        interval = config.n_substeps * config.dt
        self.p_kick = -math.expm1(-self.rate * interval)  # 1 − exp(−rate · interval), exact for small rates
        self.b = np.full(batch, float(config.b))
        self.stiffness = np.ones(batch)
        self.next_kick = np.zeros(batch, np.int64)  # the step (1, 2, ...) of the next impulse; 0: none
        self.generators = [None] * batch
        self.kicked = np.zeros(batch)  # the size of this step's impulse (0: none)

    @property
    def varies(self) -> bool:
        return self.b_range is not None or self.stiffness_range is not None

    @property
    def kicks(self) -> bool:
        return self.p_kick > 0.0

    def advance_kwargs(self) -> dict:
        """The kernel's per-member parameters (none while nothing varies: the scene's)."""
        out = {}
        if self.b_range is not None:
            out["b"] = self.b
        if self.stiffness_range is not None:
            out["stiffness"] = self.stiffness
        return out

    @property
    def info_names(self) -> tuple[str, ...]:
        """The keys of :meth:`info`: what is drawn per episode or step."""
        return (("b",) if self.b_range is not None else ()) + (
            ("stiffness",) if self.stiffness_range is not None else ()) + (("impulse",) if self.kicks else ())

    def info(self) -> dict:
        attribute = {"b": "b", "stiffness": "stiffness", "impulse": "kicked"}
        return {name: getattr(self, attribute[name]).copy() for name in self.info_names}

    def _gap(self, rng) -> int:
        return int(rng.geometric(self.p_kick))

    def reset(self, index: np.ndarray, rngs, state) -> None:
        """Draw the members' b′ and stiffness and their first impulse from their RNGs;
        a member whose stiffness is not 1 gets the energy reference its springs have."""
        for i in index:
            rng = rngs[i]
            if self.b_range is not None:
                self.b[i] = rng.uniform(*self.b_range)
            if self.stiffness_range is not None:
                self.stiffness[i] = rng.uniform(*self.stiffness_range)
            if self.kicks:
                self.generators[i] = np.random.default_rng(rng.integers(2**63))
                self.next_kick[i] = self._gap(self.generators[i])
        self.kicked[index] = 0.0
        if self.stiffness_range is not None and len(index):
            net = self.network
            x, v = state.positions[index], state.velocities[index]
            state.energy_ref[index] = (kinetic_energy(v)
                                       + self.stiffness[index] * potential_energy(x, net.edges, net.rest_lengths))

    def kick(self, state, step: np.ndarray) -> np.ndarray:
        """Apply the impulses due at ``step`` (each member's step number, 1 for its first)
        to the running members of ``state`` (in place); returns the members kicked. A
        kick whose velocities are not finite is not applied: the member is stopped there
        (non-finite state), at its state before it."""
        self.kicked[:] = 0.0
        due = np.flatnonzero((self.next_kick == step) & state.alive)
        if len(due) == 0:
            return due
        x = state.positions[due]
        c = np.stack(radial_forcing(x[..., 0], x[..., 1], 1.0, np.sqrt), axis=-1)  # (b, N, 2): ĉ of every mass
        n_free = int(self.free.sum())
        for row, i in enumerate(due):
            rng = self.generators[i]
            size = rng.uniform(*self.size)
            xi = rng.normal(size=n_free)
            xi *= 1.0 / math.sqrt(max(np.mean(xi * xi), 1e-300))
            with np.errstate(over="ignore", invalid="ignore"):
                kicked = state.velocities[i, self.free] + (size * xi)[:, None] * c[row, self.free]
            if np.all(np.isfinite(kicked)):
                state.velocities[i, self.free] = kicked
            else:
                state.status[i], state.fail_step[i] = NONFINITE, state.step[i]
            self.kicked[i] = size
            self.next_kick[i] = step[i] + self._gap(rng)
        return due
