"""A stable-baselines3 ``VecEnv`` over a drop vector env: n members, one kernel call per step.

    from drop_env.envs.sb3 import make_sb3_vec_env
    venv = make_sb3_vec_env("drop_env/DropPolygon-v0", num_envs=16, seed=0, target_lobes=8)
    model = stable_baselines3.PPO("MlpPolicy", venv)

SB3 wants autoreset in the same step with the last observation in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]``: the adapter runs
the drop vector env in ``AutoresetMode.SAME_STEP`` and only reshapes its output, a member
that ended getting the info of its last step (``final_info``).
stable_baselines3 is imported when this module is, never by ``import drop_env``.
"""
from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

REGISTERED = "registered"  # max_episode_steps: the id's registered limit


class DropSB3VecEnv(VecEnv):
    """Wraps a :class:`drop_env.envs.base.DropVectorEnv` as an SB3 ``VecEnv``."""

    def __init__(self, vector_env):
        if vector_env.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise ValueError(f"the SB3 adapter needs a vector env with autoreset_mode=SAME_STEP, "
                             f"not {vector_env.autoreset_mode.name}")
        self.venv = vector_env
        self.render_mode = vector_env.render_mode
        super().__init__(vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space)
        self._actions = None

    def reset(self):
        # SB3 hands one seed and one options dict per env (set_options); the vector env
        # takes the seeds as a list and one options dict for all members
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        given = [o for o in self._options if o]
        if given and (len(given) < self.num_envs or any(o != given[0] for o in given)):
            raise ValueError(f"set_options gave different options per env ({self._options}); the batched "
                             "drop env takes one options dict for all members")
        obs, _ = self.venv.reset(seed=seeds, options=dict(given[0]) if given else None)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        final = info.get("final_info", {})
        infos = []
        for i in range(self.num_envs):
            # a member that ended was reset in this step: its last step's info is final_info's
            source = final if "final_info" in info and info["_final_info"][i] else info
            d = {k: v[i] for k, v in source.items()
                 if not k.startswith("_") and k not in ("final_obs", "final_info") and source[f"_{k}"][i]}
            d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if source is final:
                d["terminal_observation"] = info["final_obs"][i]
            infos.append(d)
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
                     max_episode_steps: int | None | str = REGISTERED, **kwargs) -> DropSB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` members of ``env_id`` (the env's keywords in
    ``kwargs``); seeded with ``seed`` the members equal single envs seeded seed, seed+1, ...
    ``max_episode_steps``: the id's registered limit (default), an int, or None (none)."""
    kwargs.setdefault("autoreset_mode", AutoresetMode.SAME_STEP)
    if max_episode_steps == REGISTERED:
        max_episode_steps = gym.spec(env_id).max_episode_steps
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        max_episode_steps=max_episode_steps, **kwargs)
    out = DropSB3VecEnv(venv.unwrapped)
    if seed is not None:
        out.seed(seed)
    return out
