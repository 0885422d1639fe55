"""The numba CPU kernel: the reference algorithm with the batch as the innermost axis.

Arrays are laid out (N, lanes) so that every per-spring operation runs over a contiguous
run of batch members and vectorises; the batch is cut into chunks of at most ``CHUNK``
members, run in parallel (prange), each chunk keeping its whole state in cache for all
n substeps. One call does all n substeps, so Python is crossed once per call.

Everything the scene switches off is skipped by branches outside the loops over
springs and lanes: the damping law, the forcing, each record.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..kernel import Kernel
from ..stability import COMPRESSED, ENERGY, NONFINITE, OK

CHUNK = 32
LAW_CODES = {"none": 0, "axial": 1, "relative": 2, "paper-eq7": 3}
REC_POS, REC_VEL, REC_ENERGY, REC_PHASE = range(4)
TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True)
def _forces(px, py, pvx, pvy, ph, amp, ei, ej, rest, fixed_idx, law, b, forcing,
            ax, ay, tx, ty, check, min_lam, pot):
    """Accelerations (ax, ay) at one stage; with ``check`` also each lane's smallest
    stretch and potential energy."""
    N, L = px.shape
    for n in range(N):
        for l in range(L):
            ax[n, l] = 0.0
            ay[n, l] = 0.0
    for e in range(ei.shape[0]):
        i = ei[e]
        j = ej[e]
        r0 = rest[e]
        for l in range(L):
            dx = px[j, l] - px[i, l]
            dy = py[j, l] - py[i, l]
            inv_d = 1.0 / math.sqrt(dx * dx + dy * dy)
            dist = (dx * dx + dy * dy) * inv_d
            lam = dist / r0
            inv_lam = r0 * inv_d
            mag = lam - inv_lam * inv_lam
            if law == 1:
                dvx = pvx[j, l] - pvx[i, l]
                dvy = pvy[j, l] - pvy[i, l]
                rate = (dvx * dx + dvy * dy) * inv_d
                mag += b * rate * rate * rate
            elif law == 3:
                dvx = pvx[j, l] - pvx[i, l]
                dvy = pvy[j, l] - pvy[i, l]
                s2 = dvx * dvx + dvy * dvy
                mag += b * s2 * math.sqrt(s2)
            fx = mag * dx * inv_d
            fy = mag * dy * inv_d
            if law == 2:
                dvx = pvx[j, l] - pvx[i, l]
                dvy = pvy[j, l] - pvy[i, l]
                s2 = dvx * dvx + dvy * dvy
                fx += b * s2 * dvx
                fy += b * s2 * dvy
            tx[l] = fx
            ty[l] = fy
            if check:
                min_lam[l] = min(min_lam[l], lam)  # NaN shows up in pot instead
                pot[l] += r0 * (0.5 * lam * lam + inv_lam - 1.5)
        for l in range(L):
            ax[i, l] += tx[l]
            ay[i, l] += ty[l]
        for l in range(L):
            ax[j, l] -= tx[l]
            ay[j, l] -= ty[l]
    if forcing:
        for l in range(L):
            tx[l] = amp[l] * math.sin(ph[l])
        for n in range(N):
            for l in range(L):
                x = px[n, l]
                y = py[n, l]
                inv_r = 1.0 / math.sqrt(max(x * x + y * y, 1e-300))
                ax[n, l] += tx[l] * x * inv_r
                ay[n, l] += tx[l] * y * inv_r
    for k in range(fixed_idx.shape[0]):
        for l in range(L):
            ax[fixed_idx[k], l] = 0.0
            ay[fixed_idx[k], l] = 0.0


@njit(cache=True, nogil=True)
def _run_chunk(X, Y, VX, VY, phase, step, status, fail_step, energy_ref, amp, omega,
               b0, L, n_steps, h, ei, ej, rest, fixed_idx, law, b, forcing,
               ta, tb, tc, min_stretch, max_growth, every, rec, RX, RY, RVX, RVY, RE, RP):
    N = X.shape[0]
    S = tb.shape[0]
    cx = np.empty((N, L)); cy = np.empty((N, L)); cvx = np.empty((N, L)); cvy = np.empty((N, L))
    for n in range(N):
        for l in range(L):
            cx[n, l] = X[n, b0 + l]; cy[n, l] = Y[n, b0 + l]
            cvx[n, l] = VX[n, b0 + l]; cvy[n, l] = VY[n, b0 + l]
    px = cx.copy(); py = cy.copy(); pvx = cvx.copy(); pvy = cvy.copy()
    sx = np.empty((N, L)); sy = np.empty((N, L))
    kvx = np.empty((S, N, L)); kvy = np.empty((S, N, L))
    kax = np.empty((S, N, L)); kay = np.empty((S, N, L))
    tx = np.empty(L); ty = np.empty(L)
    min_lam = np.empty(L); pot = np.empty(L); sph = np.empty(L)
    ph = np.empty(L); prev_ph = np.empty(L); last_e = np.zeros(L)
    alive = np.empty(L, np.bool_)
    n_alive = 0
    for l in range(L):
        ph[l] = phase[b0 + l]
        prev_ph[l] = ph[l]
        alive[l] = status[b0 + l] == 0
        n_alive += alive[l]

    for s in range(n_steps + 1):
        # Stage 1 of every explicit method sits at the current state: its force pass
        # also checks that state, so the check costs almost nothing.
        for l in range(L):
            min_lam[l] = np.inf
            pot[l] = 0.0
        _forces(cx, cy, cvx, cvy, ph, amp[b0:b0 + L], ei, ej, rest, fixed_idx, law, b, forcing,
                kax[0], kay[0], tx, ty, True, min_lam, pot)
        for l in range(L):
            tx[l] = 0.0
        for n in range(N):
            for l in range(L):
                tx[l] += 0.5 * (cvx[n, l] * cvx[n, l] + cvy[n, l] * cvy[n, l])
        for l in range(L):
            if not alive[l]:
                continue
            energy = tx[l] + pot[l]
            code = 0
            if not (math.isfinite(energy) and math.isfinite(min_lam[l])):
                code = 1
            elif min_lam[l] < min_stretch:
                code = 2
            elif energy - energy_ref[b0 + l] > max_growth:
                code = 3
            if code == 0:
                last_e[l] = energy
                continue
            alive[l] = False
            n_alive -= 1
            status[b0 + l] = code
            fail_step[b0 + l] = step[b0 + l]
            if s > 0:
                # Keep the last good state: the one before the substep that broke it.
                for n in range(N):
                    cx[n, l] = px[n, l]; cy[n, l] = py[n, l]
                    cvx[n, l] = pvx[n, l]; cvy[n, l] = pvy[n, l]
                ph[l] = prev_ph[l]
                step[b0 + l] -= 1
        if s > 0 and s % every == 0:
            m = s // every - 1
            for n in range(N):
                for l in range(L):
                    if rec[0]:
                        RX[m, n, b0 + l] = cx[n, l]; RY[m, n, b0 + l] = cy[n, l]
                    if rec[1]:
                        RVX[m, n, b0 + l] = cvx[n, l]; RVY[m, n, b0 + l] = cvy[n, l]
            for l in range(L):
                if rec[2]:
                    RE[m, b0 + l] = last_e[l]
                if rec[3]:
                    RP[m, b0 + l] = ph[l]
        if s == n_steps:
            break
        if n_alive == 0:
            continue

        for n in range(N):
            for l in range(L):
                kvx[0, n, l] = cvx[n, l]; kvy[0, n, l] = cvy[n, l]
        for st in range(1, S):
            for n in range(N):
                for l in range(L):
                    sx[n, l] = cx[n, l]; sy[n, l] = cy[n, l]
                    kvx[st, n, l] = cvx[n, l]; kvy[st, n, l] = cvy[n, l]
            for k in range(st):
                w = h * ta[st, k]
                if w == 0.0:
                    continue
                for n in range(N):
                    for l in range(L):
                        sx[n, l] += w * kvx[k, n, l]; sy[n, l] += w * kvy[k, n, l]
                        kvx[st, n, l] += w * kax[k, n, l]; kvy[st, n, l] += w * kay[k, n, l]
            for l in range(L):
                sph[l] = ph[l] + tc[st] * h * omega[b0 + l]
            _forces(sx, sy, kvx[st], kvy[st], sph, amp[b0:b0 + L], ei, ej, rest, fixed_idx, law, b,
                    forcing, kax[st], kay[st], tx, ty, False, min_lam, pot)

        # The new state goes into the buffers of the previous one, then the two swap.
        for n in range(N):
            for l in range(L):
                px[n, l] = cx[n, l]; py[n, l] = cy[n, l]
                pvx[n, l] = cvx[n, l]; pvy[n, l] = cvy[n, l]
        for k in range(S):
            w = h * tb[k]
            if w == 0.0:
                continue
            for n in range(N):
                for l in range(L):
                    px[n, l] += w * kvx[k, n, l]; py[n, l] += w * kvy[k, n, l]
                    pvx[n, l] += w * kax[k, n, l]; pvy[n, l] += w * kay[k, n, l]
        for l in range(L):
            prev_ph[l] = ph[l]
            if alive[l]:
                p = ph[l] + h * omega[b0 + l]
                ph[l] = p - TWO_PI if p >= TWO_PI else p
                step[b0 + l] += 1
            else:
                for n in range(N):
                    px[n, l] = cx[n, l]; py[n, l] = cy[n, l]
                    pvx[n, l] = cvx[n, l]; pvy[n, l] = cvy[n, l]
        cx, px = px, cx
        cy, py = py, cy
        cvx, pvx = pvx, cvx
        cvy, pvy = pvy, cvy

    for n in range(N):
        for l in range(L):
            X[n, b0 + l] = cx[n, l]; Y[n, b0 + l] = cy[n, l]
            VX[n, b0 + l] = cvx[n, l]; VY[n, b0 + l] = cvy[n, l]
    for l in range(L):
        phase[b0 + l] = ph[l]


@njit(cache=True, parallel=True)
def _run(X, Y, VX, VY, phase, step, status, fail_step, energy_ref, amp, omega, n_steps, h,
         ei, ej, rest, fixed_idx, law, b, forcing, ta, tb, tc, min_stretch, max_growth,
         every, rec, RX, RY, RVX, RVY, RE, RP, chunk):
    B = X.shape[1]
    n_chunks = (B + chunk - 1) // chunk
    for c in prange(n_chunks):
        b0 = c * chunk
        L = min(chunk, B - b0)
        _run_chunk(X, Y, VX, VY, phase, step, status, fail_step, energy_ref, amp, omega,
                   b0, L, n_steps, h, ei, ej, rest, fixed_idx, law, b, forcing,
                   ta, tb, tc, min_stretch, max_growth, every, rec, RX, RY, RVX, RVY, RE, RP)


class NumbaKernel(Kernel):
    """Parallel over chunks of the batch; ``chunk`` members share one thread's loop."""

    backend = "numba"

    def __init__(self, scene, chunk: int = CHUNK):
        super().__init__(scene)
        if not (isinstance(chunk, int) and chunk >= 1):
            raise ValueError(f"chunk={chunk!r} must be an integer >= 1")
        self.chunk = chunk
        net = self.network
        self._ei = np.ascontiguousarray(net.edges[:, 0])
        self._ej = np.ascontiguousarray(net.edges[:, 1])
        self._rest = np.ascontiguousarray(net.rest_lengths, dtype=float)
        self._fixed = np.flatnonzero(net.fixed).astype(np.int64)
        self._law = LAW_CODES[scene.damping]
        tab = self.tableau
        self._tab = (np.ascontiguousarray(tab.a), np.ascontiguousarray(tab.b), np.ascontiguousarray(tab.c))
        self._max_growth = scene.stability.max_energy_growth * int((~net.fixed).sum())

    def _advance(self, st, n_steps, a, omega, record):
        sc = self.scene
        B = st.batch_size
        lanes = [np.ascontiguousarray(arr[..., k].T) for arr in (st.positions, st.velocities) for k in (0, 1)]
        T = n_steps // sc.record_every if record else 0
        N = self.network.n_masses
        rec = np.array([name in record for name in ("positions", "velocities", "energy", "phase")])
        big = lambda on: np.empty((T, N, B) if on else (0, 0, 0))
        RX, RY = big(rec[REC_POS]), big(rec[REC_POS])
        RVX, RVY = big(rec[REC_VEL]), big(rec[REC_VEL])
        RE = np.empty((T, B) if rec[REC_ENERGY] else (0, 0))
        RP = np.empty((T, B) if rec[REC_PHASE] else (0, 0))
        _run(*lanes, st.phase, st.step, st.status, st.fail_step, st.energy_ref,
             np.ascontiguousarray(a), np.ascontiguousarray(omega), n_steps, sc.dt,
             self._ei, self._ej, self._rest, self._fixed, self._law, float(sc.b), bool(sc.forcing),
             *self._tab, sc.stability.min_stretch, self._max_growth, sc.record_every, rec,
             RX, RY, RVX, RVY, RE, RP, self.chunk)
        X, Y, VX, VY = lanes
        st.positions[...] = np.stack([X.T, Y.T], axis=-1)
        st.velocities[...] = np.stack([VX.T, VY.T], axis=-1)
        if rec[REC_POS]:
            record["positions"][...] = np.stack([RX, RY], axis=-1).transpose(2, 0, 1, 3)
        if rec[REC_VEL]:
            record["velocities"][...] = np.stack([RVX, RVY], axis=-1).transpose(2, 0, 1, 3)
        if rec[REC_ENERGY]:
            record["energy"][...] = RE.T
        if rec[REC_PHASE]:
            record["phase"][...] = RP.T
