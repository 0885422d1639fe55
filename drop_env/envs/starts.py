"""Where an episode starts: the relaxed drop, or a drop already held in a polygon.

A start is named by a string (the ``start`` keyword of the envs, and
``reset(options={"start": ...})``):

- ``"relaxed"`` (or ``"lattice"``, the scene's own start): the network at rest, every free
  coordinate displaced by N(0, perturbation²), at phase 0 (v0's and v1's reset);
- ``"held:N"``: a drop held in N lobes: the state the network reaches under N's holding
  constant (a′, f′) (``held_constants``) after it has settled, at one of many phases of
  its oscillation, then displaced by N(0, perturbation²) as above;
- ``"random"``: ``"held:N"`` for an N drawn uniformly from the held shapes.

The held states form a pool, built once per scene by one batched kernel run
(:func:`build_pool`): every held shape's constant from ``seeds`` relaxed starts (each
displaced by its own draw), ``settle`` time units to settle, a ``window`` over which the
shape's share must reach ``hold`` (members that do not settle are dropped; a shape none
of whose members settles is refused with a ValueError naming it), then ``snapshots``
states ``spacing`` time units apart, each with its forcing phase (the runs start at
phases spread around the forcing's cycle, so the states are at spread phases of the
forcing and of the response). A reset draws a
state of the pool from the member's RNG, so ``reset(seed)`` reproduces it. The pool is
cached on disk (:func:`drop_env.analysis.chunks.run_chunks`: checksummed, written
atomically, recomputed when damaged) under a key of the scene, the constants and the
protocol, in ``cache_dir`` (the env keyword), else ``$DROP_ENV_CACHE``, else
``$XDG_CACHE_HOME/drop_env`` or ``~/.cache/drop_env``.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ..kernel import build_kernel
from ..observables import radii
from ..physics.stability import OK
from ..checks import integer, real
from ..kernel.reading import RingReading
from .interval import polygon_reading

RELAXED, RANDOM, HELD = "relaxed", "random", "held:"
PLAIN = ("relaxed", "lattice")  # the scene's starts: the network at rest
CACHE_ENV = "DROP_ENV_CACHE"
DEFORM_FLOOR = 0.01  # the polygon reward's floor: the window's share is the reward's
# Part of every pool's cache key: raise it when pool_run changes what it computes, so that
# no pool of the old algorithm is read back.
POOL_VERSION = 1


@dataclass(frozen=True)
class HeldProtocol:
    """How the pool of held states is made (times in time units, multiples of the env's dt).

    Args:
        settle: time each constant acts before its share is read (every held constant of
            the v2 ids settles within it from every seed tried, docs/ENVIRONMENTS.md).
        window: the time after ``settle`` over which the share of the held lobe count
            must reach ``hold`` (read every ``sample`` time units).
        sample: spacing of the samples the window's share is read from.
        hold: the share a settled member holds over the window.
        seeds: relaxed starts per shape (perturbation seeds 0 .. seeds−1, run i from the
            forcing phase 2π i / seeds).
        snapshots: states kept per settled member, after the window, ``spacing`` apart:
            0.52 time units is 0.31–0.49 forcing periods at the held constants, so the
            snapshots fall at spread phases of the forcing and of the response.
    """

    settle: float = 900.0
    window: float = 100.0
    sample: float = 0.2
    hold: float = 0.5
    seeds: int = 8
    snapshots: int = 32
    spacing: float = 0.52

    def __post_init__(self):
        for name in ("settle", "window", "sample", "spacing"):
            object.__setattr__(self, name, real(name, getattr(self, name), low=0.0, low_open=True,
                                                hint=f"time units, e.g. {getattr(HeldProtocol, name)}"))
        object.__setattr__(self, "hold", real("hold", self.hold, low=0.0, high=1.0, low_open=True,
                                              hint="a share in (0, 1], e.g. 0.5"))
        for name in ("seeds", "snapshots"):
            object.__setattr__(self, name, integer(name, getattr(self, name), low=1,
                                                   hint=f"e.g. {getattr(HeldProtocol, name)}"))

    def steps(self, dt: float) -> dict[str, int]:
        """The protocol's times as whole substeps of ``dt``; a ValueError names a time
        that is not a whole number of them."""
        out = {}
        for name in ("settle", "window", "sample", "spacing"):
            value = getattr(self, name)
            n = round(value / dt)
            if n < 1 or abs(n * dt - value) > 1e-9 * max(1.0, value):
                raise ValueError(f"held_protocol.{name}={value} is not a whole number of steps dt={dt}; "
                                 f"give a multiple of {dt}")
            out[name] = n
        if out["window"] % out["sample"]:
            raise ValueError(f"held_protocol.window={self.window} is not a multiple of sample={self.sample}")
        return out


def held_constants(value) -> tuple[tuple[int, float, float], ...]:
    """``held_constants`` as (lobes, a′, f′) triples, lobe counts different."""
    try:
        items = tuple(value)
    except TypeError:
        raise TypeError(f"held_constants={value!r} must be a sequence of (lobes, a′, f′) triples, "
                        "e.g. ((4, 2.25, 0.91), (8, 6.0, 0.65))") from None
    out = []
    for i, item in enumerate(items):
        try:
            n, a, f = item
        except (TypeError, ValueError):
            raise ValueError(f"held_constants[{i}]={item!r} must be a triple (lobes, a′, f′), e.g. (4, 2.25, 0.91)") \
                from None
        out.append((integer(f"held_constants[{i}][0]", n, low=1, hint="a lobe count, e.g. 4"),
                    real(f"held_constants[{i}][1]", a, low=0.0, hint="the forcing amplitude a′, e.g. 2.25"),
                    real(f"held_constants[{i}][2]", f, low=0.0, low_open=True,
                         hint="the forcing frequency f′, e.g. 0.91")))
    lobes = [n for n, _, _ in out]
    if len(set(lobes)) != len(lobes):
        raise ValueError(f"held_constants={value!r} names a lobe count twice; give one constant per lobe count")
    return tuple(out)


def check_constants_in_box(constants, a_range, f_range) -> None:
    """Every held constant lies in the action box (a constant outside it is one no action
    can hold)."""
    for n, a, f in constants:
        if not (a_range[0] <= a <= a_range[1] and f_range[0] <= f <= f_range[1]):
            raise ValueError(f"held_constants entry ({n}, {a:g}, {f:g}) lies outside the action box "
                             f"a_range={a_range}, f_range={f_range}: no action holds it; give a constant inside the "
                             "box or widen the box")


def parse_start(value, shapes: tuple[int, ...], plain: tuple[str, ...] = PLAIN, name: str = "start"):
    """A start name as (kind, lobes): ("relaxed", None) for a name in ``plain`` (the
    scene's own starts), ("random", None) or ("held", N). ``shapes`` are the lobe counts
    with a holding constant."""
    names = " or ".join(repr(p) for p in plain)
    choices = f"{names}, 'random' or 'held:N' with N one of {shapes}" if shapes else names
    if not isinstance(value, str):
        raise TypeError(f"{name}={value!r} must be a string: {choices}")
    if value in plain:
        return RELAXED, None
    if value == RANDOM or value.startswith(HELD):
        if not shapes:
            raise ValueError(f"{name}={value!r} needs a held shape, and this env has none (held_constants=()); give "
                             f"held_constants, use a v2 id (drop_env.envs.v2.HELD_CONSTANTS), or start {names}")
        if value == RANDOM:
            return RANDOM, None
        text = value[len(HELD):]
        try:
            n = int(text)
        except ValueError:
            raise ValueError(f"{name}={value!r}: {text!r} is not a lobe count; use {choices}") from None
        if n not in shapes:
            raise ValueError(f"{name}={value!r}: no constant in the action box holds {n} lobes (held shapes: "
                             f"{shapes}); use {choices}")
        return HELD, n
    raise ValueError(f"{name}={value!r} is not a start; use {choices}")


def cache_folder(cache_dir=None) -> Path:
    """The folder the pools are cached in: ``cache_dir``, else ``$DROP_ENV_CACHE``, else
    ``$XDG_CACHE_HOME/drop_env`` (``~/.cache/drop_env``)."""
    if cache_dir is not None:
        return Path(cache_dir)
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "drop_env"


def _scene_text(scene) -> dict:
    d = asdict(scene)
    d.pop("record")
    d.pop("record_every")
    return d


def pool_run(scene, constants, protocol: HeldProtocol, perturbation: float, backend: str) -> dict:
    """The pool's batched run (a chunk of :func:`drop_env.analysis.chunks.run_chunks`):
    every constant from ``protocol.seeds`` relaxed starts in one batch. Returns the kept
    states (``positions``, ``velocities`` (M, N, 2), ``phase`` (M,)), the lobe count each
    holds (``lobes``, (M,)) and per run (``run_lobes``, ``run_share`` (S·C,): its share
    over the window, NaN if it stopped)."""
    steps = protocol.steps(scene.dt)
    lobes = np.array([n for n, _, _ in constants])
    a = np.repeat([a for _, a, _ in constants], protocol.seeds)
    f = np.repeat([f for _, _, f in constants], protocol.seeds)
    run_lobes = np.repeat(lobes, protocol.seeds)
    free_run = build_kernel(replace(scene, record=()), backend=backend)
    window_run = build_kernel(replace(scene, record=(), record_every=steps["sample"]), backend=backend)
    snap_run = build_kernel(replace(scene, record=("positions", "velocities", "phase"),
                                    record_every=steps["spacing"]), backend=backend)
    net = free_run.network
    eq = np.array(free_run.start_positions)
    ring = len(net.layers) - 1
    reference = radii(eq)[net.layer_slices[ring]]
    # run i of every shape starts displaced as a reset with seed i is, at the forcing phase
    # 2π i / seeds: the runs' snapshots, taken at the same times, are at phases spread
    # evenly around the forcing's cycle (a settled shape is the same attractor from any
    # start phase)
    starts = [free_run.initial_state(1, perturbation=perturbation, rng=np.random.default_rng(i), positions=eq)
              for i in range(protocol.seeds)]
    pos = np.concatenate([s.positions for s in starts] * len(constants))
    phase = np.tile(2 * np.pi * np.arange(protocol.seeds) / protocol.seeds, len(constants))
    state = free_run.initial_state(len(a), positions=pos, phase=phase)
    state = free_run.advance(state, steps["settle"], a, f).state
    # the window's lobe powers, summed by the kernel as it samples them
    roll = window_run.advance(state, steps["window"], a, f, reading=RingReading(net, ring, reference))
    state = roll.state
    T = steps["window"] // steps["sample"]
    share = polygon_reading(roll.reading, T, DEFORM_FLOOR)["shares"][np.arange(len(a)), run_lobes - 1]
    snaps = snap_run.advance(state, steps["spacing"] * protocol.snapshots, a, f)
    ok = snaps.state.status == OK
    share = np.where(ok, share, np.nan)
    keep = ok & (share >= protocol.hold)
    rec = snaps.record
    return {
        "positions": rec["positions"][keep].reshape(-1, net.n_masses, 2),
        "velocities": rec["velocities"][keep].reshape(-1, net.n_masses, 2),
        "phase": rec["phase"][keep].reshape(-1),
        "lobes": np.repeat(run_lobes[keep], protocol.snapshots),
        "run_lobes": run_lobes, "run_share": share,
    }


_POOLS: dict = {}  # (folder, key) -> HeldPool: an env made again in this process reads no file


@dataclass(frozen=True, eq=False)
class HeldPool:
    """Held states by lobe count: ``positions``, ``velocities`` (M, N, 2), ``phase`` (M,),
    ``lobes`` (M,)."""

    positions: np.ndarray
    velocities: np.ndarray
    phase: np.ndarray
    lobes: np.ndarray

    @property
    def shapes(self) -> tuple[int, ...]:
        return tuple(int(n) for n in np.unique(self.lobes))

    def draw(self, lobes: int, rng) -> int:
        """The index of a state of ``lobes`` drawn uniformly from ``rng``."""
        members = np.flatnonzero(self.lobes == lobes)
        return int(members[rng.integers(len(members))])


def build_pool(scene, constants, protocol: HeldProtocol, perturbation: float, backend: str = "numba",
               cache_dir=None) -> HeldPool:
    """The pool of held states of ``scene`` under ``constants`` (read from the cache, else
    made by one batched kernel run and cached). A shape none of whose runs settles raises
    a ValueError naming it, its constant and its best share."""
    from ..analysis.chunks import Chunk, chunk_key, run_chunks

    key = "held-" + chunk_key("held-pool", POOL_VERSION, _scene_text(scene), [list(c) for c in constants], asdict(protocol),
                              perturbation)
    folder = cache_folder(cache_dir) / "held"
    if (folder, key) in _POOLS:
        return _POOLS[folder, key]
    cached = (folder / f"{key}.npz").exists()
    if not cached:
        print(f"drop_env: building the held starts of {len(constants)} shapes x {protocol.seeds} runs "
              f"(once; cached in {folder})", file=sys.stderr, flush=True)
    out = run_chunks([Chunk(key, pool_run, (scene, constants, protocol, perturbation, backend))],
                     cache_dir=folder, progress=False)[0]
    for n, a, f in constants:
        runs = out["run_lobes"] == n
        if not np.any(out["lobes"] == n):
            best = np.nanmax(out["run_share"][runs]) if np.isfinite(out["run_share"][runs]).any() else math.nan
            raise ValueError(f"held:{n}: the constant a′={a:g}, f′={f:g} holds {n} lobes in none of its "
                             f"{protocol.seeds} runs of this scene (best share {best:.3g} < hold={protocol.hold:g} "
                             f"after {protocol.settle:g} time units); give held_constants a constant that holds "
                             f"it, or leave {n} out")
    for name in ("positions", "velocities", "phase", "lobes"):
        out[name].setflags(write=False)  # shared by every env of this process
    pool = _POOLS[folder, key] = HeldPool(out["positions"], out["velocities"], out["phase"], out["lobes"])
    return pool
