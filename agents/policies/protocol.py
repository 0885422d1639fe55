"""What a policy is, to everything in agents: a batch of n episodes acted on at once.

Every baseline here, a trained run (:class:`agents.training.trained_policy.TrainedPolicy`)
and the planner (:class:`agents.policies.planner.CEMPlanner`, which needs ``env``) follow it; the episode loop (:func:`drop_env.envs.rollout.run`,
under :func:`agents.evaluation.rollouts.run_episodes`) calls ``start`` once after the
reset and ``act`` every step.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Policy(Protocol):
    """``name`` labels its results; ``start(n, env)`` begins n fresh episodes in the
    vector env ``env`` (None: without one); ``act(obs, info)`` gives the (n, 2) actions in
    [-1, 1]² for the members' observations, ``info`` the vector env's info of the last
    step (empty after the reset)."""

    name: str

    def start(self, n: int, env=None) -> None: ...

    def act(self, obs, info) -> np.ndarray: ...
