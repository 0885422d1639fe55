"""The integrators' bookkeeping is written once in drop_env.physics and run by every
backend: numpy on arrays, torch on tensors, numba on the numbers of one member. Each
rule gives the same answers on all three kinds, and the answers are the rule's."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from numba import njit

from drop_env.kernel.backends.numba_cpu.jit import clip, select  # also makes the formulas jitable
from drop_env.physics.energy import kinetic_energy, mass_kinetic_energy
from drop_env.physics.forces import radial_forcing
from drop_env.physics.stability import (COMPRESSED, ENERGY, MIN_STEP_FRACTION, OK, STEP_SIZE, settle, shown_energy,
                                        verdict)
from drop_env.physics.step_control import (FAC_MAX, FAC_MIN, LANDING_TOLERANCE, interval_clock, next_step, rms_error,
                                           trial_step, trial_verdict)

DT = 0.05
EXPONENT = 0.2


@njit(error_model="numpy")
def _nb_trial_step(h, rem):
    return trial_step(h, rem, select)


@njit(error_model="numpy")
def _nb_next_step(h, hi, lands, err):
    return next_step(h, hi, lands, err, EXPONENT, DT, select, clip)


@njit(error_model="numpy")
def _nb_rms_error(sum_sq, count):
    return rms_error(sum_sq, count, math.sqrt, select)


@njit(error_model="numpy")
def _nb_trial_verdict(active, accepted, too_small, code, at, status, fail_step):
    return trial_verdict(active, accepted, too_small, code, at, status, fail_step, select)


@njit(error_model="numpy")
def _nb_settle(go, stop, new, last_good, current):
    return settle(go, stop, new, last_good, current, select)


@njit(error_model="numpy")
def _nb_interval_clock(go, lands, tau, hi):
    return interval_clock(go, lands, tau, hi, select)


@njit(error_model="numpy")
def _nb_shown_energy(energy, energy_ref):
    return shown_energy(energy, energy_ref, select)


@njit(error_model="numpy")
def _nb_radial(x, y, s):
    return radial_forcing(x, y, s, math.sqrt)


@njit(error_model="numpy")
def _nb_kinetic(vx, vy):
    return mass_kinetic_energy(vx, vy)


def _three_ways(cols, numpy_fn, torch_fn, numba_fn):
    """The rule on numpy columns, on torch tensors and case by case in numba: each output
    as a numpy array, asserted equal across the three."""
    out_np = numpy_fn(*(np.asarray(c) for c in cols))
    out_t = torch_fn(*(torch.as_tensor(np.asarray(c)) for c in cols))
    out_nb = [numba_fn(*case) for case in zip(*cols)]
    single = not isinstance(out_np, tuple)
    out_np, out_t = ((out_np,), (out_t,)) if single else (out_np, out_t)
    results = []
    for k, (a, t) in enumerate(zip(out_np, out_t)):
        nb = np.array([o if single else o[k] for o in out_nb])
        a = np.asarray(a)
        assert np.array_equal(a, t.numpy()), (k, a, t)
        assert np.array_equal(a, nb.astype(a.dtype)), (k, a, nb)
        results.append(a)
    return results[0] if single else results


def test_a_step_within_rounding_of_the_interval_end_takes_the_remainder_exactly():
    rem = 0.0123456789
    h = [rem * 2, rem, rem * (1 - LANDING_TOLERANCE), rem * (1 - 4 * LANDING_TOLERANCE), rem / 3]
    lands, hi = _three_ways([h, [rem] * 5], lambda h, r: trial_step(h, r, np.where),
                            lambda h, r: trial_step(h, r, torch.where), _nb_trial_step)
    assert lands.tolist() == [True, True, True, False, False]
    assert hi.tolist() == [rem, rem, rem, h[3], h[4]]


def test_the_step_control_accepts_shrinks_and_keeps_the_clipped_step():
    # (proposal h, step tried hi, landed, err)
    cases = [
        (0.01, 0.01, False, 0.5),     # accepted: grows by 0.9·0.5^-0.2
        (0.01, 0.01, False, 0.0),     # accepted, no error: grows by FAC_MAX
        (0.01, 0.01, False, 4.0),     # rejected: shrinks
        (0.01, 0.01, False, np.inf),  # non-finite estimate: shrinks by FAC_MIN
        (0.04, 0.001, True, 0.1),     # a comfortable landing keeps the proposal it clipped
        (0.04, 0.03, True, 0.9),      # a tight landing takes the control's smaller step
        (0.5 * MIN_STEP_FRACTION * DT, 0.5 * MIN_STEP_FRACTION * DT, False, 2.0),  # rejected below the floor
        (0.5 * MIN_STEP_FRACTION * DT, 0.5 * MIN_STEP_FRACTION * DT, False, 0.5),  # accepted: no stop
    ]
    cols = [list(c) for c in zip(*cases)]
    with np.errstate(divide="ignore"):  # err = 0
        accepted, h_next, too_small = _three_ways(
            cols, lambda h, hi, la, e: next_step(h, hi, la, e, EXPONENT, DT, np.where, np.clip),
            lambda h, hi, la, e: next_step(h, hi, la, e, EXPONENT, DT, torch.where, torch.clamp), _nb_next_step)
    assert accepted.tolist() == [True, True, False, False, True, True, False, True]
    assert h_next[0] == 0.01 * (0.9 * 0.5 ** -0.2) and h_next[1] == 0.01 * FAC_MAX
    assert 0.01 * FAC_MIN < h_next[2] < 0.01 and h_next[3] == 0.01 * FAC_MIN
    assert h_next[4] == 0.04 and h_next[5] == 0.03 * (0.9 * 0.9 ** -0.2) < 0.04
    assert too_small.tolist() == [False] * 6 + [True, False]


def test_the_error_norm_is_a_root_mean_square_and_inf_when_not_finite():
    sums = [0.0, 4.0 * 49 * 0.25, np.inf, np.nan]
    with np.errstate(invalid="ignore"):  # inf − inf: the NaN that says 'not finite'
        err = _three_ways([sums, [4 * 49] * 4], lambda s, c: rms_error(s, c, np.sqrt, np.where),
                          lambda s, c: rms_error(s, c, torch.sqrt, torch.where), _nb_rms_error)
    assert err.tolist() == [0.0, 0.5, np.inf, np.inf]


def test_a_trial_stops_a_member_by_step_size_or_by_its_check_and_keeps_its_last_good_state():
    # (active, accepted, too small, check code): goes on; stopped by the check; stopped by
    # the step size whatever the check; rejected and tried again; not active.
    cases = [(True, True, False, OK), (True, True, False, ENERGY), (True, False, True, COMPRESSED),
             (True, False, False, ENERGY), (False, True, False, ENERGY)]
    cols = [list(c) for c in zip(*cases)] + [[7] * 5, [OK] * 5, [-1] * 5]
    cols[3] = np.array(cols[3], np.int8)
    cols[5] = np.array(cols[5], np.int8)
    go, stop, status, fail_step = _three_ways(
        cols, lambda *a: trial_verdict(*a, np.where), lambda *a: trial_verdict(*a, torch.where), _nb_trial_verdict)
    assert go.tolist() == [True, False, False, False, False]
    assert stop.tolist() == [False, True, True, False, False]
    assert status.tolist() == [OK, ENERGY, STEP_SIZE, OK, OK]
    assert fail_step.tolist() == [-1, 7, 7, -1, -1]
    held = _three_ways([go, stop, [1.0] * 5, [2.0] * 5, [3.0] * 5],
                       lambda *a: settle(*a, np.where), lambda *a: settle(*a, torch.where), _nb_settle)
    assert held.tolist() == [1.0, 2.0, 2.0, 3.0, 3.0]
    # A plain check (fixed steps, the start of a call) judges the members running.
    go, stop, status, fail_step = verdict(np.array([True, True, False]), np.array([OK, ENERGY, ENERGY]), 4,
                                          np.array([OK, OK, COMPRESSED]), np.array([-1, -1, 2]), np.where)
    assert go.tolist() == [True, False, False] and stop.tolist() == [False, True, False]
    assert status.tolist() == [OK, ENERGY, COMPRESSED] and fail_step.tolist() == [-1, 4, 2]


def test_the_interval_clock_advances_and_restarts_on_landing():
    go, lands = [True, True, False, False], [False, True, True, False]
    landed, tau = _three_ways([go, lands, [0.01] * 4, [0.02] * 4], lambda *a: interval_clock(*a, np.where),
                              lambda *a: interval_clock(*a, torch.where), _nb_interval_clock)
    assert landed.tolist() == [False, True, False, False]
    assert tau.tolist() == [0.01 + 0.02, 0.0, 0.01, 0.01]


def test_a_state_without_finite_energy_shows_its_reference():
    with np.errstate(invalid="ignore"):  # inf − inf: the NaN that says 'not finite'
        shown = _three_ways([[1.5, np.inf, np.nan], [2.0] * 3], lambda *a: shown_energy(*a, np.where),
                            lambda *a: shown_energy(*a, torch.where), _nb_shown_energy)
    assert shown.tolist() == [1.5, 2.0, 2.0]


def test_the_radial_forcing_is_unit_and_outward_and_zero_at_the_origin():
    x, y, s = [3.0, -0.6, 0.0, 1e-3], [4.0, 0.8, 0.0, 0.0], [2.0, 1.0, 5.0, -1.0]
    fx, fy = _three_ways([x, y, s], lambda *a: radial_forcing(*a, np.sqrt),
                         lambda *a: radial_forcing(*a, torch.sqrt), _nb_radial)
    np.testing.assert_allclose(fx, [1.2, -0.6, 0.0, -1.0], rtol=1e-15)
    np.testing.assert_allclose(fy, [1.6, 0.8, 0.0, 0.0], rtol=1e-15)
    # The floor of the radius is a normal float32 number: still 0 at the origin, not 0/0.
    zero = torch.zeros(1, dtype=torch.float32)
    assert [t.item() for t in radial_forcing(zero, zero, torch.ones(1, dtype=torch.float32), torch.sqrt)] == [0, 0]


def test_kinetic_energy_is_half_the_squared_speeds_summed():
    vx, vy = [3.0, -1.0, 0.0], [4.0, 2.0, 0.5]
    e = _three_ways([vx, vy], mass_kinetic_energy, mass_kinetic_energy, _nb_kinetic)
    assert e.tolist() == [12.5, 2.5, 0.125]
    v = np.stack([vx, vy], axis=-1)[None]  # (1, 3, 2)
    assert kinetic_energy(v).tolist() == [15.125]


@pytest.mark.parametrize("backend", ["numpy", "numba", "torch"])
def test_the_backends_take_the_landing_rule_of_physics(backend):
    # An interval dt split into three steps lands on its end exactly: every member's
    # phase after n intervals is that of n whole intervals, whatever steps it took.
    from drop_env import Scene, build_kernel
    from drop_env.physics.phase import advanced_phase

    sc = Scene(integrator="dopri5", adaptive=True, dt=0.05, rtol=1e-9, atol=1e-11)
    k = build_kernel(sc, backend=backend)
    st = k.initial_state(2, perturbation=0.05, rng=3)
    out = k.advance(st, 7, [2.0, 6.0], [0.7, 1.9]).state
    assert np.all(out.status == OK) and np.all(out.rhs_evals > 2 * 6 * 7)  # more than two steps per interval
    want = st.phase
    for _ in range(7):
        want = advanced_phase(want, sc.dt, 2 * np.pi * np.array([0.7, 1.9]), np.floor)
    np.testing.assert_allclose(out.phase, want, rtol=0, atol=1e-12)
