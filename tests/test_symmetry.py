"""Symmetries of the forces and the dynamics: Newton's third law for the internal forces,
and the 8-fold symmetry of the lattice kept by the forced, damped dynamics."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import c8_asymmetry, c8_symmetric_displacement
from drop_env import Scene, build_kernel
from drop_env.physics.forces import DAMPING_LAWS, accelerations


@pytest.mark.parametrize("damping", DAMPING_LAWS)
def test_internal_forces_sum_to_zero(network, damping):
    # Newton's third law: every spring (and every damping law) pushes its two masses
    # with opposite forces, so the internal forces on all masses, the centre's
    # included, sum to zero for any state.
    rng = np.random.default_rng(10)
    x = network.positions + rng.normal(0, 0.2, (8, network.n_masses, 2))
    v = rng.normal(0, 1.0, x.shape)
    none_fixed = np.zeros(network.n_masses, dtype=bool)
    acc = accelerations(x, v, np.zeros(8), np.zeros(8), network.edges, network.rest_lengths,
                        none_fixed, damping, 1.0, False)
    scale = np.abs(acc).max()
    assert scale > 1.0  # the forces are not trivially zero
    assert np.abs(acc.sum(axis=1)).max() < 1e-12 * scale * network.n_springs


@pytest.mark.parametrize("damping", ["axial", "relative"])
def test_8_fold_symmetric_start_stays_symmetric_under_radial_forcing(network, damping):
    # The network, the damping laws and the radial forcing are all invariant under a
    # rotation by 45° (with the masses relabelled), so a start that is 8-fold symmetric
    # stays so: the state rotated by 45° equals the state with its masses permuted, to
    # round-off, over t = 50 of the paper's forcing. The start is the lattice plus a
    # random displacement copied into all eight sectors, so the motion is not trivial.
    k = build_kernel(Scene(damping=damping, forcing=True, record=("positions", "velocities"), record_every=1000))
    x0 = network.positions + c8_symmetric_displacement(network, 0.05, np.random.default_rng(11))
    st = k.initial_state(1, positions=x0)
    assert c8_asymmetry(st.positions[0], network) < 1e-14
    roll = k.advance(st, 50000, 4.8, 1.38)
    assert roll.state.status[0] == 0
    pos, vel = roll.record["positions"][0], roll.record["velocities"][0]
    assert c8_asymmetry(pos, network).max() < 1e-12
    assert c8_asymmetry(vel, network).max() < 1e-12
    # The motion is far from rest: symmetry is not kept by standing still.
    assert np.abs(vel).max() > 0.1 and np.abs(pos - x0).max() > 0.1
