"""Every keyword argument of the drop environments, validated once, turned into a Scene.

The environments, the vector environments and the SB3 adapter all take these keywords;
:class:`EnvConfig` is the one place that checks them, so a bad value raises the same
``ValueError`` (``TypeError`` for a value of the wrong type) whichever way the environment
was made.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from functools import cached_property

from ..network.spec import NetworkSpec
from ..kernel.backends import BACKENDS
from ..physics.stability import Stability
from ..scene import Scene
from ..checks import flag, integer, real
from .dynamics import value_range
from .starts import HeldProtocol, check_constants_in_box, held_constants, parse_start

OBS_MODES = ("features", "full", "interval")

# The regime map of the paper (its figures use 0.5 <= a' <= 7.12, 1.22 <= f' <= 1.8 and
# its bifurcation diagram spans roughly these ranges): the defaults of the action mapping.
A_RANGE = (0.0, 8.0)
F_RANGE = (1.0, 2.0)


def _range(name: str, value, low: float, hint: str) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a pair (min, max); {hint}") from None
    lo = real(f"{name}[0]", lo, low=low, hint=hint)
    hi = real(f"{name}[1]", hi, low=low, hint=hint)
    if hi < lo:
        raise ValueError(f"{name}={value!r} has max < min; {hint}")
    return (lo, hi)


@dataclass(frozen=True)
class EnvConfig:
    """The physical and control options shared by both tasks (see docs/ENVIRONMENTS.md).

    Args:
        rule, layers, edges: the network (:class:`drop_env.NetworkSpec`).
        damping, b, integrator, dt, adaptive, rtol, atol: the model and its integrator
            (:class:`drop_env.Scene`; with ``adaptive`` a substep is one interval dt).
        start: where ``reset`` starts (:mod:`drop_env.envs.starts`): ``"relaxed"`` (static
            equilibrium, default), ``"lattice"`` (the pre-stressed lattice, which is then
            also the reference of the observation), ``"held:N"`` (a drop held in N lobes)
            or ``"random"`` (a held shape drawn at reset); ``reset(options={"start": ...})``
            overrides it for one reset.
        held_constants: (lobes, a′, f′) per shape a ``"held:N"`` start can hold (each
            inside the action box); () by default, :data:`drop_env.envs.v2.HELD_CONSTANTS`
            in the v2 ids.
        held_protocol: how the pool of held states is made (:class:`~drop_env.envs.starts.HeldProtocol`).
        cache_dir: where that pool is cached (None: ``$DROP_ENV_CACHE``, else the user's
            cache folder, ``~/.cache/drop_env``).
        perturbation: standard deviation of the Gaussian displacement of every free mass
            coordinate drawn at reset from the env's RNG (breaks the 8-fold symmetry).
        control_interval: simulated time an action is held (rounded to whole substeps).
        sample_every: substeps between the samples the reward is computed from (the envs
            default to their task's ``default_sample_every``: 50 polygon, 10 locking).
        a_range, f_range: the forcing amplitude a′ and frequency f′ that actions -1 and +1
            map to.
        obs_mode: ``"features"`` (a short documented vector), ``"full"`` (all positions
            and velocities) or ``"interval"`` (the features, then what the task measured
            over the last interval: its scores and the phases of the ring's lobe counts
            against the forcing; the v2 ids').
        control_cost: weight of the cost ``control_cost * (a′ / a_max)²`` subtracted from
            the reward each step.
        instability_penalty: subtracted from the reward on the step at which the
            simulation blows up (the episode then terminates).
        backend: kernel backend, ``"numba"`` (fast), ``"numpy"`` (reference) or
            ``"torch"`` (its CPU device; a batch of envs gains from it only on a GPU).
        stability: blow-up limits (:class:`drop_env.Stability`).
        b_range, stiffness_range: None (fixed: ``b`` and 1) or (lo, hi): each episode
            draws its member's damping b′ and spring stiffness uniformly from the range
            (:mod:`drop_env.envs.dynamics`).
        impulse_rate, impulse_size: radial impulses per time unit (0: none) and the range
            (lo, hi) of their size, the rms velocity change of the free masses.
        render_size: (width, height) of rendered frames in pixels.
        max_slew: None (off) or the most an action coordinate may move from the one applied
            at the last step, in action units ([-1, 1] spans the range): a slew limit that
            is part of the dynamics (the applied forcing is in the observation's tail and
            ``info["a"]``, ``info["f"]``); the first step after a reset is applied as given.
        info_keys: None (every key of the step's info) or the names of the keys to keep
            (``core.info_names`` lists them all): a learner that reads few of them steps
            faster, since every vector step then builds fewer arrays and SB3 fewer per-env
            dicts. A goal-conditioned id's ``compute_reward`` repeats the reward only from
            an info with ``reward_control`` and ``reward_instability``.
    """

    rule: str = "triangulated"
    layers: tuple[int, ...] = (1, 8, 16, 24)
    edges: tuple[tuple[int, int], ...] | None = None
    # Written out rather than taken from Scene's defaults: the v0 envs' dynamics stay
    # fixed even if a Scene default changes.
    damping: str = "axial"
    b: float = 1.0
    integrator: str = "rk4"
    dt: float = 1.0e-3
    adaptive: bool = False
    rtol: float = 1.0e-6
    atol: float = 1.0e-9
    start: str = "relaxed"
    held_constants: tuple[tuple[int, float, float], ...] = ()
    held_protocol: HeldProtocol = field(default_factory=HeldProtocol)
    cache_dir: str | None = None
    perturbation: float = 0.01
    control_interval: float = 0.5
    sample_every: int = 10
    a_range: tuple[float, float] = A_RANGE
    f_range: tuple[float, float] = F_RANGE
    obs_mode: str = "features"
    control_cost: float = 0.0
    instability_penalty: float = 10.0
    backend: str = "numba"
    stability: Stability = field(default_factory=Stability)
    b_range: tuple[float, float] | None = None
    stiffness_range: tuple[float, float] | None = None
    impulse_rate: float = 0.0
    impulse_size: tuple[float, float] = (0.0, 0.0)
    render_size: tuple[int, int] = (400, 400)
    max_slew: float | None = None
    info_keys: tuple[str, ...] | None = None

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        # Numbers are stored as plain floats and ints whatever type they came as (numpy
        # scalars included); the Scene checks the ranges of its own fields.
        for name in ("b", "dt", "rtol", "atol"):
            put(name, real(name, getattr(self, name), hint=f"e.g. {getattr(EnvConfig, name)}"))
        put("adaptive", flag("adaptive", self.adaptive))
        put("perturbation", real("perturbation", self.perturbation, low=0.0, hint="e.g. 0.01 (rest lengths)"))
        put("control_interval", real("control_interval", self.control_interval, low=0.0, low_open=True,
                                     hint="simulated time per action, e.g. 0.5"))
        put("sample_every", integer("sample_every", self.sample_every, low=1,
                                    hint="substeps between reward samples, e.g. 10"))
        if not isinstance(self.stability, Stability):
            raise TypeError(f"stability={self.stability!r} must be a drop_env.Stability, e.g. Stability(min_stretch=0.05)")
        put("held_constants", held_constants(self.held_constants))
        parse_start(self.start, self.held_shapes)
        if not isinstance(self.held_protocol, HeldProtocol):
            raise TypeError(f"held_protocol={self.held_protocol!r} must be a drop_env.envs.starts.HeldProtocol, "
                            "e.g. HeldProtocol(seeds=4)")
        if self.cache_dir is not None:
            if not isinstance(self.cache_dir, (str, os.PathLike)):
                raise TypeError(f"cache_dir={self.cache_dir!r} must be a folder (a str or a Path) or None")
            put("cache_dir", os.fspath(self.cache_dir))
        # Building the scene (and with it the NetworkSpec) checks the physical options now,
        # before any kernel is compiled; the network's canonical form is what is stored.
        put("layers", self.scene.network.layers)
        put("edges", self.scene.network.edges)
        if self.n_substeps % self.sample_every:
            raise ValueError(
                f"control_interval={self.control_interval} is {self.n_substeps} substeps of dt={self.dt}, "
                f"not a multiple of sample_every={self.sample_every}; change one of them")
        put("a_range", _range("a_range", self.a_range, 0.0, "forcing amplitudes a′ >= 0, e.g. (0.0, 8.0)"))
        put("f_range", _range("f_range", self.f_range, 0.0, "forcing frequencies f′ >= 0, e.g. (1.0, 2.0)"))
        check_constants_in_box(self.held_constants, self.a_range, self.f_range)
        if self.held_constants:
            self.held_protocol.steps(self.dt)  # its times must be whole substeps
        put("b_range", value_range("b_range", self.b_range, positive=False,
                                   hint="damping coefficients b′ >= 0, e.g. (0.5, 2.0), or None"))
        put("stiffness_range", value_range("stiffness_range", self.stiffness_range, positive=True,
                                           hint="spring stiffnesses > 0, e.g. (0.95, 1.05), or None"))
        put("impulse_rate", real("impulse_rate", self.impulse_rate, low=0.0,
                                 hint="impulses per time unit, e.g. 0.005, or 0 (none)"))
        size = value_range("impulse_size", self.impulse_size, positive=False,
                           hint="rms velocity changes >= 0, e.g. (0.05, 0.2)")
        if size is None:
            raise ValueError("impulse_size=None must be a pair (lo, hi) of sizes >= 0, e.g. (0.05, 0.2); "
                             "switch impulses off with impulse_rate=0")
        put("impulse_size", size)
        # Stroboscopic sampling finds a forcing period by the phase wrapping between two
        # samples; that needs less than half a period between samples.
        if self.f_range[1] * self.dt * self.sample_every >= 0.5:
            raise ValueError(
                f"f_range max {self.f_range[1]} * dt {self.dt} * sample_every {self.sample_every} >= 0.5: "
                "samples would be half a forcing period apart or more; lower sample_every or dt")
        if self.obs_mode not in OBS_MODES:
            raise ValueError(f"unknown obs_mode {self.obs_mode!r}; use one of {OBS_MODES}")
        put("control_cost", real("control_cost", self.control_cost, low=0.0, hint="e.g. 0.0 (off) or 0.1"))
        put("instability_penalty", real("instability_penalty", self.instability_penalty, low=0.0, hint="e.g. 10.0"))
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend!r}; use one of {BACKENDS}")
        try:
            w, h = self.render_size
        except (TypeError, ValueError):
            raise ValueError(f"render_size={self.render_size!r} must be (width, height), e.g. (400, 400)") from None
        put("render_size", (integer("render_size[0]", w, low=1, hint="pixels, e.g. (400, 400)"),
                            integer("render_size[1]", h, low=1, hint="pixels, e.g. (400, 400)")))
        if self.max_slew is not None:
            put("max_slew", real("max_slew", self.max_slew, low=0.0, low_open=True,
                                 hint="the most an action coordinate moves in a step, e.g. 0.1 (or None: off)"))
        if self.info_keys is not None:
            keys = (self.info_keys,) if isinstance(self.info_keys, str) else self.info_keys
            try:
                keys = tuple(keys)
            except TypeError:
                keys = (None,)
            if not all(isinstance(k, str) for k in keys):
                raise ValueError(f"info_keys={self.info_keys!r} must be None or a sequence of info key names, "
                                 "e.g. ('reward_task', 'is_success')")
            put("info_keys", tuple(dict.fromkeys(keys)))

    @property
    def held_shapes(self) -> tuple[int, ...]:
        """The lobe counts a held start can hold."""
        return tuple(sorted(n for n, _, _ in self.held_constants))

    @property
    def scene_start(self) -> str:
        """The scene's start: the lattice, or the relaxed equilibrium (held starts are built from it)."""
        return "lattice" if self.start == "lattice" else "relaxed"

    @property
    def network_spec(self) -> NetworkSpec:
        return self.scene.network

    @cached_property
    def scene(self) -> Scene:
        """The scene of one control interval, sampled every ``sample_every`` substeps by
        the task's ring reading (nothing recorded; built once: the config is frozen)."""
        return Scene(network=NetworkSpec(rule=self.rule, layers=tuple(self.layers), edges=self.edges),
                     damping=self.damping, b=self.b, forcing=True,
                     integrator=self.integrator, dt=self.dt, adaptive=self.adaptive, rtol=self.rtol,
                     atol=self.atol, start=self.scene_start,
                     record_every=self.sample_every,
                     stability=self.stability)

    @property
    def n_substeps(self) -> int:
        """Substeps per control interval."""
        n = round(self.control_interval / self.dt)
        if n < 1:
            raise ValueError(f"control_interval={self.control_interval} is shorter than dt={self.dt}")
        return n

    @property
    def render_fps(self) -> int:
        """One frame per control interval, played in simulated real time (at least 1)."""
        return max(1, round(1.0 / (self.n_substeps * self.dt)))


def split_kwargs(cls, kwargs: dict) -> tuple[dict, dict]:
    """Split keyword arguments into those of the dataclass ``cls`` and the rest."""
    names = {f.name for f in fields(cls)}
    return {k: v for k, v in kwargs.items() if k in names}, {k: v for k, v in kwargs.items() if k not in names}
