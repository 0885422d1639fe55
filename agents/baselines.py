"""The baselines a learned policy must beat, as policies over a batch of n episodes.

A policy here has a ``name``, ``start(n, env)`` (n fresh episodes in the vector env
``env``) and ``act(obs, info) -> (n, 2)`` actions in [-1, 1]², where ``info`` is the
vector env's info of the last step (empty after reset).

- :class:`RandomPolicy`: uniform actions each step.
- :class:`ConstantPolicy`: one action held for the whole episode; :func:`grid_search_constant`
  finds the best one on a grid over the action box, all cells in ONE vector env.
- :class:`SweepHoldController`: a hand-made feedback rule: sweep f′ at a few amplitudes,
  dwell at each forcing, wait while the measured task score in ``info`` (the lock score
  or the polygon share) is rising, and hold the forcing while the score stays high.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from drop_env.envs.checks import integer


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
    from drop_env.envs.config import EnvConfig, split_kwargs

    cfg = EnvConfig(**split_kwargs(EnvConfig, dict(env_kwargs or {}))[0])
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


@dataclass
class GridPolicy:
    """Member i holds ``actions[i]``: a whole grid of constant forcings in one batch."""

    actions: np.ndarray
    name: str = "grid"

    def start(self, n: int, env=None) -> None:
        if n != len(self.actions):
            raise ValueError(f"GridPolicy has {len(self.actions)} actions for {n} members")
        # the env's own mapping says which (a′, f′) each cell is
        self.forcing = env.unwrapped.core.map_actions(self.actions)

    def act(self, obs, info) -> np.ndarray:
        return self.actions


@dataclass(frozen=True)
class GridSearch:
    """The best constant forcing on a grid: ``returns[i, j]`` at ``a[i]``, ``f[j]``
    (the forcing the env maps the actions of row i, column j to)."""

    policy: ConstantPolicy
    a: np.ndarray
    f: np.ndarray
    returns: np.ndarray
    best_a: float
    best_f: float
    best_return: float


def grid_search_constant(env_id: str, env_kwargs: dict | None = None, na: int = 9, nf: int = 11,
                         seed: int = 0, progress: bool = False) -> GridSearch:
    """Hold each of na × nf actions spanning the action box for one episode, all cells as
    members of one vector env seeded ``seed`` (training seeds: the evaluation seeds stay
    unseen), and return the cell of the highest return."""
    from .rollouts import run_episodes

    na, nf = integer("na", na, low=1, hint="grid points over a′"), integer("nf", nf, low=1, hint="grid points over f′")
    ua, uf = np.meshgrid(np.linspace(-1, 1, na), np.linspace(-1, 1, nf), indexing="ij")
    grid = np.stack([ua.ravel(), uf.ravel()], axis=-1).astype(np.float32)
    cells = GridPolicy(grid)
    ep = run_episodes(env_id, cells, len(grid), seed, env_kwargs, progress)
    best = int(np.argmax(ep.returns))
    a_vals, f_vals = cells.forcing[0].reshape(na, nf)[:, 0], cells.forcing[1].reshape(na, nf)[0]
    i, j = divmod(best, nf)
    policy = ConstantPolicy((float(grid[best, 0]), float(grid[best, 1])), name="best-constant",
                            forcing=(float(a_vals[i]), float(f_vals[j])))
    return GridSearch(policy, a_vals, f_vals, ep.returns.reshape(na, nf), float(a_vals[i]), float(f_vals[j]),
                      float(ep.returns[best]))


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
