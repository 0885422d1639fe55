"""Run forcing points (the paper's cases) on one scene as one batch, and read each run:
locking class, symmetry, inverted polygons, dominant oscillating lobe count."""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..kernel import build_kernel
from ..scene import Scene
from .chunks import Chunk, chunk_key, run_chunks
from .locking import Locking, LockingParams, classify_locking
from ..observables import radii
from .paper_cases import PaperCase
from .regime_map import outer_mass
from .shapes import InvertedPolygons, Symmetry, inverted_polygons, symmetry_of_run
from .spectra import peaks, spectrum
from .switch_on import settle


@dataclass(frozen=True)
class CaseRun:
    """How the cases are run.

    Args:
        transient: time discarded before the analysis window.
        window: time analysed (and recorded).
        sample_every: time between recorded samples.
        perturbation: std of the symmetry-breaking start displacement per coordinate.
        seed: its seed.
        f_scale: the model's f is f_scale × the paper's f′ (1: f′ is cyclic; 1/(2π):
            the paper's f′ is an angular frequency).
        axis_tolerance: quadrant rule of :mod:`drop_env.analysis.shapes` (radians).
        ramp: time over which a′ rises from 0 at the start (0: at once, as in the paper;
            see :mod:`drop_env.analysis.switch_on`), part of the transient.
    """

    transient: float = 150.0
    window: float = 150.0
    sample_every: float = 0.01
    perturbation: float = 0.01
    seed: int = 0
    f_scale: float = 1.0
    axis_tolerance: float = 0.05
    ramp: float = 0.0

    def __post_init__(self):
        for name in ("window", "sample_every", "f_scale"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name}={getattr(self, name)!r} must be a positive number")
        if not (np.isfinite(self.transient) and self.transient >= 0):
            raise ValueError(f"transient={self.transient!r} must be a time >= 0")
        if not (np.isfinite(self.perturbation) and self.perturbation >= 0):
            raise ValueError(f"perturbation={self.perturbation!r} must be >= 0")
        if not (0.0 <= self.ramp <= self.transient):
            raise ValueError(f"ramp={self.ramp!r} must lie in [0, transient={self.transient}]")


@dataclass(frozen=True, eq=False)
class CaseResult:
    """One case read on one scene. ``positions`` (T, N, 2) and ``phase`` (T,) of the
    window are kept for figures; ``outer_radius`` is the series the locking is read on."""

    case: PaperCase
    f_model: float
    status: str
    locking: Locking | None
    symmetry: Symmetry | None
    inverted: InvertedPolygons | None
    lobes: int
    amplitude: float
    positions: np.ndarray
    phase: np.ndarray
    times: np.ndarray

    @property
    def outer_radius(self) -> np.ndarray:
        return radii(self.positions[:, self.mass])

    mass: int = 0
    network_spec: object = None
    axis_tolerance: float = 0.05
    free_line: float = float("nan")

    @property
    def agrees(self) -> bool:
        """Whether the locking class is the one the paper reports."""
        return self.locking is not None and self.locking.kind == self.case.ratio


def free_line(x, dt: float, f_p: float) -> float:
    """Frequency of the strongest spectral line of ``x`` above two bins (slower is drift)
    that is not the forcing or one of its harmonics m f_p (NaN if there is none): the
    strongest motion the forcing does not drive directly."""
    spec = spectrum(x, dt)
    tol = 2.0 * spec.resolution
    for f, _ in peaks(spec, fmin=tol, count=64):
        m = max(1, round(f / f_p))
        if abs(f - m * f_p) > tol:
            return f
    return float("nan")


