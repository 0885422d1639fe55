"""What the two tasks' single and vector environments share: keyword handling, the
single-env shell around a B = 1 core, and the vector-env shell around a B = n core."""
from __future__ import annotations

import copy
import os
import sys
import warnings
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..checks import integer
from .checks import seed as check_seed
from .config import EnvConfig, split_kwargs
from .core import DropCore


def make_core(task_class, batch: int, kwargs: dict, defaults: dict | None = None) -> DropCore:
    """A core from the keyword arguments of an env: EnvConfig's and the task's fields,
    over ``defaults`` (a version's own defaults of those fields; v0 has none)."""
    # Each task samples as densely as its reward needs: polygon shares are averages of a
    # smooth quantity (10 samples a default interval), strobes are interpolated (50).
    kwargs = {"sample_every": task_class.default_sample_every, **(defaults or {}), **kwargs}
    env_kw, rest = split_kwargs(EnvConfig, kwargs)
    task_kw, unknown = split_kwargs(task_class, rest)
    if unknown:
        from dataclasses import fields

        known = sorted(f.name for f in fields(EnvConfig)) + sorted(f.name for f in fields(task_class))
        raise TypeError(f"unknown keyword argument(s) {sorted(unknown)}; accepted: {known}")
    return DropCore(EnvConfig(**env_kw), task_class(**task_kw), batch)


# The keys ``reset(options=...)`` takes, in one place, so that an option every env gains is
# added once; the vector envs take ``reset_mask`` too. ``start``: where this reset starts
# (:mod:`drop_env.envs.starts`: the scene's own start, "held:N" or "random").
RESET_OPTIONS: tuple[str, ...] = ("start",)
VECTOR_RESET_OPTIONS = RESET_OPTIONS + ("reset_mask",)

# matplotlib backends that open no window: with them "human" could show nothing
_WINDOWLESS_BACKENDS = ("agg", "cairo", "pdf", "pgf", "ps", "svg", "template")


def _no_window() -> str:
    """Why matplotlib would open no window here ("" if it would). Told without importing
    pyplot, which takes seconds and would slow down making every env, until something has
    imported it: by MPLBACKEND if set, else as matplotlib's own choice of a backend goes,
    a window wherever there is a display."""
    if "matplotlib.pyplot" in sys.modules:
        import matplotlib

        backend = matplotlib.get_backend()
    elif os.environ.get("MPLBACKEND"):
        backend = os.environ["MPLBACKEND"]
    elif sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "there is no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    else:
        return ""
    return f"matplotlib's backend {backend!r} opens none" if backend.lower() in _WINDOWLESS_BACKENDS else ""


def _check_render_mode(render_mode, modes) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode={render_mode!r} is not supported; use None or one of {modes}")


def _check_options(options, known: tuple[str, ...]) -> dict:
    """``reset``'s options: None or a dict of the ``known`` keys."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise TypeError(f"options={options!r} must be a dict or None" + (f" (keys: {list(known)})" if known else ""))
    unknown = [k for k in options if k not in known]
    if unknown:
        takes = f"the known keys are {list(known)}" if known else "this env takes no options: give None or {}"
        raise ValueError(f"reset(options=...) has unknown key(s) {unknown}; {takes}")
    return options


def _member_info(info: dict, i: int) -> dict:
    # A numpy bool becomes Python's: Gymnasium's vector envs stack a numpy bool (not a
    # np.number) into an object array, a Python bool into a bool array.
    out = {}
    for k, v in info.items():
        v = v[i] if isinstance(v, np.ndarray) and v.ndim else v
        out[k] = bool(v) if isinstance(v, np.bool_) else v
    return out


# Observations are arrays (B, n) or, for a goal-conditioned task, dicts of them.
def obs_row(obs, i: int):
    """Member ``i``'s observation, a copy."""
    return {k: v[i].copy() for k, v in obs.items()} if isinstance(obs, dict) else obs[i].copy()


