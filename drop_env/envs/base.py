"""What the two tasks' single and vector environments share: keyword handling, the
single-env shell around a B = 1 core, and the vector-env shell around a B = n core."""
from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .config import EnvConfig, split_kwargs
from .core import DropCore


def make_core(task_class, batch: int, kwargs: dict) -> DropCore:
    """A core from the keyword arguments of an env: EnvConfig's and the task's fields."""
    # Each task samples as densely as its reward needs: polygon shares are averages of a
    # smooth quantity (10 samples a default interval), strobes are interpolated (50).
    kwargs = {"sample_every": task_class.default_sample_every, **kwargs}
    env_kw, rest = split_kwargs(EnvConfig, kwargs)
    task_kw, unknown = split_kwargs(task_class, rest)
    if unknown:
        from dataclasses import fields

        known = sorted(f.name for f in fields(EnvConfig)) + sorted(f.name for f in fields(task_class))
        raise TypeError(f"unknown keyword argument(s) {sorted(unknown)}; accepted: {known}")
    return DropCore(EnvConfig(**env_kw), task_class(**task_kw), batch)


def _check_render_mode(render_mode, modes) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode={render_mode!r} is not supported; use None or one of {modes}")


def _member_info(info: dict, i: int) -> dict:
    return {k: (v[i] if isinstance(v, np.ndarray) and v.ndim else v) for k, v in info.items()}


class DropEnv(gym.Env):
    """A single drop environment: the batched core with B = 1 (subclasses set the task)."""

    task_class: type = None
    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(self, render_mode: str | None = None, **kwargs):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        self.core = make_core(self.task_class, 1, kwargs)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": self.core.config.render_fps}
        self.action_space = self.core.action_space
        self.observation_space = self.core.observation_space
        self._figure = None

    @property
    def network(self):
        return self.core.network

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # The member draws its perturbation from the env's own RNG, so Gymnasium's seeding
        # rules (reset(seed) reseeds, reset() continues) hold as for any env.
        self.core.rngs[0] = self.np_random
        self.core.reset(np.array([0]))
        if self.render_mode == "human":
            self.render()
        return self.core.observe()[0], {}

    def step(self, action):
        u = np.asarray(action)
        if u.shape != (2,):
            raise ValueError(f"action has shape {u.shape}; expected (2,): (a′, f′) in [-1, 1]")
        obs, reward, terminated, info = self.core.step(u[None])
        if self.render_mode == "human":
            self.render()
        return obs[0], float(reward[0]), bool(terminated[0]), False, _member_info(info, 0)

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

        if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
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
        if self._figure:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
        self._figure = None

    def __getstate__(self):
        # A window cannot travel to a subprocess; the physics can.
        state = self.__dict__.copy()
        state["_figure"] = None
        state.pop("_image", None)
        return state


class DropVectorEnv(VectorEnv):
    """n drop environments stepped together in one kernel call per step.

    Autoreset is SAME_STEP: a member whose episode ended is reset within the same
    ``step``; the returned observation is its first one of the next episode, and
    ``info["final_obs"]`` / ``info["final_info"]`` (masked by ``info["_final_obs"]``)
    hold its last observation and the step's info arrays. Time limits are applied here
    (``max_episode_steps``), since no TimeLimit wrapper sits around a vector env.
    """

    task_class: type = None
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2, "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None, **kwargs):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if max_episode_steps is not None and not (isinstance(max_episode_steps, int) and max_episode_steps >= 1):
            raise ValueError(f"max_episode_steps={max_episode_steps!r} must be None or an integer >= 1")
        self.core = make_core(self.task_class, num_envs, kwargs)
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": self.core.config.render_fps}
        self.single_action_space = self.core.action_space
        self.single_observation_space = self.core.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)

    @property
    def network(self):
        return self.core.network

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset all members (or those of ``options["reset_mask"]``); ``seed`` is an int s
        (member i gets s + i, as in Gymnasium's sync vector env) or a list, one per member."""
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        n = self.num_envs
        mask = np.ones(n, bool) if not options or "reset_mask" not in options else np.asarray(options["reset_mask"], bool)
        if mask.shape != (n,):
            raise ValueError(f"options['reset_mask'] has shape {mask.shape}; expected ({n},)")
        if seed is not None:
            seeds = [seed + i for i in range(n)] if isinstance(seed, int) else list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed has {len(seeds)} entries; give one per env ({n}) or a single int")
            index = np.nonzero(mask)[0]
            self.core.seed(index, [seeds[i] for i in index])
        self.core.reset(np.nonzero(mask)[0])
        return self.core.observe(), {}

    def step(self, actions):
        obs, reward, terminated, info = self.core.step(actions)
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, bool)
        else:
            truncated = (self.core.elapsed >= self.max_episode_steps) & ~terminated
        done = terminated | truncated
        if done.any():
            index = np.nonzero(done)[0]
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in index:
                final_obs[i] = obs[i].copy()  # obs[i] is overwritten by the reset below
            info = {**info, "final_obs": final_obs, "_final_obs": done,
                    "final_info": dict(info), "_final_info": done}
            self.core.reset(index)
            obs[index] = self.core.observe(index)
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        return tuple(self.core.frame(i) for i in range(self.num_envs))
