"""Score a policy over E episodes × S seeds: mean ± std and the interquartile mean.

A seed s runs E episodes in ONE vector env (one kernel call per step for all E), member e
seeded ``EVAL_SEED + 1000 s + e``, far from the seeds training uses (0, 1, ...). For a
learner the S seeds are its S training runs (each scored on the seed-s episodes). An
episode's score is its return (the sum of its rewards, 200 steps by default). The command
line is ``python -m agents.evaluate``.

IQM is the mean of the middle 50 % of all E·S returns (scipy's ``trim_mean(x, 0.25)``),
as rliable recommends: robust to a few outliers, less noisy than the median.
"""
from __future__ import annotations

import numbers

import numpy as np

from agents.evaluation.env_factory import UserError, plain
from agents.evaluation.rollouts import run_episodes
from agents.evaluation.stats import iqm

EVAL_SEED = 1_000_000


def summarize(returns) -> dict:
    """Statistics of returns shaped (S seeds, E episodes): over all E·S episodes the mean,
    std (ddof 0), IQM, median and quartiles; and the spread of the S seed means."""
    r = np.asarray(returns, float)
    if r.ndim != 2 or r.size == 0:
        raise ValueError(f"returns must be shaped (seeds, episodes), got {r.shape}")
    flat = r.ravel()
    seed_means = r.mean(axis=1)
    q25, median, q75 = np.percentile(flat, [25, 50, 75])
    return {
        "mean": float(flat.mean()), "std": float(flat.std()), "iqm": iqm(flat),
        "median": float(median), "q25": float(q25), "q75": float(q75),
        "min": float(flat.min()), "max": float(flat.max()),
        "seed_means": seed_means.tolist(), "seed_std": float(seed_means.std()),
        "seeds": int(r.shape[0]), "episodes": int(r.shape[1]),
    }


def evaluate(env_id: str, policies: list, episodes: int, env_kwargs: dict | None = None,
             progress: bool = False, time_to_target: bool = False) -> dict:
    """Score ``policies[s]`` on the episodes of seed s (one policy per seed: the same
    object repeated for a baseline, one trained run per seed for PPO). With
    ``time_to_target`` the result also holds, per seed, every segment's time to target
    (:mod:`agents.evaluation.time_to_target`; ``time`` None where the target was not reached)."""
    if isinstance(episodes, bool) or not isinstance(episodes, numbers.Integral) or episodes < 1:
        raise UserError(f"--episodes {episodes!r} must be an integer >= 1")
    episodes = int(episodes)
    runs = [run_episodes(env_id, p, episodes, EVAL_SEED + 1000 * s, env_kwargs, progress, trace=time_to_target)
            for s, p in enumerate(policies)]
    out = summarize([r.returns for r in runs])
    steps = np.concatenate([r.lengths for r in runs])
    out.update({
        "policy": policies[0].name, "env": env_id, "env_kwargs": plain(dict(env_kwargs or {})),
        "returns": [r.returns.tolist() for r in runs],
        "task_per_step": float(np.mean(np.concatenate([r.task_per_step for r in runs]))),
        "mean_length": float(steps.mean()),
        "blow_ups": int(sum(r.blew_up.sum() for r in runs)),
    })
    if time_to_target:
        from agents.evaluation.time_to_target import json_segments

        out["segments"] = [json_segments(r.trace) for r in runs]
    forcing = getattr(policies[0], "forcing", None)
    if forcing is not None:
        out["forcing"] = {"a": forcing[0], "f": forcing[1]}
    return out
