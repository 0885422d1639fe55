"""Energy and angular momentum of a batch of network states (numpy, (B, N, 2) arrays)."""
from __future__ import annotations

import numpy as np

from .forces import spring_vectors


def neo_hookean_potential(lam):
    """Energy of a unit spring at stretch λ: λ²/2 + 1/λ − 3/2 (zero at rest, dU/dλ = λ − 1/λ²)."""
    return 0.5 * lam * lam + 1.0 / lam - 1.5


def potential_energy(x, edges, rest) -> np.ndarray:
    """Σ over springs of δ·U(Δ/δ) (δ = 1 throughout): (B,)."""
    _, dist = spring_vectors(x, edges)
    return (rest * neo_hookean_potential(dist / rest)).sum(axis=-1)


def kinetic_energy(v) -> np.ndarray:
    return 0.5 * np.einsum("bnk,bnk->b", v, v)


def total_energy(x, v, edges, rest) -> np.ndarray:
    return kinetic_energy(v) + potential_energy(x, edges, rest)


def angular_momentum(x, v) -> np.ndarray:
    """L_z = Σ x_i × v_i about the origin (unit masses): (B,)."""
    return (x[..., 0] * v[..., 1] - x[..., 1] * v[..., 0]).sum(axis=-1)
