"""Training: PPO and RecurrentPPO (stable-baselines3, sb3-contrib) on the drop envs.

- :mod:`~agents.training.train`: the training script (``python train.py``,
  ``python -m agents.training.train``): one run, checkpointed, validated, evaluated;
  :mod:`~agents.training.run_args`: its arguments, their checks and the run they resolve to.
- :mod:`~agents.training.hyperparams`: the hyperparameter blocks of ``hyperparams.yml``.
- :mod:`~agents.training.ppo`: construction and checkpoints that resume exactly;
  :mod:`~agents.training.callbacks`, :mod:`~agents.training.validation`: what runs during
  training; :mod:`~agents.training.trained_policy`: a trained run as a policy.
- :mod:`~agents.training.launch`: the command that starts a training run in its own process.
- :mod:`~agents.training.search`: the hyperparameter search (Optuna here, Ray Tune on a cluster).
- :mod:`~agents.training.curves`: learning curves from the logged episodes.
"""
import os

# OpenMP's worker threads spin for a while after each parallel region before they sleep;
# with as many workers as cores, torch's spin between its calls (the policy's forward
# passes, the updates) and take the cores from the simulator's threads, which run in
# between. Passive waiting hands the cores back at once. The OpenMP runtime reads this
# when it loads, with torch: set it before torch is imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
