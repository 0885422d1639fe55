"""Episodes of a policy in a batched vector env: the one rollout loop that the
evaluation and the baselines' grid search share."""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from .env_factory import make_eval_env


@dataclass(frozen=True)
class Episodes:
    """One batch of episodes: per member its return, length, mean task reward per step and
    whether it ended in a blow-up."""

    returns: np.ndarray
    lengths: np.ndarray
    task_per_step: np.ndarray
    blew_up: np.ndarray


def run_episodes(env_id: str, policy, n: int, seed: int, env_kwargs: dict | None = None,
                 progress: bool = False) -> Episodes:
    """Run ``n`` episodes of ``env_id`` at once, member i seeded ``seed + i``, the policy
    acting on all; the steps after a member's episode ended are not counted."""
    env = make_eval_env(env_id, n, env_kwargs or {})
    try:
        obs, info = env.reset(seed=seed)
        policy.start(n, env)
        running = np.ones(n, bool)
        ret, length, task = np.zeros(n), np.zeros(n, np.int64), np.zeros(n)
        blew_up = np.zeros(n, bool)
        bar = None
        if progress:
            from tqdm import tqdm

            # episodes run at most the env's time limit: the bar's total (none without a limit)
            limit = getattr(env.unwrapped, "max_episode_steps", None) or getattr(env.spec, "max_episode_steps", None)
            bar = tqdm(total=limit, desc=f"{policy.name}, {n} episodes from seed {seed}", unit="step", leave=False,
                       file=sys.stderr)
        while running.any():
            actions = np.asarray(policy.act(obs, info), dtype=np.float32)
            obs, reward, terminated, truncated, info = env.step(actions)
            ret += np.where(running, reward, 0.0)
            length += running
            if "reward_task" in info:
                task += np.where(running, info["reward_task"], 0.0)
            blew_up |= running & terminated
            running &= ~(terminated | truncated)
            if bar is not None:
                bar.update()
        if bar is not None:
            bar.close()
    finally:
        env.close()
    return Episodes(ret, length, task / np.maximum(length, 1), blew_up)