def obs_put(obs, index, new) -> None:
    """Overwrite the rows ``index`` of ``obs`` with ``new`` (same structure)."""
    if isinstance(obs, dict):
        for k in obs:
            obs[k][index] = new[k]
    else:
        obs[index] = new


class DropEnv(gym.Env):
    """A single drop environment: the batched core with B = 1 (subclasses set the task)."""

    task_class: type = None
    defaults: dict = {}  # a version's defaults of the EnvConfig and task fields
    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(self, render_mode: str | None = None, **kwargs):
        # the modes that work here: "human" only where matplotlib can open a window
        no_window = _no_window()
        modes = [m for m in type(self).metadata["render_modes"] if m != "human" or not no_window]
        if render_mode == "human" and no_window:
            raise ValueError(f"render_mode='human' is not supported here: it needs a window and {no_window}; use "
                             f"None or one of {modes}, or run with a display and a window backend (MPLBACKEND=TkAgg)")
        _check_render_mode(render_mode, modes)
        self.core = make_core(self.task_class, 1, kwargs, self.defaults)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_modes": modes, "render_fps": self.core.config.render_fps}
        self.action_space = self.core.action_space
        self.observation_space = self.core.observation_space
        self._figure = None

    @property
    def network(self):
        return self.core.network

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.core.check_open()
        options = _check_options(options, RESET_OPTIONS)
        start = self.core.parse_start(options["start"]) if "start" in options else None
        super().reset(seed=check_seed(seed))
        # The member draws its perturbation from the env's own RNG, so Gymnasium's seeding
        # rules (reset(seed) reseeds, reset() continues) hold as for any env.
        self.core.rngs[0] = self.np_random
        self.core.reset(np.array([0]), start)
        if self.render_mode == "human":
            self.render()
        info = {"start_lobes": int(self.core.start_lobes[0])} if self.core.config.held_shapes else {}
        return obs_row(self.core.observe(), 0), info

    def step(self, action):
        u = np.asarray(action)
        if u.shape != (2,):
            raise ValueError(f"action has shape {u.shape}; expected (2,): (a′, f′) in [-1, 1]")
        obs, reward, terminated, info = self.core.step(u[None])
        if self.render_mode == "human":
            self.render()
        return obs_row(obs, 0), float(reward[0]), bool(terminated[0]), False, _member_info(info, 0)

    def snapshot(self):
        """A copy of this env's exact state (:class:`drop_env.envs.snapshot.Snapshot`), for
        ``restore`` here or into any env made with the same id and keyword arguments."""
        return self.core.snapshot(0)

    def restore(self, snap) -> None:
        """Continue from ``snap`` (of this env's id and keyword arguments, else ValueError):
        the next steps give what the snapshot's env gave after it. Wrappers' counters
        (TimeLimit's) are not part of it."""
        self.core.restore(snap, 0)
        self._np_random = self.core.rngs[0]  # a later reset() continues the restored RNG, as it would have

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        frame = self.core.frame(0)
        if self.render_mode == "rgb_array":
            return frame
        return self._show(frame)

    def _show(self, frame: np.ndarray) -> None:
        import matplotlib

        if matplotlib.get_backend().lower() in _WINDOWLESS_BACKENDS:
            if self._figure is None:
                warnings.warn(f"render_mode='human' needs an interactive matplotlib backend, not "
                              f"{matplotlib.get_backend()!r} (headless?); frames are not shown", stacklevel=3)
                self._figure = False
            return None
        import matplotlib.pyplot as plt

        if not self._figure:
            self._figure = plt.figure("drop_env")
            self._image = self._figure.add_subplot().imshow(frame)
            self._figure.axes[0].set_axis_off()
        self._image.set_data(frame)
        plt.pause(1.0 / self.metadata["render_fps"])

    def close(self):
        """Close the window (if any) and release the kernel; step and reset then raise
        ``gymnasium.error.ClosedEnvironmentError``. Closing twice is allowed."""
        if self._figure:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
        self._figure = None
        self.core.close()

    def __getstate__(self):
        # A window cannot travel to a subprocess; the physics can.
        state = self.__dict__.copy()
        state["_figure"] = None
        state.pop("_image", None)
        return state

    def __copy__(self):
        # A shallow copy would share the physics core: stepping it would advance this env.
        return copy.deepcopy(self)


