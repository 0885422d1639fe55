"""Blow-up detection: the limits a run must stay within, and the reasons it stops.

A batch member whose state stops being trustworthy is stopped at the substep where
that is first seen; it keeps its last good state and reports the step and the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

OK, NONFINITE, COMPRESSED, ENERGY, STEP_SIZE = 0, 1, 2, 3, 4
REASONS = {
    OK: "ok",
    NONFINITE: "non-finite state (NaN or inf in positions or velocities)",
    COMPRESSED: "spring compressed below the floor min_stretch",
    ENERGY: "energy grew beyond max_energy_growth per free mass",
    STEP_SIZE: "adaptive step size fell below 1e-9·dt (MIN_STEP_FRACTION)",
}

# An adaptive step smaller than this fraction of dt resolves nothing that a real run
# needs: the member has met a singularity (a spring collapsing) and is stopped.
MIN_STEP_FRACTION = 1e-9


@dataclass(frozen=True)
class Stability:
    """Limits of a trustworthy run.

    Args:
        min_stretch: a spring shorter than this fraction of its rest length means the
            step size no longer resolves the repulsion (the neo-Hookean force grows as 1/λ²).
        max_energy_growth: allowed growth of the total energy per free mass above its value
            at the start of the run (the forcing feeds energy in, but never without bound
            at the amplitudes of the paper).
    """

    min_stretch: float = 0.05
    max_energy_growth: float = 1.0e3

    def __post_init__(self):
        if not (math.isfinite(self.min_stretch) and 0.0 < self.min_stretch < 1.0):
            raise ValueError(f"min_stretch={self.min_stretch!r} must lie in (0, 1), e.g. 0.05")
        if not (math.isfinite(self.max_energy_growth) and self.max_energy_growth > 0.0):
            raise ValueError(f"max_energy_growth={self.max_energy_growth!r} must be a positive finite number, e.g. 1e3")


def reason(code: int) -> str:
    return REASONS[int(code)]
