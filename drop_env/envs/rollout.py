"""One episode of every member of a vector env: the episode loop that the surveys, the
evaluation and the validation of agents all run.

:func:`run` resets the vector env (member i seeded ``seed + i``, or ``seed[i]`` for a
list of seeds), calls ``policy.start(n, env)``, then steps the env with
``policy.act(obs, info)`` (the info of the last step, empty after the reset) until every
member's episode has ended, terminated or truncated. The vector env autoresets a member
whose episode ended; the steps after its end belong to no episode of this batch and are
not counted: ``observe`` sees every step with ``running``, the members whose episode the
step belongs to, and takes from it what its caller needs. A member terminated before its
time limit blew up (or folded); the env stays open, for its caller to close or reuse.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Step:
    """Step ``t`` (0 first) as the vector env returned it, and ``running``: the members
    whose episode it belongs to (each member's last step included)."""

    t: int
    obs: object
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict
    running: np.ndarray


@dataclass(frozen=True)
class Rollout:
    """Per member: the return, the steps of its episode and whether it ended terminated;
    ``steps``: the steps taken, the longest episode's."""

    returns: np.ndarray
    lengths: np.ndarray
    terminated: np.ndarray
    steps: int


def run(env, policy, seed, observe=None, bar=None) -> Rollout:
    """One episode of each of the ``env.num_envs`` members under ``policy`` (an object with
    ``start(n, env)`` and ``act(obs, info) -> (n, 2)`` actions); ``observe(step)`` is
    called after every step with its :class:`Step`, ``bar.update()`` too when given."""
    n = env.num_envs
    obs, info = env.reset(seed=seed if np.ndim(seed) == 0 else [int(s) for s in seed])
    policy.start(n, env)
    running = np.ones(n, bool)
    returns, lengths, terminated_ = np.zeros(n), np.zeros(n, np.int64), np.zeros(n, bool)
    t = 0
    while running.any():
        actions = np.asarray(policy.act(obs, info), dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(actions)
        returns += np.where(running, reward, 0.0)
        lengths += running
        if observe is not None:
            observe(Step(t, obs, reward, terminated, truncated, info, running.copy()))
        terminated_ |= running & terminated
        running &= ~(terminated | truncated)
        t += 1
        if bar is not None:
            bar.update()
    return Rollout(returns, lengths, terminated_, t)


class Scripted:
    """A policy from a function of the step and the observation: ``actions(t, obs)``."""

    def __init__(self, actions):
        self.actions = actions

    def start(self, n: int, env=None) -> None:
        self._t = 0

    def act(self, obs, info) -> np.ndarray:
        u = self.actions(self._t, obs)
        self._t += 1
        return u
