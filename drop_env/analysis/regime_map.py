"""Regime maps: the locking class over an (a′, f′) grid, the paper's last figure.

The grid is run as batches of the kernel (one member per grid point, the kernel is
parallel over members), chunk by chunk, by :func:`~drop_env.analysis.chunks.run_chunks`
(here or on a Ray cluster); each finished chunk is written to the cache folder under a
name that hashes the scene and the sweep, so an interrupted sweep resumes where it
stopped and a changed sweep never reads stale results.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, replace

import numpy as np

from ..kernel import build_kernel
from ..scene import Scene
from .chunks import Chunk, run_chunks
from .locking import KINDS, LABEL_NAMES, LockingParams, classify_locking
from ..observables import polygon_modes, radii
from ..physics.stability import FOLDED
from .shapes import quadrant_imbalance
from .switch_on import settle


@dataclass(frozen=True)
class Sweep:
    """An (a′, f′) grid and how each point is run and read.

    Args:
        a: (lo, hi, n) of the forcing amplitudes a′ (inclusive, evenly spaced).
        f: (lo, hi, n) of the forcing frequencies f′ (cycles per unit time).
        transient: time run and discarded before the analysis window.
        window: time analysed.
        sample_every: time between analysed samples.
        perturbation: symmetry-breaking displacement of the start (std per coordinate).
        seed: seed of the perturbation (the same draw for every grid point).
        chunk: grid points per kernel batch.
        axis_tolerance: quadrant rule of :mod:`drop_env.analysis.shapes` (radians).
        ramp: time over which a′ rises from 0 at the start (0: at once, as in the
            paper; see :mod:`drop_env.analysis.switch_on`), part of the transient.
    """

    a: tuple[float, float, int] = (0.25, 8.0, 60)
    f: tuple[float, float, int] = (0.1, 2.0, 60)
    transient: float = 100.0
    window: float = 100.0
    sample_every: float = 0.02
    perturbation: float = 0.01
    seed: int = 0
    chunk: int = 450
    axis_tolerance: float = 0.05
    ramp: float = 0.0

    def __post_init__(self):
        for name in ("a", "f"):
            lo, hi, n = getattr(self, name)
            if not (isinstance(n, int) and n >= 1 and np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi):
                raise ValueError(f"{name}={getattr(self, name)!r} must be (lo, hi, n) with 0 <= lo <= hi and an integer n >= 1")
        if self.f[0] <= 0:
            raise ValueError(f"f={self.f!r}: frequencies must be > 0")
        for name in ("transient", "window", "sample_every"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0) or (name != "transient" and v == 0):
                raise ValueError(f"{name}={v!r} must be a positive time")
        if not (0.0 <= self.ramp <= self.transient):
            raise ValueError(f"ramp={self.ramp!r} must lie in [0, transient={self.transient}]")
        if not (isinstance(self.chunk, int) and self.chunk >= 1):
            raise ValueError(f"chunk={self.chunk!r} must be an integer >= 1")

    @property
    def a_values(self) -> np.ndarray:
        return np.linspace(*self.a[:2], self.a[2])

    @property
    def f_values(self) -> np.ndarray:
        return np.linspace(*self.f[:2], self.f[2])

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """a′ and f′ of every grid point, flattened with f′ varying fastest."""
        A, F = np.meshgrid(self.a_values, self.f_values, indexing="ij")
        return A.ravel(), F.ravel()


# Points whose run stopped: a folded network (a failure of the model under slow strong
# forcing, drop_env.physics.stability) is told apart from every other blow-up.
BLOW_UP_LABEL, FOLDED_LABEL = -1, -2
STOPPED_KINDS = ("blow-up", "folded")
STOPPED_NAMES = {BLOW_UP_LABEL: "blow-up", FOLDED_LABEL: "folded"}

FIELDS = ("label", "kind", "p", "q", "ratio", "confidence", "status", "imbalance", "lobes", "amplitude")


@dataclass(frozen=True, eq=False)
class RegimeMap:
    """Per grid point (shape (n_a, n_f)): the paper's ``label``, the ``kind`` index
    into ``KINDS``, ``p``/``q`` (0 where not locked), ``ratio`` f_n/f_p, ``confidence``,
    the kernel ``status`` (non-zero: stopped; label −2 folded, −1 any other blow-up), the largest quadrant
    ``imbalance`` over the window, the dominant oscillating ``lobes`` of the outer layer and
    the rms ``amplitude`` of the analysed radius."""

    sweep: Sweep
    scene: Scene
    data: dict

    def __getattr__(self, name):
        if name in FIELDS:
            return self.data[name]
        raise AttributeError(name)

    @property
    def kinds(self) -> np.ndarray:
        return np.asarray(KINDS + STOPPED_KINDS, dtype=object)[self.data["kind"]]


# Part of every cache key: raised whenever the reading of a chunk changes, so that a cache
# written by an older reading is never taken for this one's (2: folded points labelled -2).
READING_VERSION = 2


def _key(scene: Scene, sweep: Sweep, mass: int) -> str:
    text = json.dumps([repr(scene), asdict(sweep), mass, READING_VERSION], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def outer_mass(network) -> int:
    """Index of the outer layer's first mass (angle 0), the one the paper's figures read."""
    return int(network.layer_slices[-1].start)


def _regime_chunk(scene: Scene, sweep: Sweep, backend: str, params: LockingParams, first: int, last: int) -> dict:
    """Grid points ``first:last`` of ``sweep`` on ``scene``, run as one batch and read:
    one value per point for each of ``FIELDS``. Builds its own kernels, so that a chunk
    is a few small arguments wherever it runs."""
    every = max(1, int(round(sweep.sample_every / scene.dt)))
    k_free = build_kernel(replace(scene, record=(), record_every=1), backend=backend)
    k_rec = build_kernel(replace(scene, record=("positions",), record_every=every), backend=backend)
    net = k_free.network
    mass = outer_mass(net)
    index = np.arange(first, last)  # into sweep.points(), f′ varying fastest
    a, f = sweep.a_values[index // sweep.f[2]], sweep.f_values[index % sweep.f[2]]
    dt = scene.dt
    st = k_free.initial_state(batch=a.size, perturbation=sweep.perturbation, rng=sweep.seed)
    st = settle(k_free, st, a, f, sweep.transient, sweep.ramp)
    n_total = int(round(sweep.window / dt)) // every * every
    seg = max(every, int(round(5.0 / dt)) // every * every)
    B = a.size
    series, imb = [], np.zeros(B)
    K = net.layers[-1] // 2
    c_sum = np.zeros((B, K), complex)
    c2_sum = np.zeros((B, K))
    n_samples = 0
    done = 0
    while done < n_total:
        n = min(seg, n_total - done)
        roll = k_rec.advance(st, n, a, f)
        st = roll.state
        pos = roll.record["positions"]
        series.append(radii(pos[:, :, mass]))
        imb = np.maximum(imb, quadrant_imbalance(pos, axis_tolerance=sweep.axis_tolerance).max(axis=1))
        pm = polygon_modes(pos, net, len(net.layers) - 1)
        c = 0.5 * pm.amplitude * np.exp(-1j * pm.phase)
        c_sum += c.sum(axis=1)
        c2_sum += (np.abs(c) ** 2).sum(axis=1)
        n_samples += pos.shape[1]
        done += n
    x = np.concatenate(series, axis=1)
    sample_dt = every * dt
    out = {name: np.zeros(B) for name in FIELDS}
    fluct = np.sqrt(np.maximum(c2_sum / n_samples - np.abs(c_sum / n_samples) ** 2, 0.0))
    out["lobes"] = np.argmax(fluct, axis=1) + 1.0
    out["imbalance"] = imb
    out["status"] = st.status.astype(float)
    out["amplitude"] = x.std(axis=1)
    for b in range(B):
        if st.status[b] != 0:
            folded = st.status[b] == FOLDED
            out["label"][b] = FOLDED_LABEL if folded else BLOW_UP_LABEL
            out["kind"][b] = len(KINDS) + folded
            out["ratio"][b] = np.nan
            continue
        lk = classify_locking(x[b], sample_dt, float(f[b]), params=params)
        out["label"][b] = lk.label
        out["kind"][b] = KINDS.index(lk.kind)
        out["p"][b] = lk.p or 0
        out["q"][b] = lk.q or 0
        out["ratio"][b] = lk.ratio
        out["confidence"][b] = lk.confidence
    return out


def regime_chunks(scene: Scene, sweep: Sweep = Sweep(), *, backend: str = "numba",
                  params: LockingParams = LockingParams()) -> list[Chunk]:
    """The chunks of ``sweep`` on ``scene`` (``sweep.chunk`` grid points each), for
    :func:`~drop_env.analysis.chunks.run_chunks`; :func:`assemble` turns their results
    into the map. Several maps' chunks can go to one ``run_chunks`` call."""
    if not isinstance(scene, Scene):
        raise ValueError(f"scene={scene!r} must be a drop_env.Scene")
    if not isinstance(sweep, Sweep):
        raise ValueError(f"sweep={sweep!r} must be a Sweep(...)")
    mass = outer_mass(build_kernel(replace(scene, record=(), record_every=1), backend=backend).network)
    n = sweep.a[2] * sweep.f[2]
    # the names a map's chunks have always had in the cache, so existing caches stay valid
    key = _key(scene, sweep, mass) + f"-{hashlib.sha256(repr(params).encode()).hexdigest()[:8]}"
    bounds = [(lo, min(lo + sweep.chunk, n)) for lo in range(0, n, sweep.chunk)]
    return [Chunk(f"{key}-chunk{c:04d}", _regime_chunk, (scene, sweep, backend, params, lo, hi), cost=hi - lo)
            for c, (lo, hi) in enumerate(bounds)]


