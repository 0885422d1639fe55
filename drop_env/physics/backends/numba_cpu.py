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
(0 none, 1 axial, 2 relative, 3 paper-eq7; one compiled kernel each), and the forcing and
each record are branches outside the loops.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import literally, njit

from ...scene import RECORDABLE
from ..kernel import Kernel
from ..stability import COMPRESSED, ENERGY, NONFINITE, OK

CHUNK = 32
TWO_PI = 2.0 * math.pi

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
def _combine(out, base, flat_states, flat_acc, w, n_terms, h):
    """out = base + h Σ_{r < n_terms} w[r] (v_r, a_r), v_r the velocities of stage state r
    (state 0 is base itself) and a_r its accelerations; the copy fused with the first
    term. The derivative of a position is the stage's own velocity, so it is read
    where it is instead of being copied into a derivative array."""
    half = out.shape[0] // 2
    fresh = True
    for r in range(n_terms):
        c = h * w[r]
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


@njit(**_jit)
def _failure(energy, min_lam, energy_ref, min_stretch, max_growth):
    if not (math.isfinite(energy) and math.isfinite(min_lam)):
        return NONFINITE
    if min_lam < min_stretch:
        return COMPRESSED
    if energy - energy_ref > max_growth:
        return ENERGY
    return OK


