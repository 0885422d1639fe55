"""Static equilibrium of the pre-stressed network.

Every spring has rest length 1 but the rings start as regular polygons of radius k,
whose sides are shorter than 1: the start is pre-stressed and not at rest. The
equilibrium minimises the total spring energy with the centre held at the origin;
L-BFGS brings it close and a few Newton steps (Hessian from finite differences of
the exact gradient, least squares for the rigid-rotation zero mode) polish it to
round-off.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import minimize

from ..physics.energy import potential_energy
from ..physics.forces import accelerations
from ..network.network import Network
from ..network.spec import NetworkSpec


@dataclass(frozen=True, eq=False)
class Equilibrium:
    positions: np.ndarray  # (N, 2)
    layer_radii: np.ndarray  # (n_layers,) mean radius of each layer
    max_residual_force: float
    energy: float


def _net_force(net: Network, flat: np.ndarray) -> np.ndarray:
    x = np.zeros((1, net.n_masses, 2))
    x[0, 1:] = flat.reshape(-1, 2)
    f = accelerations(x, np.zeros_like(x), np.zeros(1), np.zeros(1), net.edges, net.rest_lengths, net.fixed, "none", 0.0, False)
    return f[0, 1:].ravel()


def _energy(net: Network, flat: np.ndarray) -> float:
    x = np.zeros((1, net.n_masses, 2))
    x[0, 1:] = flat.reshape(-1, 2)
    return float(potential_energy(x, net.edges, net.rest_lengths)[0])


def relax(net: Network, start: np.ndarray | None = None, newton_steps: int = 4) -> Equilibrium:
    """Equilibrium reached from ``start`` (default: the lattice positions)."""
    x0 = (net.positions if start is None else np.asarray(start, dtype=float))[1:].ravel()
    res = minimize(lambda q: _energy(net, q), x0, jac=lambda q: -_net_force(net, q),
                   method="L-BFGS-B", options={"maxiter": 20000, "gtol": 1e-12, "ftol": 0.0})
    q = res.x
    eps = 1e-6
    for _ in range(newton_steps):
        g = -_net_force(net, q)
        hess = np.empty((q.size, q.size))
        for k in range(q.size):
            e = np.zeros(q.size)
            e[k] = eps
            hess[:, k] = (_net_force(net, q - e) - _net_force(net, q + e)) / (2 * eps)
        q = q - np.linalg.lstsq(0.5 * (hess + hess.T), g, rcond=1e-10)[0]
    pos = np.zeros_like(net.positions)
    pos[1:] = q.reshape(-1, 2)
    resid = float(np.abs(_net_force(net, q)).max())
    return Equilibrium(pos, net.layer_radii(pos), resid, _energy(net, q))


@lru_cache(maxsize=32)
def relaxed_positions(spec: NetworkSpec) -> np.ndarray:
    """Cached equilibrium positions of the network a spec names (read-only)."""
    pos = relax(Network.from_spec(spec)).positions
    pos.setflags(write=False)
    return pos
