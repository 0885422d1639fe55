"""Hard cases: strong and fast forcing, strongly compressed starts, and blow-ups.

Every run either stays finite with its energy consistent, or ends in a reported
blow-up that keeps the last good state; no NaN leaves the kernel."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import simpson

from drop_env import Scene, Stability, build_kernel
from drop_env.physics.energy import total_energy
from drop_env.physics.forces import accelerations



def _stretches(net, pos):
    return np.linalg.norm(pos[..., net.edges[:, 1], :] - pos[..., net.edges[:, 0], :], axis=-1) / net.rest_lengths


def _shrink_to(net, lam_max):
    """Factor that shrinks the lattice until its longest spring has stretch lam_max."""
    return lam_max / _stretches(net, net.positions).max()


def _hard_grid(net):
    scales = (1.0, _shrink_to(net, 0.2))  # the lattice, and the lattice with every λ <= 0.2
    a, f, scale = (g.ravel() for g in np.meshgrid([10.0, 20.0], [0.5, 1.0, 2.0, 4.0], scales, indexing="ij"))
    return a, f, net.positions[None] * scale[:, None, None]


def _assert_finite_or_reported(kernel, start, roll):
    """Each member either ran on with finite state and consistent energy, or stopped
    with a reported reason at a recorded substep and a finite frozen state."""
    st, net = roll.state, kernel.network
    assert np.all(np.isfinite(st.positions)) and np.all(np.isfinite(st.velocities)) and np.all(np.isfinite(st.phase))
    for name, rec in roll.record.items():
        assert np.all(np.isfinite(rec)), name
    growth = kernel.scene.stability.max_energy_growth * int((~net.fixed).sum())
    for m in range(st.batch_size):
        if st.status[m] == 0:
            # The recorded energy is the energy of the recorded state, and stayed within
            # the growth bound (else the member would have been stopped).
            x, v, e = roll.record["positions"][m], roll.record["velocities"][m], roll.record["energy"][m]
            e_state = total_energy(x, v, net.edges, net.rest_lengths)
            assert np.abs(e - e_state).max() <= 1e-12 * np.abs(e).max()
            assert np.all(e - start.energy_ref[m] <= growth)
            assert st.fail_step[m] == -1 and st.reasons()[m] == "ok"
        else:
            assert st.fail_step[m] >= 0 and st.reasons()[m] != "ok"
            assert f"substep {st.fail_step[m]}" in st.reasons()[m]


@pytest.mark.parametrize("damping", ["axial", "relative"])
def test_strong_fast_forcing_and_compressed_starts_stay_finite_or_report(network, damping):
    # a′ = 10, 20 and f′ up to 4, from the lattice and from the lattice shrunk to 0.2
    # (springs at λ <= 0.2, the neo-Hookean 1/λ² repulsion near its steepest).
    a, f, pos = _hard_grid(network)
    k = build_kernel(Scene(damping=damping, record=("positions", "velocities", "energy"), record_every=100))
    st = k.initial_state(len(a), positions=pos)
    assert abs(_stretches(network, pos[1::2]).max() - 0.2) < 1e-12  # odd members: the shrunk lattice
    roll = k.advance(st, 10000, a, f)
    _assert_finite_or_reported(k, st, roll)


@pytest.mark.parametrize("damping", ["axial", "relative"])
@pytest.mark.parametrize("a, f, lam_max", [(20.0, 4.0, 0.2), (10.0, 0.5, None), (20.0, 0.5, 0.2)])
def test_energy_balance_in_hard_cases(network, damping, a, f, lam_max):
    # Springs are conservative, so E(t) − E(0) equals the work done by the forcing and
    # the damping, ∫ Σ_i v_i · (forcing + damping)_i dt. The power is evaluated from the
    # recorded states with the reference force law and integrated by Simpson's rule,
    # whose O(h⁴) error (relative ~1e-9 here) sets the tolerance.
    k = build_kernel(Scene(damping=damping, record=("positions", "velocities", "energy", "phase")))
    scale = 1.0 if lam_max is None else _shrink_to(network, lam_max)
    st = k.initial_state(1, positions=network.positions * scale)
    roll = k.advance(st, 2000, a, f)
    assert roll.state.status[0] == 0
    x = np.concatenate([st.positions, roll.record["positions"][0]])
    v = np.concatenate([st.velocities, roll.record["velocities"][0]])
    ph = np.concatenate([st.phase, roll.record["phase"][0]])
    e = np.concatenate([st.energy_ref, roll.record["energy"][0]])
    args = (ph, np.full(len(x), a), network.edges, network.rest_lengths, network.fixed)
    non_conservative = accelerations(x, v, *args, damping, 1.0, True) - accelerations(x, v, *args, "none", 0.0, False)
    power = np.einsum("tnk,tnk->t", v, non_conservative)
    work = simpson(power, dx=k.scene.dt)
    scale_e = np.abs(e).max() + simpson(np.abs(power), dx=k.scene.dt)
    assert abs((e[-1] - e[0]) - work) <= 1e-7 * scale_e, (e[-1] - e[0], work)
    assert abs(e[-1] - e[0]) > 10.0  # the forcing and damping did real work


# Deterministic blow-ups, one per reason: (scene, a′, f′, start phase, status code).
BLOWUPS = {
    # h = 0.1 is too coarse for a′ = 20: the energy grows past the bound in a few steps
    # (the network folds in the same substep: the fold test is off so that the energy
    # bound is what catches it).
    "energy": (Scene(dt=0.1, stability=Stability(detect_folding=False)), 20.0, 1.0, 0.0, 3),
    # A strong inward push (sin φ = −1) squeezes springs below a high floor.
    "compressed": (Scene(stability=Stability(min_stretch=0.3, max_energy_growth=1e300)), 200.0, 0.0, 1.5 * np.pi, 2),
    # Explicit RK with h = 0.1 on the stiff cubic damping: the state overflows to inf/NaN
    # (compression floor and energy bound switched off so that only this can catch it).
    "non-finite": (Scene(dt=0.1, stability=Stability(min_stretch=1e-300, max_energy_growth=1e300)), 20.0, 0.0, 0.5 * np.pi, 1),
    # Slow strong forcing turns the relaxed network inside out (tests/test_folding.py).
    "folded": (Scene(start="relaxed", dt=0.01), 8.0, 0.25, 0.0, 5),
}


@pytest.mark.parametrize("case", list(BLOWUPS))
def test_blow_up_is_reported_with_the_last_good_state(case):
    sc, a, f, phase, code = BLOWUPS[case]
    sc_rec = replace(sc, record=("positions", "energy"), record_every=1)
    k = build_kernel(sc_rec)
    start = k.initial_state(1, phase=phase)
    roll = k.advance(start, 500, a, f)
    st = roll.state
    fail = int(st.fail_step[0])
    # Reported: the reason's code, the substep, a message; the state is finite.
    assert st.status[0] == code and fail >= 2, st.reasons()
    assert st.reasons()[0].endswith(f"at substep {fail}")
    assert np.all(np.isfinite(st.positions)) and np.all(np.isfinite(st.velocities))
    assert np.all(np.isfinite(roll.record["positions"])) and np.all(np.isfinite(roll.record["energy"]))
    # The frozen state is the one just before the failing substep: the same as a fresh
    # run of fail − 1 substeps (bit for bit), and the numpy reference agrees.
    assert st.step[0] == fail - 1
    before = k.advance(start, fail - 1, a, f).state
    assert before.status[0] == 0
    for name in ("positions", "velocities", "phase"):
        assert np.array_equal(getattr(st, name), getattr(before, name)), name
    ref = build_kernel(sc_rec, backend="numpy")
    with np.errstate(all="ignore"):  # the reference computes the failing step in the open
        ref_roll = ref.advance(ref.initial_state(1, phase=phase), 500, a, f)
        # ... and one substep from the frozen state fails again, for the same reason.
        again = ref.advance(before, 1, a, f).state
    assert ref_roll.state.status[0] == code and ref_roll.state.fail_step[0] == fail
    for name in ("positions", "velocities"):
        ours, theirs = getattr(st, name), getattr(ref_roll.state, name)
        assert np.abs(ours - theirs).max() <= 1e-12 * max(1.0, np.abs(ours).max()), name
    assert again.status[0] == code and again.fail_step[0] == fail
    # Every sample from the failing substep on repeats the frozen state.
    assert np.array_equal(roll.record["positions"][0, fail - 1:], np.broadcast_to(st.positions[0], roll.record["positions"][0, fail - 1:].shape))


def _split_batch():
    """Three members at h = 0.1: a′ = 0 and 5 run on, a′ = 20 blows up early."""
    k = build_kernel(Scene(dt=0.1, record=("positions", "energy"), record_every=1))
    st = k.initial_state(3, perturbation=0.01, rng=30)
    a, f = np.array([0.0, 20.0, 5.0]), np.array([1.0, 1.0, 0.7])
    first = k.advance(st, 40, a, f)
    assert list(first.state.status != 0) == [False, True, False], first.state.reasons()
    return k, st, a, f, first


def test_stopped_members_stay_frozen_while_the_others_go_on():
    # A stopped member is never advanced again; the others are not affected by it.
    k, st, a, f, first = _split_batch()
    second = k.advance(first.state, 40, a, f)
    for name in ("positions", "velocities", "phase", "step", "status", "fail_step"):
        assert np.array_equal(getattr(second.state, name)[1], getattr(first.state, name)[1]), name
    assert np.array_equal(second.record["positions"][1], np.broadcast_to(first.state.positions[1], second.record["positions"][1].shape))
    assert np.array_equal(second.state.step[[0, 2]], [80, 80])
    others = k.advance(st.select([0, 2]), 80, a[[0, 2]], f[[0, 2]])
    assert np.array_equal(others.state.positions, second.state.positions[[0, 2]])


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_frozen_member_records_its_energy_in_later_calls(backend):
    # A stopped member 'repeats its last good state' (Rollout): its energy too.
    k, st, a, f, first = _split_batch()
    k = build_kernel(k.scene, backend=backend)
    second = k.advance(first.state, 10, a, f)
    frozen = first.state.select(1)
    e = total_energy(frozen.positions, frozen.velocities, k.network.edges, k.network.rest_lengths)[0]
    np.testing.assert_allclose(second.record["energy"][1], e, rtol=1e-12)


def test_frozen_member_sample_steps_do_not_depend_on_where_a_run_is_cut():
    k, st, a, f, first = _split_batch()
    second = k.advance(first.state, 40, a, f)
    whole = k.advance(st, 80, a, f)
    assert np.array_equal(np.concatenate([first.sample_steps, second.sample_steps], axis=1), whole.sample_steps)