@njit(**_jit)
def _run_chunk(law, Q, phase, step, status, fail_step, energy_ref, amp, omega, b0, L, n_steps, h,
               ei, ej, rest, irest, fixed_idx, b, forcing, ta, tb, tc,
               min_stretch, max_growth, every, rec, RQ, RE, RP):
    N = Q.shape[1]
    S = tb.shape[0]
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
    kin = np.empty(L)
    scratch = np.empty(L)
    springs = np.empty((4, ei.shape[0]))
    min_lam = np.empty(L)
    pot = np.empty(L)
    sph = np.empty(L)
    ph = phase[b0:b0 + L].copy()
    prev_ph = ph.copy()
    last_e = np.zeros(L)
    lane_amp = amp[b0:b0 + L].copy()
    lane_omega = omega[b0:b0 + L].copy()
    alive = status[b0:b0 + L] == OK
    n_alive = alive.sum()

    for s in range(n_steps + 1):
        # Stage 1 of every explicit method sits at the current state: its force pass
        # also checks that state, so the check costs almost nothing.
        for l in range(L):
            min_lam[l] = np.inf
            pot[l] = 0.0
            kin[l] = 0.0
        _derivative(law, True, cur, acc[0], ph, lane_amp, ei, ej, rest, irest, fixed_idx, b, forcing,
                    min_lam, pot, scratch, springs)
        flat_v = flat_cur[size // 2:]
        if L == 1:
            for z in range(size // 2):
                kin[0] += 0.5 * flat_v[z] * flat_v[z]
        else:
            for c in range(2, 4):
                for n in range(N):
                    for l in range(L):
                        kin[l] += 0.5 * cur[c, n, l] * cur[c, n, l]
        for l in range(L):
            if s == 0:
                # Members stopped in an earlier call hold their last good state: its energy
                # is what their samples repeat (a state that is bad from the start has none).
                e0 = kin[l] + pot[l]
                last_e[l] = e0 if math.isfinite(e0) else energy_ref[b0 + l]
            if not alive[l]:
                continue
            code = _failure(kin[l] + pot[l], min_lam[l], energy_ref[b0 + l], min_stretch, max_growth)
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
            m = s // every - 1
            if rec[0]:
                RQ[m, 0:2, :, b0:b0 + L] = cur[0:2]
            if rec[1]:
                RQ[m, 2:4, :, b0:b0 + L] = cur[2:4]
            if rec[2]:
                RE[m, b0:b0 + L] = last_e
            if rec[3]:
                RP[m, b0:b0 + L] = ph
        if s == n_steps:
            break
        if n_alive == 0:
            continue

        for st in range(1, S):
            _combine(flat_stages[st], flat_cur, flat_stages, flat_acc, ta[st], st, h)
            for l in range(L):
                sph[l] = ph[l] + tc[st] * h * lane_omega[l]
            _derivative(law, False, stages[st], acc[st], sph, lane_amp, ei, ej, rest, irest, fixed_idx, b,
                        forcing, min_lam, pot, scratch, springs)

        # The new state goes into the buffer of the previous one, then the two swap.
        _combine(flat_prev, flat_cur, flat_stages, flat_acc, tb, S, h)
        for l in range(L):
            prev_ph[l] = ph[l]
            if alive[l]:
                p = ph[l] + h * lane_omega[l]
                ph[l] = p - TWO_PI if p >= TWO_PI else p
                step[b0 + l] += 1
            else:
                prev[:, :, l] = cur[:, :, l]
        cur, prev = prev, cur
        flat_cur, flat_prev = flat_prev, flat_cur

    Q[:, :, b0:b0 + L] = cur
    phase[b0:b0 + L] = ph


@njit(**_jit)
def _run_chunks(law, state, drive, net, tableau, params, records, first, last):
    """Chunks first..last-1 of the batch, one after the other (one thread's share).

    state = (Q, phase, step, status, fail_step, energy_ref), drive = (amp, omega),
    net = (ei, ej, rest, irest, fixed_idx), tableau = (a, b, c), params = (n_steps, h,
    b′, forcing, min_stretch, max_growth, record_every, chunk), records = (rec, RQ, RE, RP).
    """
    # One compiled (and cached) kernel per damping law: the law becomes a constant.
    literally(law)
    Q, phase, step, status, fail_step, energy_ref = state
    amp, omega = drive
    ei, ej, rest, irest, fixed_idx = net
    ta, tb, tc = tableau
    n_steps, h, b, forcing, min_stretch, max_growth, every, chunk = params
    rec, RQ, RE, RP = records
    B = Q.shape[2]
    for c in range(first, last):
        b0 = c * chunk
        _run_chunk(law, Q, phase, step, status, fail_step, energy_ref,
                   amp, omega, b0, min(chunk, B - b0), n_steps, h, ei, ej, rest, irest,
                   fixed_idx, b, forcing, ta, tb, tc, min_stretch, max_growth, every, rec,
                   RQ, RE, RP)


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


RUNNERS = {"none": _run_none, "axial": _run_axial, "relative": _run_relative, "paper-eq7": _run_paper_eq7}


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


def _chunk_size(batch: int, threads: int, cap: int) -> int:
    """Members per chunk: every thread busy, but no chunk wider than ``cap``."""
    return max(1, min(cap, -(-batch // threads)))


class NumbaKernel(Kernel):
    """Parallel over chunks of at most ``chunk`` members on ``threads`` threads (default:
    every core numba sees, ``numba.get_num_threads()`` at each call).

    The threads are Python threads running nogil numba code on disjoint chunks; numba's
    prange would not keep the damping law a compile-time constant (``literally``).
    """

    backend = "numba"

    def __init__(self, scene, chunk: int = CHUNK, threads: int | None = None):
        super().__init__(scene)
        if not (isinstance(chunk, int) and chunk >= 1):
            raise ValueError(f"chunk={chunk!r} must be an integer >= 1")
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
        self._run = RUNNERS[scene.damping]
        tab = self.tableau
        self._tab = tuple(np.array(t, dtype=float) for t in (tab.a, tab.b, tab.c))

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
        args = ((Q, st.phase, st.step, st.status, st.fail_step, st.energy_ref),
                (np.ascontiguousarray(a), np.ascontiguousarray(omega)),
                (self._ei, self._ej, self._rest, self._irest, self._fixed), self._tab,
                (int(n_steps), float(sc.dt), float(sc.b), bool(sc.forcing), float(sc.stability.min_stretch),
                 float(self.energy_growth_bound), int(sc.record_every), int(chunk)),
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
