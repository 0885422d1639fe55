"""The numba CPU kernel: the Kernel front's layout, chunking and threads around the
compiled entry points of :mod:`.entries`.

The batch is cut into chunks of members run on parallel threads, each keeping its state
in cache for all n substeps of a call, so Python is crossed once per call. Only the code
path a scene uses is compiled (fixed or adaptive steps, its damping law, a partitioned
tableau or not, single members or chunks of several), the first time it is called, and
numba caches it on disk: a later process loads it in a fraction of a second.
"""
from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba.core import event

from ....physics.forces import LAW_CODES
from ...front import Kernel
from ...reading import offsets
from .entries import entry_point
from .layout import Batch, Call, Drive, Net, Records, Tableau
from .records import SCRATCH_ROWS
from .workspace import work_buffers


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


# A call without a reading: arrays of no entries of the reading's kinds (one compiled
# signature serves both), never written, so made once.
_NO_READING = {"ring": np.zeros(0, np.uint64), "ref": np.zeros(0), "sums": np.zeros((0, 0)),
               "n_strobes": np.zeros(0, np.int64), "offsets": np.zeros(11, np.int64), "scratch": np.zeros((0, 0))}


def _ring_buffers(reading, sums) -> dict:
    """The Records fields of a ring reading."""
    if reading is None:
        return _NO_READING
    (_, B), K, w, S = sums["flat"].shape, reading.lobes, sums["dev_sum"].shape[1], sums["strobes"].shape[1]
    return {"ring": reading.masses, "ref": reading.reference, "sums": sums["flat"], "n_strobes": sums["n_strobes"],
            "offsets": np.array(offsets(K, w, S), np.int64), "scratch": np.empty((2 * K + SCRATCH_ROWS, B))}


class _CompileNotice(event.Listener):
    """Says on stderr, once, that numba starts compiling (it broadcasts "numba:compile"
    only when no cached kernel matched: a cache hit passes silently)."""

    def __init__(self, what: str):
        self.what = what
        self.said = False

    def on_start(self, event):
        if not self.said:
            self.said = True
            print(f"drop_env: compiling the numba kernel for {self.what} (once: numba caches it on disk)",
                  file=sys.stderr, flush=True)

    def on_end(self, event):
        pass


class NumbaKernel(Kernel):
    """Parallel over chunks of at most ``chunk`` members (default: sized to the cache,
    :func:`default_chunk`) on ``threads`` threads (default: every core numba sees,
    ``numba.get_num_threads()`` at each call).

    The threads are Python threads running nogil numba code on disjoint chunks; numba's
    prange would not keep the compile-time constants of an entry point.
    """

    backend = "numba"
    reads_rings = True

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
        rest = np.array(net.rest_lengths[order], dtype=float)
        # No elements, no fold test: the loop over them is empty.
        corners = net.triangles if scene.stability.detect_folding else np.zeros((0, 3), np.int64)
        self._net = Net(ei=np.array(net.edges[order, 0], dtype=np.uint64),
                        ej=np.array(net.edges[order, 1], dtype=np.uint64), rest=rest, irest=1.0 / rest,
                        fixed=np.flatnonzero(net.fixed).astype(np.uint64),
                        corners=np.ascontiguousarray(corners.T, dtype=np.uint64))
        tab = self.tableau
        if scene.adaptive and not tab.fsal:
            raise ValueError(f"integrator {tab.name!r}: the numba kernel steps adaptively with FSAL pairs only")
        exponent = 1.0 / (min(tab.order, tab.err_order) + 1) if tab.adaptive else 0.0
        # Stage rows and, last, the step's weights: one table for the velocities, one for
        # the positions (the same numbers unless the method is partitioned).
        wv = np.vstack([tab.a, tab.b])
        wx = np.vstack([tab.a_pos, tab.b_pos])
        err = tab.b_err if tab.adaptive else np.zeros(tab.stages)
        self._tab = Tableau(wv=np.array(wv, dtype=float), wx=np.array(wx, dtype=float), c=np.array(tab.c, dtype=float),
                            err=np.array(err, dtype=float), fsal=bool(tab.fsal), exponent=exponent)
        self._constants = (bool(scene.adaptive), LAW_CODES[scene.damping], tab.a_x is not None)
        self._called: set[bool] = set()  # the paths (single or not) already run in this process

    def options(self) -> dict:
        return {"chunk": self.chunk, "threads": self.threads}

    def _path(self, single: bool) -> str:
        adaptive, _, partitioned = self._constants
        return (f"{'adaptive' if adaptive else 'fixed'} steps, {self.scene.damping} damping"
                f"{', a partitioned tableau' if partitioned else ''}, "
                f"{'one member at a time' if single else 'chunks of members'}")

    def _advance(self, st, n_steps, a, omega, record, b, stiffness, reading=None, sums=None):
        import numba

        sc = self.scene
        B = st.batch_size
        Q = np.ascontiguousarray(np.concatenate([st.positions, st.velocities], axis=2).transpose(2, 1, 0))
        T = n_steps // sc.record_every if record else 0
        N = self.network.n_masses
        shapes = {"positions": (T, 2, N, B), "velocities": (T, 2, N, B), "energy": (T, B), "phase": (T, B)}
        # A quantity not recorded gets a buffer of no samples; no reading, a ring of no masses.
        records = Records(**{name: np.empty(shape if name in record else (0,) + shape[1:])
                             for name, shape in shapes.items()}, **_ring_buffers(reading, sums))
        threads = self.threads or numba.get_num_threads()
        chunk = _chunk_size(B, threads, self.chunk)
        n_chunks = -(-B // chunk)
        single = chunk == 1
        run = entry_point(*self._constants, single)
        args = (Batch(q=Q, phase=st.phase, step=st.step, status=st.status, fail_step=st.fail_step,
                      energy_ref=st.energy_ref, rhs_evals=st.rhs_evals, step_size=st.step_size),
                Drive(amp=np.ascontiguousarray(a), omega=np.ascontiguousarray(omega), damping=np.ascontiguousarray(b),
                      stiffness=np.ascontiguousarray(stiffness)), self._net, self._tab,
                Call(n_steps=int(n_steps), dt=float(sc.dt), forcing=bool(sc.forcing),
                     min_stretch=float(sc.stability.min_stretch), max_growth=float(self.energy_growth_bound),
                     every=int(sc.record_every), chunk=int(chunk), rtol=float(sc.rtol), atol=float(sc.atol)),
                records)
        workers = min(threads, n_chunks)
        bounds = np.linspace(0, n_chunks, workers + 1).round().astype(int)
        sizes = (self.tableau.stages, self.network.n_masses, chunk, self.network.n_springs)

        def share(k):
            """Worker k's chunks, in buffers of its own."""
            run(*args, *work_buffers(*sizes), bounds[k], bounds[k + 1])

        def go():
            if workers == 1:
                share(0)
            else:
                list(_pool(workers).map(share, range(workers)))

        if single in self._called:
            go()
        else:
            with event.install_listener("numba:compile", _CompileNotice(self._path(single))):
                go()
            self._called.add(single)
        qt = Q.transpose(2, 1, 0)  # (B, N, 4)
        st.positions[...] = qt[..., 0:2]
        st.velocities[...] = qt[..., 2:4]
        for name, buf in record.items():
            # (T, 2, N, B) -> (B, T, N, 2) and (T, B) -> (B, T)
            buf[...] = getattr(records, name).transpose(3, 0, 2, 1) if buf.ndim == 4 else getattr(records, name).T
