"""The simplest baselines: uniform random actions, and one constant action (a forcing
(a′, f′) held for the whole episode)."""
from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np


@dataclass
class RandomPolicy:
    """Independent uniform actions in [-1, 1]² each step, from a seeded generator."""

    seed: int = 0
    name: str = "random"

    def start(self, n: int, env=None) -> None:
        self._n, self._rng = n, np.random.default_rng(self.seed)

    def act(self, obs, info) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, (self._n, 2)).astype(np.float32)


def forcing_to_action(env_id: str, a: float, f: float, env_kwargs: dict | None = None) -> np.ndarray:
    """The action in [-1, 1]² that the env maps to the forcing (a′, f′) (the inverse of
    its linear action mapping); a ValueError when (a′, f′) lies outside its ranges."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    from drop_env.envs.config import EnvConfig, split_kwargs

    # the id's own defaults first (a v1 id has another box than v0), then the caller's
    entry = gym.spec(env_id).entry_point
    defaults = getattr(load_env_creator(entry) if isinstance(entry, str) else entry, "defaults", {})
    cfg = EnvConfig(**split_kwargs(EnvConfig, {**defaults, **(env_kwargs or {})})[0])
    u = []
    for name, value, key, (lo, hi) in (("a′", a, "a_range", cfg.a_range), ("f′", f, "f_range", cfg.f_range)):
        if not lo <= value <= hi:
            raise ValueError(f"{name}={value} is outside the env's {key} [{lo}, {hi}]; give a value in it "
                             f"(or widen {key} with --env-kwargs)")
        u.append(-1.0 if hi == lo else 2.0 * (value - lo) / (hi - lo) - 1.0)
    return np.array(u, np.float32)


@dataclass
class ConstantPolicy:
    """The same action for every member and every step; ``forcing`` is the (a′, f′) the
    env maps it to, where known."""

    action: tuple[float, float]
    name: str = "constant"
    forcing: tuple[float, float] | None = None

    def __post_init__(self):
        ok = (np.shape(self.action) == (2,)
              and all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in self.action))
        if not ok or not np.all(np.abs(np.asarray(self.action, float)) <= 1.0):
            raise ValueError(f"action={self.action!r} must be two numbers in [-1, 1]")
        self.action = (float(self.action[0]), float(self.action[1]))

    @classmethod
    def from_forcing(cls, env_id: str, a: float, f: float, env_kwargs: dict | None = None, name: str = "constant"):
        u = forcing_to_action(env_id, a, f, env_kwargs)
        return cls((float(u[0]), float(u[1])), name, forcing=(float(a), float(f)))

    def start(self, n: int, env=None) -> None:
        self._actions = np.tile(np.asarray(self.action, np.float32), (n, 1))

    def act(self, obs, info) -> np.ndarray:
        return self._actions
