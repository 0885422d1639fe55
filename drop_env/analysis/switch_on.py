"""Switching the forcing on: at once (the paper) or by a linear ramp of a′.

A forcing switched on at full amplitude kicks the network's slow free modes, and the
cubic damping of eq. 7 hardly damps a small oscillation (the decay rate of an amplitude
A goes as A², so A falls only as t^(−1/2)); the ringing then outlives any practical
transient. Raising a′ over a ramp of a few tens of time units leaves almost nothing to
ring. The forcing phase is continuous across the kernel calls, so a ramp changes only
the amplitude.
"""
from __future__ import annotations

import numpy as np

from ..kernel import Kernel
from ..physics.state import State

RAMP_STEP = 0.2  # time units per amplitude step: finer steps kick the slow modes less


def settle(kernel: Kernel, state: State, a, f, duration: float, ramp: float = 0.0) -> State:
    """Advance ``state`` by ``duration`` time units at forcing (a′, f′), the first
    ``ramp`` of them with a′ rising linearly from 0 in steps of ``RAMP_STEP``."""
    if not (np.isfinite(ramp) and 0.0 <= ramp <= duration):
        raise ValueError(f"ramp={ramp!r} must lie in [0, duration={duration}]: the ramp is part of the transient")
    dt = kernel.scene.dt
    a = np.asarray(a, dtype=float)
    done = 0.0
    n_ramp = int(np.ceil(ramp / RAMP_STEP)) if ramp > 0 else 0
    for i in range(n_ramp):
        span = min(RAMP_STEP, ramp - i * RAMP_STEP)
        state = kernel.advance(state, int(round(span / dt)), a * (i + 0.5) * RAMP_STEP / ramp, f).state
        done += span
    rest = int(round((duration - done) / dt))
    return kernel.advance(state, rest, a, f).state if rest > 0 else state
