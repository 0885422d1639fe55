"""The numba CPU kernel: the reference algorithm with the batch as the innermost axis.

A chunk of L members is held as one array q of shape (4, N, L): x, y, vx, vy of every
mass, the members contiguous. Every per-spring operation then runs over L contiguous
members and vectorises. A Runge-Kutta stage keeps its state (4, N, L) and its
accelerations (2, N, L); the tableau combinations are flat loops over them. The batch is
cut into chunks run on parallel threads, each keeping its state in cache for all n
substeps of a call, so Python is crossed once per call. A single member (L = 1) has no
batch to vectorise over: its springs vectorise over springs instead.

Spring force on mass i, with d = x_j − x_i, Δ = |d|, δ the rest length and λ = Δ/δ:
(λ − 1/λ²) d/Δ = (1/δ − δ²/Δ³) d, so one 1/√(d·d) per spring is all the spring needs.
Everything the scene switches off is skipped: the damping law is a compile-time constant
(0 none, 1 axial, 2 relative, 3 paper-eq7, and 4 for none with a partitioned tableau; one
compiled kernel each), and the forcing and each record are branches outside the loops.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import literally, njit

from ...scene import RECORDABLE
from ..front import Kernel
from ...physics.stability import MIN_STEP_FRACTION, OK, STEP_SIZE, failure_code, twice_signed_area
from ...physics.step_control import step_factor

TWO_PI = 2.0 * math.pi
# The "law" of an undamped run with a partitioned tableau (velocity Verlet): the forces of
# law 0, and the partitioned combinations compiled in. A runtime branch between the two
# kinds of combination in the stage loop cost a single member 8 %.
PARTITIONED = 4

# error_model="numpy": a zero-length spring gives inf/NaN (caught by the check) instead of
# raising, and it keeps the division branch-free so the loops vectorise.
_jit = dict(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})


def _noalias_option() -> dict:
    """``noalias=True`` where this numba can take it.

    Without it LLVM cannot know that the state and its derivative are different arrays,
    and guards the vector loop over members with some fifteen run-time overlap checks,
    paid once per spring: a third of the spring pass for a chunk of 32 members. numba has the
    flag (its parallel backend sets it) but does not expose it to ``@njit``; this maps it.
    A numba without it runs the same code, only slower.
    """
    try:
        from numba.core import cpu, options

        if not hasattr(cpu.CPUTargetOptions, "noalias"):
            cpu.CPUTargetOptions.noalias = options.TargetOptions.Mapping("noalias")
        return {"noalias": True}
    except (ImportError, AttributeError):
        return {}


@njit(inline="always", **_jit)
def _spring(law, q, i, j, l, ir0, r02, b):
    """Force (fx, fy) of one spring on its first mass i, with d·d and 1/Δ for the check.
    ``law`` (0 none, 1 axial, 2 relative, 3 paper-eq7) is a compile-time constant (see
    ``_run_chunks``): only its branch is built."""
    dx = q[0, j, l] - q[0, i, l]
    dy = q[1, j, l] - q[1, i, l]
    d2 = dx * dx + dy * dy
    inv_d = 1.0 / math.sqrt(d2)
    c = ir0 - r02 * inv_d * inv_d * inv_d
    if law == 1:
        rate = ((q[2, j, l] - q[2, i, l]) * dx + (q[3, j, l] - q[3, i, l]) * dy) * inv_d  # dΔ/dt
        return (c + b * rate * rate * rate * inv_d) * dx, (c + b * rate * rate * rate * inv_d) * dy, d2, inv_d
    if law == 2:
        dvx = q[2, j, l] - q[2, i, l]
        dvy = q[3, j, l] - q[3, i, l]
        w = b * (dvx * dvx + dvy * dvy)
        return c * dx + w * dvx, c * dy + w * dvy, d2, inv_d
    if law == 3:
        dvx = q[2, j, l] - q[2, i, l]
        dvy = q[3, j, l] - q[3, i, l]
        s2 = dvx * dvx + dvy * dvy
        c += b * s2 * math.sqrt(s2) * inv_d
    return c * dx, c * dy, d2, inv_d


@njit(inline="always", **_jit)
def _stretch_energy(d2, inv_d, r0, ir0):
    """Stretch λ of a spring and its energy δ (λ²/2 + 1/λ − 3/2)."""
    lam = d2 * inv_d * ir0
    return lam, r0 * (0.5 * lam * lam + r0 * inv_d - 1.5)


@njit(inline="always", **_jit)
def _checked(d2, inv_d, r0, ir0, min_lam, pot):
    """Smallest stretch so far and the potential energy with this spring added."""
    lam, u = _stretch_energy(d2, inv_d, r0, ir0)
    return min(min_lam, lam), pot + u


@njit(inline="always", **_jit)
def _radial(q, n, l, s):
    """Radial forcing s ĉ on mass n of member l."""
    x = q[0, n, l]
    y = q[1, n, l]
    g = s / math.sqrt(max(x * x + y * y, 1e-300))
    return g * x, g * y


@njit(**_jit, **_noalias_option())
def _derivative(law, check, q, acc, ph, amp, ei, ej, rest, irest, fixed_idx, b, forcing, min_lam, pot,
                sin_amp, springs):
    """Accelerations acc (2, N, L) at state q (4, N, L) and forcing phases ph (L,); with
    ``check`` also each member's smallest stretch and potential energy. ``law`` and
    ``check`` are compile-time constants, so no branch on them sits in the loops.
    ``sin_amp`` (L,) and ``springs`` (4, E) are scratch space. No array written here may
    share memory with another argument (compiled with noalias)."""
    _, N, L = q.shape
    # The forcing starts the accelerations (one pass over the masses instead of a zero
    # fill and a forcing pass). With one member, loops over members would cost a
    # vector-loop set-up per mass.
    for l in range(L):
        sin_amp[l] = amp[l] * math.sin(ph[l]) if forcing else 0.0
    if L == 1:
        if forcing:
            for n in range(N):
                acc[0, n, 0], acc[1, n, 0] = _radial(q, n, 0, sin_amp[0])
        else:
            for n in range(N):
                acc[0, n, 0] = 0.0
                acc[1, n, 0] = 0.0
    else:
        if forcing:
            for n in range(N):
                for l in range(L):
                    acc[0, n, l], acc[1, n, l] = _radial(q, n, l, sin_amp[l])
        else:
            for c in range(2):
                for n in range(N):
                    for l in range(L):
                        acc[c, n, l] = 0.0
    if L == 1:
        # One member: the springs vectorise over springs instead (gathers), the forces
        # parked in ``springs`` and added to the masses in a second, serial pass.
        E = ei.shape[0]
        for e in range(E):
            r0 = rest[e]
            ir0 = irest[e]
            fx, fy, d2, inv_d = _spring(law, q, ei[e], ej[e], 0, ir0, r0 * r0, b)
            springs[0, e] = fx
            springs[1, e] = fy
            if check:
                springs[2, e], springs[3, e] = _stretch_energy(d2, inv_d, r0, ir0)
        for e in range(E):
            i = ei[e]
            j = ej[e]
            acc[0, i, 0] += springs[0, e]
            acc[1, i, 0] += springs[1, e]
            acc[0, j, 0] -= springs[0, e]
            acc[1, j, 0] -= springs[1, e]
        if check:
            for e in range(E):
                min_lam[0] = min(min_lam[0], springs[2, e])
                pot[0] += springs[3, e]
    else:
        for e in range(ei.shape[0]):
            i = ei[e]
            j = ej[e]
            r0 = rest[e]
            ir0 = irest[e]
            r02 = r0 * r0
            for l in range(L):
                fx, fy, d2, inv_d = _spring(law, q, i, j, l, ir0, r02, b)
                if check:
                    min_lam[l], pot[l] = _checked(d2, inv_d, r0, ir0, min_lam[l], pot[l])
                acc[0, i, l] += fx
                acc[1, i, l] += fy
                acc[0, j, l] -= fx
                acc[1, j, l] -= fy
    for m in range(fixed_idx.shape[0]):
        for l in range(L):
            acc[0, fixed_idx[m], l] = 0.0
            acc[1, fixed_idx[m], l] = 0.0


@njit(inline="always", **_jit)
def _combine(out, base, flat_states, flat_acc, w, row, n_terms, h):
    """out = base + h Σ_{r < n_terms} w[row, r] (v_r, a_r), v_r the velocities of stage
    state r (state 0 is base itself) and a_r its accelerations; the copy fused with the
    first term. The derivative of a position is the stage's own velocity, so it is read
    where it is instead of being copied into a derivative array. The weights come as a
    whole table and a row: a row view per call would cost a reference count, which a
    single member notices."""
    half = out.shape[0] // 2
    fresh = True
    for r in range(n_terms):
        c = h * w[row, r]
        if c == 0.0:
            continue
        v = base if r == 0 else flat_states[r]
        a = flat_acc[r]
        if fresh:
            for z in range(half):
                out[z] = base[z] + c * v[half + z]
                out[half + z] = base[half + z] + c * a[z]
            fresh = False
        else:
            for z in range(half):
                out[z] += c * v[half + z]
                out[half + z] += c * a[z]
    if fresh:
        for z in range(out.shape[0]):
            out[z] = base[z]


@njit(inline="always", **_jit)
def _combine_partitioned(out, base, flat_states, flat_acc, wv, wx, row, n_terms, own, h):
    """_combine for a partitioned method: velocities weighted by wv, positions by wx, which
    may weight ``own`` velocities, those of out itself (index n_terms): they are made
    first. Kept apart from _combine: one function with both branches vectorised worse."""
    half = out.shape[0] // 2
    for z in range(half):
        out[half + z] = base[half + z]
    for r in range(n_terms):
        c = h * wv[row, r]
        if c != 0.0:
            a = flat_acc[r]
            for z in range(half):
                out[half + z] += c * a[z]
    for z in range(half):
        out[z] = base[z]
    for r in range(n_terms + own):
        c = h * wx[row, r]
        if c != 0.0:
            u = out if r == n_terms else (base if r == 0 else flat_states[r])
            for z in range(half):
                out[z] += c * u[half + z]


@njit(inline="always", **_jit)
def _combine_any(out, base, flat_states, flat_acc, partitioned, wv, wx, row, n_terms, own, h):
    if partitioned:
        _combine_partitioned(out, base, flat_states, flat_acc, wv, wx, row, n_terms, own, h)
    else:
        _combine(out, base, flat_states, flat_acc, wv, row, n_terms, h)


@njit(**_jit, **_noalias_option())
def _combine_lanes(out, base, states, accs, wv, wx, row, n_terms, own, h):
    """_combine with a step h[l] of its own for every member l, on (4, N, L) arrays
    (written for any tableau, partitioned or not). Compiled apart with noalias: out is
    a stage of ``states`` but never one that is read through it (the loops over members
    would otherwise carry run-time overlap checks, costly for short chunks)."""
    _, N, L = out.shape
    for c in range(2):
        for n in range(N):
            for l in range(L):
                out[2 + c, n, l] = base[2 + c, n, l]
                out[c, n, l] = base[c, n, l]
    for r in range(n_terms):
        if wv[row, r] != 0.0:
            for c in range(2):
                for n in range(N):
                    for l in range(L):
                        out[2 + c, n, l] += h[l] * wv[row, r] * accs[r, c, n, l]
    for r in range(n_terms + own):
        if wx[row, r] != 0.0:
            v = out if r == n_terms else (base if r == 0 else states[r])
            for c in range(2):
                for n in range(N):
                    for l in range(L):
                        out[c, n, l] += h[l] * wx[row, r] * v[2 + c, n, l]


@njit(inline="always", **_jit)
def _stage_phase(ph, c, h, omega):
    """The forcing phase at stage time c·h, wrapped like the state's phase (so an FSAL
    stage sees exactly the new state's phase)."""
    p = ph + c * h * omega
    return p - TWO_PI if p >= TWO_PI else p


