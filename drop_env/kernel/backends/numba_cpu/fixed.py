"""n substeps of a fixed step h for a batch of members: the numpy reference's algorithm
(``NumpyKernel._run``) with each chunk's state kept in cache for all n substeps."""
from __future__ import annotations

import numpy as np
from numba import njit

from ....physics.stability import OK
from .combinations import combine, combine_partitioned
from .forces import derivative_lanes, derivative_single, kinetic
from .jit import ENTRY, advanced_phase, failure_code, select, shown_energy, verdict
from .records import copy_members, store_lanes
from .workspace import carve


def fixed_entry(law: int, partitioned: bool, single: bool, source: int):
    """The compiled fixed-step runner for one damping law, kind of tableau and chunk
    kind (see :mod:`.entries`); ``source`` is the digest that keys its cache."""

    @njit(**ENTRY)
    def run(batch, drive, net, tab, call, records, floats, counts, flags, first, last):
        """n substeps of the fixed step h for chunks first..last-1 (one thread's share),
        each in views of the buffers (floats, counts, flags) of :func:`.workspace.work_buffers`.

        Stage 1 of every explicit method sits at the current state: its force pass also
        checks that state (energy, stretches, element areas), so the check costs almost
        nothing. An FSAL method makes both in the last stage of its previous step. A
        member that fails a check returns to the state before the substep that broke it.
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
        energy_ref, rhs_evals = batch.energy_ref, batch.rhs_evals
        n_steps, h, forcing, every = call.n_steps, call.dt, call.forcing, call.every
        wv, wx, tc, fsal = tab.wv, tab.wx, tab.c, tab.fsal
        S = tc.shape[0]
        _, N, B = Q.shape
        E = net.ei.shape[0]
        for chunk in range(first, last):
            b0 = chunk * call.chunk
            w = carve(floats, counts, flags, S, N, min(call.chunk, B - b0), E)
            cur, prev, stages, acc = w.cur, w.prev, w.stages, w.acc
            lane, ph, prev_ph, amp, omega, sph, kin, last_e, alive = (w.lane, w.ph, w.prev_ph, w.amp, w.omega,
                                                                      w.sph, w.kin, w.last_e, w.alive)
            pot, min_lam, min_area = lane.pot, lane.min_lam, lane.min_area
            damp, stiff = w.damp, w.stiff
            _, N, L = cur.shape
            size = 4 * N * L
            # Flat views made once: a reshape per use cost more than the loop it served
            # for one member.
            flat_cur = cur.reshape(size)
            flat_prev = prev.reshape(size)
            flat_stages = stages.reshape((S, size))
            flat_acc = acc.reshape((S, size // 2))
            copy_members(cur, 0, Q, b0, L)
            copy_members(prev, 0, Q, b0, L)
            n_alive = 0
            for l in range(L):
                ph[l] = prev_ph[l] = phase[b0 + l]
                amp[l] = drive.amp[b0 + l]
                omega[l] = drive.omega[b0 + l]
                damp[l] = drive.damping[b0 + l]
                stiff[l] = drive.stiffness[b0 + l]
                alive[l] = status[b0 + l] == OK
                n_alive += alive[l]

            for s in range(n_steps + 1):
                reuse = fsal and s > 0
                if reuse:
                    copy_members(acc[0], 0, acc[S - 1], 0, L)
                else:
                    # Checked, unless the last stage of the step before checked it. (The
                    # flag is data, not a constant: one compiled force pass serves
                    # checked and unchecked stages.)
                    forces(law, not reuse, cur, acc[0], ph, amp, net, damp, stiff, forcing, lane)
                kinetic(cur, kin)
                for l in range(L):
                    energy = kin[l] + pot[l]
                    if s == 0:
                        # Members stopped in an earlier call hold their last good state:
                        # its energy is what their samples repeat.
                        last_e[l] = shown_energy(energy, energy_ref[b0 + l], select)
                    if not alive[l]:
                        continue
                    # The state checked is that of substep step[b0 + l], already counted.
                    code = failure_code(energy - energy_ref[b0 + l], min_lam[l], min_area[l], call.min_stretch,
                                        call.max_growth)
                    go, _, status[b0 + l], fail_step[b0 + l] = verdict(True, code, step[b0 + l], status[b0 + l],
                                                                       fail_step[b0 + l], select)
                    if go:
                        last_e[l] = energy
                        continue
                    alive[l] = False
                    n_alive -= 1
                    if s > 0:
                        # Keep the last good state: the one before the substep that broke it.
                        copy_members(cur, l, prev, l, 1)
                        ph[l] = prev_ph[l]
                        step[b0 + l] -= 1
                if s > 0 and s % every == 0:
                    store_lanes(records, s // every - 1, b0, cur, 0, L, last_e, ph)
                if s == n_steps:
                    break
                if n_alive == 0:
                    continue

                for st in range(1, S):
                    combination(flat_stages[st], flat_cur, flat_stages, flat_acc, wv, wx, st, h)
                    for l in range(L):
                        sph[l] = advanced_phase(ph[l], tc[st] * h, omega[l], np.floor)
                    # The last stage of an FSAL method sits at the new state: it checks
                    # it for the next step.
                    forces(law, fsal and st == S - 1, stages[st], acc[st], sph, amp, net, damp, stiff, forcing, lane)

                # The new state goes into the buffer of the previous one, then the two swap.
                combination(flat_prev, flat_cur, flat_stages, flat_acc, wv, wx, S, h)
                for l in range(L):
                    prev_ph[l] = ph[l]
                    if alive[l]:
                        ph[l] = advanced_phase(ph[l], h, omega[l], np.floor)
                        step[b0 + l] += 1
                        rhs_evals[b0 + l] += S - reuse
                    else:
                        copy_members(prev, l, cur, l, 1)
                cur, prev = prev, cur
                flat_cur, flat_prev = flat_prev, flat_cur

            copy_members(Q, b0, cur, 0, L)
            for l in range(L):
                phase[b0 + l] = ph[l]

    return run
