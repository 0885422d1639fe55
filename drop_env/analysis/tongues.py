"""Tongue maps: which polygon constant forcing (a′, f′) builds from the envs' reset state.

For every cell (a′, f′) the network starts from the state an environment resets to
(the relaxed equilibrium, every free coordinate displaced by N(0, perturbation²) drawn
from ``seed``, phase 0) and is forced at constant a′ sin(2π f′ t) for ``duration`` time
units. The outer ring's shape is read as the polygon reward reads it
(:func:`drop_env.observables.polygon_modes` about the equilibrium radii): over a set of
samples, lobe count n has the share Σ_t A_n² / (Σ_t Σ_k A_k² + T·deform_floor²).

Per cell and start:

* ``dominant``, ``share``: the lobe count with the largest share over the last
  ``window`` time units, and that share;
* ``buildup``: the time from which the share of ``dominant`` *holds*: the run is cut
  into blocks of a whole number of forcing periods, each at least ``block`` time units
  long, starting at t = 0; the share holds from the start of block k0 when every block
  from k0 to the end of the run has a share of at least ``hold``. The start is
  *settled* when that time is at most ``duration − window`` (the share holds through
  the whole window at least); otherwise ``buildup`` is NaN;
* ``ratio``: the response ratio of the dominant lobe count's oscillation, f_n/f′, from
  the stroboscopic classifier of :mod:`drop_env.analysis.locking` applied to its mode
  coefficient over the window: ``"1"``, ``"1/2"``, ``"other"`` (other p/q,
  quasi-periodic or aperiodic) or ``"none"`` (the window's rms deformation is below
  ``deform_floor``: no polygon to speak of);
* ``status``: the kernel's stop code (0 intact); ``folded`` (triangles inverted, the
  kernel's FOLDED stop) and ``blown_up`` (any other stop) are read from it.

A second start tests multistability: the state reached in the nearest cell along f′
(same a′, within ``donor_reach``) whose first start settled in another lobe count (a
neighbouring tongue), at its own forcing phase, continued under this cell's forcing;
where no such cell exists, the relaxed state with the larger ``second_perturbation``
(seed + 1). A cell is ``multistable`` when both starts stay intact and settle, in
different lobe counts. The reach is short on purpose: the cubic damping hardly damps a
small free oscillation (its amplitude decays as t^(-1/2)), so a shape carried far from
its tongue rings on for hundreds of time units without any forcing sustaining it.

The map is a pure function of (scene, cells, protocol): each chunk of cells is one
batched kernel run (:mod:`drop_env.analysis.chunks`), cached and resumable, and runs on
any executor ``run_chunks`` offers.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..kernel import build_kernel
from ..observables import polygon_modes, radii
from ..physics.stability import FOLDED, OK, Stability
from ..scene import Scene
from .chunks import Chunk, chunk_key, run_chunks
from .locking import KINDS, LockingParams, classify_locking

RATIOS = ("none", "1", "1/2", "other")


def tongue_scene(dt: float = 0.04) -> Scene:
    """The environments' dynamics (triangulated 1-8-16-24, axial damping b′ = 1, RK4,
    the relaxed start) at step ``dt`` (default: the step the maps run at, chosen by
    comparison with dt = 0.001, docs/TONGUES.md), with folding detection on."""
    return Scene(damping="axial", b=1.0, integrator="rk4", dt=dt, start="relaxed",
                 stability=Stability(detect_folding=True))


def _positive(name, value):
    if isinstance(value, bool) or not (isinstance(value, (int, float, np.floating, np.integer))
                                       and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}={value!r} must be a positive finite number")
    return float(value)


def _multiple(big: float, small: float) -> bool:
    k = big / small
    return abs(k - round(k)) < 1e-9 * max(1.0, k) and round(k) >= 1


@dataclass(frozen=True)
class TongueProtocol:
    """How every cell is run and read (times in nondimensional time units).

    Args:
        duration: time each start is forced.
        window: the last part of the run that gives the dominant lobe count, its share
            and the response ratio.
        block: shortest block of the build-up reading (blocks are whole forcing periods).
        sample: spacing of the samples the blocks are read from.
        window_sample: spacing of the samples in the window (the ratio needs a finer one).
        perturbation, seed: the reset displacement (std per coordinate) and its seed,
            the same draw for every cell, as an environment reset with that seed.
        second_perturbation: the displacement of the second start where no neighbouring
            tongue offers a state (seed + 1).
        donor_reach: how far along f′ (same a′) a neighbouring tongue's state is taken from.
        hold: the share that must hold for the build-up.
        deform_floor: the polygon reward's floor (rms deformation in rest lengths).
        ring: the ring read (1 = innermost, -1 = outermost).
        segment: time per kernel call inside a chunk (bounds the memory of the records).
        chunk: cells per chunk (one batched kernel run each).
        locking: tolerances of the ratio classifier.
    """

    duration: float = 1000.0
    window: float = 100.0
    block: float = 5.0
    sample: float = 0.2
    window_sample: float = 0.04
    perturbation: float = 0.01
    seed: int = 0
    second_perturbation: float = 0.1
    donor_reach: float = 0.05
    hold: float = 0.5
    deform_floor: float = 0.01
    ring: int = -1
    segment: float = 20.0
    chunk: int = 64
    locking: LockingParams = field(default_factory=LockingParams)

    def __post_init__(self):
        for name in ("duration", "window", "block", "sample", "window_sample", "deform_floor", "segment", "donor_reach"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        if self.window > self.duration:
            raise ValueError(f"window={self.window} exceeds duration={self.duration}; the window is the run's last part")
        if not (_multiple(self.sample, self.window_sample) and _multiple(self.window, self.sample)
                and (self.duration == self.window or _multiple(self.duration - self.window, self.sample))
                and _multiple(self.segment, self.sample)):
            raise ValueError(f"sample={self.sample} must be a multiple of window_sample={self.window_sample}, and "
                             f"window={self.window}, duration - window and segment={self.segment} multiples of sample")
        for name in ("perturbation", "second_perturbation"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}={v!r} must be a finite number >= 0, e.g. 0.01")
        if not (0 < self.hold < 1):
            raise ValueError(f"hold={self.hold!r} must lie in (0, 1), e.g. 0.5")
        for name, low in (("seed", 0), ("chunk", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"{name}={v!r} must be an integer >= {low}")
        if isinstance(self.ring, bool) or not isinstance(self.ring, int) or self.ring == 0:
            raise ValueError(f"ring={self.ring!r} must be a ring index (1 = innermost, -1 = outermost)")
        if not isinstance(self.locking, LockingParams):
            raise ValueError(f"locking={self.locking!r} must be a LockingParams(...)")


def _steps(time: float, dt: float, name: str) -> int:
    if not _multiple(time, dt):
        raise ValueError(f"{name}={time} is not a whole number of steps dt={dt}; choose a dt that divides it "
                         "(e.g. 0.02, 0.01, 0.005, 0.001)")
    return int(round(time / dt))


def _ring_index(network, ring: int) -> int:
    r = ring if ring > 0 else len(network.layers) + ring
    if not 1 <= r < len(network.layers):
        raise ValueError(f"ring={ring} is not a ring of layers={network.layers}")
    return r


def _block_shares(power: np.ndarray, f: np.ndarray, p: TongueProtocol):
    """Shares per block (B, n_blocks, K), block start times (B, n_blocks) and a mask of
    the blocks each member has (blocks of whole forcing periods, >= p.block)."""
    B, T, K = power.shape
    length = np.ceil(p.block * f - 1e-9) / f  # whole forcing periods
    n_blocks = np.floor(T * p.sample / length + 1e-9).astype(int)
    k = np.arange(n_blocks.max() + 1)
    bounds = np.minimum(np.rint(k[None, :] * length[:, None] / p.sample).astype(int), T)
    cum = np.concatenate([np.zeros((B, 1, K)), np.cumsum(power, axis=1)], axis=1)
    at = np.take_along_axis(cum, bounds[:, :, None], axis=1)
    block_power = np.diff(at, axis=1)
    counts = np.diff(bounds, axis=1)[:, :, None]
    denom = block_power.sum(axis=-1, keepdims=True) + counts * p.deform_floor**2
    shares = np.divide(block_power, denom, out=np.zeros_like(block_power), where=counts > 0)
    valid = k[None, :-1] < n_blocks[:, None]
    return shares, bounds[:, :-1] * p.sample, valid


def _buildup(block_share: np.ndarray, starts: np.ndarray, valid: np.ndarray, hold: float, latest: float) -> np.ndarray:
    """Start of the first block from which every later block holds the share (B,);
    NaN unless that start is at most ``latest``."""
    bad = valid & ~(block_share >= hold)
    n = valid.sum(axis=1)
    last_bad = np.where(bad.any(axis=1), valid.shape[1] - 1 - np.argmax(bad[:, ::-1], axis=1), -1)
    first = np.minimum(last_bad + 1, valid.shape[1] - 1)
    t = starts[np.arange(len(n)), first]
    return np.where((n > 0) & (last_bad < n - 1) & (t <= latest + 1e-9), t, np.nan)


def _ratio(amplitude: np.ndarray, phase: np.ndarray, dt: float, f: float, params: LockingParams) -> tuple[int, int, float]:
    """Ratio class, locking kind and response frequency of one lobe count's mode
    coefficient c = A e^{-iφ} (T,), projected on its principal axis so that a standing
    wave reads as a signed oscillation."""
    c = amplitude * np.exp(-1j * phase)
    z = np.stack([c.real - c.real.mean(), c.imag - c.imag.mean()])
    _, vec = np.linalg.eigh(z @ z.T)
    x = vec[:, -1] @ z
    lk = classify_locking(x, dt, f, params=params)
    ratio = {"1": 1, "1/2": 2, "none": 0}.get(lk.kind, 3)
    return ratio, KINDS.index(lk.kind), lk.f_n


FIELDS = ("dominant", "share", "buildup", "ratio", "kind", "response_frequency", "deformation", "status",
          "fail_time")


def run_cells(scene: Scene, protocol: TongueProtocol, a, f, positions=None, velocities=None, phase=None,
              backend: str = "numba") -> dict:
    """One batched run of the cells (a′, f′) (B,) and its reading (a chunk's work).

    Every member starts from ``positions``/``velocities`` (B, N, 2) at forcing
    ``phase`` (B,), or, where these are None, from the protocol's reset state. Returns
    the fields of :data:`FIELDS` (B,), ``lobe_shares`` (B, K) over the window and the
    final ``positions``, ``velocities`` and ``phase``."""
    p = protocol
    a = np.asarray(a, dtype=float)
    f = np.asarray(f, dtype=float)
    B = a.size
    dt = scene.dt
    every = _steps(p.sample, dt, "sample")
    every_w = _steps(p.window_sample, dt, "window_sample")
    k_build = build_kernel(replace(scene, record=("positions",), record_every=every), backend=backend)
    k_window = build_kernel(replace(scene, record=("positions",), record_every=every_w), backend=backend)
    net = k_build.network
    ring = _ring_index(net, p.ring)
    eq = np.array(k_build.start_positions)
    reference = radii(eq)[net.layer_slices[ring]]
    if positions is None:
        start = k_build.initial_state(1, perturbation=p.perturbation, rng=p.seed, positions=eq)
        st = k_build.initial_state(B, positions=np.broadcast_to(start.positions, (B,) + eq.shape))
    else:
        st = k_build.initial_state(B, positions=positions, velocities=velocities, phase=phase)

    def run(kernel, time, seg_steps):
        nonlocal st
        amp, ph = [], []
        left = int(round(time / dt))
        while left > 0:
            n = min(seg_steps, left)
            roll = kernel.advance(st, n, a, f)
            st = roll.state
            pm = polygon_modes(roll.record["positions"], net, ring, reference=reference)
            amp.append(pm.amplitude)
            ph.append(pm.phase)
            left -= n
        K = net.layers[ring] // 2
        return (np.concatenate(amp, axis=1) if amp else np.zeros((B, 0, K)),
                np.concatenate(ph, axis=1) if ph else np.zeros((B, 0, K)))

    seg = _steps(p.segment, dt, "segment")
    amp_build, _ = run(k_build, p.duration - p.window, seg)
    amp_win, ph_win = run(k_window, p.window, seg)
    stride = int(round(p.sample / p.window_sample))
    coarse = np.concatenate([amp_build, amp_win[:, stride - 1::stride]], axis=1) ** 2

    power = np.sum(amp_win**2, axis=1)  # (B, K) over the window
    T = amp_win.shape[1]
    lobe_shares = power / (power.sum(axis=-1, keepdims=True) + T * p.deform_floor**2)
    dom = np.argmax(power, axis=-1)
    shares, starts, valid = _block_shares(coarse, f, p)
    out = {
        "dominant": dom + 1,
        "share": lobe_shares[np.arange(B), dom],
        "buildup": _buildup(shares[np.arange(B), :, dom], starts, valid, p.hold, p.duration - p.window),
        "deformation": np.sqrt(power.sum(axis=-1) / T),
        "ratio": np.zeros(B, int),
        "kind": np.full(B, KINDS.index("none")),
        "response_frequency": np.full(B, np.nan),
        "status": st.status.astype(int),
        "fail_time": np.where(st.status != OK, st.fail_step * dt, np.nan),
        "lobe_shares": lobe_shares,
    }
    for b in range(B):
        if st.status[b] != OK or out["deformation"][b] < p.deform_floor:
            continue
        out["ratio"][b], out["kind"][b], out["response_frequency"][b] = _ratio(
            amp_win[b, :, dom[b]], ph_win[b, :, dom[b]], p.window_sample, float(f[b]), p.locking)
    stopped = st.status != OK
    out["dominant"][stopped] = 0
    for name in ("share", "buildup", "deformation"):
        out[name][stopped] = np.nan
    out["lobe_shares"][stopped] = np.nan
    out.update(positions=st.positions, velocities=st.velocities, phase=st.phase)
    return out


@dataclass(frozen=True, eq=False)
class TongueMap:
    """The map over cells (a′, f′) (C,). ``first`` and ``second`` hold the fields of
    each start (:data:`FIELDS` and ``lobe_shares`` (C, K)); ``donor`` (C,) is the cell
    whose state the second start took (-1: the perturbed start)."""

    scene: Scene
    protocol: TongueProtocol
    a: np.ndarray
    f: np.ndarray
    first: dict
    second: dict
    donor: np.ndarray
    backend: str = "numba"

    @property
    def folded(self) -> np.ndarray:
        """(2, C) bool: the start stopped because the network folded."""
        return np.stack([self.first["status"], self.second["status"]]) == FOLDED

    @property
    def blown_up(self) -> np.ndarray:
        """(2, C) bool: the start stopped for any other reason (a blow-up)."""
        st = np.stack([self.first["status"], self.second["status"]])
        return (st != OK) & ~self.folded

    @property
    def settled(self) -> np.ndarray:
        """(2, C) bool: intact, and the dominant share holds to the end of the run."""
        return np.isfinite(np.stack([self.first["buildup"], self.second["buildup"]]))

    @property
    def multistable(self) -> np.ndarray:
        """(C,) bool: both starts settle, in different lobe counts."""
        return self.settled.all(axis=0) & (self.first["dominant"] != self.second["dominant"])

    def ratio_names(self, start: int = 0) -> np.ndarray:
        return np.asarray(RATIOS, dtype=object)[(self.first, self.second)[start]["ratio"]]

    def grid(self, name: str, start: int = 0):
        """Field ``name`` of a start on the (a′, f′) grid the cells form: the a′ values,
        the f′ values and an (n_a, n_f) array (NaN where a grid point is not a cell)."""
        values = {"folded": self.folded[start], "blown_up": self.blown_up[start],
                  "settled": self.settled[start], "multistable": self.multistable}.get(name)
        if values is None:
            values = (self.first, self.second)[start][name]
        av, ai = np.unique(self.a, return_inverse=True)
        fv, fi = np.unique(self.f, return_inverse=True)
        g = np.full((av.size, fv.size), np.nan)
        g[ai, fi] = values
        return av, fv, g

    def save(self, path) -> Path:
        """A compact .npz: the cells, both starts' fields (``first_*``, ``second_*``),
        ``donor``, ``multistable``, ``folded``, and ``meta`` (JSON: scene, protocol,
        field descriptions)."""
        path = Path(path)
        data = {"a": self.a, "f": self.f, "donor": self.donor.astype(np.int32),
                "multistable": self.multistable, "folded": self.folded, "blown_up": self.blown_up}
        for tag, d in (("first", self.first), ("second", self.second)):
            for name, v in d.items():
                v = np.asarray(v)
                data[f"{tag}_{name}"] = v.astype(np.float32) if v.dtype.kind == "f" else v.astype(np.int16)
        meta = {
            "about": __doc__,
            "scene": _scene_json(self.scene), "protocol": asdict(self.protocol), "backend": self.backend,
            "ratios": list(RATIOS), "kinds": list(KINDS), "folded_code": FOLDED,
            "fields": FIELD_DOCS,
        }
        np.savez_compressed(path, meta=json.dumps(meta), **data)
        return path


FIELD_DOCS = {
    "a, f": "forcing amplitude a′ and frequency f′ of each cell (C,)",
    "first_*, second_*": "the fields of the first start (the env reset state) and the second start",
    "dominant": "lobe count with the largest share of the outer ring's deformation over the window (0: stopped)",
    "share": "that share, as the polygon reward computes it over the window's samples",
    "lobe_shares": "(C, K) share of every lobe count 1..K over the window",
    "buildup": "time from which the dominant share holds >= hold in every block to the end; NaN when that is "
               "later than duration - window (not settled)",
    "ratio": "index into ratios: none, 1, 1/2, other (f_n/f′ of the dominant lobe count's oscillation)",
    "kind": "index into kinds: the locking classifier's verdict",
    "response_frequency": "f_n of the dominant lobe count's oscillation (cycles per unit time)",
    "deformation": "rms deformation over the window (rest lengths)",
    "status": "kernel stop code (0 intact; folded_code: folded)",
    "fail_time": "time at which the start stopped (NaN: intact)",
    "donor": "index of the cell whose final state started the second start (-1: perturbed reset state)",
    "multistable": "both starts settled, in different lobe counts",
    "folded, blown_up": "(2, C) per start",
}


def _scene_json(scene: Scene) -> dict:
    return json.loads(json.dumps(asdict(scene), default=str))


def _chunks(tag, fn, scene, protocol, backend, a, f, starts=None, key_extra=()):
    chunks = []
    for lo in range(0, a.size, protocol.chunk):
        sl = slice(lo, lo + protocol.chunk)
        args = (scene, protocol, a[sl], f[sl])
        if starts is not None:
            args += tuple(s[sl] for s in starts)
        else:
            args += (None, None, None)
        key = chunk_key(tag, repr(scene), asdict(protocol), backend, a[sl].tolist(), f[sl].tolist(),
                        *[k[sl].tolist() for k in key_extra])
        chunks.append(Chunk(key, fn, args + (backend,), cost=float(a[sl].size * protocol.duration)))
    return chunks


def _concat(parts: list[dict]) -> dict:
    return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}


def choose_donors(a: np.ndarray, f: np.ndarray, first: dict, reach: float) -> np.ndarray:
    """For every cell, the nearest cell along f′, at the same a′ and at most ``reach``
    away, whose first start settled (intact, polygon above the floor) in a different
    lobe count (for a cell that stopped: in any). Ties go to the lower f′; -1 where
    there is none."""
    settled = np.isfinite(first["buildup"]) & (first["ratio"] != 0)
    donor = np.full(a.size, -1)
    for i in range(a.size):
        ok = settled & (a == a[i]) & (first["dominant"] != first["dominant"][i]) & (np.abs(f - f[i]) <= reach + 1e-9)
        ok[i] = False
        if ok.any():
            j = np.flatnonzero(ok)
            dist = np.abs(f[j] - f[i])
            best = j[dist == dist.min()]
            donor[i] = best[np.argmin(f[best])]
    return donor


def tongue_map(scene: Scene, a, f, protocol: TongueProtocol = TongueProtocol(), *, backend: str = "numba",
               cache_dir=None, executor: str = "local", address: str | None = None,
               progress: bool = True) -> TongueMap:
    """The tongue map of ``scene`` (its record settings are replaced) over the cells
    (a′, f′) (1-D arrays of one length, e.g. from :func:`grid_cells`)."""
    if not isinstance(scene, Scene):
        raise ValueError(f"scene={scene!r} must be a drop_env.Scene, e.g. tongue_scene()")
    if not isinstance(protocol, TongueProtocol):
        raise ValueError(f"protocol={protocol!r} must be a TongueProtocol(...)")
    a = np.asarray(a, dtype=float).ravel()
    f = np.asarray(f, dtype=float).ravel()
    if a.shape != f.shape or a.size == 0:
        raise ValueError(f"a and f must be 1-D arrays of one length (got {a.shape} and {f.shape})")
    if not (np.all(np.isfinite(a)) and np.all(a >= 0) and np.all(np.isfinite(f)) and np.all(f > 0)):
        raise ValueError("every a′ must be a finite number >= 0 and every f′ a finite number > 0")
    for name in ("sample", "window_sample", "segment"):
        _steps(getattr(protocol, name), scene.dt, name)
    opts = dict(cache_dir=cache_dir, executor=executor, address=address, progress=progress, unit="cell·t")
    first = _concat(run_chunks(_chunks("tongues-first", run_cells, scene, protocol, backend, a, f),
                               desc="tongue map, first start", **opts))
    donor = choose_donors(a, f, first, protocol.donor_reach)
    has = donor >= 0
    d = np.where(has, donor, 0)
    pos, vel, ph = _second_starts(scene, protocol, backend, first, d, has)
    key_a = np.where(has, a[d], np.nan)
    key_f = np.where(has, f[d], np.nan)
    second = _concat(run_chunks(_chunks("tongues-second", run_cells, scene, protocol, backend, a, f,
                                        starts=(pos, vel, ph), key_extra=(key_a, key_f)),
                                desc="tongue map, second start", **opts))
    for d_ in (first, second):
        for name in ("positions", "velocities", "phase"):
            d_.pop(name)
    return TongueMap(scene, protocol, a, f, first, second, donor, backend)


def _second_starts(scene, protocol, backend, first, donor, has):
    """Start states of the second start: the donors' final states, else the relaxed
    state displaced by second_perturbation (seed + 1)."""
    k = build_kernel(replace(scene, record=()), backend=backend)
    alt = k.initial_state(1, perturbation=protocol.second_perturbation, rng=protocol.seed + 1)
    C = donor.size
    pos = np.where(has[:, None, None], first["positions"][donor], alt.positions)
    vel = np.where(has[:, None, None], first["velocities"][donor], alt.velocities)
    ph = np.where(has, first["phase"][donor], alt.phase)
    return pos.reshape(C, -1, 2), vel.reshape(C, -1, 2), ph


def grid_cells(a_range=(0.0, 8.0), n_a: int = 33, f_range=(0.2, 2.0), n_f: int = 181):
    """The cells of an evenly spaced (a′, f′) grid, f′ varying fastest: (a, f), each (n_a·n_f,)."""
    A, F = np.meshgrid(np.linspace(*a_range, n_a), np.linspace(*f_range, n_f), indexing="ij")
    return A.ravel(), F.ravel()


def load_tongue_map(path) -> TongueMap:
    """The map :meth:`TongueMap.save` wrote (fields as stored: float32 and int16)."""
    from ..network.spec import NetworkSpec

    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        data = {name: z[name] for name in z.files if name != "meta"}
    sc = dict(meta["scene"])
    net = sc.pop("network")
    edges = None if net["edges"] is None else tuple(tuple(e) for e in net["edges"])
    scene = Scene(network=NetworkSpec(rule=net["rule"], layers=tuple(net["layers"]), edges=edges),
                  stability=Stability(**sc.pop("stability")), record=tuple(sc.pop("record")), **sc)
    proto = dict(meta["protocol"])
    protocol = TongueProtocol(locking=LockingParams(**proto.pop("locking")), **proto)
    starts = [{k[len(tag) + 1:]: v for k, v in data.items() if k.startswith(tag + "_")} for tag in ("first", "second")]
    return TongueMap(scene, protocol, data["a"].astype(float), data["f"].astype(float), starts[0], starts[1],
                     data["donor"].astype(int), meta["backend"])