def assemble(scene: Scene, sweep: Sweep, parts) -> RegimeMap:
    """The map from the results of :func:`regime_chunks`, in their order."""
    shape = (sweep.a[2], sweep.f[2])
    data = {name: np.concatenate([p[name] for p in parts]).reshape(shape) for name in FIELDS}
    for name in ("label", "kind", "p", "q", "status", "lobes"):
        data[name] = data[name].astype(int)
    return RegimeMap(sweep, scene, data)


def sweep_regimes(scene: Scene, sweep: Sweep = Sweep(), *, cache_dir=None, backend: str = "numba",
                  params: LockingParams = LockingParams(), progress: bool = True, desc: str = "regime map",
                  executor: str = "local", address: str | None = None) -> RegimeMap:
    """Run the grid of ``sweep`` on ``scene`` (its record settings are replaced by what
    the sweep needs) and classify every point. With ``cache_dir`` each chunk is stored
    there and read back on a later call with the same scene and sweep. ``executor`` and
    ``address`` say where the chunks run (:func:`~drop_env.analysis.chunks.run_chunks`);
    the map is the same bit for bit wherever they do."""
    chunks = regime_chunks(scene, sweep, backend=backend, params=params)
    parts = run_chunks(chunks, cache_dir=cache_dir, executor=executor, address=address, progress=progress,
                       desc=desc, unit="point")
    return assemble(scene, sweep, parts)


