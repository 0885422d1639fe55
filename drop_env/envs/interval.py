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
    member frozen by a blow-up, whose Gram matrix is nearly singular).

    The 3 × 3 normal equations are solved by Cramer's rule, written out: the Gram matrix
    G = [[T, S, C], [S, SS, SC], [C, SC, CC]] is symmetric, and the two coefficients need
    only the cofactors of its last two rows."""
    S, C, SS, SC, CC = sums["basis"].T
    T = float(n_samples)
    c01, c02 = C * SC - S * CC, S * SC - C * SS
    c11, c12, c22 = T * CC - C * C, S * C - T * SC, T * SS - S * S
    det = T * (SS * CC - SC * SC) + S * c01 + C * c02
    turns = sums["turned"] >= MIN_TURN
    P, Ps, Pc = sums["power"], sums["power_sin"], sums["power_cos"]
    scale = (turns / np.where(turns, det, 1.0))[:, None] / (P / n_samples + floor**2)
    return np.stack([(c01[:, None] * P + c11[:, None] * Ps + c12[:, None] * Pc) * scale,
                     (c02[:, None] * P + c12[:, None] * Ps + c22[:, None] * Pc) * scale], axis=1)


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
