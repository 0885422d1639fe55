"""Blow-up detection: the limits a run must stay within, and the reasons it stops.

A batch member whose state stops being trustworthy is stopped at the substep where
that is first seen; it keeps its last good state and reports the step and the reason.

Folding. A spring network can turn inside out without any spring failing: under slow
strong forcing (for the default network, below an edge measured per a′ that rises from
f′ = 0.28 at a′ = 0.25 to 0.52 at 2 and 0.61 at 8, not a straight line: docs/TONGUES.md,
Folding) masses of a ring pass each other and a triangle of springs inverts, and it
stays inverted. That is a failure of the model, not a polygon of the drop, so it stops
the member like a blow-up.
The elements watched are :attr:`drop_env.Network.triangles`: the triangular faces of
the network at its lattice positions, and for a ring side with no face inside it (sparse
or custom networks) the sector it spans with the centre, so that every ring keeps its
angular order. An element has turned over when its signed area (corners ordered
counter-clockwise at the lattice) is no longer positive; a start that is already folded
is stopped at substep 0, as a compressed one is.

The tests themselves are written here once, as plain arithmetic on numbers: numpy runs
them on arrays, torch on tensors and numba inlines them on scalars, so every backend
decides alike. So is what a check decides for a member (:func:`verdict`), which state
it holds after it (:func:`settle`) and the energy its samples show (:func:`shown_energy`);
those take the caller's ``where`` (np.where, torch.where, or numba's scalar select).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..checks import flag, real

OK, NONFINITE, COMPRESSED, ENERGY, STEP_SIZE, FOLDED = 0, 1, 2, 3, 4, 5
REASONS = {
    OK: "ok",
    NONFINITE: "non-finite state (NaN or inf in positions or velocities)",
    COMPRESSED: "spring compressed below the floor min_stretch",
    ENERGY: "energy grew beyond max_energy_growth per free mass",
    STEP_SIZE: "adaptive step size fell below 1e-9·dt (MIN_STEP_FRACTION)",
    FOLDED: "folded: a triangle of the network turned over",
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
        detect_folding: stop a member whose network folds: one of its elements
            (:attr:`drop_env.Network.triangles`) turned over, which the model cannot
            undo and which no polygon of the drop looks like.
    """

    min_stretch: float = 0.05
    max_energy_growth: float = 1.0e3
    detect_folding: bool = True

    def __post_init__(self):
        min_stretch = real("min_stretch", self.min_stretch, "give a fraction of the rest length in (0, 1), e.g. 0.05")
        if not 0.0 < min_stretch < 1.0:
            raise ValueError(f"min_stretch={min_stretch!r} must lie in (0, 1), e.g. 0.05")
        growth = real("max_energy_growth", self.max_energy_growth, "give a positive energy per free mass, e.g. 1e3")
        if not growth > 0.0:
            raise ValueError(f"max_energy_growth={growth!r} must be a positive finite number, e.g. 1e3")
        object.__setattr__(self, "min_stretch", min_stretch)
        object.__setattr__(self, "max_energy_growth", growth)
        object.__setattr__(self, "detect_folding", flag("detect_folding", self.detect_folding))


def reason(code: int) -> str:
    return REASONS[int(code)]


def twice_signed_area(xa, ya, xb, yb, xc, yc):
    """(b − a) × (c − a): twice the signed area of the triangle a, b, c, positive while
    its corners run counter-clockwise. An element turned over when it is <= 0."""
    return (xb - xa) * (yc - ya) - (yb - ya) * (xc - xa)


def failure_code(energy_gain, min_stretch_seen, min_area, min_stretch, max_gain):
    """The status code of a state: NONFINITE, else COMPRESSED, else FOLDED, else ENERGY,
    else OK, from its energy gain over the start of the run, its smallest spring
    stretch, its smallest :func:`twice_signed_area` of an element (+inf when folding is
    not detected) and the limits.

    Plain arithmetic, so that it runs alike on numbers, arrays and tensors: t − t is 0
    for a finite t and NaN for ±inf or NaN (t the sum of the two numbers a blow-up makes
    non-finite), and a comparison times a code is that code or 0. Once the numbers are
    finite each test and its opposite are exact complements.
    """
    total = energy_gain + min_stretch_seen
    finite = total - total == 0.0
    code = (min_stretch_seen < min_stretch) * COMPRESSED + (min_stretch_seen >= min_stretch) * (
        (min_area <= 0.0) * FOLDED + (min_area > 0.0) * (energy_gain > max_gain) * ENERGY)
    return NONFINITE + finite * (code - NONFINITE)


def verdict(judged, code, at, status, fail_step, where):
    """What a check decides for the members it judged (those running): a member whose
    state passed (``code`` OK) goes on with it; the others stop, with the code as their
    status and ``at``, the substep that broke, as their fail_step, and keep their last
    good state. Returns (go, stop, status, fail_step)."""
    go = judged & (code == OK)
    stop = judged & (code != OK)
    return go, stop, where(stop, code, status), where(stop, at, fail_step)


def settle(go, stop, new, last_good, current, where):
    """A member's state (or phase, or energy) after a verdict: the new one if it goes on,
    its last good one if it stopped, its current one if it was not judged."""
    return where(go, new, where(stop, last_good, current))


def shown_energy(energy, energy_ref, where):
    """The energy the samples of a member show while it holds a state: the state's own,
    or its reference where that is not finite (a state bad from the start has no good
    energy to repeat)."""
    return where(energy - energy == 0.0, energy, energy_ref)
