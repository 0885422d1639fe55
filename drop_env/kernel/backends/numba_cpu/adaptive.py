"""n intervals dt for a chunk of members, each member with steps of its own: the numpy
reference's algorithm (``NumpyKernel._run_adaptive``), with an embedded pair's error
estimate controlling the step."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ....physics.stability import OK
from .combinations import combine, combine_lanes, combine_partitioned
from .forces import derivative_lanes, derivative_single, kinetic
from .jit import (ENTRY, INNER_NOALIAS, advanced_phase, clip, failure_code, interval_clock, next_step, rms_error,
                  scaled_error, select, settle, shown_energy, trial_step, trial_verdict, verdict)
from .records import copy_members, store_lanes
from .workspace import carve


@njit(**INNER_NOALIAS)
def error_norms(errsum, err, cur, trial, stages, acc, te, h, rtol, atol):
    """Sum over coordinates of (e / (atol + rtol·max(|y|, |y_new|)))² of every member into
    errsum (L,), e = h Σ b_err k the error estimate, built in err (4, N, L) term by term
    in the reference's order. One member runs flat loops over its coordinates."""
    _, N, L = cur.shape
    half = 2 * N * L
    e = err.reshape(2 * half)
    y0 = cur.reshape(2 * half)
    y1 = trial.reshape(2 * half)
    for z in range(2 * half):
        e[z] = 0.0
    for r in range(te.shape[0]):
        w = te[r]
        if w == 0.0:
            continue
        v = (cur if r == 0 else stages[r]).reshape(2 * half)
        a = acc[r].reshape(half)
        if L == 1:
            c = h[0] * w
            for z in range(half):
                e[z] += c * v[half + z]
                e[half + z] += c * a[z]
        else:
            for q in range(2 * N):
                for l in range(L):
                    e[q * L + l] += (h[l] * w) * v[half + q * L + l]
                    e[half + q * L + l] += (h[l] * w) * a[q * L + l]
    for l in range(L):
        errsum[l] = 0.0
    if L == 1:
        total = 0.0
        for z in range(2 * half):
            q = scaled_error(e[z], y0[z], y1[z], rtol, atol, max)
            total += q * q
        errsum[0] = total
    else:
        for q in range(4 * N):
            for l in range(L):
                z = q * L + l
                u = scaled_error(e[z], y0[z], y1[z], rtol, atol, max)
                errsum[l] += u * u


@njit(**INNER_NOALIAS)
def move_lanes(cur, trial, kept, acc0, acc_last, take, back, landed):
    """The state moves of one adaptive pass, for the whole chunk: a member that goes on
    takes its trial state and its last stage's accelerations (FSAL), a stopped one returns
    to its kept state, and one that completed an interval keeps its new state."""
    _, N, L = cur.shape
    for c in range(4):
        for n in range(N):
            for l in range(L):
                y = settle(take[l], back[l], trial[c, n, l], kept[c, n, l], cur[c, n, l], select)
                cur[c, n, l] = y
                kept[c, n, l] = select(landed[l], y, kept[c, n, l])
    for c in range(2):
        for n in range(N):
            for l in range(L):
                if take[l]:
                    acc0[c, n, l] = acc_last[c, n, l]


