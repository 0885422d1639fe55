"""A feedback controller on the oracle's constants: where the current target's constant
does not take, quench the forcing and re-enter it."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drop_env.checks import integer

from agents.evaluation.goals import env_goals, goal_of


@dataclass
class QuenchController:
    """Hold the current target's constant and, where it does not take, quench and re-enter.

    ``actions[g]`` is the constant of target g (the oracle's; key -1 for an env without
    targets). On a new target the member jumps to its constant. Once the target has had
    ``patience`` steps, while the task score (``info["reward_task"]``: the target's share,
    the lock score) stays below ``threshold`` and has not risen by ``min_gain`` within the
    last ``patience`` steps, the member switches the forcing off (a′ at the bottom of its
    range, action −1) for ``quench`` steps, letting the shape that holds the drop decay,
    and then re-enters the target's constant: on the tongue map a polygon builds from the
    round drop under its forcing, but a drop held in another shape may stay there.
    """

    actions: dict
    patience: int = 25
    quench: int = 10
    threshold: float = 0.5
    min_gain: float = 0.05
    name: str = "quench-reenter"

    def __post_init__(self):
        self.patience = integer("patience", self.patience, low=1, hint="steps, e.g. 25")
        self.quench = integer("quench", self.quench, low=1, hint="steps, e.g. 10")
        self._goals = np.array(sorted(self.actions))
        self._table = np.array([self.actions[g] for g in self._goals], np.float32)

    def start(self, n: int, env=None) -> None:
        self._n, self._labels = n, env_goals(env) if env is not None else None
        self._goal = None
        self._since = np.zeros(n, np.int64)  # steps on the current target's constant
        self._off = np.zeros(n, np.int64)  # quench steps left
        self._best = np.zeros(n)
        self._stall = np.zeros(n, np.int64)

    def act(self, obs, info) -> np.ndarray:
        goal = goal_of(obs, info, self._n, self._labels)
        new = np.ones(self._n, bool) if self._goal is None else goal != self._goal
        self._goal = goal
        if info and "reward_task" in info:
            score = np.asarray(info["reward_task"], float)
            off = self._off > 0
            self._off[off] -= 1
            back = off & (self._off == 0)  # the quench is over: re-enter the constant
            hold = ~off
            self._since[hold] += 1
            rising = score > self._best + self.min_gain
            self._best = np.where(hold, np.maximum(self._best, score), self._best)
            self._stall = np.where(hold & ~rising, self._stall + 1, np.where(hold, 0, self._stall))
            stuck = hold & (self._since >= self.patience) & (score < self.threshold) & (self._stall >= self.patience)
            self._off[stuck] = self.quench
            fresh = back | stuck
            self._since[fresh], self._best[fresh], self._stall[fresh] = 0, 0.0, 0
        self._since[new], self._off[new], self._best[new], self._stall[new] = 0, 0, 0.0, 0
        row = np.argmin(np.abs(goal[:, None] - self._goals[None, :]), axis=1)
        u = self._table[row].copy()
        u[self._off > 0, 0] = -1.0  # a′ at the bottom of its range: no forcing
        return u
