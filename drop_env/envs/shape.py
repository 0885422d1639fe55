"""``drop_env/DropShape-v1``: follow a target polygon that changes during the episode."""
from __future__ import annotations

from . import _docs, v1, v2
from .base import DropEnv, DropVectorEnv
from .shape_task import ShapeTask, compute_reward, compute_terminated, compute_truncated

_DOC = """Steer a forced spring-mass drop into a target polygon that switches at random times.

    ## Description

    The spring-mass network and forcing of ``DropPolygon`` (v1 box and step). At reset a
    target lobe count is drawn from ``goals`` (default ``REACHABLE_LOBES``) and held for a
    random time in ``hold_range`` (default 800–1200 time units, whole control intervals);
    then it switches to another of ``goals``, and so on, all drawn from the env's RNG, so
    ``reset(seed)`` reproduces the schedule. The reward of a step is the share of the outer
    ring's deformation in the step's target (the polygon reward).

    ## Observation space

    ``Dict`` (Gymnasium-Robotics GoalEnv convention):

    - ``observation``: the feature vector of ``DropPolygon`` (see below);
    - ``achieved_goal``: float32 lobe shares of ``goals`` over the last control interval
      (zero after reset and for a blown-up member);
    - ``desired_goal``: float32 one-hot over ``goals``: the target of the next step.

    ``compute_reward(achieved_goal, desired_goal, info)`` is Σ achieved · desired +
    ``info["reward_control"]`` + ``info["reward_instability"]``, batched over leading axes;
    with the achieved goal after a step, the desired goal before it and the step's info it
    returns the env's reward bitwise.
""" + _docs.ACTION + _docs.OBSERVATION + """
    ## Reward

        reward = share of the target − control_cost · (a′ / a_max)²   (− instability_penalty on a blow-up)

    ``info``: the polygon keys (``polygon_share`` = ``reward_task`` = ``target_share``,
    ``lobe_shares``, ``dominant_lobes``, ``deformation``, ``reward_control``,
    ``reward_instability``, ``a``, ``f``, ``time``, ``instability``) and
    ``desired_lobes`` (the step's target), ``target_switched`` (the target changed at the
    start of this step), ``is_success`` (``target_share >= success_threshold``, 0.5).

    Task keywords: ``goals``, ``hold_range=(800.0, 1200.0)``, ``layer=-1``,
    ``deform_floor=0.01``, ``success_threshold=0.5``.
""" + _docs.EPISODE_END + _docs.ARGUMENTS + """
    ## Version history

    - v1: first version (built on the v1 configuration, :mod:`drop_env.envs.v1`).
    - v2: from a random held shape, goals of one kind (below), observing the last
      interval's shares and mode phases (:mod:`drop_env.envs.v2`); see docs/ENVIRONMENTS.md.
""" + _docs.v1_section(v1.MAX_EPISODE_STEPS["shape"], v1.EPISODE_TIME["shape"])

_GOALS_V2 = """
    ## Goals in v2: one kind

    ``achieved_goal`` and ``desired_goal`` are both share vectors over ``goals``: entries in
    [0, 1] summing to at most 1, the part of the ring's deformation in each goal's lobe
    count. The env poses the pure polygons, one-hot vectors, which are share vectors too
    (all deformation in one count: the limit the shares approach). The reward of a step is
    ``goal_reward="overlap"``: Σ_k min(achieved_k, desired_k), for a one-hot desired goal
    the target's share, bitwise the v1 reward. It is defined on every share vector and
    reaches its most (the achieved goal's total share) exactly when the achieved goal is
    the desired one, so a goal that SB3's ``HerReplayBuffer`` relabels with, an achieved
    goal, scores as a goal of the env's own kind; v1's dot product Σ achieved · desired
    scored the drop that reached a relabelled mixed goal exactly below 1 (Σ s², 0.5 for
    an even mixture of two counts).

    ``compute_terminated(achieved_goal, desired_goal, info)``: the episode ends only when
    the model stops (``info["instability"]`` not empty), whatever the goals;
    ``compute_truncated`` is False (the time limit is the only truncation). Both are
    batched like ``compute_reward``.
"""


class _ShapeGoals:
    """The GoalEnv methods of both shape envs, read with the task's goals and reward."""

    def compute_reward(self, achieved_goal, desired_goal, info):
        task = self.core.task
        return compute_reward(achieved_goal, desired_goal, info, len(task.goals), task.task.goal_reward)


class _ShapeGoalsV2(_ShapeGoals):
    def compute_terminated(self, achieved_goal, desired_goal, info):
        return compute_terminated(achieved_goal, desired_goal, info, len(self.core.task.goals))

    def compute_truncated(self, achieved_goal, desired_goal, info):
        return compute_truncated(achieved_goal, desired_goal, info, len(self.core.task.goals))


class DropShapeEnv(_ShapeGoals, DropEnv):
    task_class = ShapeTask
    defaults = v1.SHAPE


class DropShapeVectorEnv(_ShapeGoals, DropVectorEnv):
    task_class = ShapeTask
    defaults = v1.SHAPE


class DropShapeV2Env(_ShapeGoalsV2, DropEnv):
    task_class = ShapeTask
    defaults = v2.SHAPE


class DropShapeV2VectorEnv(_ShapeGoalsV2, DropVectorEnv):
    task_class = ShapeTask
    defaults = v2.SHAPE


_V2 = _docs.v2_section(v2.MAX_EPISODE_STEPS["shape"], v2.EPISODE_TIME["shape"], (
    f"``start=\"random\"`` (a held shape, any of {v2.HELD_LOBES}) and ``goal_reward=\"overlap\"``: "
    "switching between shapes from a held one, with goals of one kind (below)."))
DropShapeEnv.__doc__ = _DOC
DropShapeVectorEnv.__doc__ = _DOC + DropVectorEnv.__doc__
DropShapeV2Env.__doc__ = _DOC + _V2 + _GOALS_V2
DropShapeV2VectorEnv.__doc__ = _DOC + _V2 + _GOALS_V2 + DropVectorEnv.__doc__