_failure_code = njit(inline="always", **_jit)(failure_code)
_twice_signed_area = njit(inline="always", **_jit)(twice_signed_area)


@njit(inline="always", **_jit)
def _failure(energy, min_lam, min_area, energy_ref, min_stretch, max_growth):
    return _failure_code(energy - energy_ref, min_lam, min_area, min_stretch, max_growth)


@njit(**_jit, **_noalias_option())
def _min_area(q, tri, min_area):
    """Smallest twice-signed area of the elements tri (3, T) of every member of state q
    (4, N, L) into min_area (L,); +inf with no elements (folding not detected)."""
    L = q.shape[2]
    for l in range(L):
        min_area[l] = np.inf
    if L == 1:
        for t in range(tri.shape[1]):
            i, j, k = tri[0, t], tri[1, t], tri[2, t]
            min_area[0] = min(min_area[0], _twice_signed_area(q[0, i, 0], q[1, i, 0], q[0, j, 0], q[1, j, 0],
                                                              q[0, k, 0], q[1, k, 0]))
    else:
        for t in range(tri.shape[1]):
            i, j, k = tri[0, t], tri[1, t], tri[2, t]
            for l in range(L):
                min_area[l] = min(min_area[l], _twice_signed_area(q[0, i, l], q[1, i, l], q[0, j, l], q[1, j, l],
                                                                  q[0, k, l], q[1, k, l]))


