"""What a control interval says about the drop: the one place each task reads it.

The kernel accumulates, as it makes the interval's T samples, the sums of a ring
reading (:mod:`drop_env.kernel.reading`): the ring's lobe powers, their sums against
sin φ and cos φ of the forcing phase, and for the locking task the stroboscopic radii.
:func:`polygon_reading` turns them into the lobe powers and shares (the polygon and
shape rewards) and, when asked, the phase of every lobe count's oscillation against
the forcing (:func:`phase_parts`, the v2 observation).

The phase of a mode against the forcing. A polygon grows by parametric resonance: the
n-lobed mode responds at f′/2, its coefficient c_n(t) ∝ cos(π f′ t + χ), so its power
P_n = A_n² ∝ 1 + cos(2π f′ t + 2χ) oscillates at the forcing frequency, with the phase 2χ
that decides whether the forcing pumps the mode or brakes it. The power is fitted over
the interval's samples by least squares,

    P_n(t) ≈ p_0 + p_s sin φ(t) + p_c cos φ(t),

and (p_s, p_c) / (mean_t P_n + floor²) is its in-phase and quadrature part: of length
about 1 for a mode whose power swings fully at f′, near 0 for a mode that does not move
at f′ or has no power. The power, not the coefficient, because it does not change
when the drop turns (the coefficient's angle is the orientation of the polygon) and it
has no sign to flip between the two equivalent states of a period-doubled response. A
mode that responds at f′ itself around a standing deformation (ratio 1) shows its phase
in the power too (P ≈ D² + 2 D a cos(φ + χ)). The fit needs the forcing phase to turn:
an interval over which it turns by less than half a cycle gets zeros.
"""
from __future__ import annotations

import numpy as np

MIN_TURN = np.pi  # how far the forcing phase must turn over an interval for the phase fit


def phase_parts(sums: dict, n_samples: int, floor: float) -> np.ndarray:
    """In-phase and quadrature parts (B, 2, K) of the lobe powers against sin φ and cos φ,
    from a reading's ``sums`` over ``n_samples`` samples: the least-squares coefficients
    of A_k² on (1, sin φ, cos φ), divided by the mean power plus ``floor``²; zero where
    the phase turned by less than half a cycle over the samples (a short interval, or a
    member frozen by a blow-up)."""
    S, C, SS, SC, CC = np.moveaxis(sums["basis"], -1, 0)
    T = np.full(len(S), float(n_samples))
    gram = np.stack([np.stack([T, S, C], -1), np.stack([S, SS, SC], -1), np.stack([C, SC, CC], -1)], axis=1)
    turns = sums["turned"] >= MIN_TURN
    # A member whose phase does not turn has a (nearly) singular Gram matrix: it gets the
    # identity (and zeros below), so the batched solve stays finite.
    gram[~turns] = np.eye(3)
    rhs = np.stack([sums["power"], sums["power_sin"], sums["power_cos"]], axis=1)  # (B, 3, K)
    parts = np.linalg.solve(gram, rhs)[:, 1:] / (sums["power"][:, None, :] / n_samples + floor**2)
    parts[~turns] = 0.0
    return parts


def polygon_reading(sums: dict, n_samples: int, deform_floor: float, with_phases: bool = False) -> dict:
    """The polygon reading of an interval from its ring reading's ``sums`` over
    ``n_samples`` samples: ``power`` (B, K), Σ_t A_k(t)² per lobe count k; ``shares``
    (B, K), power / (Σ_k power + T · deform_floor²); and, ``with_phases``,
    ``phase_parts`` (B, 2, K) of :func:`phase_parts`."""
    power = sums["power"]
    out = {"power": power, "shares": power / (power.sum(axis=-1, keepdims=True) + n_samples * deform_floor**2)}
    if with_phases:
        out["phase_parts"] = phase_parts(sums, n_samples, deform_floor)
    return out
