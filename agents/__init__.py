"""PPO baselines for the drop environments and the baselines an agent must beat, in four
rooms whose imports run one way (agents/README.md draws them):

- :mod:`agents.evaluation`: env ids and vector envs, episodes of a policy, scores over
  seeds (mean ± std, IQM), interval statistics, time to target, goals.
- :mod:`agents.policies`: the :class:`~agents.policies.Policy` protocol and every baseline
  (random, constant, the grid search, sweep-hold, schedules and CMA-ES, quench).
- :mod:`agents.training`: the training script behind ``python train.py``, PPO and
  RecurrentPPO with checkpoints that resume exactly, hyperparameters, validation, the
  hyperparameter search.
- :mod:`agents.studies`: the runs behind docs/BASELINES.md and their report.

The commands on top: ``python -m agents.evaluate`` (score a policy), ``python -m
agents.results`` (a study), ``python -m agents.search`` (a hyperparameter search).

Importing this package imports neither torch nor stable-baselines3; the modules that need
them import them.
"""
