"""Episodes of a policy in a batched vector env, with what the evaluation and the grid search
read from them (returns, task score, a trace for the time to target, sums of info arrays)."""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from drop_env.envs import rollout

from agents.evaluation.env_factory import make_eval_env
from agents.evaluation.task_info import score_key

@dataclass(frozen=True)
class Episodes:
    """One batch of episodes: per member its return, length, mean task reward per step and
    whether it ended in a blow-up. With ``trace``: ``trace`` holds per member and step
    (n, T arrays, T the longest episode) the task score (NaN after the member's end), the
    simulated time, whether the target switched at the start of that step and the target
    in force (-1 where the env has no ``desired_lobes``); ``sums`` the sums over each
    member's steps of the info arrays asked for that the env reports (e.g.
    ``lobe_shares``: (n, K))."""

    returns: np.ndarray
    lengths: np.ndarray
    task_per_step: np.ndarray
    blew_up: np.ndarray
    trace: dict | None = None
    sums: dict | None = None


def run_episodes(env_id: str, policy, n: int, seed, env_kwargs: dict | None = None,
                 progress: bool = False, trace: bool = False, sum_keys: tuple[str, ...] = ()) -> Episodes:
    """Run ``n`` episodes of ``env_id`` at once, member i seeded ``seed + i`` (or
    ``seed[i]`` for a list of n seeds: several members on one episode), the policy acting
    on all (the episode loop of :func:`drop_env.envs.rollout.run`); the steps after a
    member's episode ended are not counted."""
    env = make_eval_env(env_id, n, env_kwargs or {})
    rows = {"score": [], "time": [], "switched": [], "goal": []}
    sums = {}
    task = np.zeros(n)

    def observe(step) -> None:
        info, running = step.info, step.running
        if "reward_task" in info:
            task[:] += np.where(running, info["reward_task"], 0.0)
        if trace:
            key = score_key(info)
            nan = np.full(n, np.nan)
            rows["score"].append(np.where(running, info[key], np.nan) if key else nan)
            rows["time"].append(np.asarray(info["time"], float) if "time" in info else nan)
            rows["switched"].append(running & np.asarray(info.get("target_switched", np.zeros(n, bool)), bool))
            rows["goal"].append(np.where(running, np.asarray(info["desired_lobes"]), -1)
                                if "desired_lobes" in info else np.full(n, -1))
        for k in (k for k in sum_keys if k in info):
            v = np.asarray(info[k], float)
            sums[k] = sums.get(k, 0.0) + np.where(running.reshape((n,) + (1,) * (v.ndim - 1)), v, 0.0)

    bar = None
    try:
        if progress:
            from tqdm import tqdm

            # episodes run at most the env's time limit: the bar's total (none without a limit)
            limit = getattr(env.unwrapped, "max_episode_steps", None) or getattr(env.spec, "max_episode_steps", None)
            origin = seed if np.ndim(seed) == 0 else f"{min(seed)}..{max(seed)}"
            bar = tqdm(total=limit, desc=f"{policy.name}, {n} episodes from seed {origin}", unit="step", leave=False,
                       file=sys.stderr)
        ep = rollout.run(env, policy, seed, observe, bar)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    traced = {k: np.stack(v, axis=1) for k, v in rows.items()} if trace else None
    return Episodes(ep.returns, ep.lengths, task / np.maximum(ep.lengths, 1), ep.terminated, traced, sums or None)
