"""Evaluation: what every other room of agents scores a policy with.

- :mod:`~agents.evaluation.env_factory`: env ids and keyword arguments as users type them,
  the vector envs (SB3's for training, Gymnasium's for evaluation), an id's episode length.
- :mod:`~agents.evaluation.rollouts`: n episodes of a policy at once, on drop_env's one
  episode loop (:mod:`drop_env.envs.rollout`), with a trace for the time to target.
- :mod:`~agents.evaluation.scoring`: a policy over E episodes × S seeds on the test seeds.
- :mod:`~agents.evaluation.stats`: IQM and means with bootstrap intervals, probability of
  improvement, verdicts; :mod:`~agents.evaluation.time_to_target`: how long until the
  target holds.
- :mod:`~agents.evaluation.task_info`, :mod:`~agents.evaluation.goals`: the task score and
  the current target, read from an env's info and observation.
"""
