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
- :mod:`agents.results`: the runs behind ``docs/BASELINES.md`` and its figures.

Importing this package imports neither torch nor stable-baselines3; the modules that need
them import them.
"""
