"""The numpy reference kernel: clear rather than fast; every backend must agree with it."""
from __future__ import annotations

import numpy as np

from ..energy import total_energy
from ..forces import accelerations, spring_vectors
from ..kernel import Kernel
from ..stability import COMPRESSED, ENERGY, NONFINITE, OK
from ..tableaus import rk_step

TWO_PI = 2.0 * np.pi


class NumpyKernel(Kernel):
    backend = "numpy"

    def _check(self, x, v, energy_ref):
        """Status code of each member's state (B,) and its energy."""
        net, stab = self.network, self.scene.stability
        _, dist = spring_vectors(x, net.edges)
        min_lam = (dist / net.rest_lengths).min(axis=1)
        energy = total_energy(x, v, net.edges, net.rest_lengths)
        code = np.full(len(x), OK, np.int8)
        finite = np.isfinite(min_lam) & np.isfinite(energy)
        code[~finite] = NONFINITE
        code[finite & (min_lam < stab.min_stretch)] = COMPRESSED
        code[finite & (min_lam >= stab.min_stretch) & (energy - energy_ref > self.energy_growth_bound)] = ENERGY
        return code, energy

    def _advance(self, st, n_steps, a, omega, record):
        # A member that blows up makes inf/NaN on its way: the checks report it, so
        # numpy's warnings about it would only be noise.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            self._run(st, n_steps, a, omega, record)

    def _run(self, st, n_steps, a, omega, record):
        sc, net = self.scene, self.network
        h = sc.dt

        def rhs(c, y):
            x, v, ph = y
            acc = accelerations(x, v, ph, a, net.edges, net.rest_lengths,
                                net.fixed, sc.damping, sc.b, sc.forcing)
            return v, acc, omega

        x, v, ph = st.positions, st.velocities, st.phase
        prev = (x.copy(), v.copy(), ph.copy())
        for s in range(n_steps + 1):
            code, energy = self._check(x, v, st.energy_ref)
            if s == 0:
                # Members stopped in an earlier call hold their last good state: its energy
                # is what their samples repeat (a state that is bad from the start has none).
                last_energy = np.where(np.isfinite(energy), energy, st.energy_ref)
            new_fail = (st.status == OK) & (code != OK)
            st.status[new_fail] = code[new_fail]
            st.fail_step[new_fail] = st.step[new_fail]
            if s > 0 and new_fail.any():
                # Keep the last good state: the one before the substep that broke it.
                x[new_fail], v[new_fail], ph[new_fail] = (p[new_fail] for p in prev)
                st.step[new_fail] -= 1
            alive = st.status == OK
            last_energy[alive] = energy[alive]
            if record and s > 0 and s % sc.record_every == 0:
                m = s // sc.record_every - 1
                sample = {"positions": x, "velocities": v, "energy": last_energy, "phase": ph}
                for name, buf in record.items():
                    buf[:, m] = sample[name]
            if s == n_steps:
                break
            if not alive.any():
                continue
            prev = (x.copy(), v.copy(), ph.copy())
            xn, vn, phn = rk_step(rhs, (x, v, ph), h, self.tableau)
            phn = np.where(phn >= TWO_PI, phn - TWO_PI, phn)
            x[alive], v[alive], ph[alive] = xn[alive], vn[alive], phn[alive]
            st.step[alive] += 1
