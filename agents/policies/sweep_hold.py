"""A sweep-and-hold feedback controller: sweep the forcing, hold what works, from the task
score the env reports."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drop_env.checks import integer


@dataclass
class SweepHoldController:
    """Sweep the forcing and hold what works, from the task score the env reports.

    The candidates are every f′ of ``f_levels`` at each a′ of ``a_levels`` (action units,
    in that order; the default raises a′ from weak to strong, as an experimenter would,
    through a′ = 2, 4, 6, 8 at f′ = 1, 1.25, 1.5, 1.75, 2 for the default ranges;
    :meth:`strong_first` reverses the amplitudes). With s = ``info["reward_task"]`` (the
    lock score / polygon share) a member stays at a candidate at least ``dwell`` steps,
    holds it while s >= ``threshold``, keeps waiting while s is still rising (by more
    than ``min_gain`` within the last ``patience`` steps: a response building up through
    the switch-on transient), and moves on to the next candidate (cyclically) otherwise.
    No knowledge of the env's regime map is built in.
    """

    a_levels: tuple[float, ...] = (-0.5, 0.0, 0.5, 1.0)
    f_levels: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
    dwell: int = 6
    patience: int = 6
    threshold: float = 0.5
    min_gain: float = 0.01
    name: str = "sweep-hold"
    candidates: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        levels = np.asarray(list(self.a_levels) + list(self.f_levels), float)
        if not len(self.a_levels) or not len(self.f_levels) or np.any(np.abs(levels) > 1):
            raise ValueError(f"a_levels={self.a_levels}, f_levels={self.f_levels} must be non-empty, in [-1, 1]")
        self.dwell = integer("dwell", self.dwell, low=1, hint="steps at each candidate, e.g. 6")
        self.patience = integer("patience", self.patience, low=1, hint="steps without a gain, e.g. 6")
        self.candidates = np.array([(a, f) for a in self.a_levels for f in self.f_levels], np.float32)

    @classmethod
    def strong_first(cls, **kwargs) -> "SweepHoldController":
        """The sweep from the strongest amplitude down."""
        return cls(a_levels=tuple(reversed(cls.a_levels)), name="sweep-hold-down", **kwargs)

    def start(self, n: int, env=None) -> None:
        self._index = np.zeros(n, np.int64)
        self._here = np.zeros(n, np.int64)
        self._best = np.zeros(n)
        self._stall = np.zeros(n, np.int64)

    def act(self, obs, info) -> np.ndarray:
        if info and "reward_task" in info:
            score = np.asarray(info["reward_task"], float)
            self._here += 1
            rising = score > self._best + self.min_gain
            self._best = np.maximum(self._best, score)
            self._stall = np.where(rising, 0, self._stall + 1)
            move = (self._here >= self.dwell) & (score < self.threshold) & (self._stall >= self.patience)
            self._index = np.where(move, (self._index + 1) % len(self.candidates), self._index)
            self._here[move], self._best[move], self._stall[move] = 0, 0.0, 0
        return self.candidates[self._index]