def _case_set(scene: Scene, cases: tuple, run: CaseRun, backend: str, params: LockingParams,
              keep_series: bool) -> tuple[list[CaseResult], float]:
    """One set of cases run as one batch and read (a chunk of :func:`run_case_sets`):
    the results and the seconds it took where it ran."""
    t0 = time.perf_counter()
    every = max(1, int(round(run.sample_every / scene.dt)))
    k_free = build_kernel(replace(scene, record=(), record_every=1), backend=backend)
    k_rec = build_kernel(replace(scene, record=("positions", "phase"), record_every=every), backend=backend)
    net = k_free.network
    a = np.array([c.a for c in cases])
    f = np.array([c.f for c in cases]) * run.f_scale
    st = k_free.initial_state(batch=len(cases), perturbation=run.perturbation, rng=run.seed)
    st = settle(k_free, st, a, f, run.transient, run.ramp)
    n = int(round(run.window / scene.dt)) // every * every
    roll = k_rec.advance(st, n, a, f)
    pos, ph = roll.record["positions"], roll.record["phase"]
    times = roll.sample_steps * scene.dt
    mass = outer_mass(net)
    sample_dt = every * scene.dt
    out = []
    outer = len(net.layers) - 1
    for b, c in enumerate(cases):
        status = roll.state.reasons()[b]
        x = radii(pos[b, :, mass])
        if status != "ok":
            out.append(CaseResult(c, float(f[b]), status, None, None, None, 0, float(x.std()),
                                  pos[b], ph[b], times[b], mass, scene.network, run.axis_tolerance))
            continue
        lk = classify_locking(x, sample_dt, float(f[b]), t0=float(times[b, 0]), params=params)
        free = free_line(x, sample_dt, float(f[b]))
        sym = symmetry_of_run(pos[b], axis_tolerance=run.axis_tolerance)
        # inverted polygons within one motion period (q forcing periods; one when unlocked)
        q = lk.q or 1
        span = min(pos.shape[1], int(round(q / f[b] / sample_dt)) + 1)
        inv = inverted_polygons(pos[b, -span:], net, outer)
        start = pos.shape[1] - span  # report sample indices of the whole window
        inv = replace(inv, first=inv.first + start, second=inv.second + start)
        out.append(CaseResult(c, float(f[b]), status, lk, sym, inv, inv.lobes, float(x.std()),
                              pos[b], ph[b], times[b], mass, scene.network, run.axis_tolerance, free))
    if not keep_series:
        # copies: a view of the batch's record would keep all of it in memory
        out = [replace(r, positions=r.positions[:0].copy(), phase=r.phase[:0].copy(), times=r.times[:0].copy())
               for r in out]
    return out, time.perf_counter() - t0


def run_case_sets(sets, *, backend: str = "numba", params: LockingParams = LockingParams(),
                  keep_series: bool = True, executor: str = "local", address: str | None = None,
                  progress: bool = False, desc: str = "case runs") -> list[tuple[list[CaseResult], float]]:
    """Run each ``(scene, cases, run)`` of ``sets`` as one batch (one chunk of
    :func:`~drop_env.analysis.chunks.run_chunks`, so that on ``executor="ray"`` the sets
    run at the same time) and read it. Returns, per set, its results (as
    :func:`run_cases`) and the seconds its run took."""
    chunks = []
    for scene, cases, run in sets:
        cases = tuple(cases)
        if not cases or not all(isinstance(c, PaperCase) for c in cases):
            raise ValueError("cases must be a non-empty sequence of PaperCase (see drop_env.analysis.paper_cases)")
        if not isinstance(scene, Scene) or not isinstance(run, CaseRun):
            raise ValueError(f"each set is (Scene, cases, CaseRun); got ({scene!r}, ..., {run!r})")
        args = (scene, cases, run, backend, params, keep_series)
        chunks.append(Chunk(chunk_key(*args), _case_set, args, cost=len(cases)))
    return run_chunks(chunks, executor=executor, address=address, progress=progress, desc=desc, unit="case")


def run_cases(scene: Scene, cases, run: CaseRun = CaseRun(), *, backend: str = "numba",
              params: LockingParams = LockingParams(), keep_series: bool = True,
              executor: str = "local", address: str | None = None) -> list[CaseResult]:
    """Run every case of ``cases`` on ``scene`` as one batch and read it; without
    ``keep_series`` the results hold the verdicts only (the series are dropped).
    ``executor``/``address``: where the batch runs (:func:`run_case_sets`)."""
    ((results, _),) = run_case_sets([(scene, cases, run)], backend=backend, params=params, keep_series=keep_series,
                                    executor=executor, address=address)
    return results