# The controller of the numpy reference, compiled: it is written to run on numbers too.
_step_factor = njit(inline="always", **_jit)(step_factor)


@njit(inline="always", **_jit)
def _kinetic(cur, flat_cur, kin):
    """Kinetic energy of every member of state cur (4, N, L) into kin (L,)."""
    _, N, L = cur.shape
    for l in range(L):
        kin[l] = 0.0
    if L == 1:
        flat_v = flat_cur[flat_cur.shape[0] // 2:]
        for z in range(flat_v.shape[0]):
            kin[0] += 0.5 * flat_v[z] * flat_v[z]
    else:
        for c in range(2, 4):
            for n in range(N):
                for l in range(L):
                    kin[l] += 0.5 * cur[c, n, l] * cur[c, n, l]


@njit(inline="always", **_jit)
def _store(rec, RQ, RE, RP, m, col, cur, l, energy, phase):
    """Sample m of member column col: lane l of cur, its energy and phase."""
    if rec[0]:
        RQ[m, 0:2, :, col] = cur[0:2, :, l]
    if rec[1]:
        RQ[m, 2:4, :, col] = cur[2:4, :, l]
    if rec[2]:
        RE[m, col] = energy
    if rec[3]:
        RP[m, col] = phase


@njit(inline="always", **_jit)
def _lane_buffers(L, E):
    """Per-member scratch of a chunk: kinetic energy, forcing amplitude term, spring
    forces (4, E) of a single member, smallest stretch, potential energy, stage phase,
    last good energy, smallest element area."""
    return (np.empty(L), np.empty(L), np.empty((4, E)), np.empty(L), np.empty(L), np.empty(L),
            np.zeros(L), np.empty(L))


@njit(inline="always", **_jit)
def _lanes(phase, amp, omega, status, b0, L):
    """The chunk's own copies of its members' phase, a′ and ω, and which are running."""
    return (phase[b0:b0 + L].copy(), amp[b0:b0 + L].copy(), omega[b0:b0 + L].copy(),
            status[b0:b0 + L] == OK)


@njit(**_jit)
def _run_chunk(law, state, drive, net, tableau, params, records, b0, L):
    """n substeps of the fixed step h for members b0..b0+L-1."""
    Q, phase, step, status, fail_step, energy_ref, rhs_evals, _ = state
    amp, omega = drive
    ei, ej, rest, irest, fixed_idx, tri = net
    wv, wx, tc, _, fsal, _ = tableau
    partitioned = law == PARTITIONED
    n_steps, h, b, forcing, min_stretch, max_growth, every, _, _, _, _ = params
    rec, RQ, RE, RP = records
    N = Q.shape[1]
    S = tc.shape[0]
    size = 4 * N * L
    cur = np.ascontiguousarray(Q[:, :, b0:b0 + L])
    prev = cur.copy()
    stages = np.empty((S, 4, N, L))  # stage states; stage 0 is cur itself
    acc = np.empty((S, 2, N, L))  # and their accelerations
    # Flat views made once: a reshape per use cost more than the loop it served for one member.
    flat_cur = cur.reshape(size)
    flat_prev = prev.reshape(size)
    flat_stages = stages.reshape((S, size))
    flat_acc = acc.reshape((S, size // 2))
    kin, scratch, springs, min_lam, pot, sph, last_e, min_area = _lane_buffers(L, ei.shape[0])
    ph, lane_amp, lane_omega, alive = _lanes(phase, amp, omega, status, b0, L)
    prev_ph = ph.copy()
    n_alive = alive.sum()

    for s in range(n_steps + 1):
        # Stage 1 of every explicit method sits at the current state: its force pass
        # also checks that state, so the check costs almost nothing. An FSAL method made
        # both in the last stage of its previous step.
        reuse = fsal and s > 0
        if reuse:
            flat_acc[0, :] = flat_acc[S - 1, :]
        else:
            for l in range(L):
                min_lam[l] = np.inf
                pot[l] = 0.0
            _derivative(law, True, cur, acc[0], ph, lane_amp, ei, ej, rest, irest, fixed_idx, b, forcing,
                        min_lam, pot, scratch, springs)
            _min_area(cur, tri, min_area)
        _kinetic(cur, flat_cur, kin)
        for l in range(L):
            if s == 0:
                # Members stopped in an earlier call hold their last good state: its energy
                # is what their samples repeat (a state that is bad from the start has none).
                e0 = kin[l] + pot[l]
                last_e[l] = e0 if math.isfinite(e0) else energy_ref[b0 + l]
            if not alive[l]:
                continue
            code = _failure(kin[l] + pot[l], min_lam[l], min_area[l], energy_ref[b0 + l], min_stretch, max_growth)
            if code == OK:
                last_e[l] = kin[l] + pot[l]
                continue
            alive[l] = False
            n_alive -= 1
            status[b0 + l] = code
            fail_step[b0 + l] = step[b0 + l]
            if s > 0:
                # Keep the last good state: the one before the substep that broke it.
                cur[:, :, l] = prev[:, :, l]
                ph[l] = prev_ph[l]
                step[b0 + l] -= 1
        if s > 0 and s % every == 0:
            for l in range(L):
                _store(rec, RQ, RE, RP, s // every - 1, b0 + l, cur, l, last_e[l], ph[l])
        if s == n_steps:
            break
        if n_alive == 0:
            continue

        for st in range(1, S):
            _combine_any(flat_stages[st], flat_cur, flat_stages, flat_acc, partitioned, wv, wx, st, st, 1, h)
            for l in range(L):
                sph[l] = _stage_phase(ph[l], tc[st], h, lane_omega[l])
            if fsal and st == S - 1:
                # The last stage sits at the new state: it checks it for the next step.
                for l in range(L):
                    min_lam[l] = np.inf
                    pot[l] = 0.0
                _derivative(law, True, stages[st], acc[st], sph, lane_amp, ei, ej, rest, irest, fixed_idx, b,
                            forcing, min_lam, pot, scratch, springs)
                _min_area(stages[st], tri, min_area)
            else:
                _derivative(law, False, stages[st], acc[st], sph, lane_amp, ei, ej, rest, irest, fixed_idx, b,
                            forcing, min_lam, pot, scratch, springs)

        # The new state goes into the buffer of the previous one, then the two swap.
        _combine_any(flat_prev, flat_cur, flat_stages, flat_acc, partitioned, wv, wx, S, S, 0, h)
        for l in range(L):
            prev_ph[l] = ph[l]
            if alive[l]:
                ph[l] = _stage_phase(ph[l], 1.0, h, lane_omega[l])
                step[b0 + l] += 1
                rhs_evals[b0 + l] += S - reuse
            else:
                prev[:, :, l] = cur[:, :, l]
        cur, prev = prev, cur
        flat_cur, flat_prev = flat_prev, flat_cur

    Q[:, :, b0:b0 + L] = cur
    phase[b0:b0 + L] = ph


@njit(**_jit, **_noalias_option())
def _error_norms(errsum, err, cur, trial, stages, acc, te, h, rtol, atol):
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
            q = e[z] / (atol + rtol * max(abs(y0[z]), abs(y1[z])))
            total += q * q
        errsum[0] = total
    else:
        for q in range(4 * N):
            for l in range(L):
                z = q * L + l
                u = e[z] / (atol + rtol * max(abs(y0[z]), abs(y1[z])))
                errsum[l] += u * u


@njit(**_jit, **_noalias_option())
def _move_lanes(cur, trial, kept, acc0, acc_last, take, back, landed):
    """The state moves of one adaptive pass, for the whole chunk: an accepted member takes
    its trial state and its last stage's accelerations (FSAL), a stopped one returns to
    its kept state, and one that completed an interval keeps its new state."""
    _, N, L = cur.shape
    for c in range(4):
        for n in range(N):
            for l in range(L):
                y = cur[c, n, l]
                if take[l]:
                    y = trial[c, n, l]
                elif back[l]:
                    y = kept[c, n, l]
                cur[c, n, l] = y
                if landed[l]:
                    kept[c, n, l] = y
    for c in range(2):
        for n in range(N):
            for l in range(L):
                if take[l]:
                    acc0[c, n, l] = acc_last[c, n, l]


@njit(**_jit)
def _run_chunk_adaptive(law, state, drive, net, tableau, params, records, b0, L):
    """n intervals dt for members b0..b0+L-1, each member with steps of its own.

    The algorithm of the numpy reference (``NumpyKernel._run_adaptive``): every pass is
    one trial step of every member still inside its n intervals (a finished or stopped
    member rides along with h = 0). The tableau is FSAL, so the last stage's force pass
    also checks the trial state. The decisions are taken member by member; the state
    moves they imply are then made for the whole chunk in loops over members, and a
    single member combines its stages with the flat loops of the fixed-step kernel.
    """
    Q, phase, step, status, fail_step, energy_ref, rhs_evals, step_size = state
    amp, omega = drive
    ei, ej, rest, irest, fixed_idx, tri = net
    wv, wx, tc, te, _, exponent = tableau
    partitioned = law == PARTITIONED
    n_steps, dt, b, forcing, min_stretch, max_growth, every, _, _, rtol, atol = params
    rec, RQ, RE, RP = records
    N = Q.shape[1]
    S = tc.shape[0]
    size = 4 * N * L
    cur = np.ascontiguousarray(Q[:, :, b0:b0 + L])
    kept = cur.copy()  # the state at the end of the last whole interval
    trial = np.empty_like(cur)
    err = np.empty_like(cur)
    stages = np.empty((S, 4, N, L))
    acc = np.empty((S, 2, N, L))
    flat_cur = cur.reshape(size)
    flat_trial = trial.reshape(size)
    flat_stages = stages.reshape((S, size))
    flat_acc = acc.reshape((S, size // 2))
    kin, scratch, springs, min_lam, pot, sph, last_e, min_area = _lane_buffers(L, ei.shape[0])
    ph, lane_amp, lane_omega, alive = _lanes(phase, amp, omega, status, b0, L)
    errsum = np.empty(L)
    kept_ph = ph.copy()
    h = step_size[b0:b0 + L].copy()
    hi = np.zeros(L)
    tau = np.zeros(L)
    done = np.zeros(L, np.int64)
    lands = np.zeros(L, np.bool_)
    take = np.zeros(L, np.bool_)  # this pass: the trial state is accepted
    back = np.zeros(L, np.bool_)  # this pass: the member stops at its kept state
    landed = np.zeros(L, np.bool_)  # this pass: an interval is complete
    h_min = MIN_STEP_FRACTION * dt

    for l in range(L):
        min_lam[l] = np.inf
        pot[l] = 0.0
    _derivative(law, True, cur, acc[0], ph, lane_amp, ei, ej, rest, irest, fixed_idx, b, forcing,
                min_lam, pot, scratch, springs)
    _min_area(cur, tri, min_area)
    _kinetic(cur, flat_cur, kin)
    for l in range(L):
        e0 = kin[l] + pot[l]
        last_e[l] = e0 if math.isfinite(e0) else energy_ref[b0 + l]
        if alive[l]:
            code = _failure(e0, min_lam[l], min_area[l], energy_ref[b0 + l], min_stretch, max_growth)
            if code != OK:
                alive[l] = False
                status[b0 + l] = code
                fail_step[b0 + l] = step[b0 + l]
            else:
                rhs_evals[b0 + l] += 1
    kept_e = last_e.copy()

    while True:
        n_active = 0
        for l in range(L):
            hi[l] = 0.0
            if alive[l] and done[l] < n_steps:
                rem = dt - tau[l]
                # A remainder within rounding of the step is taken whole: no sliver step.
                lands[l] = h[l] >= rem * (1.0 - 1e-12)
                hi[l] = rem if lands[l] else h[l]
                n_active += 1
        if n_active == 0:
            break
        for st in range(1, S):
            if L == 1:
                _combine_any(flat_stages[st], flat_cur, flat_stages, flat_acc, partitioned, wv, wx, st, st, 1, hi[0])
            else:
                _combine_lanes(stages[st], cur, stages, acc, wv, wx, st, st, 1, hi)
            for l in range(L):
                sph[l] = _stage_phase(ph[l], tc[st], hi[l], lane_omega[l])
            if st == S - 1:
                for l in range(L):
                    min_lam[l] = np.inf
                    pot[l] = 0.0
                _derivative(law, True, stages[st], acc[st], sph, lane_amp, ei, ej, rest, irest, fixed_idx, b,
                            forcing, min_lam, pot, scratch, springs)
                _min_area(stages[st], tri, min_area)
            else:
                _derivative(law, False, stages[st], acc[st], sph, lane_amp, ei, ej, rest, irest, fixed_idx, b,
                            forcing, min_lam, pot, scratch, springs)
        if L == 1:
            _combine_any(flat_trial, flat_cur, flat_stages, flat_acc, partitioned, wv, wx, S, S, 0, hi[0])
        else:
            _combine_lanes(trial, cur, stages, acc, wv, wx, S, S, 0, hi)
        _error_norms(errsum, err, cur, trial, stages, acc, te, hi, rtol, atol)
        _kinetic(trial, flat_trial, kin)
        for l in range(L):
            take[l] = False
            back[l] = False
            landed[l] = False
            if hi[l] == 0.0:
                continue
            rhs_evals[b0 + l] += S - 1
            e = math.sqrt(errsum[l] / (4 * N))
            if not math.isfinite(e):
                e = np.inf
            ok = e <= 1.0
            factor = _step_factor(e, exponent)
            h_new = hi[l] * (factor if ok else min(factor, 1.0))
            # After a comfortable landing keep the step the interval's end clipped.
            h[l] = max(h[l], h_new) if (ok and lands[l] and factor >= 1.0) else h_new
            if not ok:
                if h[l] >= h_min:
                    continue
                code = STEP_SIZE
            else:
                code = _failure(kin[l] + pot[l], min_lam[l], min_area[l], energy_ref[b0 + l], min_stretch, max_growth)
            if code != OK:
                # Stop at the end of the last whole interval.
                alive[l] = False
                back[l] = True
                status[b0 + l] = code
                fail_step[b0 + l] = step[b0 + l] + 1
                ph[l] = kept_ph[l]
                last_e[l] = kept_e[l]
                continue
            take[l] = True
            ph[l] = _stage_phase(ph[l], 1.0, hi[l], lane_omega[l])
            last_e[l] = kin[l] + pot[l]
            tau[l] += hi[l]
            if lands[l]:
                landed[l] = True
                tau[l] = 0.0
                done[l] += 1
                step[b0 + l] += 1
                kept_ph[l] = ph[l]
                kept_e[l] = last_e[l]
        _move_lanes(cur, trial, kept, acc[0], acc[S - 1], take, back, landed)
        for l in range(L):
            if landed[l] and done[l] % every == 0:
                _store(rec, RQ, RE, RP, done[l] // every - 1, b0 + l, cur, l, last_e[l], ph[l])
    # A stopped member repeats its frozen state (and its energy) from then on.
    for l in range(L):
        for m in range(done[l] // every, n_steps // every):
            _store(rec, RQ, RE, RP, m, b0 + l, cur, l, last_e[l], ph[l])
    Q[:, :, b0:b0 + L] = cur
    phase[b0:b0 + L] = ph
    step_size[b0:b0 + L] = h


@njit(**_jit)
def _run_chunks(law, state, drive, net, tableau, params, records, first, last):
    """Chunks first..last-1 of the batch, one after the other (one thread's share).

    state = (Q, phase, step, status, fail_step, energy_ref, rhs_evals, step_size),
    drive = (amp, omega), net = (ei, ej, rest, irest, fixed_idx, elements (3, T)), tableau = (a over b,
    a_x over b_x, c, b_err, fsal, error exponent), params = (n_steps, h, b′, forcing,
    min_stretch, max_growth, record_every, chunk, adaptive, rtol, atol), records = (rec,
    RQ, RE, RP).
    """
    # One compiled (and cached) kernel per damping law: the law becomes a constant.
    literally(law)
    chunk, adaptive = params[7], params[8]
    B = state[0].shape[2]
    for c in range(first, last):
        b0 = c * chunk
        if adaptive:
            _run_chunk_adaptive(law, state, drive, net, tableau, params, records, b0, min(chunk, B - b0))
        else:
            _run_chunk(law, state, drive, net, tableau, params, records, b0, min(chunk, B - b0))


# One entry point per damping law, each passing its law as a constant: the literal is then
# resolved once, when numba compiles the entry point, instead of at every call from Python
# (where ``literally`` goes through the compiler's dispatch, ~15 ms a call).
@njit(**_jit)
def _run_none(state, drive, net, tableau, params, records, first, last):
    _run_chunks(0, state, drive, net, tableau, params, records, first, last)


@njit(**_jit)
def _run_axial(state, drive, net, tableau, params, records, first, last):
    _run_chunks(1, state, drive, net, tableau, params, records, first, last)


@njit(**_jit)
def _run_relative(state, drive, net, tableau, params, records, first, last):
    _run_chunks(2, state, drive, net, tableau, params, records, first, last)


@njit(**_jit)
def _run_paper_eq7(state, drive, net, tableau, params, records, first, last):
    _run_chunks(3, state, drive, net, tableau, params, records, first, last)


@njit(**_jit)
def _run_partitioned(state, drive, net, tableau, params, records, first, last):
    _run_chunks(PARTITIONED, state, drive, net, tableau, params, records, first, last)


RUNNERS = {"none": _run_none, "axial": _run_axial, "relative": _run_relative, "paper-eq7": _run_paper_eq7,
           "none, partitioned": _run_partitioned}


def matching_order(edges: np.ndarray) -> np.ndarray:
    """An order of the springs in which consecutive ones share no mass.

    Each spring adds its force to both of its masses; when the next spring touches one of
    them, its update must wait for the previous store (a dependency through memory of
    ~10 cycles). Grouping the springs into matchings (a greedy edge colouring) takes these
    chains out of the loop. Returns the permutation of the spring indices.
    """
    used: dict[int, set[int]] = {}
    colour = np.empty(len(edges), dtype=np.int64)
    for e, (i, j) in enumerate(edges):
        taken = used.setdefault(int(i), set()) | used.setdefault(int(j), set())
        c = next(c for c in range(len(edges) + 1) if c not in taken)
        colour[e] = c
        used[int(i)].add(c)
        used[int(j)].add(c)
    return np.lexsort((edges[:, 1], edges[:, 0], colour))


_POOLS: dict[int, ThreadPoolExecutor] = {}


def _pool(workers: int) -> ThreadPoolExecutor:
    if workers not in _POOLS:
        _POOLS[workers] = ThreadPoolExecutor(workers, thread_name_prefix="drop_env-kernel")
    return _POOLS[workers]


# A chunk's state, stages and accelerations should stay in one core's L2 cache (2 MiB on
# the machine benchmarks/bench_scaling.py measured): past it, chunks of 32 members cost up
# to 46 % more per spring than chunks of 16 or 8 (docs/PERFORMANCE.md, Scaling).
L2_BYTES = 2 * 2**20


def default_chunk(n_masses: int, stages: int) -> int:
    """The widest of 32, 16 and 8 members whose working set fits the cache budget; the
    budget doubles as the chunk halves, as measured (32 members up to N ≈ 290 masses for
    RK4, 16 up to N ≈ 1,200, then 8: narrower chunks spread each vector loop's set-up
    over fewer members)."""
    per_member = 8 * n_masses * (4 * (stages + 1) + 2 * stages)
    for chunk, budget in ((32, L2_BYTES), (16, 2 * L2_BYTES)):
        if per_member * chunk <= budget:
            return chunk
    return 8


def _chunk_size(batch: int, threads: int, cap: int) -> int:
    """Members per chunk: every thread busy, but no chunk wider than ``cap``. A thread
    with fewer than 4 members runs them one by one: the single-member path (loops over
    springs) beats vector loops over 2 or 3 members."""
    share = -(-batch // threads)
    return 1 if share < 4 else min(cap, share)


class NumbaKernel(Kernel):
    """Parallel over chunks of at most ``chunk`` members (default: sized to the cache,
    :func:`default_chunk`) on ``threads`` threads (default: every core numba sees,
    ``numba.get_num_threads()`` at each call).

    The threads are Python threads running nogil numba code on disjoint chunks; numba's
    prange would not keep the damping law a compile-time constant (``literally``).
    """

    backend = "numba"

    def __init__(self, scene, chunk: int | None = None, threads: int | None = None):
        super().__init__(scene)
        if chunk is None:
            chunk = default_chunk(self.network.n_masses, self.tableau.stages)
        if not (isinstance(chunk, int) and chunk >= 1):
            raise ValueError(f"chunk={chunk!r} must be an integer >= 1 or None (sized to the cache)")
        if threads is not None and not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads={threads!r} must be an integer >= 1 or None (all cores)")
        self.chunk = chunk
        self.threads = threads
        net = self.network
        order = matching_order(net.edges)
        # Unsigned indices: numba then skips the negative-index wraparound, which would
        # otherwise stop the spring loop from vectorising.
        # Fresh writeable copies: numba types read-only arrays apart, and an array that is
        # read-only here but writeable after unpickling would compile the kernel again.
        self._ei = np.array(net.edges[order, 0], dtype=np.uint64)
        self._ej = np.array(net.edges[order, 1], dtype=np.uint64)
        self._rest = np.array(net.rest_lengths[order], dtype=float)
        self._irest = 1.0 / self._rest
        self._fixed = np.flatnonzero(net.fixed).astype(np.uint64)
        # No elements, no fold test: the loop over them is empty.
        tri = net.triangles if scene.stability.detect_folding else np.zeros((0, 3), np.int64)
        self._tri = np.ascontiguousarray(tri.T, dtype=np.uint64)
        tab = self.tableau
        if tab.a_x is not None and scene.damping != "none":
            raise ValueError(f"integrator {tab.name!r}: the numba kernel runs partitioned methods without damping only")
        self._run = RUNNERS["none, partitioned" if tab.a_x is not None else scene.damping]
        if scene.adaptive and not tab.fsal:
            raise ValueError(f"integrator {tab.name!r}: the numba kernel steps adaptively with FSAL pairs only")
        exponent = 1.0 / (min(tab.order, tab.err_order) + 1) if tab.adaptive else 0.0
        # Stage rows and, last, the step's weights: one table for the velocities, one for
        # the positions (the same numbers unless the method is partitioned).
        wv = np.vstack([tab.a, tab.b])
        wx = np.vstack([tab.a_pos, tab.b_pos])
        err = tab.b_err if tab.adaptive else np.zeros(tab.stages)
        self._tab = tuple(np.array(t, dtype=float) for t in (wv, wx, tab.c, err)) + (tab.fsal, exponent)

    def _advance(self, st, n_steps, a, omega, record):
        import numba

        sc = self.scene
        B = st.batch_size
        Q = np.ascontiguousarray(np.concatenate([st.positions, st.velocities], axis=2).transpose(2, 1, 0))
        T = n_steps // sc.record_every if record else 0
        rec = np.array([name in record for name in RECORDABLE])
        RQ = np.empty((T, 4, self.network.n_masses, B) if rec[0] or rec[1] else (0, 4, 0, 0))
        RE = np.empty((T, B) if rec[2] else (0, 0))
        RP = np.empty((T, B) if rec[3] else (0, 0))
        threads = self.threads or numba.get_num_threads()
        chunk = _chunk_size(B, threads, self.chunk)
        n_chunks = -(-B // chunk)
        args = ((Q, st.phase, st.step, st.status, st.fail_step, st.energy_ref, st.rhs_evals, st.step_size),
                (np.ascontiguousarray(a), np.ascontiguousarray(omega)),
                (self._ei, self._ej, self._rest, self._irest, self._fixed, self._tri), self._tab,
                (int(n_steps), float(sc.dt), float(sc.b), bool(sc.forcing), float(sc.stability.min_stretch),
                 float(self.energy_growth_bound), int(sc.record_every), int(chunk), bool(sc.adaptive),
                 float(sc.rtol), float(sc.atol)),
                (rec, RQ, RE, RP))
        workers = min(threads, n_chunks)
        if workers == 1:
            self._run(*args, 0, n_chunks)
        else:
            bounds = np.linspace(0, n_chunks, workers + 1).round().astype(int)
            list(_pool(workers).map(lambda k: self._run(*args, bounds[k], bounds[k + 1]), range(workers)))
        qt = Q.transpose(2, 1, 0)  # (B, N, 4)
        st.positions[...] = qt[..., 0:2]
        st.velocities[...] = qt[..., 2:4]
        if rec[0]:
            record["positions"][...] = RQ[:, 0:2].transpose(3, 0, 2, 1)
        if rec[1]:
            record["velocities"][...] = RQ[:, 2:4].transpose(3, 0, 2, 1)
        if rec[2]:
            record["energy"][...] = RE.T
        if rec[3]:
            record["phase"][...] = RP.T
