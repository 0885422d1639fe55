"""Validation during training: the current policy acting deterministically on a fixed set
of validation episodes, the best model so far kept in ``RUN/best/``.

The validation episodes are seeded ``VALIDATION_SEED + e`` (member e of ONE batched
vector env, built once per run): disjoint from the training seeds (0, 1, ... and the
members' seed, seed+1, ...) and from agents.evaluate's test seeds (1_000_000 + 1000 s + e).
A validation restores the Python / NumPy / torch RNG states it found, and its env is not
the training env, so a run with validation trains exactly as one without.

Each validation adds a row to ``RUN/validation.csv``: env steps, mean and std of the
return, the task score (the env's score in ``info``: polygon share, lock score or target
share, averaged over the steps of each episode, then over episodes), the success rate
(``info["is_success"]`` at an episode's last step) and the blow-ups. A mean return above
every earlier row's replaces ``RUN/best/`` (model.zip, vecnormalize.pkl, best.json).
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from drop_env.atomic import write_atomic
from drop_env.envs import rollout

from agents.evaluation.env_factory import make_eval_env
from agents.evaluation.task_info import score_key

VALIDATION_SEED = 500_000
BEST = "best"
VALIDATION_CSV = "validation.csv"
FIELDS = ("steps", "mean_return", "std_return", "task_score", "success_rate", "blow_ups")


class Validator:
    """``episodes`` validation episodes of ``env_id``, run at once in one vector env."""

    def __init__(self, env_id: str, env_kwargs: dict | None, episodes: int, seed: int = VALIDATION_SEED):
        self.env_id, self.env_kwargs, self.episodes, self.seed = env_id, dict(env_kwargs or {}), int(episodes), seed
        self._env = None

    def run(self, policy) -> dict:
        """The row of ``policy``'s validation (without ``steps``)."""
        if self._env is None:
            self._env = make_eval_env(self.env_id, self.episodes, self.env_kwargs)
        n = self.episodes
        task, success, blew_up = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)

        def observe(step) -> None:
            info, running = step.info, step.running
            key = score_key(info)
            if key is not None:
                task[:] += np.where(running, np.asarray(info[key], float), 0.0)
            ended = running & (step.terminated | step.truncated)
            if "is_success" in info:
                success[:] |= ended & np.asarray(info["is_success"], bool)
            blew_up[:] |= running & step.terminated & ~np.asarray(info.get("is_success", np.zeros(n, bool)), bool)

        ep = rollout.run(self._env, policy, self.seed, observe)
        return {"mean_return": float(ep.returns.mean()), "std_return": float(ep.returns.std()),
                "task_score": float(np.mean(task / np.maximum(ep.lengths, 1))),
                "success_rate": float(success.mean()), "blow_ups": int(blew_up.sum())}

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None


def read_rows(path: Path) -> list[dict]:
    if not Path(path).exists():
        return []
    with open(path, newline="") as fh:
        return [{k: (int(float(r[k])) if k in ("steps", "blow_ups") else float(r[k])) for k in FIELDS}
                for r in csv.DictReader(fh)]


def write_rows(path: Path, rows: list[dict]) -> None:
    def write(fh):
        w = csv.DictWriter(fh, FIELDS)
        w.writeheader()
        w.writerows(rows)

    write_atomic(path, write, text=True, newline="")


class ValidationCallback(BaseCallback):
    """Validates every ``every`` env steps (at a rollout's start, so on the parameters of
    the last update) and keeps the best model. ``rows``: the validations a resumed run
    already has (those up to its checkpoint)."""

    def __init__(self, validator: Validator, run_dir: Path, every: int, rows: list[dict] | None = None):
        super().__init__()
        self.validator, self.run_dir, self.every = validator, Path(run_dir), int(every)
        self.rows = list(rows or [])

    @property
    def last_step(self) -> int:
        return self.rows[-1]["steps"] if self.rows else 0

    @property
    def best(self) -> dict | None:
        return max(self.rows, key=lambda r: r["mean_return"]) if self.rows else None

    def _on_rollout_start(self) -> None:
        if self.num_timesteps - self.last_step >= self.every:
            self.validate()

    def _on_step(self) -> bool:
        return True

    def validate(self) -> dict:
        """Validate the model now (unless this step already was), log it, keep it if best."""
        from agents.training.ppo import rng_state, set_rng_state
        from agents.training.trained_policy import TrainedPolicy, save_final

        if self.rows and self.rows[-1]["steps"] == self.model.num_timesteps:
            return self.rows[-1]
        before = self.best
        saved = rng_state()
        try:
            row = {"steps": int(self.model.num_timesteps),
                   **self.validator.run(TrainedPolicy(self.model, self.model.get_vec_normalize_env()))}
        finally:
            set_rng_state(saved)
        self.rows.append(row)
        write_rows(self.run_dir / VALIDATION_CSV, self.rows)
        for k in FIELDS[1:]:
            self.logger.record(f"validation/{k}", row[k])
        if before is None or row["mean_return"] > before["mean_return"]:
            best = self.run_dir / BEST
            best.mkdir(parents=True, exist_ok=True)
            save_final(best, self.model)
            (best / "best.json").write_text(json.dumps(row, indent=2))
        return row


def every_default(total: int, rollout: int, n_envs: int = 1, episode_steps: int | None = None,
                  validations: int = 4, share: float = 0.25) -> int:
    """Env steps between validations, in whole rollouts: ``validations`` a run (the last at
    the end), fewer where episodes are long. A validation costs one episode's steps of
    batched env calls whatever its number of episodes, training ``total / n_envs`` of them:
    the count is cut so that validating costs at most ``share`` of training's env calls
    (at least the final validation is always made)."""
    if episode_steps:
        validations = max(1, min(validations, int(share * total / n_envs / episode_steps)))
    return max(1, math.ceil(total / validations / rollout)) * rollout
