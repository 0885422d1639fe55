"""The current target of each member of a goal-conditioned drop env, as the lobe count.

The observation says it first: ``obs["desired_goal"]`` is a one-hot over the env's
``goals`` holding the target of the NEXT step, so a target switched for step k shows in
the observation returned by step k − 1, and ``info["target_switched"]`` of step k says
so a step later. Envs whose observation has no goal but whose info has
``desired_lobes`` (the target of the step just taken) give that; envs without a goal
give -1 for every member.
"""
from __future__ import annotations

import numpy as np

NO_GOAL = -1


def env_goals(env) -> tuple[int, ...] | None:
    """The lobe counts a goal-conditioned env's one-hot goals stand for (its task's
    ``goals``), None for an env without them."""
    task = getattr(getattr(getattr(env, "unwrapped", env), "core", None), "task", None)
    goals = getattr(task, "goals", None)
    return None if goals is None else tuple(int(g) for g in goals)


def decode_goal(desired_goal, goals: tuple[int, ...] | None = None) -> np.ndarray:
    """Lobe counts (n,) from ``desired_goal`` rows (n, d): a one-hot over ``goals``
    (default the lobe counts 1..d); a one-column goal holds the lobe count itself."""
    g = np.asarray(desired_goal, float)
    if g.ndim == 1:
        g = g[:, None]
    if g.shape[-1] == 1 and goals is None:
        return np.rint(g[:, 0]).astype(np.int64)
    labels = np.arange(1, g.shape[-1] + 1) if goals is None else np.asarray(goals, np.int64)
    if len(labels) != g.shape[-1]:
        raise ValueError(f"desired_goal has {g.shape[-1]} entries but goals={goals} has {len(labels)}")
    return labels[np.argmax(g, axis=-1)]


def goal_of(obs, info, n: int, goals: tuple[int, ...] | None = None) -> np.ndarray:
    """The target lobe count of each of the n members for the next step (-1: no goal)."""
    if isinstance(obs, dict) and "desired_goal" in obs:
        return decode_goal(obs["desired_goal"], goals)
    if info and "desired_lobes" in info:
        has = np.asarray(info.get("_desired_lobes", np.ones(n, bool)), bool)
        return np.where(has, np.asarray(info["desired_lobes"]).astype(np.int64), NO_GOAL)
    return np.full(n, NO_GOAL, np.int64)
