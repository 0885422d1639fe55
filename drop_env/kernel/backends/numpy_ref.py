"""The numpy reference kernel: clear rather than fast; every backend must agree with it."""
from __future__ import annotations

import numpy as np

from ...physics.energy import kinetic_energy, stretches_and_potential, total_energy
from ...physics.forces import accelerations
from ..front import Kernel
from ...physics.stability import MIN_STEP_FRACTION, OK, STEP_SIZE, failure_code, twice_signed_area
from ...physics.step_control import error_norm, step_factor
from ...physics.tableaus import rk_step


class NumpyKernel(Kernel):
    backend = "numpy"

    def _check(self, x, v, energy_ref):
        """Status code of each member's state (B,) and its energy."""
        net, stab = self.network, self.scene.stability
        lam, pot = stretches_and_potential(x, net.edges, net.rest_lengths)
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

    def _accel(self, a):
        """The right-hand side for members with forcing amplitudes ``a``."""
        sc, net = self.scene, self.network
        return lambda x, v, ph: accelerations(x, v, ph, a, net.edges, net.rest_lengths,
                                              net.fixed, sc.damping, sc.b, sc.forcing)

    def _advance(self, st, n_steps, a, omega, record):
        # A member that blows up makes inf/NaN on its way: the checks report it, so
        # numpy's warnings about it would only be noise.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if self.scene.adaptive:
                self._run_adaptive(st, n_steps, a, omega, record)
            else:
                self._run(st, n_steps, a, omega, record)

    def _start(self, st):
        """Check the states a call starts from; returns the energy their samples repeat
        while they stay (members stopped in an earlier call hold their last good state,
        and a state that is bad from the start has none: it repeats its reference)."""
        code, energy = self._check(st.positions, st.velocities, st.energy_ref)
        new_fail = (st.status == OK) & (code != OK)
        st.status[new_fail] = code[new_fail]
        st.fail_step[new_fail] = st.step[new_fail]
        return np.where(np.isfinite(energy), energy, st.energy_ref)

    @staticmethod
    def _store(record, m, members, x, v, energy, ph):
        sample = {"positions": x, "velocities": v, "energy": energy, "phase": ph}
        for name, buf in record.items():
            buf[members, m] = sample[name][members]

    def _run(self, st, n_steps, a, omega, record):
        sc, tab = self.scene, self.tableau
        accel = self._accel(a)
        every = sc.record_every
        x, v, ph = st.positions, st.velocities, st.phase
        last_energy = self._start(st)
        everyone = np.arange(st.batch_size)
        acc0 = None  # the FSAL accelerations of the current state, once a step has made them
        for s in range(1, n_steps + 1):
            alive = st.status == OK
            if alive.any():
                prev = (x.copy(), v.copy(), ph.copy())
                xn, vn, phn, _, stage_acc = rk_step(accel, x, v, ph, omega, sc.dt, tab, acc0)
                st.rhs_evals[alive] += tab.stages - (acc0 is not None)
                acc0 = stage_acc[-1] if tab.fsal else None
                x[alive], v[alive], ph[alive] = xn[alive], vn[alive], phn[alive]
                st.step[alive] += 1
                code, energy = self._check(x, v, st.energy_ref)
                new_fail = alive & (code != OK)
                st.status[new_fail] = code[new_fail]
                st.fail_step[new_fail] = st.step[new_fail]
                # Keep the last good state: the one before the substep that broke it.
                x[new_fail], v[new_fail], ph[new_fail] = (p[new_fail] for p in prev)
                st.step[new_fail] -= 1
                ok = alive & ~new_fail
                last_energy[ok] = energy[ok]
            if record and s % every == 0:
                self._store(record, s // every - 1, everyone, x, v, last_energy, ph)

    def _run_adaptive(self, st, n_steps, a, omega, record):
        """Each member takes its own steps, never across the end of an interval dt; a
        member that stops returns to the state at the end of its last whole interval."""
        sc, tab = self.scene, self.tableau
        dt, every, B = sc.dt, sc.record_every, st.batch_size
        exponent = 1.0 / (min(tab.order, tab.err_order) + 1)
        x, v, ph, h = st.positions, st.velocities, st.phase, st.step_size
        last_energy = self._start(st)
        done = np.zeros(B, np.int64)  # intervals completed in this call
        tau = np.zeros(B)  # time into the current interval
        kept = (x.copy(), v.copy(), ph.copy())  # the state at the end of the last interval
        acc0 = np.zeros_like(x)
        have_acc0 = np.zeros(B, bool)

        def stop(members, code):
            st.status[members] = code
            st.fail_step[members] = st.step[members] + 1  # the interval that broke
            x[members], v[members], ph[members] = (p[members] for p in kept)

        while True:
            idx = np.flatnonzero((st.status == OK) & (done < n_steps))
            if idx.size == 0:
                break
            rem = dt - tau[idx]
            # A remainder within rounding of the step is taken whole: no sliver step.
            lands = h[idx] >= rem * (1.0 - 1e-12)
            hi = np.where(lands, rem, h[idx])
            known = have_acc0[idx]
            a0 = acc0[idx] if known.all() else None
            xi, vi = x[idx], v[idx]
            xn, vn, phn, (ex, ev), stage_acc = rk_step(self._accel(a[idx]), xi, vi, ph[idx], omega[idx], hi, tab, a0)
            st.rhs_evals[idx] += tab.stages - (a0 is not None)
            err = error_norm(ex, ev, xi, vi, xn, vn, sc.rtol, sc.atol)
            accepted = err <= 1.0
            factor = step_factor(err, exponent)
            # After a rejection never grow; after a comfortable landing keep the step the
            # control had before the interval's end clipped it.
            h_new = hi * np.where(accepted, factor, np.minimum(factor, 1.0))
            h[idx] = np.where(accepted & lands & (factor >= 1.0), np.maximum(h[idx], h_new), h_new)
            # The current state's accelerations are known for the next try either way:
            # stage 1's after a rejection, the last stage's (FSAL) after an acceptance.
            acc0[idx] = np.where(accepted[:, None, None], stage_acc[-1], stage_acc[0]) if tab.fsal else acc0[idx]
            have_acc0[idx] = tab.fsal
            too_small = idx[~accepted & (h[idx] < MIN_STEP_FRACTION * dt)]
            stop(too_small, STEP_SIZE)

            go = idx[accepted]
            x[go], v[go], ph[go] = xn[accepted], vn[accepted], phn[accepted]
            # Checked on the whole batch: numpy's sums then never depend on which members
            # happen to step together, and a cut run repeats its energies bit for bit.
            code, energy = (c[go] for c in self._check(x, v, st.energy_ref))
            stop(go[code != OK], code[code != OK])
            ok = go[code == OK]
            last_energy[ok] = energy[code == OK]
            landed = ok[lands[accepted][code == OK]]
            tau[ok] += hi[accepted][code == OK]
            tau[landed] = 0.0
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
            for b in np.flatnonzero(done < n_steps):
                e = total_energy(x[b:b + 1], v[b:b + 1], self.network.edges, self.network.rest_lengths)[0]
                e = e if np.isfinite(e) else st.energy_ref[b]
                for m in range(done[b] // every, n_steps // every):
                    self._store(record, m, [b], x, v, np.full(B, e), ph)
