"""Static equilibrium of the pre-stressed network.

Every spring has rest length 1 but the rings start as regular polygons of radius k,
whose sides are shorter than 1: the start is pre-stressed and not at rest. The
equilibrium minimises the total spring energy with the centre held at the origin.
L-BFGS brings it close and a few Newton steps (the analytic Hessian of
:mod:`drop_env.physics.hessian`, least squares for the rigid-rotation zero mode)
polish it to round-off.

A force-free point need not be a minimum: from the symmetric lattice start, some layer
counts (e.g. (1, 8, 8, 8) or (1, 12, 8), whose rings are crowded) reach a symmetric
saddle, from which a real network would buckle away. So the Hessian is checked at the
point found; while it has a negative eigenvalue, the network is displaced along that
mode (in the direction that lowers the energy more) and relaxed again,
until only non-negative eigenvalues (the rotation's zero mode) are left. For those two
networks the minimum is buckled (rings cross), so a run started there stops at once as
folded: they have no unfolded stable equilibrium to start from.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import minimize

from ..physics.energy import potential_energy
from ..physics.forces import accelerations
from ..physics.hessian import potential_hessian
from ..network.network import Network
from ..network.spec import NetworkSpec

# An eigenvalue below -NEGATIVE_CURVATURE (in units of the spring stiffness) is a real
# unstable direction; the rotation's zero mode sits at round-off (~1e-14).
NEGATIVE_CURVATURE = 1e-9
# Displacement along an unstable mode (rest lengths, the mode normalised to 1) before
# relaxing again: L-BFGS only ever lowers the energy, so it cannot climb back to the
# saddle, and a small step keeps to the minimum next to it.
DESCENT_STEP = 0.01
MAX_DESCENTS = 50


@dataclass(frozen=True, eq=False)
class Equilibrium:
    positions: np.ndarray  # (N, 2)
    layer_radii: np.ndarray  # (n_layers,) mean radius of each layer
    max_residual_force: float
    energy: float
    min_curvature: float  # smallest Hessian eigenvalue but the rotation's zero mode (> 0: a minimum)
    descents: int  # saddles left along an unstable mode on the way


def _positions(net: Network, flat: np.ndarray) -> np.ndarray:
    x = np.zeros((1, net.n_masses, 2))
    x[0, ~net.fixed] = flat.reshape(-1, 2)
    return x


def _net_force(net: Network, flat: np.ndarray) -> np.ndarray:
    x = _positions(net, flat)
    f = accelerations(x, np.zeros_like(x), np.zeros(1), np.zeros(1), net.edges, net.rest_lengths, net.fixed, "none", 0.0, False)
    return f[0, ~net.fixed].ravel()


def _energy(net: Network, flat: np.ndarray) -> float:
    return float(potential_energy(_positions(net, flat), net.edges, net.rest_lengths)[0])


def _hessian(net: Network, flat: np.ndarray) -> np.ndarray:
    return potential_hessian(_positions(net, flat), net.edges, net.rest_lengths, ~net.fixed)[0]


def _stationary_point(net: Network, q: np.ndarray, newton_steps: int) -> np.ndarray:
    res = minimize(lambda p: _energy(net, p), q, jac=lambda p: -_net_force(net, p),
                   method="L-BFGS-B", options={"maxiter": 20000, "gtol": 1e-12, "ftol": 0.0})
    q = res.x
    for _ in range(newton_steps):
        q = q - np.linalg.lstsq(_hessian(net, q), -_net_force(net, q), rcond=1e-10)[0]
    return q


def _descend(net: Network, q: np.ndarray, mode: np.ndarray) -> np.ndarray:
    """q displaced along ``mode`` in the direction of lower energy. Ties go to the sign
    that makes the mode's largest component positive, so the result does not depend on
    the sign the eigensolver happens to return."""
    mode = mode * np.sign(mode[np.argmax(np.abs(mode))])
    return min((q + DESCENT_STEP * mode, q - DESCENT_STEP * mode), key=lambda p: _energy(net, p))


def relax(net: Network, start: np.ndarray | None = None, newton_steps: int = 4) -> Equilibrium:
    """The static equilibrium (a minimum of the energy) reached from ``start``
    (default: the lattice positions)."""
    x0 = (net.positions if start is None else np.asarray(start, dtype=float))[~net.fixed].ravel()
    q = _stationary_point(net, x0, newton_steps)
    descents = 0
    while True:
        w, v = np.linalg.eigh(_hessian(net, q))  # ascending
        if w[0] >= -NEGATIVE_CURVATURE:
            break
        if descents == MAX_DESCENTS:
            raise RuntimeError(f"relax: still at a saddle (eigenvalue {w[0]:.3e}) after {MAX_DESCENTS} descents")
        q = _stationary_point(net, _descend(net, q, v[:, 0]), newton_steps)
        descents += 1
    # The rotation's zero mode is the eigenvalue nearest zero; every other one is > 0.
    nonzero = np.delete(w, np.argmin(np.abs(w)))
    pos = _positions(net, q)[0]
    resid = float(np.abs(_net_force(net, q)).max())
    return Equilibrium(pos, net.layer_radii(pos), resid, _energy(net, q), float(nonzero.min()), descents)


@lru_cache(maxsize=32)
def relaxed_positions(spec: NetworkSpec) -> np.ndarray:
    """Cached equilibrium positions of the network a spec names (read-only)."""
    pos = relax(Network.from_spec(spec)).positions
    pos.setflags(write=False)
    return pos
