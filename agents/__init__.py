"""PPO baselines for the drop environments and the baselines an agent must beat.

- :mod:`agents.hyperparams`: per-env PPO hyperparameters (``agents/hyperparams.yml``, one
  block per env id, in the style of rl-baselines3-zoo) as a validated dataclass.
- :mod:`agents.env_factory`: env ids and keyword arguments from the command line, checked,
  and the batched SB3 vector env PPO trains on.
- :mod:`agents.ppo`: PPO construction (with VecNormalize where the config asks for it),
  checkpoints that resume exactly, and a trained run as a policy.
- :mod:`agents.baselines`: random, constant (and the best constant by grid search) and a
  sweep-and-hold feedback controller.
- :mod:`agents.evaluate`: score any policy over E episodes × S seeds (mean ± std, IQM);
  ``python -m agents.evaluate``.
- :mod:`agents.goals`: the current target of a goal-conditioned env (DropShape-v1).
- :mod:`agents.openloop`: piecewise-constant forcing schedules optimised by CMA-ES.
- :mod:`agents.stats`: IQM and mean with bootstrap intervals, probability of improvement,
  the interval of a difference of means and its verdict.
- :mod:`agents.time_to_target`: the time from a reset or a target switch until the
  target's share holds >= 0.5.
- :mod:`agents.results`: the runs behind ``docs/BASELINES.md`` and its figures: the v0
  study, and with ``--set v1`` the v1 study (:mod:`agents.results_v1`, its report
  :mod:`agents.report_v1`).

Importing this package imports neither torch nor stable-baselines3; the modules that need
them import them.
"""
