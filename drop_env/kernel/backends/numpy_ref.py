"""The numpy reference kernel: clear rather than fast; every backend must agree with it."""
from __future__ import annotations

import numpy as np

from ...physics.energy import kinetic_energy, stretches_and_potential, total_energy
from ...physics.forces import accelerations
from ..front import Kernel
from ...physics.stability import OK, failure_code, settle, shown_energy, twice_signed_area, verdict
from ...physics.step_control import error_norm, interval_clock, next_step, trial_step, trial_verdict
from ...physics.tableaus import rk_step


def _per_member(mask):
    """A (B,) mask broadcast against (B, N, 2) arrays."""
    return mask[:, None, None]


class NumpyKernel(Kernel):
    backend = "numpy"

    def _check(self, x, v, energy_ref, stiffness):
        """Status code of each member's state (B,) and its energy."""
        net, stab = self.network, self.scene.stability
        lam, pot = stretches_and_potential(x, net.edges, net.rest_lengths, stiffness)
        energy = kinetic_energy(v) + pot  # = total_energy, bit for bit
        min_lam = lam.min(axis=1)
        min_area = np.full(len(x), np.inf)
        if stab.detect_folding:
            # (2, B, T, 3): the coordinates of every element's corners, gathered at once.
            c = np.moveaxis(x, -1, 0)[:, :, net.triangles]
            min_area = twice_signed_area(c[0, ..., 0], c[1, ..., 0], c[0, ..., 1], c[1, ..., 1],
                                         c[0, ..., 2], c[1, ..., 2]).min(axis=1)
        code = failure_code(energy - energy_ref, min_lam, min_area, stab.min_stretch, self.energy_growth_bound)
        return code.astype(np.int8), energy

    def _accel(self, a, b, k):
        """The right-hand side for members with forcing amplitudes ``a``, damping ``b`` and
        stiffness ``k`` (each (B,), or the members stepped together's)."""
        sc, net = self.scene, self.network
        return lambda x, v, ph: accelerations(x, v, ph, a, net.edges, net.rest_lengths,
                                              net.fixed, sc.damping, b, sc.forcing, k)

    def _advance(self, st, n_steps, a, omega, record, b, stiffness):
        # A member that blows up makes inf/NaN on its way: the checks report it, so
        # numpy's warnings about it would only be noise.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if self.scene.adaptive:
                self._run_adaptive(st, n_steps, a, omega, record, b, stiffness)
            else:
                self._run(st, n_steps, a, omega, record, b, stiffness)

    def _start(self, st, k):
        """Check the states a call starts from; returns the energy their samples repeat
        while they stay (members stopped in an earlier call hold their last good state,
        and a state that is bad from the start has none: it repeats its reference)."""
        code, energy = self._check(st.positions, st.velocities, st.energy_ref, k)
        _, _, st.status[:], st.fail_step[:] = verdict(st.status == OK, code, st.step, st.status, st.fail_step,
                                                      np.where)
        return shown_energy(energy, st.energy_ref, np.where)

    @staticmethod
    def _store(record, m, members, x, v, energy, ph):
        sample = {"positions": x, "velocities": v, "energy": energy, "phase": ph}
        for name, buf in record.items():
            buf[members, m] = sample[name][members]

    def _run(self, st, n_steps, a, omega, record, b, k):
        sc, tab = self.scene, self.tableau
        accel = self._accel(a, b, k)
        every = sc.record_every
        x, v, ph = st.positions, st.velocities, st.phase
        last_energy = self._start(st, k)
        everyone = np.arange(st.batch_size)
        acc0 = None  # the FSAL accelerations of the current state, once a step has made them
        for s in range(1, n_steps + 1):
            alive = st.status == OK
            if alive.any():
                xn, vn, phn, _, stage_acc = rk_step(accel, x, v, ph, omega, sc.dt, tab, acc0)
                st.rhs_evals[alive] += tab.stages - (acc0 is not None)
                acc0 = stage_acc[-1] if tab.fsal else None
                code, energy = self._check(xn, vn, st.energy_ref, k)
                go, _, st.status[:], st.fail_step[:] = verdict(alive, code, st.step + 1, st.status, st.fail_step,
                                                               np.where)
                # A member that stops keeps its last good state: the one it holds.
                x[go], v[go], ph[go] = xn[go], vn[go], phn[go]
                st.step[go] += 1
                last_energy[go] = energy[go]
            if record and s % every == 0:
                self._store(record, s // every - 1, everyone, x, v, last_energy, ph)

    def _run_adaptive(self, st, n_steps, a, omega, record, b, k):
        """Each member takes its own steps, never across the end of an interval dt; a
        member that stops returns to the state at the end of its last whole interval."""
        sc, tab = self.scene, self.tableau
        dt, every, B = sc.dt, sc.record_every, st.batch_size
        exponent = 1.0 / (min(tab.order, tab.err_order) + 1)
        x, v, ph, h = st.positions, st.velocities, st.phase, st.step_size
        last_energy = self._start(st, k)
        done = np.zeros(B, np.int64)  # intervals completed in this call
        tau = np.zeros(B)  # time into the current interval
        kept = (x.copy(), v.copy(), ph.copy())  # the state at the end of the last interval
        acc0 = np.zeros_like(x)
        have_acc0 = np.zeros(B, bool)

        while True:
            idx = np.flatnonzero((st.status == OK) & (done < n_steps))
            if idx.size == 0:
                break
            lands, hi = trial_step(h[idx], dt - tau[idx], np.where)
            known = have_acc0[idx]
            a0 = acc0[idx] if known.all() else None
            xi, vi = x[idx], v[idx]
            xn, vn, phn, (ex, ev), stage_acc = rk_step(self._accel(a[idx], b[idx], k[idx]), xi, vi, ph[idx],
                                                       omega[idx], hi, tab, a0)
            st.rhs_evals[idx] += tab.stages - (a0 is not None)
            err = error_norm(ex, ev, xi, vi, xn, vn, sc.rtol, sc.atol)
            accepted, h[idx], too_small = next_step(h[idx], hi, lands, err, exponent, dt, np.where, np.clip)
            # The current state's accelerations are known for the next try either way:
            # stage 1's after a rejection, the last stage's (FSAL) after an acceptance.
            acc0[idx] = np.where(_per_member(accepted), stage_acc[-1], stage_acc[0]) if tab.fsal else acc0[idx]
            have_acc0[idx] = tab.fsal

            # The trial states, checked on the whole batch: numpy's sums then never depend
            # on which members happen to step together, and a cut run repeats its
            # energies bit for bit.
            xt, vt = x.copy(), v.copy()
            xt[idx], vt[idx] = xn, vn
            code, energy = (c[idx] for c in self._check(xt, vt, st.energy_ref, k))
            go, stop, st.status[idx], st.fail_step[idx] = trial_verdict(
                True, accepted, too_small, code, st.step[idx] + 1, st.status[idx], st.fail_step[idx], np.where)
            # A member that stops returns to the state at the end of its last whole interval.
            x[idx] = settle(_per_member(go), _per_member(stop), xn, kept[0][idx], xi, np.where)
            v[idx] = settle(_per_member(go), _per_member(stop), vn, kept[1][idx], vi, np.where)
            ph[idx] = settle(go, stop, phn, kept[2][idx], ph[idx], np.where)
            last_energy[idx] = np.where(go, energy, last_energy[idx])
            landed, tau[idx] = interval_clock(go, lands, tau[idx], hi, np.where)
            landed = idx[landed]
            done[landed] += 1
            st.step[landed] += 1
            for p, q in zip(kept, (x, v, ph)):
                p[landed] = q[landed]
            if record:
                rec = landed[done[landed] % every == 0]
                for m in np.unique(done[rec] // every - 1):
                    self._store(record, m, rec[done[rec] // every - 1 == m], x, v, last_energy, ph)
        if record:
            # A stopped member repeats its frozen state (and its energy) from then on.
            for m in np.flatnonzero(done < n_steps):
                e = shown_energy(total_energy(x[m:m + 1], v[m:m + 1], self.network.edges, self.network.rest_lengths,
                                              k[m:m + 1])[0], st.energy_ref[m], np.where)
                for s in range(done[m] // every, n_steps // every):
                    self._store(record, s, [m], x, v, np.full(B, e), ph)
