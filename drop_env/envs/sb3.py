"""A stable-baselines3 ``VecEnv`` over a drop vector env: n members, one kernel call per step.

    from drop_env.envs.sb3 import make_sb3_vec_env
    venv = make_sb3_vec_env("drop_env/DropPolygon-v0", num_envs=16, seed=0, target_lobes=8)
    model = stable_baselines3.PPO("MlpPolicy", venv)

SB3 wants autoreset in the same step with the last observation in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]``, which is what
the drop vector envs do (SAME_STEP); this adapter only reshapes their output.
stable_baselines3 is imported when this module is, never by ``import drop_env``.
"""
from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from . import MAX_EPISODE_STEPS


class DropSB3VecEnv(VecEnv):
    """Wraps a :class:`drop_env.envs.base.DropVectorEnv` as an SB3 ``VecEnv``."""

    def __init__(self, vector_env):
        self.venv = vector_env
        self.render_mode = vector_env.render_mode
        super().__init__(vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space)
        self._actions = None

    def reset(self):
        seeds = self._seeds
        if any(s is not None for s in seeds):
            # SB3 hands one seed per env; give them all at once in the vector env's form
            obs, _ = self.venv.reset(seed=[s for s in seeds])
        else:
            obs, _ = self.venv.reset()
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        infos = [{} for _ in range(self.num_envs)]
        scalar_keys = [k for k, v in info.items() if not k.startswith(("_", "final_")) and isinstance(v, np.ndarray)]
        for i, d in enumerate(infos):
            for k in scalar_keys:
                d[k] = info[k][i]
            d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if "final_obs" in info:
            for i in np.nonzero(info["_final_obs"])[0]:
                infos[i]["terminal_observation"] = info["final_obs"][i]
        return obs, reward.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        self.venv.close()

    def render(self, mode: str | None = None):
        frames = self.get_images()
        return frames[0] if frames else None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        return list(self.venv.render())

    # The members live in one object, so attributes and methods are the vector env's.
    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]


def make_sb3_vec_env(env_id: str, num_envs: int = 8, seed: int | None = None,
                     max_episode_steps: int | None = MAX_EPISODE_STEPS, **kwargs) -> DropSB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` members of ``env_id`` (the env's keywords in
    ``kwargs``); seeded with ``seed`` the members equal single envs seeded seed, seed+1, ..."""
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        max_episode_steps=max_episode_steps, **kwargs)
    out = DropSB3VecEnv(venv.unwrapped)
    if seed is not None:
        out.seed(seed)
    return out
