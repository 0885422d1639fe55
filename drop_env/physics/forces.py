"""The forces of eq. 7: each spring's force written once as plain arithmetic, and the
numpy reference that applies it to a batch (B, N, 2).

Masses have unit mass, so a force is an acceleration. For a spring from mass i to mass
j, with d = x_j − x_i, length Δ = |d|, unit vector u = d/Δ, rest length δ, stretch
λ = Δ/δ and dv = v_j − v_i, the force on i is (the force on j is its negative):

* neo-Hookean spring: k (λ − 1/λ²) u = k (1/δ − δ²/Δ³) d (pulls when stretched, pushes
  hard when compressed), k the spring stiffness (1 in the model; a member's own k when
  a run varies it, as its b′);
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

:func:`spring_force` is the one definition of a spring's force and :func:`radial_forcing`
that of the forcing on a mass: numpy runs them on arrays (:func:`accelerations`), torch
on tensors and numba, compiled, on the numbers of one spring or mass. Written on d and
1/Δ, one 1/√(d·d) per spring is all a spring needs.
"""
from __future__ import annotations

import numpy as np

DAMPING_LAWS = ("none", "axial", "relative", "paper-eq7")
# The law as a number: compiled kernels take it as a constant and build only its branch.
NONE, AXIAL, RELATIVE, PAPER_EQ7 = range(4)
LAW_CODES = dict(zip(DAMPING_LAWS, range(4)))
# Added to |x|² under the root of the forcing direction: a direction of 0 at the origin
# instead of 0/0, a normal number in float32 as in float64, and lost in the rounding of
# |x|² (either precision) for every mass farther than 2e-7 from the origin.
RADIUS2_FLOOR = 1e-30


def spring_force(law, dx, dy, dvx, dvy, inv_d, inv_rest, rest2, b, k=1.0):
    """Force (fx, fy) of a spring on its first mass i, from d = (dx, dy), dv = (dvx, dvy)
    (not read without damping), 1/Δ, 1/δ, δ², b′ and the stiffness k, for a damping law
    code of :data:`LAW_CODES`. Numbers, arrays or tensors alike. (k = 1 multiplies
    exactly: the model's springs round as they always did.)"""
    c = k * (inv_rest - rest2 * inv_d * inv_d * inv_d)
    if law == AXIAL:
        rate = (dvx * dx + dvy * dy) * inv_d  # dΔ/dt
        c = c + b * rate * rate * rate * inv_d
    elif law == RELATIVE:
        w = b * (dvx * dvx + dvy * dvy)
        return c * dx + w * dvx, c * dy + w * dvy
    elif law == PAPER_EQ7:
        s2 = dvx * dvx + dvy * dvy
        c = c + b * s2 * s2 ** 0.5 * inv_d
    return c * dx, c * dy


def spring_vectors(x: np.ndarray, edges: np.ndarray):
    """d = x_j - x_i (B, E, 2) and its length (B, E)."""
    d = x[:, edges[:, 1]] - x[:, edges[:, 0]]
    return d, np.sqrt(np.einsum("bek,bek->be", d, d))


def per_member(value, batch: int):
    """b′ or k as numpy broadcasts it against (B, E) spring arrays: a number stays one, a
    (B,) array becomes (B, 1)."""
    value = np.asarray(value, dtype=float)
    return value if value.ndim == 0 else value.reshape(batch, 1)


def spring_forces(x, v, edges, rest, damping: str, b, stiffness=1.0) -> np.ndarray:
    """Force of each spring on its first mass i: (B, E, 2); ``b`` and ``stiffness`` a
    number or one per member (B,)."""
    if damping not in LAW_CODES:
        raise ValueError(f"unknown damping law {damping!r}; use one of {DAMPING_LAWS}")
    # Coordinates first, (2, B, E): each component a contiguous array.
    i, j = edges[:, 0], edges[:, 1]
    xt = np.moveaxis(x, -1, 0)
    dx, dy = xt[:, :, j] - xt[:, :, i]
    dv = (None, None)
    if damping != "none":
        vt = np.moveaxis(v, -1, 0)
        dv = vt[:, :, j] - vt[:, :, i]
    inv_d = 1.0 / np.sqrt(dx * dx + dy * dy)
    B = len(x)
    fx, fy = spring_force(LAW_CODES[damping], dx, dy, *dv, inv_d, 1.0 / rest, rest * rest, per_member(b, B),
                          per_member(stiffness, B))
    return np.stack([fx, fy], axis=-1)


def radial_forcing(x, y, s, sqrt):
    """The forcing s ĉ (fx, fy) on a mass at (x, y), ĉ the unit vector from the origin
    to it, for s = a′ sin φ; ``sqrt`` is the caller's square root (np.sqrt, torch.sqrt,
    math.sqrt). Numbers, arrays or tensors alike."""
    g = s / sqrt(x * x + y * y + RADIUS2_FLOOR)
    return g * x, g * y


def accelerations(x, v, phase, a, edges, rest, fixed, damping: str, b, forcing: bool, stiffness=1.0):
    """Acceleration of every mass (B, N, 2) for positions x, velocities v (B, N, 2),
    forcing phase and amplitude (B,), damping b′ and spring stiffness (numbers or (B,))."""
    fe = spring_forces(x, v, edges, rest, damping, b, stiffness)
    acc = np.zeros_like(x)
    np.add.at(acc, (slice(None), edges[:, 0]), fe)
    np.add.at(acc, (slice(None), edges[:, 1]), -fe)
    if forcing:
        fx, fy = radial_forcing(x[..., 0], x[..., 1], (a * np.sin(phase))[:, None], np.sqrt)
        acc[..., 0] += fx
        acc[..., 1] += fy
    acc[:, fixed] = 0.0
    return acc
