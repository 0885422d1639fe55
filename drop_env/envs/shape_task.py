"""The shape task, goal-conditioned: hold the drop in a target lobe count that changes.

At reset every member draws a target from ``goals`` and a hold time from ``hold_range``
(simulated time units, whole control intervals) from its own RNG; when the hold has
run out the target switches to another of ``goals`` (never the same one) with a fresh
hold. The reward of a step is the share of the outer ring's deformation in the target
lobe count, as the polygon task computes it, over the step's interval.

The observation follows Gymnasium-Robotics' GoalEnv: a Dict of ``observation`` (the
feature vector of the other tasks), ``achieved_goal`` (the lobe shares of ``goals`` over
the last interval, float32, zero after reset and for a blown-up member) and
``desired_goal`` (one-hot over ``goals``: the target of the NEXT step). The reward of a
step is therefore ``compute_reward(achieved_goal after it, desired_goal before it,
info)``: the dot product of the two plus ``info["reward_control"]`` and
``info["reward_instability"]``, exactly the env's reward.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ..network.network import Network
from ..checks import integer, real
from .checks import ring_index, success_threshold
from .polygon_task import PolygonTask, ring_lobes, success
from .v1 import REACHABLE_LOBES

# Holds are counted in int64 steps, as an episode's steps are: a longer one cannot be drawn.
MAX_HOLD_STEPS = np.iinfo(np.int64).max - 1

# How a transition's reward follows from its goals (both share vectors over ``goals``):
# "dot" Σ achieved · desired (v1), "overlap" Σ min(achieved, desired) (v2). Both are the
# target's share for a one-hot desired goal; see compute_reward.
GOAL_REWARDS = ("dot", "overlap")


def _goals(value) -> tuple[int, ...]:
    try:
        goals = tuple(value)
    except TypeError:
        raise TypeError(f"goals={value!r} must be a sequence of lobe counts, e.g. (4, 5, 8, 9, 10)") from None
    goals = tuple(integer(f"goals[{i}]", g, low=1, hint="a lobe count, e.g. 4") for i, g in enumerate(goals))
    if len(goals) < 2 or len(set(goals)) != len(goals):
        raise ValueError(f"goals={value!r} must hold at least two different lobe counts, e.g. (4, 5, 8, 9, 10)")
    return goals


@dataclass(frozen=True)
class ShapeTask:
    """Follow a target lobe count drawn from ``goals`` and switched at random times.

    Args:
        goals: the lobe counts a target is drawn from (at least two, each at most half the
            ring's masses); their order is the order of ``achieved_goal`` and ``desired_goal``.
        hold_range: (min, max) simulated time a target is held, drawn uniformly and
            rounded to whole control intervals (at least one).
        layer, deform_floor: as :class:`PolygonTask`.
        success_threshold: ``info["is_success"]`` is ``target_share >= success_threshold``.
        goal_reward: how :func:`compute_reward` scores a desired goal, one of
            :data:`GOAL_REWARDS`: ``"dot"`` (v1) or ``"overlap"`` (v2, a reward defined on
            every share vector, so that HER's relabelled goals are goals of the env's own kind).
    """

    goals: tuple[int, ...] = (4, 5, 8, 9, 10)
    hold_range: tuple[float, float] = (800.0, 1200.0)
    layer: int = -1
    deform_floor: float = 0.01
    success_threshold: float = 0.5
    goal_reward: str = "dot"

    default_sample_every = 50

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("goals", _goals(self.goals))
        try:
            lo, hi = self.hold_range
        except (TypeError, ValueError):
            raise ValueError(f"hold_range={self.hold_range!r} must be a pair (min, max) of simulated times, "
                             "e.g. (800.0, 1200.0)") from None
        lo = real("hold_range[0]", lo, low=0.0, low_open=True, hint="simulated time, e.g. 800.0")
        hi = real("hold_range[1]", hi, low=0.0, low_open=True, hint="simulated time, e.g. 1200.0")
        if hi < lo:
            raise ValueError(f"hold_range={self.hold_range!r} has max < min; e.g. (800.0, 1200.0)")
        put("hold_range", (lo, hi))
        put("layer", ring_index(self.layer))
        put("deform_floor", real("deform_floor", self.deform_floor, low=0.0, low_open=True,
                                 hint="a deformation in rest lengths, e.g. 0.01"))
        threshold = success_threshold(self.success_threshold)
        if threshold is None:
            raise ValueError("success_threshold=None: the shape task always reports is_success; give e.g. 0.5")
        put("success_threshold", threshold)
        if self.goal_reward not in GOAL_REWARDS:
            raise ValueError(f"goal_reward={self.goal_reward!r} is not one of {GOAL_REWARDS}; use 'overlap' "
                             "(Σ min(achieved, desired)) or 'dot' (Σ achieved · desired, v1)")

    def bind(self, network: Network, equilibrium: np.ndarray, config) -> "_ShapeRun":
        ring, n_lobes = ring_lobes(network, self.layer)
        too_many = [g for g in self.goals if g > n_lobes]
        if too_many:
            example = f", e.g. REACHABLE_LOBES={REACHABLE_LOBES}" if max(REACHABLE_LOBES) <= n_lobes else ""
            raise ValueError(f"goals={self.goals} holds {too_many}, more lobes than ring {ring} "
                             f"({network.layers[ring]} masses) can show; give lobe counts from 1 to {n_lobes}{example}")
        polygon = PolygonTask(target_lobes=max(self.goals), layer=self.layer,
                              deform_floor=self.deform_floor).bind(network, equilibrium, config)
        interval = config.n_substeps * config.dt
        return _ShapeRun(self, polygon, interval)


class _ShapeRun:
    """The task bound to a network: every member's target, hold and last shares."""

    score_name = "polygon_share"

    def __init__(self, task: ShapeTask, polygon, interval: float):
        self.task, self.polygon = task, polygon
        self.goals = np.array(task.goals)
        lo, hi = task.hold_range
        self.hold_steps = (max(1, round(lo / interval)), max(1, round(hi / interval)))
        if self.hold_steps[1] > MAX_HOLD_STEPS:
            raise ValueError(f"hold_range={task.hold_range} holds a target for up to {hi / interval:.3g} control "
                             f"intervals of {interval:g}, more than the {MAX_HOLD_STEPS} steps an episode can count; "
                             f"give holds below {MAX_HOLD_STEPS * interval:.3g} time units, e.g. (800.0, 1200.0)")
        self.target = self.steps_left = self.switched = self.achieved = self.schedules = None

    # -- the goal-conditioned observation ------------------------------------------
    @property
    def interval_size(self) -> int:
        return self.polygon.interval_size

    def interval_features(self, index) -> np.ndarray:
        return self.polygon.interval_features(index)

    def observation_space(self, features: spaces.Box) -> spaces.Dict:
        n = len(self.goals)
        return spaces.Dict({
            "observation": features,
            "achieved_goal": spaces.Box(0.0, 1.0, (n,), np.float32),
            "desired_goal": spaces.Box(0.0, 1.0, (n,), np.float32),
        })

    def observation(self, features: np.ndarray, index) -> dict:
        return {"observation": features, "achieved_goal": self.achieved[index].copy(),
                "desired_goal": self.one_hot(self.target[index])}

    def one_hot(self, target: np.ndarray) -> np.ndarray:
        return (self.goals[None, :] == np.asarray(target)[:, None]).astype(np.float32)

    # -- the schedule --------------------------------------------------------------
    def _hold(self, rng) -> int:
        return int(rng.integers(self.hold_steps[0], self.hold_steps[1] + 1))

    def reset(self, batch: int, index: np.ndarray, state, rngs=None) -> None:
        if self.target is None or len(self.target) != batch:
            self.target = np.full(batch, self.goals[0])
            self.steps_left = np.ones(batch, np.int64)
            self.switched = np.zeros(batch, bool)
            self.achieved = np.zeros((batch, len(self.goals)), np.float32)
            self.schedules = [None] * batch
        # Each episode's schedule comes from a generator seeded from the member's RNG at
        # reset, so draws made in a step that an autoreset discards cannot shift the next
        # episode's: reset(seed) reproduces the whole schedule.
        for i in index:
            self.schedules[i] = np.random.default_rng(rngs[i].integers(2**63))
            self.target[i] = self.goals[self.schedules[i].integers(len(self.goals))]
            self.steps_left[i] = self._hold(self.schedules[i])
        self.switched[index] = False
        self.achieved[index] = 0.0
        self.polygon.reset(batch, index, state, rngs)

    @property
    def reading(self):
        return self.polygon.reading

    @property
    def info_names(self) -> tuple[str, ...]:
        """The keys of the info :meth:`evaluate` returns."""
        return self.polygon.info_names + ("desired_lobes", "target_switched", "target_share", "is_success")

    def evaluate(self, sums: dict, n_samples: int, periods: np.ndarray,
                 alive: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
        """Score the interval (its ring reading ``sums`` over ``n_samples`` samples)
        against each member's current target, then advance the schedule: a target whose
        hold ran out switches for the next step."""
        _, info = self.polygon.evaluate(sums, n_samples, periods, alive)
        B = len(info["lobe_shares"])
        live = np.ones(B, bool) if alive is None else alive
        shares = info["lobe_shares"][:, self.goals - 1].astype(np.float32)
        self.achieved = np.where(live[:, None], shares, np.float32(0.0)).astype(np.float32)
        # the reward is read from the float32 achieved goal, so compute_reward repeats it exactly
        column = np.argmax(self.goals[None, :] == self.target[:, None], axis=1)
        score = self.achieved[np.arange(B), column].astype(np.float64)
        info.update({
            "desired_lobes": self.target.copy(),
            "target_switched": self.switched.copy(),
            "target_share": score,
            "is_success": success(score, self.task.success_threshold, alive),
        })
        self.steps_left -= 1
        self.switched[:] = False
        for i in np.nonzero(self.steps_left <= 0)[0]:
            rng = self.schedules[i]
            others = self.goals[self.goals != self.target[i]]
            self.target[i] = others[rng.integers(len(others))]
            self.steps_left[i] = self._hold(rng)
            self.switched[i] = True
        return score, info


def _info_term(info, key: str, shape) -> np.ndarray:
    """``info[key]`` as float64 of ``shape``: from one info dict (scalars or the vector
    env's arrays) or a sequence of per-transition dicts (SB3's HER hands an array of them).
    A dict without the key counts 0: SB3's HerReplayBuffer keeps empty infos unless made
    with ``copy_info_dict=True``, and its relabelled rewards then leave out cost and penalty."""
    if isinstance(info, dict):
        value = np.asarray(info.get(key, 0.0), dtype=np.float64)
    else:
        value = np.array([d.get(key, 0.0) for d in np.asarray(info, dtype=object).ravel()], dtype=np.float64)
    if not np.all(np.isfinite(value)):
        raise ValueError(f"info[{key!r}] holds NaN or inf; give the info the env returned with the transition "
                         "(its reward terms are finite)")
    return np.broadcast_to(value.reshape(value.shape if value.ndim else ()), shape)


def _goal(name: str, value) -> np.ndarray:
    """A goal array as the env gives it (float32), widened to float64 for the sum."""
    goal = np.asarray(value)
    if goal.dtype.kind not in "iuf" or goal.ndim == 0:
        raise TypeError(f"{name}={value!r} must be an array of real numbers (the lobe shares or a one-hot "
                        "over the goals), e.g. obs['achieved_goal']")
    goal = goal.astype(np.float32).astype(np.float64)
    if not np.all(np.isfinite(goal)):
        raise ValueError(f"{name} holds NaN or inf; give finite goals as the env returns them "
                         "(lobe shares in [0, 1], a blown-up member's are 0), e.g. obs['achieved_goal']")
    return goal


def _goals_pair(achieved_goal, desired_goal, n_goals: int | None) -> tuple[np.ndarray, np.ndarray]:
    achieved, desired = _goal("achieved_goal", achieved_goal), _goal("desired_goal", desired_goal)
    for name, goal in (("achieved_goal", achieved), ("desired_goal", desired)):
        if n_goals is not None and goal.shape[-1] != n_goals:
            raise ValueError(f"{name} has shape {goal.shape}; the goals have {n_goals} entries (its last axis)")
    if achieved.shape[-1] != desired.shape[-1]:
        raise ValueError(f"achieved_goal has shape {achieved.shape}, desired_goal {desired.shape}; "
                         "their last axes must be the goals' lobe counts")
    return achieved, desired


def compute_reward(achieved_goal, desired_goal, info, n_goals: int | None = None,
                   goal_reward: str = "dot") -> np.ndarray | float:
    """The reward of a transition from its goals: Σ achieved · desired (``"dot"``) or
    Σ min(achieved, desired) (``"overlap"``), either the target's share for a one-hot
    desired goal, + ``info["reward_control"]`` + ``info["reward_instability"]``.
    Batched over leading axes; for the env's own goals it equals the env's reward bitwise."""
    achieved, desired = _goals_pair(achieved_goal, desired_goal, n_goals)
    if goal_reward == "overlap":
        task = np.sum(np.minimum(achieved, desired), axis=-1)
    else:
        task = np.sum(achieved * desired, axis=-1)
    # the same operations, in the same order, as the core: score - control - penalty
    out = task + _info_term(info, "reward_control", task.shape) + _info_term(info, "reward_instability", task.shape)
    return float(out) if out.ndim == 0 else out


def _ended_by_the_model(info, shape) -> np.ndarray:
    """Whether each transition's info says the kernel stopped the member (a non-empty
    ``info["instability"]``), from one info dict or a sequence of them (None or a missing
    key: it did not)."""
    if isinstance(info, dict):
        value = np.asarray(info.get("instability", ""), dtype=object)
    else:
        value = np.array([d.get("instability", "") for d in np.asarray(info, dtype=object).ravel()], dtype=object)
    ended = np.array([bool(v) for v in value.ravel()], dtype=bool).reshape(value.shape)
    return np.broadcast_to(ended, shape)


def compute_terminated(achieved_goal, desired_goal, info, n_goals: int | None = None) -> np.ndarray | bool:
    """Whether a transition ended its episode, for any goals: only the model ends one (a
    blow-up or a fold, ``info["instability"]`` not empty); reaching a goal does not, the
    drop must be held there. Batched as :func:`compute_reward`."""
    achieved, _ = _goals_pair(achieved_goal, desired_goal, n_goals)
    out = _ended_by_the_model(info, achieved.shape[:-1])
    return bool(out) if out.ndim == 0 else out.copy()


def compute_truncated(achieved_goal, desired_goal, info, n_goals: int | None = None) -> np.ndarray | bool:
    """Whether a transition was cut short, for any goals: never by the goals (the time
    limit, Gymnasium's TimeLimit or the vector env's count, is the only truncation).
    Batched as :func:`compute_reward`."""
    achieved, _ = _goals_pair(achieved_goal, desired_goal, n_goals)
    out = np.zeros(achieved.shape[:-1], bool)
    return bool(out) if out.ndim == 0 else out
