"""``drop_env/DropShape-v1``: follow a target polygon that changes during the episode."""
from __future__ import annotations

from . import _docs, v1
from .base import DropEnv, DropVectorEnv
from .shape_task import ShapeTask, compute_reward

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
""" + _docs.v1_section(v1.MAX_EPISODE_STEPS["shape"], v1.EPISODE_TIME["shape"])


class DropShapeEnv(DropEnv):
    task_class = ShapeTask
    defaults = v1.SHAPE

    def compute_reward(self, achieved_goal, desired_goal, info):
        return compute_reward(achieved_goal, desired_goal, info, len(self.core.task.goals))


class DropShapeVectorEnv(DropVectorEnv):
    task_class = ShapeTask
    defaults = v1.SHAPE

    def compute_reward(self, achieved_goal, desired_goal, info):
        return compute_reward(achieved_goal, desired_goal, info, len(self.core.task.goals))


DropShapeEnv.__doc__ = _DOC
DropShapeVectorEnv.__doc__ = _DOC + DropVectorEnv.__doc__
