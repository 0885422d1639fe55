"""The callback of a training run: training episodes logged, a progress bar, checkpoints at
rollout starts (:func:`agents.training.ppo.save_checkpoint`), the task's own scalars in
TensorBoard. Validation has its own callback (:mod:`agents.training.validation`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.evaluation.task_info import INFO_SCALARS, score_key
from agents.training.ppo import save_checkpoint


class TrainingCallback(BaseCallback):
    """Logs finished training episodes, shows a tqdm bar, checkpoints every ``every``
    steps (rounded up to whole rollouts, at a rollout's start) and logs the task's own
    scalars to TensorBoard each rollout: ``task/score`` (the env's task score),
    ``task/dominant_lobes``, ``task/measured_ratio`` (where the info has them) and
    ``task/success_rate`` (``is_success`` at the end of the rollout's episodes)."""

    def __init__(self, run_dir: Path, total: int, every: int, episodes: list[dict], extra_state,
                 progress: bool = True, desc: str = "PPO"):
        super().__init__()
        self.run_dir, self.total, self.every = Path(run_dir), total, every
        self.episodes, self.extra_state, self.progress, self.desc = episodes, extra_state, progress, desc
        self.last_checkpoint = None
        self.bar = None
        self._sums, self._counts, self._successes = {}, {}, []

    def _on_training_start(self) -> None:
        self.last_checkpoint = self.num_timesteps
        if self.progress:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, initial=self.num_timesteps, unit="step", desc=self.desc,
                            dynamic_ncols=True, mininterval=1.0)

    def _on_rollout_start(self) -> None:
        if self.num_timesteps - self.last_checkpoint >= self.every:
            save_checkpoint(self.run_dir, self.model, self.episodes, self.extra_state(), at_rollout_start=True)
            self.last_checkpoint = self.num_timesteps
        self._sums, self._counts, self._successes = {}, {}, []

    def _add(self, name: str, value) -> None:
        self._sums[name] = self._sums.get(name, 0.0) + float(value)
        self._counts[name] = self._counts.get(name, 0) + 1

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            key = score_key(info)
            if key is not None:
                self._add("score", info[key])
            for name in INFO_SCALARS:
                if name in info:
                    self._add(name, info[name])
            ep = info.get("episode")
            if ep is not None:
                self.episodes.append({"timesteps": self.num_timesteps, "return": float(ep["r"]), "length": int(ep["l"])})
                if "is_success" in info:
                    self._successes.append(bool(info["is_success"]))
        if self.bar is not None:
            self.bar.update(self.num_timesteps - self.bar.n)
            if self.episodes and self.n_calls % 20 == 0:
                recent = [e["return"] for e in self.episodes[-32:]]
                self.bar.set_postfix(episode_return=f"{np.mean(recent):.1f}", refresh=False)
        return True

    def _on_rollout_end(self) -> None:
        for name, total in self._sums.items():
            self.logger.record(f"task/{name}", total / self._counts[name])
        if self._successes:
            self.logger.record("task/success_rate", float(np.mean(self._successes)))

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
