"""The hyperparameter search: one search space (:mod:`~agents.training.search.space`), one
trial (:mod:`~agents.training.search.trial`: a training run of a drawn block), run by one
of two executors: Optuna's TPE sampler here with a fixed budget
(:mod:`~agents.training.search.optuna_executor`, scored on the validation seeds) or Ray Tune
on a cluster (:mod:`~agents.training.search.ray_executor`, seeds × draws, ASHA on the
training return). ``python -m agents.search [--executor optuna|ray]`` runs it
(:mod:`~agents.training.search.cli`).
"""
