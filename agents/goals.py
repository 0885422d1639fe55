"""The current target of each member of a goal-conditioned drop env, as the lobe count.

After a step the env says it in ``info["desired_lobes"]``; right after a reset (whose info
is empty) only the observation does, in ``obs["desired_goal"]``. Envs without a goal give
-1 for every member.
"""
from __future__ import annotations

import numpy as np

NO_GOAL = -1


def decode_goal(desired_goal) -> np.ndarray:
    """Lobe counts (n,) from ``desired_goal`` rows (n, d): a one-column goal holds the lobe
    count itself, a wider one a one-hot over lobe counts 1..d."""
    g = np.asarray(desired_goal, float)
    if g.ndim == 1:
        g = g[:, None]
    if g.shape[-1] == 1:
        return np.rint(g[:, 0]).astype(np.int64)
    return np.argmax(g, axis=-1).astype(np.int64) + 1


def goal_of(obs, info, n: int) -> np.ndarray:
    """The target lobe count of each of the n members (-1 where the env has none)."""
    if info and "desired_lobes" in info:
        goal = np.asarray(info["desired_lobes"]).astype(np.int64)
        has = np.asarray(info.get("_desired_lobes", np.ones(n, bool)), bool)
        if has.all() or not (isinstance(obs, dict) and "desired_goal" in obs):
            return np.where(has, goal, NO_GOAL)
        return np.where(has, goal, decode_goal(obs["desired_goal"]))  # members just reset
    if isinstance(obs, dict) and "desired_goal" in obs:
        return decode_goal(obs["desired_goal"])
    return np.full(n, NO_GOAL, np.int64)


def switched(info, n: int) -> np.ndarray:
    """Whether each member's target changed at the start of the last step."""
    if info and "target_switched" in info:
        return np.asarray(info["target_switched"], bool)
    return np.zeros(n, bool)
