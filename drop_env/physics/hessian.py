"""The Hessian of the spring potential, analytic, batched over a leading axis B.

A spring of rest length δ between masses i and j stores δ·U(λ), U(λ) = λ²/2 + 1/λ − 3/2,
λ = Δ/δ (:mod:`drop_env.physics.energy`). With d = x_j − x_i, Δ = |d|, u = d/Δ, its
tension is T = U′(λ) = λ − 1/λ² and its second derivatives with respect to the two end
positions form one 2×2 block

    K = k_a u uᵀ + (T/Δ)(I − u uᵀ),   k_a = U″(λ)/δ = (1 + 2/λ³)/δ,

entering the Hessian as +K at (i, i) and (j, j) and −K at (i, j) and (j, i). The axial
stiffness k_a is always positive; the transverse one T/Δ is negative for a compressed
spring, which is how a pre-stressed lattice can have unstable (negative) directions.
"""
from __future__ import annotations

import numpy as np

from .forces import spring_vectors


def spring_blocks(x, edges, rest) -> np.ndarray:
    """The 2×2 stiffness block K of every spring at positions x (B, N, 2): (B, E, 2, 2)."""
    d, dist = spring_vectors(np.asarray(x, dtype=float), edges)
    u = d / dist[..., None]
    lam = dist / rest
    k_axial = (1.0 + 2.0 / lam**3) / rest
    k_trans = (lam - 1.0 / lam**2) / dist
    uu = u[..., :, None] * u[..., None, :]
    return (k_axial - k_trans)[..., None, None] * uu + k_trans[..., None, None] * np.eye(2)


def potential_hessian(x, edges, rest, free=None) -> np.ndarray:
    """Hessian of the total spring energy at positions x (B, N, 2): (B, 2M, 2M) over the
    coordinates (x_0, y_0, x_1, y_1, ...) of the M masses selected by the boolean mask
    ``free`` (N,) (default: all N masses). Rows and columns of the other masses are
    dropped, i.e. those masses are held fixed."""
    x = np.asarray(x, dtype=float)
    B, N = x.shape[:2]
    K = spring_blocks(x, edges, rest)
    i, j = edges[:, 0], edges[:, 1]
    H = np.zeros((B, N, N, 2, 2))
    np.add.at(H, (slice(None), i, i), K)
    np.add.at(H, (slice(None), j, j), K)
    np.add.at(H, (slice(None), i, j), -K)
    np.add.at(H, (slice(None), j, i), -K)
    if free is not None:
        keep = np.flatnonzero(np.asarray(free, dtype=bool))
        H = H[:, keep][:, :, keep]
    M = H.shape[1]
    return H.transpose(0, 1, 3, 2, 4).reshape(B, 2 * M, 2 * M)
