"""Conservation laws: energy without forcing and damping (and its h⁴ drift under RK4),
energy decay under the dissipative damping laws, angular momentum under central forces,
and its decay under the relative-velocity damping."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import loglog_slope
from drop_env import Scene, build_kernel
from drop_env.physics.energy import angular_momentum
from drop_env.physics.forces import accelerations


def test_energy_drift_falls_as_h4(measured):
    # Without forcing and damping the flow conserves the total energy (kinetic +
    # Σ neo-Hookean λ²/2 + 1/λ − 3/2); RK4 only approximates it, with an error over a
    # fixed time that falls as h⁴. The start (lattice, pre-stressed, plus a 0.15
    # perturbation) makes the motion strongly nonlinear; the dt values keep the
    # largest drift well above round-off (~1e-13 here) and in the asymptotic range.
    dts = np.array([0.01, 0.005, 0.0025, 0.00125, 0.000625])
    t_end = 2.0
    drift = []
    for dt in dts:
        k = build_kernel(Scene(damping="none", forcing=False, dt=dt, record=("energy",)))
        st = k.initial_state(1, perturbation=0.15, rng=0)
        roll = k.advance(st, int(round(t_end / dt)), 0.0, 0.0)
        assert roll.state.status[0] == 0
        drift.append(np.abs(roll.record["energy"][0] - st.energy_ref[0]).max())
    drift = np.array(drift)
    slope = loglog_slope(dts, drift)
    text = f"slope {slope:.3f} (max |E(t) - E(0)| over t <= {t_end}: {', '.join(f'{d:.2e}' for d in drift)} at dt = {', '.join(map(str, dts))})"
    measured["RK4 energy drift ~ h^p"] = text
    print(f"\nRK4 energy drift: {text}")
    assert drift[-1] > 1e-12, "smallest drift is at round-off; the slope would be meaningless"
    assert 3.5 <= slope <= 4.5, f"energy drift slope {slope:.3f} is not ~4: {text}"


@pytest.mark.parametrize("damping", ["axial", "relative"])
def test_damping_never_increases_energy(damping):
    # axial: −b (dΔ/dt)³ along the spring dissipates (dΔ/dt)⁴ per spring;
    # relative: −b |v_i − v_j|² (v_i − v_j) dissipates |v_i − v_j|⁴. Without forcing
    # the energy can only fall, sample after sample, to round-off.
    k = build_kernel(Scene(damping=damping, forcing=False, record=("energy",)))
    st = k.initial_state(4, perturbation=0.1, rng=3)
    roll = k.advance(st, 20000, 0.0, 0.0)
    assert np.all(roll.state.status == 0)
    e = np.concatenate([st.energy_ref[:, None], roll.record["energy"]], axis=1)
    rise = np.diff(e, axis=1)
    assert np.all(rise <= 1e-12 * np.abs(e[:, 1:])), f"largest rise {rise.max():.3e}"
    assert np.all(e[:, -1] < 0.5 * e[:, 0])  # and it does dissipate: a test that can fail


def _rigid_rotation(x: np.ndarray, omega: float) -> np.ndarray:
    """Velocities ω ẑ × x of a rigid rotation about the origin."""
    return omega * np.stack([-x[..., 1], x[..., 0]], axis=-1)


def _torque(kernel, x, v, phase, a):
    """Σ_i x_i × a_i over all masses: the rate of change of L about the origin."""
    net, sc = kernel.network, kernel.scene
    acc = accelerations(x, v, phase, a, net.edges, net.rest_lengths, net.fixed, sc.damping, sc.b, sc.forcing)
    return (x[..., 0] * acc[..., 1] - x[..., 1] * acc[..., 0]).sum(axis=-1)


@pytest.mark.parametrize("damping", ["none", "axial"])
def test_central_forces_exert_no_torque(damping):
    """Springs and axial damping act along the line between two masses, the forcing
    a′ sin φ ĉ_i points radially, and the fixed centre's reaction acts at the origin:
    none of them has a torque about the origin, for any state."""
    k = build_kernel(Scene(damping=damping, forcing=True), backend="numpy")
    rng = np.random.default_rng(4)
    x = k.network.positions + rng.normal(0, 0.2, (16, k.network.n_masses, 2))
    x[:, 0] = 0.0
    v = rng.normal(0, 1.0, x.shape)
    tau = _torque(k, x, v, rng.uniform(0, 2 * np.pi, 16), rng.uniform(0, 20, 16))
    assert np.abs(tau).max() < 1e-12


def test_axial_damping_with_forcing_conserves_angular_momentum():
    """Axial damping + radial forcing: every force is central or radial (see above), so
    L_z = Σ x_i × v_i about the centre is a constant of the motion. RK4 conserves linear
    invariants exactly but L is quadratic, so it keeps it only to its O(h⁴) truncation
    error, which at the paper's step is at round-off: |ΔL| <= 1e-12 |L| over t = 10
    of a forced, damped, rotating and perturbed network."""
    k = build_kernel(Scene(damping="axial", forcing=True, start="relaxed",
                           record=("positions", "velocities"), record_every=100))
    x0 = k.start_positions
    st = k.initial_state(2, perturbation=0.05, rng=5, velocities=_rigid_rotation(x0, 0.3))
    roll = k.advance(st, 10000, [4.8, 10.0], [1.38, 2.0])
    assert np.all(roll.state.status == 0)
    l0 = angular_momentum(st.positions, st.velocities)
    lt = angular_momentum(roll.record["positions"], roll.record["velocities"])
    assert np.all(np.abs(l0) > 50)  # a real rotation, not L = 0 by symmetry
    assert np.abs(lt - l0[:, None]).max() <= 1e-12 * np.abs(l0).max()


def test_relative_damping_torque_on_a_rigid_rotation():
    """Under a rigid rotation v = ω ẑ × x every spring keeps its length, so the spring
    forces and the axial damping vanish or are central, but the relative velocity
    v_j − v_i = ω ẑ × d is not zero: the relative law −b |dv|² dv is tangential and
    brakes the rotation with the torque −b ω³ Σ_springs Δ⁴ (d × (ẑ × d) = |d|² ẑ)."""
    b, omega = 1.0, 0.4
    for damping, expected in (("relative", None), ("axial", 0.0)):
        k = build_kernel(Scene(damping=damping, b=b, forcing=False, start="relaxed"), backend="numpy")
        x = k.start_positions[None]
        v = _rigid_rotation(x, omega)
        tau = _torque(k, x, v, np.zeros(1), np.zeros(1))[0]
        if expected is None:
            d = x[0, k.network.edges[:, 1]] - x[0, k.network.edges[:, 0]]
            expected = -b * omega**3 * (np.einsum("ek,ek->e", d, d) ** 2).sum()
            assert expected < -1.0
        assert abs(tau - expected) <= 1e-12 * max(1.0, abs(expected))


def test_relative_damping_damps_a_rigid_rotation_and_axial_does_not():
    """Start: the relaxed network rotating rigidly, v = ω ẑ × x, no forcing. The
    relative-velocity damping acts on v_i − v_j, which a rotation makes nonzero, so
    its torque (computed above) drains the angular momentum: L falls at every sample.
    The axial damping acts only on changes of spring length and is central, so L stays
    put (the centrifugal stretching it damps carries no angular momentum away)."""
    omega = 0.4
    ls = {}
    for damping in ("relative", "axial"):
        k = build_kernel(Scene(damping=damping, forcing=False, start="relaxed",
                               record=("positions", "velocities"), record_every=100))
        x0 = k.start_positions
        st = k.initial_state(1, velocities=_rigid_rotation(x0, omega))
        roll = k.advance(st, 10000, 0.0, 0.0)
        assert roll.state.status[0] == 0
        l0 = angular_momentum(st.positions, st.velocities)[0]
        ls[damping] = np.concatenate([[l0], angular_momentum(roll.record["positions"][0], roll.record["velocities"][0])])
    rel, ax = ls["relative"], ls["axial"]
    assert np.all(np.diff(rel) < 0), "relative damping must brake the rotation at every sample"
    assert rel[-1] < 0.9 * rel[0]
    assert np.abs(ax - ax[0]).max() <= 1e-12 * abs(ax[0])
