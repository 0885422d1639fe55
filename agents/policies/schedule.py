"""Piecewise-constant forcing schedules, one per target, indexed by the time since the
target was set: the per-target oracle constant and the open-loop schedules of CMA-ES
(:mod:`agents.policies.openloop`) are such schedules."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drop_env.checks import integer

from agents.evaluation.goals import env_goals, goal_of


@dataclass
class SchedulePolicy:
    """A piecewise-constant forcing per target, indexed by the time since the target was
    set (the reset or the last switch): ``table[c, g, k]`` is the action of candidate c for
    the target ``goals[g]`` during steps k·``segment_steps`` .. (k+1)·``segment_steps`` − 1
    since the switch (the last segment held to the end). It knows only the current target
    (:func:`agents.evaluation.goals.goal_of`: the observation announces the next step's target, so a
    new target's schedule starts on the step its target starts); with ``goals=()`` (an env
    without targets) there is one schedule, from the reset. Member i follows candidate
    ``which[i]`` (default all 0)."""

    table: np.ndarray
    goals: tuple[int, ...] = ()
    segment_steps: int = 1
    name: str = "schedule"
    which: np.ndarray | None = None
    forcing: tuple[float, float] | None = None

    def __post_init__(self):
        t = np.asarray(self.table, np.float32)
        if t.ndim == 3:
            t = t[None]
        if t.ndim != 4 or t.shape[-1] != 2 or t.shape[1] != max(1, len(self.goals)):
            raise ValueError(f"table of shape {np.shape(self.table)} must be (candidates, max(1, len(goals))="
                             f"{max(1, len(self.goals))}, segments, 2)")
        if not np.all(np.abs(t) <= 1.0):
            raise ValueError("table holds actions outside [-1, 1]; clip them")
        self.table = t
        self.goals = tuple(int(g) for g in self.goals)
        self.segment_steps = integer("segment_steps", self.segment_steps, low=1, hint="steps per segment, e.g. 16")

    @classmethod
    def constant(cls, action, name: str = "constant", forcing=None) -> "SchedulePolicy":
        return cls(np.asarray(action, np.float32).reshape(1, 1, 1, 2), name=name, forcing=forcing)

    @classmethod
    def per_goal(cls, actions: dict[int, tuple[float, float]], name: str = "oracle-constant") -> "SchedulePolicy":
        """Hold the action of the current target, changed as soon as the target switches."""
        goals = tuple(sorted(actions))
        return cls(np.array([[[actions[g]] for g in goals]], np.float32), goals, 1, name)

    def start(self, n: int, env=None) -> None:
        self._n = n
        self._which = np.zeros(n, np.int64) if self.which is None else np.asarray(self.which, np.int64)
        if self._which.shape != (n,) or self._which.max() >= len(self.table):
            raise ValueError(f"which must give one of {len(self.table)} candidates to each of the {n} members")
        self._goal = None
        self._since = np.zeros(n, np.int64)
        self._labels = env_goals(env) if env is not None else None

    def _slot(self, goal: np.ndarray) -> np.ndarray:
        if not self.goals:
            return np.zeros(self._n, np.int64)
        known = np.asarray(self.goals)
        # a target the table has no row for takes the row of the nearest lobe count
        return np.argmin(np.abs(goal[:, None] - known[None, :]), axis=1)

    def act(self, obs, info) -> np.ndarray:
        goal = goal_of(obs, info, self._n, self._labels)
        if self._goal is None:  # the first step after the reset
            self._since[:] = 0
        else:  # a target never switches to itself
            self._since = np.where(goal != self._goal, 0, self._since + 1)
        self._goal = goal
        k = np.minimum(self._since // self.segment_steps, self.table.shape[2] - 1)
        return self.table[self._which, self._slot(goal), k]