LABEL_COLOURS = {-2: "#7f3b08", -1: "#000000", 0: "#bdbdbd", 1: "#4c72b0", 2: "#dd8452", 3: "#55a868", 4: "#c44e52", 5: "#8172b3"}


def plot_regime_map(rmap: RegimeMap, path, *, title: str = "", marks=()) -> None:
    """Draw the map with the paper's labels 0–4 (5: other p/q, −1: blow-up, −2: folded) over a′
    (x) and f′ (y), with optional ``marks`` [(a′, f′, text)], and save a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    labels = sorted(LABEL_COLOURS)
    cmap = ListedColormap([LABEL_COLOURS[k] for k in labels])
    norm = BoundaryNorm(np.arange(labels[0] - 0.5, labels[-1] + 1.5), cmap.N)
    a, f = rmap.sweep.a_values, rmap.sweep.f_values
    fig, ax = plt.subplots(figsize=(7.2, 6))
    da = (a[1] - a[0]) / 2 if a.size > 1 else 0.5
    df = (f[1] - f[0]) / 2 if f.size > 1 else 0.5
    im = ax.imshow(rmap.label.T, origin="lower", aspect="auto", cmap=cmap, norm=norm,
                   extent=(a[0] - da, a[-1] + da, f[0] - df, f[-1] + df), interpolation="nearest")
    for x, y, text in marks:
        ax.plot(x, y, "k+", markersize=9, mew=1.5)
        ax.annotate(text, (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7)
    cb = fig.colorbar(im, ax=ax, ticks=labels)
    cb.ax.set_yticklabels([STOPPED_NAMES[k] if k < 0 else LABEL_NAMES[k] for k in labels], fontsize=8)
    ax.set_xlabel("a′ (forcing amplitude)")
    ax.set_ylabel("f′ (forcing frequency, cycles per unit time)")
    ax.set_title(title or f"regime map {a.size}×{f.size}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
