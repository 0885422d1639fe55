"""What a control interval's records say about the drop: the one place each task reads them.

A step records T samples of the positions (B, T, N, 2) and of the forcing phase (B, T).
:func:`polygon_interval` turns them into the outer ring's lobe powers and shares (the
polygon and shape rewards) and, when asked, the phase of every lobe count's oscillation
against the forcing (:func:`mode_phase_parts`, the v2 observation). The locking task
reads the ring's radii for its strobes and the same phase parts. Everything a task
takes from the records passes through these functions, so that computing them where the
samples are made (in the kernel) replaces them one for one.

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

from ..observables import polygon_modes

MIN_TURN = np.pi  # how far the forcing phase must turn over an interval for the phase fit


def mode_phase_parts(power: np.ndarray, phases: np.ndarray, floor: float) -> np.ndarray:
    """In-phase and quadrature parts (B, 2, K) of the lobe powers ``power`` (B, T, K)
    against sin φ and cos φ of the samples' forcing phases ``phases`` (B, T), normalised
    by the mean power plus ``floor``²; zero where the phase turned by less than half a
    cycle over the samples (a short interval, or a member frozen by a blow-up)."""
    B, T, K = power.shape
    turned = np.sum(np.mod(np.diff(phases, axis=1), 2 * np.pi), axis=1)
    turns = turned >= MIN_TURN
    basis = np.stack([np.ones_like(phases), np.sin(phases), np.cos(phases)], axis=-1)  # (B, T, 3)
    gram = np.einsum("bti,btj->bij", basis, basis)
    # A member whose phase does not turn has a (nearly) singular Gram matrix: it gets the
    # identity (and zeros below), so the batched solve stays finite.
    gram[~turns] = np.eye(3)
    coef = np.linalg.solve(gram, np.einsum("bti,btk->bik", basis, power))  # (B, 3, K)
    parts = coef[:, 1:] / (power.mean(axis=1)[:, None, :] + floor**2)
    parts[~turns] = 0.0
    return parts


def polygon_interval(samples: np.ndarray, phases: np.ndarray | None, network, ring: int, reference: np.ndarray,
                     deform_floor: float, with_phases: bool = False) -> dict:
    """The polygon reading of an interval's samples (B, T, N, 2) on ring ``ring`` about
    the ``reference`` radii: ``power`` (B, K), Σ_t A_k(t)² per lobe count k; ``shares``
    (B, K), power / (Σ_k power + T · deform_floor²); and, ``with_phases``,
    ``phase_parts`` (B, 2, K) of :func:`mode_phase_parts` against the samples'
    forcing phases (B, T)."""
    amp = polygon_modes(samples, network, ring, reference=reference).amplitude
    power_t = amp**2
    power = np.sum(power_t, axis=1)  # (B, K): over the interval's samples
    T = samples.shape[1]
    out = {"power": power, "shares": power / (power.sum(axis=-1, keepdims=True) + T * deform_floor**2)}
    if with_phases:
        out["phase_parts"] = mode_phase_parts(power_t, phases, deform_floor)
    return out