def adaptive_entry(law: int, partitioned: bool, single: bool, source: int):
    """The compiled adaptive runner for one damping law, kind of tableau and chunk kind
    (see :mod:`.entries`); ``source`` is the digest that keys its cache."""

    @njit(**ENTRY)
    def run(batch, drive, net, tab, call, records, floats, counts, flags, first, last):
        """n intervals dt for chunks first..last-1 (one thread's share), each in the
        buffers ``work`` (``last_work`` for a shorter last chunk), every member with
        steps of its own.

        Every pass is one trial step of every member still inside its n intervals (a
        finished or stopped member rides along with h = 0). The tableau is FSAL, so the
        last stage's force pass also checks the trial state. The decisions are taken
        member by member; the state moves they imply are then made for the whole chunk
        in loops over members, and a single member combines its stages with the flat
        loops of the fixed-step kernel. A member that stops returns to the state at the
        end of its last whole interval.
        """
        assert source >= 0  # keeps the digest among the captured values
        # Constants of this entry point: numba builds only the branch taken.
        if single:
            forces = derivative_single
        else:
            forces = derivative_lanes
        if partitioned:
            combination = combine_partitioned
        else:
            combination = combine
        Q, phase, step, status, fail_step = batch.q, batch.phase, batch.step, batch.status, batch.fail_step
        energy_ref, rhs_evals, step_size = batch.energy_ref, batch.rhs_evals, batch.step_size
        n_steps, dt, forcing, every, rtol, atol = (call.n_steps, call.dt, call.forcing, call.every, call.rtol,
                                                   call.atol)
        wv, wx, tc, te, exponent = tab.wv, tab.wx, tab.c, tab.err, tab.exponent
        S = tc.shape[0]
        _, N, B = Q.shape
        E = net.ei.shape[0]
        for chunk in range(first, last):
            b0 = chunk * call.chunk
            w = carve(floats, counts, flags, S, N, min(call.chunk, B - b0), E)
            cur, kept, stages, acc, trial, err = w.cur, w.prev, w.stages, w.acc, w.trial, w.err
            lane, ph, kept_ph, amp, omega, sph, kin, last_e, alive = (w.lane, w.ph, w.prev_ph, w.amp, w.omega,
                                                                      w.sph, w.kin, w.last_e, w.alive)
            h, hi, tau, errsum, kept_e, done = w.h, w.hi, w.tau, w.errsum, w.kept_e, w.done
            lands, take, back, landed = w.lands, w.take, w.back, w.landed  # this pass's decisions
            pot, min_lam, min_area = lane.pot, lane.min_lam, lane.min_area
            damp, stiff = w.damp, w.stiff
            _, N, L = cur.shape
            size = 4 * N * L
            flat_cur = cur.reshape(size)
            flat_trial = trial.reshape(size)
            flat_stages = stages.reshape((S, size))
            flat_acc = acc.reshape((S, size // 2))
            copy_members(cur, 0, Q, b0, L)
            copy_members(kept, 0, Q, b0, L)
            for l in range(L):
                ph[l] = kept_ph[l] = phase[b0 + l]
                amp[l] = drive.amp[b0 + l]
                omega[l] = drive.omega[b0 + l]
                damp[l] = drive.damping[b0 + l]
                stiff[l] = drive.stiffness[b0 + l]
                alive[l] = status[b0 + l] == OK
                h[l] = step_size[b0 + l]
                hi[l] = tau[l] = 0.0
                done[l] = 0

            # The start is checked. (S > 0 is true, but not a constant: a flag a compiled
            # force pass takes as data, so one pass serves checked and unchecked stages.)
            forces(law, S > 0, cur, acc[0], ph, amp, net, damp, stiff, forcing, lane)
            kinetic(cur, kin)
            for l in range(L):
                e0 = kin[l] + pot[l]
                last_e[l] = shown_energy(e0, energy_ref[b0 + l], select)
                code = failure_code(e0 - energy_ref[b0 + l], min_lam[l], min_area[l], call.min_stretch,
                                    call.max_growth)
                go, _, status[b0 + l], fail_step[b0 + l] = verdict(alive[l], code, step[b0 + l], status[b0 + l],
                                                                   fail_step[b0 + l], select)
                alive[l] = go
                rhs_evals[b0 + l] += go
            for l in range(L):
                kept_e[l] = last_e[l]

            while True:
                n_active = 0
                for l in range(L):
                    hi[l] = 0.0
                    if alive[l] and done[l] < n_steps:
                        lands[l], hi[l] = trial_step(h[l], dt - tau[l], select)
                        n_active += 1
                if n_active == 0:
                    break
                for st in range(1, S):
                    if single:
                        combination(flat_stages[st], flat_cur, flat_stages, flat_acc, wv, wx, st, hi[0])
                    else:
                        combine_lanes(stages[st], cur, stages, acc, wv, wx, st, hi)
                    for l in range(L):
                        sph[l] = advanced_phase(ph[l], tc[st] * hi[l], omega[l], np.floor)
                    # The last stage sits at the trial state (FSAL): it checks it.
                    forces(law, st == S - 1, stages[st], acc[st], sph, amp, net, damp, stiff, forcing, lane)
                if single:
                    combination(flat_trial, flat_cur, flat_stages, flat_acc, wv, wx, S, hi[0])
                else:
                    combine_lanes(trial, cur, stages, acc, wv, wx, S, hi)
                error_norms(errsum, err, cur, trial, stages, acc, te, hi, rtol, atol)
                kinetic(trial, kin)
                for l in range(L):
                    take[l] = False
                    back[l] = False
                    landed[l] = False
                    if hi[l] == 0.0:
                        continue
                    rhs_evals[b0 + l] += S - 1
                    e = rms_error(errsum[l], 4 * N, math.sqrt, select)
                    ok, h[l], too_small = next_step(h[l], hi[l], lands[l], e, exponent, dt, select, clip)
                    energy = kin[l] + pot[l]
                    code = failure_code(energy - energy_ref[b0 + l], min_lam[l], min_area[l], call.min_stretch,
                                        call.max_growth)
                    go, stop, status[b0 + l], fail_step[b0 + l] = trial_verdict(
                        True, ok, too_small, code, step[b0 + l] + 1, status[b0 + l], fail_step[b0 + l], select)
                    # A member that stops returns to the end of its last whole interval.
                    take[l], back[l], alive[l] = go, stop, not stop
                    ph[l] = settle(go, stop, advanced_phase(ph[l], hi[l], omega[l], np.floor), kept_ph[l], ph[l],
                                   select)
                    last_e[l] = settle(go, stop, energy, kept_e[l], last_e[l], select)
                    landed[l], tau[l] = interval_clock(go, lands[l], tau[l], hi[l], select)
                    done[l] += landed[l]
                    step[b0 + l] += landed[l]
                    kept_ph[l] = select(landed[l], ph[l], kept_ph[l])
                    kept_e[l] = select(landed[l], last_e[l], kept_e[l])
                move_lanes(cur, trial, kept, acc[0], acc[S - 1], take, back, landed)
                for l in range(L):
                    if landed[l] and done[l] % every == 0:
                        store_lanes(records, done[l] // every - 1, b0, cur, l, l + 1, last_e, ph)
            # A stopped member repeats its frozen state (and its energy) from then on.
            for l in range(L):
                for m in range(done[l] // every, n_steps // every):
                    store_lanes(records, m, b0, cur, l, l + 1, last_e, ph)
            copy_members(Q, b0, cur, 0, L)
            for l in range(L):
                phase[b0 + l] = ph[l]
                step_size[b0 + l] = h[l]

    return run
