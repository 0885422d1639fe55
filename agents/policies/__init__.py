"""Policies: every baseline a learner is read against, behind one protocol
(:class:`~agents.policies.protocol.Policy`: ``name``, ``start(n, env)``, ``act(obs, info)``).

- :mod:`~agents.policies.basic`: random actions, one constant forcing.
- :mod:`~agents.policies.grid`: the grid search over constant forcings (the best constant,
  the per-target oracle constants).
- :mod:`~agents.policies.sweep_hold`, :mod:`~agents.policies.quench`: feedback rules on the
  task score the env reports.
- :mod:`~agents.policies.schedule`: piecewise-constant schedules per target;
  :mod:`~agents.policies.openloop` optimises them by CMA-ES.
- :mod:`~agents.policies.constant_reference`: the best constant, cached, that train.py
  prints its result against.
- :mod:`~agents.policies.planner`: the cross-entropy method over forcing schedules, rolled
  out on exact clones of the env it controls.

Policies stand on :mod:`agents.evaluation` (episodes, goals) and nothing above it.
"""
from agents.policies.basic import ConstantPolicy, RandomPolicy, forcing_to_action
from agents.policies.grid import Grid, GridPolicy, grid_search
from agents.policies.planner import CEMPlanner
from agents.policies.protocol import Policy
from agents.policies.quench import QuenchController
from agents.policies.schedule import SchedulePolicy
from agents.policies.sweep_hold import SweepHoldController

__all__ = ["CEMPlanner", "ConstantPolicy", "Grid", "GridPolicy", "Policy", "QuenchController", "RandomPolicy", "SchedulePolicy",
           "SweepHoldController", "forcing_to_action", "grid_search"]
