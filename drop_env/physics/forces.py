"""The forces of eq. 7, written once in numpy, batched over a leading axis B.

This is the reference every backend is checked against. Masses have unit mass, so a
force is an acceleration. For a spring from mass i to mass j, with d = x_j - x_i,
length Δ = |d|, unit vector u = d/Δ, stretch λ = Δ/δ and dv = v_j - v_i, the force
on i is (the force on j is its negative):

* neo-Hookean spring: (λ - 1/λ²) u  (pulls when stretched, pushes hard when compressed);
* damping, one of the readings of the paper (DESIGN.md):

  - ``axial``:     b (dΔ/dt)³ u with dΔ/dt = u·dv: resists the change of length only;
    central, so it exerts no torque and leaves a rigid rotation undamped;
  - ``relative``:  b |dv|² dv, i.e. -b |v_i - v_j|² (v_i - v_j): opposes the relative
    velocity (the paper's text); it damps rigid rotation;
  - ``paper-eq7``: b |dv|³ u: eq. 7 taken literally, always attractive; it is not
    dissipative and is kept only as the literal equation;
  - ``none``.

The radial forcing on every free mass is a′ sin φ ĉ_i, ĉ_i the unit vector from the
origin to the mass. The centre mass is held fixed.
"""
from __future__ import annotations

import numpy as np

DAMPING_LAWS = ("none", "axial", "relative", "paper-eq7")


def spring_vectors(x: np.ndarray, edges: np.ndarray):
    """d = x_j - x_i (B, E, 2) and its length (B, E)."""
    d = x[:, edges[:, 1]] - x[:, edges[:, 0]]
    return d, np.sqrt(np.einsum("bek,bek->be", d, d))


def spring_forces(x, v, edges, rest, damping: str, b: float) -> np.ndarray:
    """Force of each spring on its first mass i: (B, E, 2)."""
    d, dist = spring_vectors(x, edges)
    u = d / dist[..., None]
    lam = dist / rest
    mag = lam - 1.0 / lam**2
    f = mag[..., None] * u
    if damping == "none":
        return f
    dv = v[:, edges[:, 1]] - v[:, edges[:, 0]]
    if damping == "axial":
        rate = np.einsum("bek,bek->be", u, dv)
        return f + (b * rate**3)[..., None] * u
    speed2 = np.einsum("bek,bek->be", dv, dv)
    if damping == "relative":
        return f + (b * speed2)[..., None] * dv
    if damping == "paper-eq7":
        return f + (b * speed2**1.5)[..., None] * u
    raise ValueError(f"unknown damping law {damping!r}; use one of {DAMPING_LAWS}")


def forcing_directions(x: np.ndarray) -> np.ndarray:
    """ĉ_i = x_i/|x_i| (B, N, 2), zero at the origin."""
    r = np.sqrt(np.maximum(np.einsum("bnk,bnk->bn", x, x), 1e-300))
    return x / r[..., None]


def accelerations(x, v, phase, a, edges, rest, fixed, damping: str, b: float, forcing: bool):
    """Acceleration of every mass (B, N, 2) for positions x, velocities v (B, N, 2),
    forcing phase and amplitude (B,)."""
    fe = spring_forces(x, v, edges, rest, damping, b)
    acc = np.zeros_like(x)
    np.add.at(acc, (slice(None), edges[:, 0]), fe)
    np.add.at(acc, (slice(None), edges[:, 1]), -fe)
    if forcing:
        acc += (a * np.sin(phase))[:, None, None] * forcing_directions(x)
    acc[:, fixed] = 0.0
    return acc
