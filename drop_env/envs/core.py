"""The batched core of every drop environment: B networks, one kernel call per step.

The single environments are this core with B = 1, the vector environments and the SB3
adapter the same core with B = n, so all of them compute the same numbers: a vector env
seeded with s equals n single envs seeded with s, s+1, ..., s+n-1, step by step.
Per step the core does a fixed number of vectorised numpy calls, independent of B.
"""
from __future__ import annotations

from dataclasses import fields

import numpy as np
from gymnasium import spaces
from gymnasium.error import ClosedEnvironmentError
from gymnasium.utils import seeding

from ..observables import polygon_modes, radii
from ..kernel import build_kernel
from ..physics.state import State
from ..checks import integer
from .config import EnvConfig
from . import snapshot as cloning
from .dynamics import Dynamics
from .snapshot import Snapshot
from .starts import RANDOM, RELAXED, HeldPool, build_pool, parse_start

OBS_CLIP = 1.0e6  # finite bound of every observation entry (a frozen blown-up member can be large)


class DropCore:
    """B members of one environment configuration and one task."""

    def __init__(self, config: EnvConfig, task, batch: int):
        """``task``: a PolygonTask, LockingTask or ShapeTask (anything with ``bind``). A
        bound task may shape the observation (``observation_space(features_space)`` and
        ``observation(features, index)``, e.g. a goal-conditioned Dict)."""
        batch = integer("num_envs", batch, low=1, hint="the number of members, e.g. 16")
        self.config, self.batch = config, batch
        self.closed = False
        self.kernel = build_kernel(config.scene, backend=config.backend)
        self.network = net = self.kernel.network
        self.equilibrium = np.array(self.kernel.start_positions)  # relaxing is costly: once
        self.task_spec = task  # the task's settings: with the config, what a snapshot must match
        self.task = task.bind(net, self.equilibrium, config)
        eq_r = radii(self.equilibrium)
        self._ring_layers = list(range(1, len(net.layers)))
        self._mode_layers = self._ring_layers[-2:]  # the outer (up to two) rings' shapes
        # the rings are contiguous from the first ring's first mass on: one reduceat sums them all
        first = net.layer_slices[1].start
        self._ring_starts = np.array([net.layer_slices[L].start - first for L in self._ring_layers])
        self._ring_sizes = np.array([net.layers[L] for L in self._ring_layers], dtype=float)
        self._first_ring_mass = first
        self._eq_layer_radius = net.layer_radii(self.equilibrium)[1:]
        self._mode_refs = [eq_r[net.layer_slices[L]] for L in self._mode_layers]
        self._free = ~net.fixed
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        n_obs = self._obs_size()
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (n_obs,), np.float32)
        self._shapes_observation = hasattr(self.task, "observation")
        if self._shapes_observation:
            self.observation_space = self.task.observation_space(self.observation_space)
        self.rngs = [seeding.np_random(None)[0] for _ in range(batch)]
        self.state = self.kernel.initial_state(batch, positions=self.equilibrium)
        self.a = np.zeros(batch)
        self.f = np.zeros(batch)
        self.elapsed = np.zeros(batch, np.int64)
        self.applied = np.zeros((batch, 2))  # the actions applied at the last step, in [-1, 1] (for max_slew)
        self.start = parse_start(config.start, config.held_shapes)  # what a reset starts from by default
        self.start_lobes = np.zeros(batch, np.int64)  # the held shape each member started from (0: none)
        self._pool: HeldPool | None = None
        self.dynamics = Dynamics(config, batch, net)
        self.info_names = (self.task.score_name, "reward_task", "reward_control", "reward_instability", "a", "f",
                           "time", "instability") + self.task.info_names + self.dynamics.info_names
        missing = [k for k in config.info_keys or () if k not in self.info_names]
        if missing:
            raise ValueError(f"info_keys={config.info_keys} names {missing}, not keys of this env's info; choose from "
                             f"{self.info_names}")
        self.task.reset(batch, np.arange(batch), self.state, self.rngs)
        self.dynamics.reset(np.arange(batch), self.rngs, self.state)

    # -- closing (a kernel pickles as its scene and options, so the core pickles as is) --
    def close(self) -> None:
        """Release the kernel; stepping or resetting afterwards raises."""
        self.closed = True
        self.kernel = None

    def check_open(self) -> None:
        if self.closed:
            raise ClosedEnvironmentError("this drop environment was closed; make a new one to step or reset it")

    # -- cloning members (:mod:`drop_env.envs.snapshot`) --------------------------------
    def snapshot(self, index) -> "Snapshot":
        """A copy of the exact state of members ``index`` (an int, indices or a mask)."""
        return cloning.snapshot(self, index)

    def restore(self, snap: "Snapshot", index, source=None) -> None:
        """Members ``index`` become the snapshot's members ``source`` (default: in order,
        or its one member into all of ``index``); a snapshot of another configuration raises."""
        cloning.restore(self, snap, index, source)

    # -- observation ------------------------------------------------------------------
    def _obs_size(self) -> int:
        net = self.network
        if self.config.obs_mode == "full":
            return 4 * net.n_masses + 4
        n = 2 * len(self._ring_layers) + sum(net.layers[L] // 2 for L in self._mode_layers) + 4
        return n + (self.task.interval_size if self.config.obs_mode == "interval" else 0)

    def observe(self, index=slice(None)):
        """Observations of the members ``index``: float32 (b, obs_dim), or the task's
        shape of them (a dict of such arrays); see the env docs."""
        features = self._features(index)
        return self.task.observation(features, index) if self._shapes_observation else features

    def _features(self, index) -> np.ndarray:
        st = self.state
        pos, vel = st.positions[index], st.velocities[index]
        tail = [np.sin(st.phase[index])[:, None], np.cos(st.phase[index])[:, None],
                self.a[index][:, None], self.f[index][:, None]]
        if self.config.obs_mode == "full":
            parts = [pos.reshape(len(pos), -1), vel.reshape(len(vel), -1)] + tail
        else:
            net = self.network
            ring_pos, ring_vel = pos[:, self._first_ring_mass:], vel[:, self._first_ring_mass:]
            r = radii(ring_pos)
            r_dot = np.where(r > 0, np.sum(ring_pos * ring_vel, axis=-1) / np.where(r > 0, r, 1.0), 0.0)
            mean_r = np.add.reduceat(r, self._ring_starts, axis=1) / self._ring_sizes - self._eq_layer_radius
            mean_r_dot = np.add.reduceat(r_dot, self._ring_starts, axis=1) / self._ring_sizes
            modes = [polygon_modes(pos, net, L, reference=ref).amplitude
                     for L, ref in zip(self._mode_layers, self._mode_refs)]
            parts = [mean_r, mean_r_dot] + modes + tail
            if self.config.obs_mode == "interval":
                parts.append(self.task.interval_features(index))
        return np.clip(np.concatenate(parts, axis=-1), -OBS_CLIP, OBS_CLIP).astype(np.float32)

    # -- reset and step ---------------------------------------------------------------
    def seed(self, index: np.ndarray, seeds) -> None:
        for i, s in zip(index, seeds):
            self.rngs[i] = seeding.np_random(s)[0]

    @property
    def held_pool(self) -> HeldPool:
        """The held states (:mod:`drop_env.envs.starts`), built or read from the cache on first use."""
        if self._pool is None:
            c = self.config
            self._pool = build_pool(c.scene, c.held_constants, c.held_protocol, c.perturbation, c.backend, c.cache_dir)
        return self._pool

    def parse_start(self, start) -> tuple[str, int | None]:
        """A start given to one reset (``options["start"]``): the scene's own, random or held."""
        return parse_start(start, self.config.held_shapes, (self.config.scene_start,), name="options['start']")

    def reset(self, index: np.ndarray, start: tuple[str, int | None] | None = None) -> None:
        """Members ``index`` start again, with the forcing off until the first action:
        at the equilibrium displaced by a fresh draw from their own RNG, at phase 0, or,
        with a held ``start`` (default: the env's ``start``), at a state of the held pool
        drawn from that RNG, displaced alike (see :mod:`drop_env.envs.starts`)."""
        self.check_open()
        index = np.asarray(index, dtype=np.int64)
        if len(index) == 0:
            return
        kind, lobes = self.start if start is None else start
        p = self.config.perturbation
        if kind == RELAXED:
            fresh = [self.kernel.initial_state(1, perturbation=p, rng=self.rngs[i], positions=self.equilibrium)
                     for i in index]
            self.start_lobes[index] = 0
        else:
            pool, shapes, fresh = self.held_pool, self.config.held_shapes, []
            for i in index:
                rng = self.rngs[i]
                n = shapes[rng.integers(len(shapes))] if kind == RANDOM else lobes
                j = pool.draw(n, rng)
                fresh.append(self.kernel.initial_state(1, perturbation=p, rng=rng, positions=pool.positions[j],
                                                       velocities=pool.velocities[j], phase=pool.phase[j]))
                self.start_lobes[i] = n
        st = self.state
        # Every per-member field of the State, whatever fields it has: a reset member is
        # bitwise a fresh one (the adaptive step size and the cost counter included).
        for f in fields(State):
            value = getattr(st, f.name)
            if isinstance(value, np.ndarray):
                value[index] = np.concatenate([getattr(s, f.name) for s in fresh])
        self.a[index] = 0.0
        self.f[index] = 0.0
        self.elapsed[index] = 0
        # the task draws what it draws (a goal, say) after the perturbation, from the same RNGs,
        # and then the dynamics their parameters and impulses
        self.task.reset(self.batch, index, st, self.rngs)
        self.dynamics.reset(index, self.rngs, st)

    def map_actions(self, actions) -> tuple[np.ndarray, np.ndarray]:
        """Check actions (B, 2), clip them to [-1, 1] and map them linearly to a′ and f′."""
        return self._forcing(self._checked(actions))

    def _checked(self, actions) -> np.ndarray:
        u = np.asarray(actions)
        if u.dtype.kind not in "iuf":
            raise TypeError(f"action {u.tolist()!r} has dtype {u.dtype}; give real numbers in [-1, 1] "
                            "(a float array, e.g. np.float32)")
        u = u.astype(float)
        if u.shape != (self.batch, 2):
            want = "(2,)" if self.batch == 1 else f"({self.batch}, 2)"
            raise ValueError(f"action has shape {np.shape(actions)}; expected {want} (a′ and f′ in [-1, 1])")
        if not np.all(np.isfinite(u)):
            raise ValueError(f"action {np.asarray(actions).tolist()} is not finite; give numbers in [-1, 1]")
        return np.clip(u, -1.0, 1.0)

    def _forcing(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        (a_lo, a_hi), (f_lo, f_hi) = self.config.a_range, self.config.f_range
        return a_lo + 0.5 * (u[:, 0] + 1.0) * (a_hi - a_lo), f_lo + 0.5 * (u[:, 1] + 1.0) * (f_hi - f_lo)

    def _slewed(self, u: np.ndarray) -> np.ndarray:
        """With ``max_slew``, each action coordinate moved from the one applied at the last
        step by at most ``max_slew`` (the first step after a reset is applied as given)."""
        s = self.config.max_slew
        if s is None:
            return u
        fresh = (self.elapsed == 0)[:, None]
        u = np.where(fresh, u, np.clip(u, self.applied - s, self.applied + s))
        self.applied = u.copy()
        return u

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Hold the actions for one control interval in ONE kernel call; returns the
        observations, rewards, terminations (blow-ups) and the info arrays of all B: new
        arrays each step, never views of the core's own, which later steps and resets change."""
        self.check_open()
        a, f = self._forcing(self._slewed(self._checked(actions)))
        was_alive = self.state.alive
        dyn = self.dynamics
        kicked = dyn.kick(self.state, self.elapsed + 1) if dyn.kicks else np.zeros(0, np.int64)
        n_sub = self.config.n_substeps
        roll = self.kernel.advance(self.state, n_sub, a, f, reading=self.task.reading, **dyn.advance_kwargs())
        self.state, self.a, self.f = roll.state, a, f
        self.elapsed += 1
        alive = self.state.alive
        score, info = self.task.evaluate(roll.reading, n_sub // self.config.sample_every, f * n_sub * self.config.dt,
                                         alive)
        blew_up = was_alive & ~alive
        score = np.where(alive, score, 0.0)
        a_max = self.config.a_range[1]
        control = self.config.control_cost * (a / a_max) ** 2 if a_max > 0 else np.zeros_like(a)
        penalty = np.where(blew_up, self.config.instability_penalty, 0.0)
        reward = score - control - penalty
        instability = np.full(self.batch, "", dtype=object)
        if not alive.all():  # the reasons are strings: build them only when needed
            instability[~alive] = [r for r, ok in zip(self.state.reasons(), alive) if not ok]
            for i in kicked[blew_up[kicked]]:
                instability[i] += f" after an impulse of size {dyn.kicked[i]:.3g}"
        info.update({
            self.task.score_name: score,
            "reward_task": score,
            "reward_control": -control,
            "reward_instability": -penalty,
            "a": a.copy(),
            "f": f.copy(),
            "time": self.state.time,
            "instability": instability,
            **dyn.info(),
        })
        if self.config.info_keys is not None:
            info = {k: info[k] for k in self.config.info_keys}
        return self.observe(), reward, ~alive, info

    def frame(self, i: int = 0) -> np.ndarray:
        """An RGB frame (uint8 H×W×3) of member ``i``: masses, springs by strain, phase dial."""
        from ..render.network_plot import network_rgb

        st = self.state
        return network_rgb(st.positions[i], self.network, phase=float(st.phase[i]), a=float(self.a[i]),
                           size=self.config.render_size)
