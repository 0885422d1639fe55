"""The forcing phase φ, integrated as φ' = ω = 2π f′ and kept in [0, 2π).

Kept small so that sin φ stays accurate over any run: a phase that grew without bound
would lose a digit of its fraction of a period for every factor of ten it grew. The
formulas are plain arithmetic, run alike by numpy on arrays, torch on tensors and numba
on numbers; ``floor`` is the caller's floor function (``np.floor``, ``torch.floor``).
"""
from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi
INV_TWO_PI = 1.0 / TWO_PI


def wrap_phase(p, floor):
    """p modulo 2π, in [0, 2π), for any p (also after steps longer than a period).

    The whole periods come off by a floor; the rounding of p/2π can leave the result
    one period out, which the two comparisons take back. For 0 <= p < 4π (a step
    shorter than a period from a wrapped phase) the result is p, or p − 2π exactly."""
    r = p - TWO_PI * floor(p * INV_TWO_PI)
    return r - (r >= TWO_PI) * TWO_PI + (r < 0.0) * TWO_PI


def advanced_phase(phase, dt, omega, floor):
    """The phase dt later, wrapped: φ + dt·ω modulo 2π (dt a step or a stage's c·h)."""
    return wrap_phase(phase + dt * omega, floor)
