"""The torch kernel: the numpy reference's algorithm on a torch device (CPU or CUDA).

One ``advance`` call uploads the State once, runs every substep on the device and
downloads once; records go into preallocated device buffers copied back at the end.
Tensors keep the batch innermost, ``(N, 2, B)`` for positions and velocities and
``(E, 2, B)`` per spring, so a gather over edge endpoints copies contiguous rows of B
members and a reduction over springs or masses runs along an outer axis.

A substep is a fixed sequence of tensor operations on static tensors, updated in place:
the blow-up checks are masks (a member that fails keeps its previous state through
``torch.where``), so the fixed-step path never waits on the host. That makes a block
of substeps capturable as a CUDA graph and replayable at the cost of one launch
(``compile="graph"``, the default on CUDA), and lets ``torch.compile`` fuse a substep's
element-wise work (``compile="compile"``, opt-in; ``"compile+graph"`` does both on CUDA).
The adaptive path runs one trial step per iteration for every member still running,
masked the same way. A trial lands at most one interval, so the host asks how many
intervals the slowest member still has to go and runs that many trials before it asks
again: a few questions per call, and never a trial that nobody needs.

Float64 is the default. With ``dtype="float32"`` the positions, velocities and all the
force work are float32; the forcing phase, the step sizes and the time within an
interval stay float64: they are B numbers, and in float32 the phase would drift by
rounding (~2e-7 rad per substep near 2π) and the landing test on an interval end
(relative ``step_control.LANDING_TOLERANCE``, 1e-12) would be meaningless.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import torch

from ..front import Kernel
from ...physics import step_control
from ...physics.stability import OK, failure_code, settle, shown_energy, twice_signed_area, verdict
from ...physics.energy import mass_kinetic_energy, spring_energy
from ...physics.forces import LAW_CODES, NONE, radial_forcing, spring_force
from ...physics.phase import advanced_phase
from ...physics.step_control import interval_clock, next_step, rms_error, scaled_error, trial_step, trial_verdict

DTYPES = {"float64": torch.float64, "float32": torch.float32}
COMPILE_MODES = ("auto", "eager", "graph", "compile", "compile+graph")
SCATTERS = ("auto", "index_add", "matmul", "segment")
# Substeps per captured graph (or per call of the block function): long enough that one
# replay's launch is small against its work, short enough that capture stays quick.
BLOCK = 16
# Warm-up runs before a capture, as the torch CUDA-graph notes ask (lazy initialisation
# of libraries and of the allocator must not happen inside the capture).
WARMUP_RUNS = 3


def step_factor(err, exponent):
    """:func:`drop_env.physics.step_control.step_factor` on tensors (torch's clamp: the
    numpy clip cannot run on CUDA tensors)."""
    return step_control.step_factor(err, exponent, torch.clamp)


def error_norm(ex, ev, x, v, xn, vn, rtol, atol):
    """:func:`drop_env.physics.step_control.error_norm` for batch-last tensors (N, 2, B):
    the RMS over all 4N coordinates of the scaled error, inf where it is not finite."""
    qx = scaled_error(ex, x, xn, rtol, atol, torch.maximum)
    qv = scaled_error(ev, v, vn, rtol, atol, torch.maximum)
    return rms_error((qx * qx).sum((0, 1)) + (qv * qv).sum((0, 1)), 4 * x.shape[0], torch.sqrt, torch.where)


def _mask(m):
    """A (B,) mask broadcast against (N, 2, B) tensors."""
    return m[None, None, :]


class _Run:
    """The static device tensors of one batch size: the state, the drive, the
    bookkeeping of a call and the record buffers. Every block of substeps reads and
    writes these in place, which is what lets a CUDA graph replay it."""


class TorchKernel(Kernel):
    """The kernel on a torch device.

    Args:
        scene: the Scene.
        device: ``"cpu"``, ``"cuda"`` or ``"cuda:N"`` (a ``torch.device`` works too).
        dtype: ``"float64"`` (default) or ``"float32"``; results come back as float64.
        compile: ``"auto"`` (``"graph"`` on CUDA, ``"eager"`` on CPU), ``"eager"``
            (plain torch operations), ``"graph"`` (blocks of substeps captured once as
            CUDA graphs and replayed; CUDA only), ``"compile"`` (``torch.compile`` of a
            substep; slow to start, opt-in on CPU), ``"compile+graph"`` (the compiled
            substep captured in graphs; CUDA only). ``True``/``False`` mean
            ``"compile"``/``"eager"``.
        scatter: how spring forces are summed onto masses: ``"index_add"``
            (``index_add_`` over both endpoints), ``"matmul"`` (a dense N×E incidence
            matmul), ``"segment"`` (each mass gathers its own springs, padded to the
            largest degree). ``"auto"``: index_add on CPU (as fast as matmul there for
            the default network, and it scales with the edge count, not N·E); matmul on
            CUDA, deterministic where index_add_'s atomics are not (segment in float32
            when TF32 matmuls are allowed).
    """

    backend = "torch"

    def __init__(self, scene, device="cpu", dtype="float64", compile="auto", scatter="auto"):
        super().__init__(scene)
        self.device = _check_device(device)
        if isinstance(dtype, torch.dtype):
            dtype = str(dtype).removeprefix("torch.")
        if not isinstance(dtype, str) or dtype not in DTYPES:
            raise ValueError(f"dtype={dtype!r} is not supported; use 'float64' (default) or 'float32'")
        self.dtype = DTYPES[dtype]
        cuda = self.device.type == "cuda"
        mode = ("compile" if compile else "eager") if isinstance(compile, bool) else compile
        if not isinstance(mode, str) or mode not in COMPILE_MODES:
            raise ValueError(f"compile={compile!r} is not a mode; use one of {COMPILE_MODES}")
        if mode == "auto":
            mode = "graph" if cuda else "eager"
        if mode.endswith("graph") and not cuda:
            raise ValueError(f"compile={mode!r} captures CUDA graphs and needs device='cuda' "
                             f"(got {str(self.device)!r}); use compile='eager' or 'compile' on the CPU")
        self.compile_mode = mode
        if not isinstance(scatter, str) or scatter not in SCATTERS:
            raise ValueError(f"scatter={scatter!r} is not a method; use one of {SCATTERS}")
        # A float32 matmul on CUDA runs in TF32 (10-bit mantissa) once the user allows it,
        # which would round every spring force to ~1e-3.
        tf32 = cuda and self.dtype == torch.float32 and torch.backends.cuda.matmul.allow_tf32
        if scatter == "auto":
            scatter = "index_add" if not cuda else ("segment" if tf32 else "matmul")
        elif scatter == "matmul" and tf32:
            warnings.warn("scatter='matmul' in float32 with TF32 matmuls allowed rounds the spring forces to "
                          "~1e-3; use scatter='segment' or torch.backends.cuda.matmul.allow_tf32 = False",
                          stacklevel=2)
        self.scatter = scatter
        if self.dtype == torch.float32 and scene.adaptive and scene.rtol < 1e-5:
            warnings.warn(f"rtol={scene.rtol:g} with dtype='float32': float32 resolves ~1e-7 relative, so "
                          "the step control chases rounding noise; use rtol >= 1e-5 or dtype='float64'",
                          stacklevel=2)
        self._constants()
        self._tableau_floats()
        self._run = None  # the static tensors of the batch size last used
        self._blocks = {}  # (key) -> callable running one block on self._run
        self._live = False  # a call's state is on the device: no capture may run now
        step = self._step_adaptive if scene.adaptive else self._step_fixed
        # torch's automatic dynamic shapes: the first batch size gets code specialised to
        # it (an env's B stays fixed), a second one a recompile that serves all others.
        # Compiled graphs are shared by kernels with the same scene physics and dtype.
        self._step = torch.compile(step) if mode.startswith("compile") else step

    def options(self) -> dict:
        dtype = next(name for name, t in DTYPES.items() if t == self.dtype)
        return {"device": str(self.device), "dtype": dtype, "compile": self.compile_mode, "scatter": self.scatter}

    # ---------------------------------------------------------------- set-up

    def _constants(self):
        net, dev, dt = self.network, self.device, self.dtype
        self._law = LAW_CODES[self.scene.damping]
        self._ei = torch.as_tensor(np.array(net.edges[:, 0]), device=dev)
        self._ej = torch.as_tensor(np.array(net.edges[:, 1]), device=dev)
        self._ends = torch.cat([self._ej, self._ei])
        rest = np.array(net.rest_lengths)[:, None]
        self._rest, self._inv_rest, self._rest2 = (torch.as_tensor(r, dtype=dt, device=dev)
                                                   for r in (rest, 1.0 / rest, rest * rest))
        self._fixed = torch.as_tensor(np.flatnonzero(net.fixed), device=dev)
        self._corners = None
        if self.scene.stability.detect_folding:
            self._corners = torch.as_tensor(np.array(net.triangles.T.ravel()), device=dev)
        n, e = net.n_masses, net.n_springs
        if self.scatter == "matmul":
            inc = np.zeros((n, e))
            inc[net.edges[:, 0], np.arange(e)] += 1.0  # the force of a spring acts on i ...
            inc[net.edges[:, 1], np.arange(e)] -= 1.0  # ... and its negative on j
            self._incidence = torch.as_tensor(inc, dtype=dt, device=dev)
        if self.scatter == "segment":
            # Per mass: its springs as first endpoint (+), then as second (−), padded to
            # the largest degree with spring 0 at weight 0 (which adds an exact 0 while
            # that spring's force is finite, and NaN only to a member already blowing up).
            slots = [[(k, 1.0) for k in np.flatnonzero(net.edges[:, 0] == m)]
                     + [(k, -1.0) for k in np.flatnonzero(net.edges[:, 1] == m)] for m in range(n)]
            deg = max(1, max(len(s) for s in slots))
            idx, sign = np.zeros((n, deg), np.int64), np.zeros((n, deg))
            for m, s in enumerate(slots):
                for q, (k, w) in enumerate(s):
                    idx[m, q], sign[m, q] = k, w
            self._seg_idx = torch.as_tensor(idx.ravel(), device=dev)
            self._seg_sign = torch.as_tensor(sign, dtype=dt, device=dev)[:, :, None, None]
            self._deg = deg
        # A plain float: the property counts masses with numpy, which torch.compile would
        # trace as a data-dependent read (a host sync, fatal inside a CUDA graph).
        self._energy_bound = float(self.energy_growth_bound)

    def _tableau_floats(self):
        """The tableau as plain floats: read as data, constant to the tracer of torch.compile."""
        tab = self.tableau
        rows = lambda m: [[float(w) for w in r] for r in m]  # noqa: E731
        self._a, self._a_pos = rows(tab.a), rows(tab.a_pos)
        self._b, self._b_pos = [float(w) for w in tab.b], [float(w) for w in tab.b_pos]
        self._b_err = None if tab.b_err is None else [float(w) for w in tab.b_err]
        self._c = [float(w) for w in tab.c]
        self._evals = tab.stages - int(tab.fsal)  # per step once the FSAL stage is known

    # ---------------------------------------------------------------- physics

    def _springs(self, x):
        """d = x_j − x_i (E, 2, B) and its squared length (E, B), one gather for both ends."""
        ends = x.index_select(0, self._ends)
        e = self.network.n_springs
        d = ends[:e] - ends[e:]
        return d, d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]

    def _scatter(self, f):
        """Σ over springs of ±f onto their endpoints: (E, 2, B) -> (N, 2, B)."""
        n, B = self.network.n_masses, f.shape[-1]
        if self.scatter == "index_add":
            acc = torch.zeros((n, 2, B), dtype=f.dtype, device=f.device)
            acc.index_add_(0, self._ei, f)
            return acc.index_add_(0, self._ej, f, alpha=-1)
        if self.scatter == "matmul":
            return (self._incidence @ f.reshape(f.shape[0], -1)).view(n, 2, B)
        g = f.index_select(0, self._seg_idx).view(n, self._deg, 2, B)
        return (g * self._seg_sign).sum(1)

    def _accel(self, x, v, ph, a):
        """Accelerations (N, 2, B): forces.accelerations, batch last, with the spring force
        of :func:`drop_env.physics.forces.spring_force` on (E, B) tensors (the members'
        damping and stiffness, (B,), those of the call: static tensors of the run)."""
        sc, R = self.scene, self._run
        d, dd = self._springs(x)
        dv = (None, None)
        if self._law != NONE:
            ends = v.index_select(0, self._ends)
            dv = (ends[:self.network.n_springs] - ends[self.network.n_springs:]).unbind(1)
        fx, fy = spring_force(self._law, d[:, 0], d[:, 1], *dv, torch.rsqrt(dd), self._inv_rest, self._rest2, R.b, R.k)
        acc = self._scatter(torch.stack((fx, fy), 1))
        if sc.forcing:
            fx, fy = radial_forcing(x[:, 0], x[:, 1], (a * torch.sin(ph)).to(x.dtype), torch.sqrt)
            acc = acc + torch.stack((fx, fy), 1)
        return acc.index_fill_(0, self._fixed, 0.0)

    def _energy(self, x, v):
        """Total energy (B,) in float64, and the springs' stretches (E, B)."""
        dd = self._springs(x)[1]
        lam, u = spring_energy(dd, torch.rsqrt(dd), self._rest, self._inv_rest)
        kin = mass_kinetic_energy(v[:, 0], v[:, 1]).sum(0)
        return (kin + self._run.k * u.sum(0)).double(), lam

    def _min_area(self, x):
        """Smallest twice-signed area of the network's elements (B,), +inf without the
        fold test."""
        if self._corners is None:
            return torch.full((x.shape[-1],), math.inf, dtype=x.dtype, device=x.device)
        a, b, c = x.index_select(0, self._corners).view(3, -1, 2, x.shape[-1]).unbind(0)
        return twice_signed_area(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1]).amin(0)

    def _check(self, x, v, energy_ref):
        """Status code (B,) int8 of each state and its energy: NumpyKernel._check."""
        stab = self.scene.stability
        energy, lam = self._energy(x, v)
        code = failure_code(energy - energy_ref, lam.amin(0), self._min_area(x), stab.min_stretch,
                            self._energy_bound)
        return code.to(torch.int8), energy

    def _weighted(self, base, h, weights, terms):
        """base + h Σ weights[j] terms[j] (tableaus._weighted), zero weights skipped, one
        fused multiply-add per term; h a float or a (1, 1, B) tensor of per-member steps."""
        out = base
        for w, t in zip(weights, terms):
            if w == 0.0:
                continue
            if out is None:
                out = (h * w) * t
            elif isinstance(h, torch.Tensor):
                out = torch.addcmul(out, h * w, t)
            else:
                out = torch.add(out, t, alpha=h * w)
        return out

    def _rk(self, x, v, ph, omega, a, h, acc0):
        """One step of the tableau (tableaus.rk_step): the new x, v, φ, the error
        estimate (ex, ev) of an embedded pair (else None) and the last stage's
        accelerations. ``h`` a float (fixed) or a (B,) float64 tensor (adaptive)."""
        adaptive = isinstance(h, torch.Tensor)
        hx = h.to(x.dtype)[None, None, :] if adaptive else h
        # The phase at each stage time, made once per distinct c (RK4's two stages at
        # c = 1/2 share one, its last stage and the new state c = 1): a handful of small
        # tensor operations each, which count where a substep is as small as one member.
        phases = {}

        def phase_at(c):
            if c not in phases:
                phases[c] = advanced_phase(ph, c * h, omega, torch.floor)
            return phases[c]

        V, A = [], []
        for s in range(len(self._b)):
            Vs = self._weighted(v, hx, self._a[s][:s], A)
            Xs = self._weighted(x, hx, self._a_pos[s][:s + 1], V + [Vs])
            V.append(Vs)
            if s == 0 and acc0 is not None:
                A.append(acc0)
            else:
                A.append(self._accel(Xs, Vs, phase_at(self._c[s]), a))
        xn = self._weighted(x, hx, self._b_pos, V)
        vn = self._weighted(v, hx, self._b, A)
        err = None
        if self._b_err is not None:
            err = (self._weighted(None, hx, self._b_err, V), self._weighted(None, hx, self._b_err, A))
        return xn, vn, phase_at(1.0), err, A[-1]

    # ---------------------------------------------------------------- substeps

    def _step_fixed(self, R):
        """One substep of every running member, in place on R (NumpyKernel._run's body)."""
        alive = R.status == OK
        xn, vn, phn, _, acc_last = self._rk(R.x, R.v, R.ph, R.omega, R.a, self.scene.dt, R.acc0)
        code, energy = self._check(xn, vn, R.energy_ref)
        ok, _, status, fail_step = verdict(alive, code, R.step + 1, R.status, R.fail_step, torch.where)
        R.rhs_evals.add_(alive.long() * self._evals)
        R.status.copy_(status)
        R.fail_step.copy_(fail_step)
        R.step.add_(ok.long())
        # A member that stops keeps its last good state: the one it holds.
        R.x.copy_(torch.where(_mask(ok), xn, R.x))
        R.v.copy_(torch.where(_mask(ok), vn, R.v))
        R.ph.copy_(torch.where(ok, phn, R.ph))
        R.last_energy.copy_(torch.where(ok, energy, R.last_energy))
        if R.acc0 is not None:
            R.acc0.copy_(acc_last)

    def _step_adaptive(self, R):
        """One trial step of every member still inside the call (NumpyKernel._run_adaptive's
        loop body, masked instead of indexed)."""
        sc, dt = self.scene, self.scene.dt
        act = (R.status == OK) & (R.done < R.n_target)
        lands, hi = trial_step(R.h, dt - R.tau, torch.where)
        xn, vn, phn, (ex, ev), acc_last = self._rk(R.x, R.v, R.ph, R.omega, R.a, hi, R.acc0)
        R.rhs_evals.add_(act.long() * self._evals)
        err = error_norm(ex, ev, R.x, R.v, xn, vn, sc.rtol, sc.atol).double()
        accept, h_next, too_small = next_step(R.h, hi, lands, err, self._exponent, dt, torch.where, torch.clamp)
        R.h.copy_(torch.where(act, h_next, R.h))
        if R.acc0 is not None:
            # The current state's accelerations are known for the next try either way:
            # unchanged after a rejection, the last stage's (FSAL) after an acceptance.
            R.acc0.copy_(torch.where(_mask(act & accept), acc_last, R.acc0))
        code, energy = self._check(xn, vn, R.energy_ref)
        ok, stop, status, fail_step = trial_verdict(act, accept, too_small, code, R.step + 1, R.status, R.fail_step,
                                                    torch.where)
        R.status.copy_(status)
        R.fail_step.copy_(fail_step)
        # A member that stops returns to the state at the end of its last whole interval.
        R.x.copy_(settle(_mask(ok), _mask(stop), xn, R.kept_x, R.x, torch.where))
        R.v.copy_(settle(_mask(ok), _mask(stop), vn, R.kept_v, R.v, torch.where))
        R.ph.copy_(settle(ok, stop, phn, R.kept_ph, R.ph, torch.where))
        R.last_energy.copy_(torch.where(ok, energy, R.last_energy))
        landed, tau = interval_clock(ok, lands, R.tau, hi, torch.where)
        R.tau.copy_(tau)
        R.done.add_(landed.long())
        R.step.add_(landed.long())
        R.kept_x.copy_(torch.where(_mask(landed), R.x, R.kept_x))
        R.kept_v.copy_(torch.where(_mask(landed), R.v, R.kept_v))
        R.kept_ph.copy_(torch.where(landed, R.ph, R.kept_ph))
        if R.record:
            # Each member writes its own sample slot: a gather and a scatter_ along the
            # sample axis (plain kernels, no host round trip to find who landed where).
            every = sc.record_every
            rec = landed & (R.done % every == 0)
            m = torch.clamp(R.done // every - 1, 0, R.n_samples - 1)
            sample = {"positions": R.x, "velocities": R.v, "energy": R.last_energy, "phase": R.ph}
            for name, buf in R.record.items():
                value = sample[name]
                if value.dim() == 3:
                    slot, keep = m[None, None, None, :].expand(1, *value.shape), _mask(rec)[None]
                else:
                    slot, keep = m[None, :], rec[None]
                buf.scatter_(0, slot, torch.where(keep, value[None], buf.gather(0, slot)))

    @property
    def _exponent(self):
        tab = self.tableau
        return 1.0 / (min(tab.order, tab.err_order) + 1)

    # ---------------------------------------------------------------- blocks and graphs

    def _block(self, key, count):
        """A callable that runs ``count`` steps on the static tensors: plain calls
        (eager, compile) or the replay of a CUDA graph captured once per key."""
        if key not in self._blocks:
            # A capture's warm-up runs would overwrite the state of a call in progress.
            assert not (self._live and self.compile_mode.endswith("graph")), f"block {key} built mid-call"
            R, step = self._run, self._step

            def block():
                for _ in range(count):
                    step(R)

            self._blocks[key] = self._capture(block) if self.compile_mode.endswith("graph") else block
        return self._blocks[key]

    def _capture(self, fn):
        """Capture ``fn`` as a CUDA graph: warm-up runs on a side stream first (library
        handles, allocator, torch.compile's compilation), then one captured run.
        ``fn`` only works in place on tensors allocated before the capture, so a replay
        reads and writes exactly those. The warm-up runs scribble on the static state,
        which the caller uploads only after this."""
        side = torch.cuda.Stream(device=self.device)
        side.wait_stream(torch.cuda.current_stream(self.device))
        with torch.cuda.stream(side):
            for _ in range(WARMUP_RUNS):
                fn()
        torch.cuda.current_stream(self.device).wait_stream(side)
        graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(graph):
            fn()
        return graph.replay

    def _run_steps(self, count):
        """``count`` steps: whole blocks, then single steps (each a graph of its own)."""
        full, rest = divmod(count, self._block_size)
        for _ in range(full):
            self._block(("block", self._block_size), self._block_size)()
        for _ in range(rest):
            self._block(("block", 1), 1)()

    # ---------------------------------------------------------------- a call

    def _prepare(self, B, n_samples, names=()):
        """The static tensors for batch B recording ``names`` (kept while B and the
        records stay)."""
        shape = (B, n_samples if self.scene.adaptive else 0, tuple(names))
        if self._run is not None and self._run.shape == shape:
            return self._run
        self._blocks.clear()
        self._run = None
        if self.device.type == "cuda":
            torch.cuda.empty_cache()  # the graphs of the old batch size held their pools
        dev, dt, n = self.device, self.dtype, self.network.n_masses
        f64, i64 = dict(dtype=torch.float64, device=dev), dict(dtype=torch.int64, device=dev)
        R = _Run()
        R.shape = shape
        R.x, R.v = (torch.zeros((n, 2, B), dtype=dt, device=dev) for _ in range(2))
        R.acc0 = torch.zeros((n, 2, B), dtype=dt, device=dev) if self.tableau.fsal else None
        R.ph, R.omega, R.a, R.energy_ref, R.last_energy, R.h = (torch.zeros(B, **f64) for _ in range(6))
        R.b, R.k = (torch.zeros(B, dtype=dt, device=dev) for _ in range(2))  # damping and stiffness, in the state's type
        R.step, R.fail_step, R.rhs_evals = (torch.zeros(B, **i64) for _ in range(3))
        R.status = torch.zeros(B, dtype=torch.int8, device=dev)
        R.record = {}
        if self.scene.adaptive:
            R.tau, R.kept_ph = torch.zeros(B, **f64), torch.zeros(B, **f64)
            R.done = torch.zeros(B, **i64)
            R.n_target = torch.zeros((), **i64)
            R.kept_x, R.kept_v = (torch.zeros((n, 2, B), dtype=dt, device=dev) for _ in range(2))
            R.n_samples = max(n_samples, 1)
            for name in names:  # the trial step writes into them: static too
                R.record[name] = self._device_buffer(name, B, n_samples)
        self._run = R
        # With records a block must end on every sample; the largest divisor of
        # record_every up to BLOCK keeps the blocks long.
        every = self.scene.record_every
        self._block_size = BLOCK
        if names and not self.scene.adaptive:
            self._block_size = max(k for k in range(1, BLOCK + 1) if every % k == 0)
        return R

    def _device_buffer(self, name, B, T):
        if name in ("positions", "velocities"):
            return torch.zeros((T, self.network.n_masses, 2, B), dtype=self.dtype, device=self.device)
        return torch.zeros((T, B), dtype=torch.float64, device=self.device)

    def _upload(self, R, st, a, omega, n_steps, b, stiffness):
        dev, dt = self.device, self.dtype
        batch_last = lambda arr: torch.as_tensor(arr).permute(1, 2, 0).to(dev, dt)  # noqa: E731
        R.x.copy_(batch_last(st.positions))
        R.v.copy_(batch_last(st.velocities))
        for name, arr in (("ph", st.phase), ("omega", omega), ("a", a), ("b", b), ("k", stiffness),
                          ("energy_ref", st.energy_ref),
                          ("h", st.step_size), ("step", st.step), ("fail_step", st.fail_step),
                          ("rhs_evals", st.rhs_evals), ("status", st.status)):
            getattr(R, name).copy_(torch.as_tensor(np.ascontiguousarray(arr)))
        if self.scene.adaptive:
            R.n_target.fill_(n_steps)
            R.done.zero_()
            R.tau.zero_()
            # The state at the end of the last whole interval: the start, so far.
            R.kept_x.copy_(R.x)
            R.kept_v.copy_(R.v)
            R.kept_ph.copy_(R.ph)

    def _download(self, R, st):
        host = lambda t: t.permute(2, 0, 1).to(torch.float64).cpu().numpy()  # noqa: E731
        st.positions[...] = host(R.x)
        st.velocities[...] = host(R.v)
        for name in ("phase", "step", "fail_step", "rhs_evals", "status", "step_size"):
            src = {"phase": R.ph, "step_size": R.h}.get(name, getattr(R, name, None))
            getattr(st, name)[...] = src.cpu().numpy()

    def _start(self, R, n_steps):
        """Check the states a call starts from (NumpyKernel._start) and make the FSAL
        accelerations of the current state, which the first step would make anyway."""
        code, energy = self._check(R.x, R.v, R.energy_ref)
        _, _, status, fail_step = verdict(R.status == OK, code, R.step, R.status, R.fail_step, torch.where)
        R.status.copy_(status)
        R.fail_step.copy_(fail_step)
        R.last_energy.copy_(shown_energy(energy, R.energy_ref, torch.where))
        if R.acc0 is not None and n_steps > 0:
            # Stage 1 of a step sits at the current state with the current phase, so this
            # is bit for bit the acceleration that step would compute; counted as its.
            R.acc0.copy_(self._accel(R.x, R.v, R.ph, R.a))
            R.rhs_evals.add_((R.status == OK).long())

    def _advance(self, st, n_steps, a, omega, record, b, stiffness):
        B = st.batch_size
        n_samples = next(iter(record.values())).shape[1] if record else 0
        R = self._prepare(B, n_samples, tuple(record))
        if n_steps > 0:
            # Capture first: the warm-up runs scribble on the static state.
            for k in {self._block_size, 1}:
                self._block(("block", k), k)
        self._upload(R, st, a, omega, n_steps, b, stiffness)
        self._live = True
        try:
            self._start(R, n_steps)
            if self.scene.adaptive:
                out = self._run_adaptive(R, n_steps, record)
            else:
                out = self._run_fixed(R, n_steps, record)
        finally:
            self._live = False
        self._download(R, st)
        for name, buf in out.items():
            record[name][...] = _host_record(buf)

    def _run_fixed(self, R, n_steps, record):
        bufs = {name: self._device_buffer(name, R.x.shape[-1], buf.shape[1]) for name, buf in record.items()}
        sample = {"positions": R.x, "velocities": R.v, "energy": R.last_energy, "phase": R.ph}
        every = self.scene.record_every
        done = 0
        while done < n_steps:
            k = self._block_size if n_steps - done >= self._block_size else 1
            self._run_steps(k)
            done += k
            if bufs and done % every == 0:
                for name, buf in bufs.items():
                    buf[done // every - 1].copy_(sample[name])
        return bufs

    def _run_adaptive(self, R, n_steps, record):
        while True:
            # Every trial lands at most one interval per member, so the slowest member's
            # intervals to go is a number of trials that is never too many.
            todo = int(torch.where((R.status == OK) & (R.done < n_steps), n_steps - R.done, 0).max())
            if todo == 0:
                break
            self._run_steps(todo)
        if record:
            # A stopped member repeats its frozen state (and its energy) from then on.
            every, T = self.scene.record_every, n_steps // self.scene.record_every
            energy = shown_energy(self._energy(R.x, R.v)[0], R.energy_ref, torch.where)
            after = (torch.arange(T, device=self.device)[:, None] >= (R.done // every)[None, :]) & (R.done < n_steps)
            frozen = {"positions": R.x, "velocities": R.v, "energy": energy, "phase": R.ph}
            for name, buf in R.record.items():
                value = frozen[name]
                cond = after[:, None, None, :] if value.dim() == 3 else after
                buf.copy_(torch.where(cond, value, buf))
        return R.record


def _host_record(buf):
    """A device record buffer, (T, N, 2, B) or (T, B), as the host's (B, T, N, 2) or (B, T)."""
    order = (3, 0, 1, 2) if buf.dim() == 4 else (1, 0)
    return buf.permute(*order).to(torch.float64).cpu().numpy()


def _check_device(device) -> torch.device:
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise ValueError(f"device={device!r} is not a torch device; use 'cpu', 'cuda' or 'cuda:N'") from None
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"device={device!r} is not supported; use 'cpu', 'cuda' or 'cuda:N'")
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"device={device!r} asked for CUDA, but this torch ({torch.__version__}) sees no "
                             "CUDA GPU; use device='cpu', or install a CUDA build of torch on a machine with a GPU")
        index = 0 if dev.index is None else dev.index
        if index >= torch.cuda.device_count():
            raise ValueError(f"device={device!r}: there are {torch.cuda.device_count()} CUDA devices; "
                             f"use an index below that")
        dev = torch.device("cuda", index)
    return dev