class DropVectorEnv(VectorEnv):
    """n drop environments stepped together in one kernel call per step.

    ``autoreset_mode`` (an :class:`gymnasium.vector.AutoresetMode` or its value) says what
    happens to a member whose episode ended, as in Gymnasium's own vector envs:

    - ``NEXT_STEP`` (default, Gymnasium's): the next ``step`` resets it (its action is
      ignored) and returns its first observation, reward 0 and both flags False.
    - ``SAME_STEP`` (what stable-baselines3 expects, :mod:`drop_env.envs.sb3`): it is reset
      within the same ``step``; the returned observation is its first one of the next
      episode, and ``info["final_obs"]`` / ``info["final_info"]`` (masked by
      ``info["_final_obs"]`` / ``info["_final_info"]``) hold its last observation and info.
    - ``DISABLED``: nothing is reset; reset the ended members with
      ``reset(options={"reset_mask": mask})`` before stepping them again.

    Every info entry ``key`` comes with a mask ``info["_key"]`` saying which members have
    it: a member reset in this step has its reset info (none), so its slots hold 0 (None
    for strings). Time limits are applied here (``max_episode_steps``), since no
    TimeLimit wrapper sits around a vector env, by TimeLimit's rule: the limit's step has
    ``truncated`` True, also when the member terminates in it.
    """

    task_class: type = None
    defaults: dict = {}  # a version's defaults of the EnvConfig and task fields
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if max_episode_steps is not None:
            max_episode_steps = integer("max_episode_steps", max_episode_steps, low=1, hint="or None (no limit)")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.core = make_core(self.task_class, num_envs, kwargs, self.defaults)
        self.num_envs = self.core.batch
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": self.core.config.render_fps,
                         "autoreset_mode": self.autoreset_mode}
        self.single_action_space = self.core.action_space
        self.single_observation_space = self.core.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._ended = np.zeros(self.num_envs, bool)  # members whose episode ended at the last step

    @property
    def network(self):
        return self.core.network

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        """Reset all members (or those of ``options["reset_mask"]``, a boolean array);
        ``seed`` is an int s (member i gets s + i, as in Gymnasium's sync vector env) or a
        list, one per member (None: unseeded)."""
        self.core.check_open()
        n = self.num_envs
        seeds = _member_seeds(seed, n)
        options = _check_options(options, VECTOR_RESET_OPTIONS)
        mask = np.ones(n, bool)
        if "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,):
                raise ValueError(f"options['reset_mask'] has shape {mask.shape}; expected ({n},)")
            if mask.dtype != bool:
                raise TypeError(f"options['reset_mask'] has dtype {mask.dtype}; give a boolean array of shape ({n},)")
        start = self.core.parse_start(options["start"]) if "start" in options else None
        super().reset(seed=None if seeds is None or _is_sequence(seed) else seeds[0])
        index = np.nonzero(mask)[0]
        if seeds is not None:
            self.core.seed(index, [seeds[i] for i in index])
        self.core.reset(index, start)
        self._ended[index] = False
        return self.core.observe(), self._reset_info(mask)

    def _reset_info(self, mask: np.ndarray) -> dict:
        """The reset info of the members ``mask`` (Gymnasium's vector envs put an
        autoreset member's reset info in its step info): the held shape each started
        from (0: none), in envs that have held shapes."""
        if not self.core.config.held_shapes or not mask.any():
            return {}
        return {"start_lobes": np.where(mask, self.core.start_lobes, 0), "_start_lobes": mask.copy()}

    def step(self, actions):
        pending = np.nonzero(self._ended)[0]
        if len(pending) and self.autoreset_mode is AutoresetMode.DISABLED:
            raise ValueError(f"members {pending.tolist()} ended at the last step; with autoreset_mode=DISABLED "
                             "reset them first: env.reset(options={'reset_mask': mask})")
        obs, reward, terminated, info = self.core.step(actions)
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, bool)
        else:
            # as Gymnasium's TimeLimit: the limit's step truncates, even one that also terminates
            truncated = self.core.elapsed >= self.max_episode_steps
        done = terminated | truncated
        has_info = np.ones(self.num_envs, bool)
        extra = {}
        reset = np.zeros(self.num_envs, bool)
        if self.autoreset_mode is AutoresetMode.NEXT_STEP and len(pending):
            # this step's interval of those members is discarded: they start afresh
            self.core.reset(pending)
            obs_put(obs, pending, self.core.observe(pending))
            reward[pending] = 0.0
            terminated[pending] = truncated[pending] = done[pending] = False
            has_info[pending] = False
            reset[pending] = True
        elif self.autoreset_mode is AutoresetMode.SAME_STEP and done.any():
            index = np.nonzero(done)[0]
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in index:
                final_obs[i] = obs_row(obs, i)  # obs[i] is overwritten by the reset below
            extra = {"final_obs": final_obs, "_final_obs": done.copy(),
                     "final_info": _masked(info, done), "_final_info": done.copy()}
            self.core.reset(index)
            obs_put(obs, index, self.core.observe(index))
            has_info[index] = False
            reset[index] = True
        self._ended = done.copy()
        return obs, reward, terminated, truncated, {**_masked(info, has_info), **extra, **self._reset_info(reset)}

    def snapshot(self, index):
        """A copy of the exact state of members ``index`` (an int, indices or a boolean
        mask): :class:`drop_env.envs.snapshot.Snapshot`, for ``restore``."""
        return self.core.snapshot(index)

    def restore(self, snap, index, source=None) -> None:
        """Members ``index`` become copies of the snapshot's members ``source`` (default: in
        order, or its one member into every member of ``index``); the snapshot must come from
        an env of the same id and keyword arguments (else ValueError). The restored members
        continue their episodes: their next step is the one the snapshot's member took next,
        whatever autoreset was pending here."""
        self.core.restore(snap, index, source)
        self._ended[index] = False

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        return tuple(self.core.frame(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs) -> None:
        self.core.close()

    def __copy__(self):
        # A shallow copy would share the physics core: stepping it would advance this env.
        return copy.deepcopy(self)


def _autoreset_mode(value) -> AutoresetMode:
    if isinstance(value, AutoresetMode):
        return value
    for mode in AutoresetMode:
        if value in (mode.value, mode.name):
            return mode
    raise ValueError(f"autoreset_mode={value!r} is not one of {[m.name for m in AutoresetMode]} "
                     "(gymnasium.vector.AutoresetMode)")


def _member_seeds(seed, n: int) -> list | None:
    """One seed (None or an int >= 0) per member from an int s (s, s+1, ...) or a list."""
    if seed is None:
        return None
    if not _is_sequence(seed):
        s = check_seed(seed)  # an int, or a TypeError naming what was given
        return [s + i for i in range(n)]
    seeds = [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
    if len(seeds) != n:
        raise ValueError(f"seed has {len(seeds)} entries; give one per env ({n}) or a single int")
    return seeds


def _is_sequence(value) -> bool:
    return isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes))


def _masked(info: dict, has: np.ndarray) -> dict:
    """The info arrays with their ``_key`` masks; members without an entry get 0 (None
    for strings), and an entry no member has is left out, as Gymnasium's vector envs do."""
    if not has.any():
        return {}
    out = {}
    for key, value in info.items():
        if not has.all():
            value = value.copy()
            value[~has] = None if value.dtype == object else 0
        out[key], out[f"_{key}"] = value, has.copy()
    return out
