"""Energy and angular momentum of a batch of network states (numpy, (B, N, 2) arrays).

:func:`spring_energy` is the one definition of a spring's stretch and energy, and
:func:`mass_kinetic_energy` that of a mass's kinetic energy: numpy runs them on arrays
here, torch on tensors and numba, compiled, on the numbers of one spring or mass."""
from __future__ import annotations

import numpy as np

from .forces import spring_vectors


def neo_hookean_energy(lam, inv_lam):
    """Energy of a unit spring at stretch λ, given λ and 1/λ: λ²/2 + 1/λ − 3/2 (zero at
    rest, dU/dλ = λ − 1/λ²)."""
    return 0.5 * lam * lam + inv_lam - 1.5


def spring_energy(d2, inv_d, rest, inv_rest):
    """Stretch λ = Δ/δ of a spring and its energy δ·U(λ), from d·d, 1/Δ (Δ = |d|), the
    rest length δ and 1/δ: no square root or division beyond the 1/Δ a force needs."""
    lam = d2 * inv_d * inv_rest
    return lam, rest * neo_hookean_energy(lam, rest * inv_d)


def stretches_and_potential(x, edges, rest, stiffness=1.0):
    """Every spring's stretch (B, E) and the potential energy k Σ δ·U(Δ/δ) (B,), k the
    spring stiffness (a number or one per member, (B,))."""
    d, _ = spring_vectors(x, edges)
    d2 = np.einsum("bek,bek->be", d, d)
    lam, u = spring_energy(d2, 1.0 / np.sqrt(d2), rest, 1.0 / rest)
    return lam, stiffness * u.sum(axis=-1)


def potential_energy(x, edges, rest, stiffness=1.0) -> np.ndarray:
    """k Σ over springs of δ·U(Δ/δ): (B,)."""
    return stretches_and_potential(x, edges, rest, stiffness)[1]


def mass_kinetic_energy(vx, vy):
    """½|v|² of a unit mass with velocity (vx, vy); the kernels sum it over the masses."""
    return 0.5 * (vx * vx + vy * vy)


def kinetic_energy(v) -> np.ndarray:
    """Σ over masses of ½|v|²: (B,)."""
    return mass_kinetic_energy(v[..., 0], v[..., 1]).sum(axis=-1)


def total_energy(x, v, edges, rest, stiffness=1.0) -> np.ndarray:
    """Kinetic plus potential energy (B,) at spring stiffness k (a number or (B,))."""
    return kinetic_energy(v) + potential_energy(x, edges, rest, stiffness)


def angular_momentum(x, v) -> np.ndarray:
    """L_z = Σ x_i × v_i about the origin (unit masses): (B,)."""
    return (x[..., 0] * v[..., 1] - x[..., 1] * v[..., 0]).sum(axis=-1)
