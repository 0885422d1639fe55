"""The static equilibrium is a minimum of the spring energy, not merely force-free."""
from __future__ import annotations

import importlib

import numpy as np
import pytest

from drop_env import Network, NetworkSpec, relax
from drop_env.physics.hessian import potential_hessian

relax_module = importlib.import_module("drop_env.kernel.relax")


def _eigenvalues(net, positions):
    return np.linalg.eigvalsh(potential_hessian(positions[None], net.edges, net.rest_lengths, ~net.fixed)[0])


@pytest.mark.parametrize("layers", [(1, 8, 8, 8), (1, 12, 8)])
def test_crowded_networks_leave_the_symmetric_saddle_for_a_minimum(layers):
    # From the lattice, these layer counts relax to a force-free symmetric point with
    # negative curvature (a saddle); the equilibrium must be a minimum beside it: every
    # Hessian eigenvalue but the rotation's zero positive, force-free, lower in energy.
    net = Network.from_spec(NetworkSpec(layers=layers))
    saddle = relax_module._stationary_point(net, net.positions[~net.fixed].ravel(), newton_steps=4)
    assert np.linalg.eigvalsh(relax_module._hessian(net, saddle))[0] < -1e-2  # the saddle is real
    eq = relax(net)
    w = _eigenvalues(net, eq.positions)
    assert np.abs(w).min() < 1e-9  # the rotation
    nonzero = np.delete(w, np.argmin(np.abs(w)))
    assert nonzero.min() > 1e-3, f"smallest non-zero eigenvalue {nonzero.min():.3e}"
    assert eq.min_curvature == pytest.approx(nonzero.min(), rel=1e-9) and eq.descents >= 1
    assert eq.max_residual_force < 1e-12
    assert eq.energy < relax_module._energy(net, saddle) - 0.1


# The layer radii relax gave before it checked the curvature (these networks were
# already minima): they must not move beyond round-off.
KNOWN_RADII = {
    NetworkSpec(): [0.0, 1.2369695523560644, 2.2115983949433256, 3.1831898327737105],
    NetworkSpec(rule="sparse"): [0.0, 1.1330268588219643, 1.1382340034433285, 1.9468814875711138],
    NetworkSpec(rule="second-neighbours"): [0.0, 0.8875263419408346, 1.7533311457764955, 2.684864026089322],
    NetworkSpec(layers=(1, 8, 16, 24, 32, 40)): [0.0, 1.3050706470562123, 2.317028381293558, 3.3168813209916457,
                                                 4.302406678311667, 5.269994379813457],
}


@pytest.mark.parametrize("spec", list(KNOWN_RADII), ids=lambda s: f"{s.rule}-{len(s.layers)}")
def test_networks_that_were_minima_keep_their_equilibrium(spec):
    net = Network.from_spec(spec)
    eq = relax(net)
    assert eq.descents == 0 and eq.min_curvature > 0
    np.testing.assert_allclose(eq.layer_radii, KNOWN_RADII[spec], rtol=0, atol=1e-13)
    assert eq.max_residual_force < 1e-13


def test_default_equilibrium_radii_and_curvature():
    eq = relax(Network.from_spec(NetworkSpec()))
    np.testing.assert_allclose(eq.layer_radii, [0.0, 1.237, 2.212, 3.183], atol=6e-4)
    # the softest mode (lobe count 1, f = 0.0555) has eigenvalue (2π f)²
    assert eq.min_curvature == pytest.approx(0.121782, abs=1e-6)
