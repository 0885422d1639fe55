"""Shared fixtures of the physics validation suite.

Everything here is built from the engine's own API; the suite never re-implements the
forces. The symmetry helpers encode the lattice numbering (rings numbered from the
centre out, angle 0 first, counter-clockwise), which is a documented fact of the network.
Measured figures (convergence slopes) are collected in ``measured`` and printed at the
end of the run, so they are visible without ``-s``.
"""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Network, NetworkSpec, relax
from drop_env.physics.reference import dop853_solution

_MEASURED: dict[str, str] = {}


@pytest.fixture(scope="session")
def measured():
    """Figures a test measured (name -> text); printed in the terminal summary."""
    return _MEASURED


def pytest_terminal_summary(terminalreporter):
    if _MEASURED:
        terminalreporter.section("measured by the physics validation suite")
        for name, text in _MEASURED.items():
            terminalreporter.write_line(f"{name}: {text}")


@pytest.fixture(scope="session")
def network() -> Network:
    """The default network: triangulated ring lattice 1-8-16-24 (N = 49)."""
    return Network.from_spec(NetworkSpec())


@pytest.fixture(scope="session")
def equilibrium(network):
    """Static equilibrium of the default network (centre held at the origin)."""
    return relax(network)


def rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def sector_permutation(net: Network, sectors: int = 8) -> np.ndarray:
    """perm[m] = the mass that a rotation by 2π/sectors carries mass m onto: in a ring
    of n evenly spaced masses (angle 0 first) that is n/sectors places further on."""
    out = []
    for sl, n in zip(net.layer_slices, net.layers):
        assert n % sectors == 0 or n == 1, f"layer of {n} masses is not {sectors}-fold"
        out.append(sl.start + (np.arange(n) + n // sectors) % n)
    return np.concatenate(out)


def mirror_permutation(net: Network) -> np.ndarray:
    """perm[m] = the mass that the reflection y -> -y carries mass m onto."""
    return np.concatenate([sl.start + (-np.arange(n)) % n for sl, n in zip(net.layer_slices, net.layers)])


def c8_asymmetry(x: np.ndarray, net: Network) -> np.ndarray:
    """How far positions (or velocities) x (..., N, 2) are from 8-fold symmetry: the
    largest difference between x rotated by 45° and x with the masses permuted."""
    perm = sector_permutation(net)
    return np.abs(x @ rotation(np.pi / 4).T - x[..., perm, :]).max(axis=(-1, -2))


def c8_symmetric_displacement(net: Network, scale: float, rng) -> np.ndarray:
    """(N, 2) displacement drawn at random in one 45° sector and copied by rotation into
    the other seven, so that the lattice plus it is exactly 8-fold symmetric."""
    d = np.zeros((net.n_masses, 2))
    for sl, n in zip(net.layer_slices[1:], net.layers[1:]):
        m = n // 8
        base = rng.normal(0.0, scale, (m, 2))
        for q in range(8):
            d[sl.start + q * m: sl.start + (q + 1) * m] = base @ rotation(q * np.pi / 4).T
    return d


def reference_solution(kernel, x0: np.ndarray, v0: np.ndarray, a: float, f: float, t_end: float,
                       rtol: float = 1e-12, atol: float = 1e-12):
    """Positions and velocities (N, 2) at t_end of the scene's ODE solved by scipy's DOP853
    with tight tolerances (:func:`drop_env.physics.reference.dop853_solution`)."""
    xs, vs = dop853_solution(kernel, x0, v0, a, f, [t_end], rtol=rtol, atol=atol)
    return xs[0], vs[0]


def loglog_slope(h, err) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])
