"""A trained run as a policy, and the files of a trained model: :func:`load_policy` turns a
run folder, its ``best/`` folder, a checkpoint or a model .zip into a policy with the
protocol of :mod:`agents.policies` (``name``, ``start(n, env)``, ``act(obs, info)``);
:func:`save_final` writes the model and its normalisation statistics it reads."""
from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
from sb3_contrib import RecurrentPPO
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from agents.evaluation.env_factory import UserError
from agents.training.hyperparams import OFF_POLICY
from agents.training.ppo import BASES, algo_of, algo_of_zip, latest_checkpoint


class TrainedPolicy:
    """A trained PPO, RecurrentPPO, SAC or TQC model acting deterministically over a batch of n
    episodes, with the protocol of agents.policies (``name``, ``start(n, env)``,
    ``act(obs, info) -> (n, 2)``): observations (a Box array or a dict of arrays)
    normalised with the training statistics (frozen); for RecurrentPPO the LSTM states of
    the n members carried from step to step, zero at :meth:`start`.

    ``act(obs, info, episode_start=mask)`` starts the LSTM state afresh for the members
    of ``mask`` (a member whose episode was reset by an autoresetting env); the protocol's
    callers run one episode per member and need not pass it."""

    def __init__(self, model, normalize: VecNormalize | None, name: str | None = None):
        self.model, self.normalize = model, normalize
        self.recurrent = isinstance(model, RecurrentPPO)
        self.name = name or algo_of(model)
        self._state, self._starts = None, None

    def start(self, n: int, env=None) -> None:
        self._state, self._starts = None, np.ones(int(n), bool)

    def act(self, obs, info=None, episode_start=None) -> np.ndarray:
        if self.normalize is not None:
            obs = self.normalize.normalize_obs(obs)
        if not self.recurrent:
            actions, _ = self.model.predict(obs, deterministic=True)
            return actions
        n = len(next(iter(obs.values()))) if isinstance(obs, dict) else len(obs)
        if self._starts is None or len(self._starts) != n:
            self.start(n)
        starts = self._starts if episode_start is None else self._starts | np.asarray(episode_start, bool)
        actions, self._state = self.model.predict(obs, state=self._state, episode_start=starts, deterministic=True)
        self._starts = np.zeros(n, bool)
        return actions


PPOPolicy = TrainedPolicy  # the name this class had before RecurrentPPO


def _resolve_model_path(path: Path) -> Path:
    if path.is_dir() and not (path / "model.zip").exists():
        ckpt = latest_checkpoint(path)
        if ckpt is None:
            raise UserError(f"{str(path)!r} holds neither model.zip nor a checkpoint; give a train.py run folder "
                            f"(or its best/ folder)")
        path = ckpt
    zip_path = path / "model.zip" if path.is_dir() else path
    if not zip_path.exists():
        raise UserError(f"{str(zip_path)!r} does not exist; give a train.py run folder, its best/ folder or a model .zip")
    return zip_path


def load_policy(path: str | Path, device: str = "cpu", name: str | None = None) -> TrainedPolicy:
    """The policy of a train.py run folder (its final model, else its latest checkpoint),
    its ``best/`` folder (the best validated model), a checkpoint folder or a model .zip
    (with vecnormalize.pkl beside it if it was normalised); PPO, RecurrentPPO, SAC or TQC,
    as the .zip says. ``name`` defaults to the algorithm (``ppo``, ``recurrent-ppo``, ...)."""
    zip_path = _resolve_model_path(Path(path))
    algo = algo_of_zip(zip_path)
    # acting needs no replay buffer: a one-row plain one (HER's would need the env)
    buffer = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1} if algo in OFF_POLICY else {}
    model = BASES[algo].load(zip_path, device=device, custom_objects=buffer)
    normalize = None
    stats = zip_path.parent / "vecnormalize.pkl"
    env_pkl = zip_path.parent / "env.pkl"
    if stats.exists():
        with open(stats, "rb") as fh:
            normalize = pickle.load(fh)
    elif env_pkl.exists():  # a checkpoint keeps the statistics in its env snapshot
        with open(env_pkl, "rb") as fh:
            normalize = pickle.load(fh)["normalize"]
    if normalize is not None:
        normalize.training = False
    return TrainedPolicy(model, normalize, name)


def save_final(run_dir: Path, model: PPO) -> None:
    """The model and its VecNormalize statistics (without the env) into ``run_dir``."""
    model.save(Path(run_dir) / "model.zip")
    norm = model.get_vec_normalize_env()
    if norm is not None:
        with open(Path(run_dir) / "vecnormalize.pkl", "wb") as fh:
            pickle.dump(norm, fh)
