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
    from agents.evaluation.rollouts import run_episodes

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


def episode_steps(env_id: str, env_kwargs: dict | None = None) -> int:
    """The steps of a full episode: the ``max_episode_steps`` given, else the id's limit."""
    import gymnasium as gym

    steps = (env_kwargs or {}).get("max_episode_steps") or gym.spec(env_id).max_episode_steps
    if not steps:
        raise ValueError(f"{env_id} has no time limit; give max_episode_steps in the env kwargs")
    return int(steps)


@dataclass
class SchedulePolicy:
    """A piecewise-constant forcing per target, indexed by the time since the target was
    set (the reset or the last switch): ``table[c, g, k]`` is the action of candidate c for
    the target ``goals[g]`` during steps k·``segment_steps`` .. (k+1)·``segment_steps`` − 1
    since the switch (the last segment held to the end). It knows only the current target
    (:func:`agents.goals.goal_of`: the observation announces the next step's target, so a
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
        from agents.evaluation.goals import env_goals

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
        from agents.evaluation.goals import goal_of

        goal = goal_of(obs, info, self._n, self._labels)
        if self._goal is None:  # the first step after the reset
            self._since[:] = 0
        else:  # a target never switches to itself
            self._since = np.where(goal != self._goal, 0, self._since + 1)
        self._goal = goal
        k = np.minimum(self._since // self.segment_steps, self.table.shape[2] - 1)
        return self.table[self._which, self._slot(goal), k]


@dataclass(frozen=True)
class Grid:
    """Constant forcings held for whole training episodes: cell c holds ``actions[c]``
    ((a′, f′) = ``forcing[c]``, a grid ``a`` × ``f``) on each of the same m episodes;
    ``returns`` (cells, m). ``goal_scores[g]`` (cells,) is, for each lobe count g the env
    reports shares of, the cell's mean per-step share of g minus its control cost: the
    reward it would earn with g as the target throughout."""

    actions: np.ndarray
    forcing: np.ndarray
    a: np.ndarray
    f: np.ndarray
    returns: np.ndarray
    goal_scores: dict
    goals_seen: tuple[int, ...]

    def best(self) -> int:
        return int(np.argmax(self.returns.mean(axis=1)))

    def best_for(self, goal: int) -> int:
        return int(np.argmax(self.goal_scores[goal]))


def grid_evaluate(env_id: str, env_kwargs: dict | None = None, na: int = 7, nf: int = 10, episodes: int = 2,
                  seed: int = 0, progress: bool = False) -> Grid:
    """Hold each of na × nf actions spanning the action box on the same ``episodes``
    training episodes (seeds ``seed`` .., far from the test seeds), all na·nf·episodes
    members in ONE vector env."""
    from agents.evaluation.rollouts import run_episodes

    na, nf = integer("na", na, low=1, hint="grid points over a′"), integer("nf", nf, low=1, hint="grid points over f′")
    m = integer("episodes", episodes, low=1, hint="training episodes per cell")
    ua, uf = np.meshgrid(np.linspace(-1, 1, na), np.linspace(-1, 1, nf), indexing="ij")
    cells = np.stack([ua.ravel(), uf.ravel()], axis=-1).astype(np.float32)
    members = np.repeat(cells, m, axis=0)  # member c·m + j: cell c on episode j
    policy = GridPolicy(members, name=f"grid {na}×{nf}")
    ep = run_episodes(env_id, policy, len(members), [seed + j for j in range(m)] * len(cells), env_kwargs, progress,
                      trace=True, sum_keys=("lobe_shares", "reward_control"))
    a_all, f_all = policy.forcing
    forcing = np.stack([a_all, f_all], axis=-1)[::m]
    goal_scores = {}
    if ep.sums and "lobe_shares" in ep.sums:
        per_step = (ep.sums["lobe_shares"] + ep.sums["reward_control"][:, None]) / np.maximum(ep.lengths, 1)[:, None]
        per_cell = per_step.reshape(len(cells), m, -1).mean(axis=1)
        goal_scores = {g: per_cell[:, g - 1] for g in range(1, per_cell.shape[1] + 1)}
    goals = ep.trace["goal"]
    seen = tuple(sorted(int(g) for g in np.unique(goals[goals >= 1])))
    return Grid(cells, forcing, forcing[::nf, 0].copy(), forcing[:nf, 1].copy(), ep.returns.reshape(len(cells), m),
                goal_scores, seen)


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
        from agents.evaluation.goals import env_goals

        self._n, self._labels = n, env_goals(env) if env is not None else None
        self._goal = None
        self._since = np.zeros(n, np.int64)  # steps on the current target's constant
        self._off = np.zeros(n, np.int64)  # quench steps left
        self._best = np.zeros(n)
        self._stall = np.zeros(n, np.int64)

    def act(self, obs, info) -> np.ndarray:
        from agents.evaluation.goals import goal_of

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
