"""PPO, RecurrentPPO, SAC and TQC on a drop env: construction, and checkpoints that resume exactly.

A checkpoint is taken at the start of a rollout (just after an update), where everything
that decides the rest of the run is: the model and its optimiser (``model.zip``, which
also holds the step count, the last observation and the episode starts), the vector env
mid-episode (its members' states and RNGs), the VecMonitor's running episode sums, the
VecNormalize statistics, the Python / NumPy / torch RNG states, the training episodes
logged so far and, for RecurrentPPO, the LSTM states the next rollout starts from
(``lstm.pkl``: sb3-contrib's save leaves them out and its load sets them to zero), for
SAC and TQC the replay buffer (``replay.pkl``, HER's episode bookkeeping included: SB3's
save leaves it out too; a checkpoint is as large as the buffer's filled and empty rows).
Restoring all of it continues the run as if it had never stopped: the parameters after a
resume equal those of an uninterrupted run (tests/test_train.py, tests/test_train_off_policy.py).

A trained run as a policy is :mod:`agents.training.trained_policy`; the callback that
logs, shows progress and checkpoints during training is :mod:`agents.training.callbacks`.
"""
from __future__ import annotations

import csv
import hashlib
import json
import os
import pickle
import random
import shutil
from pathlib import Path

import numpy as np
import torch
from sb3_contrib import TQC, RecurrentPPO
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from drop_env.atomic import write_text
from agents.evaluation.env_factory import UserError
from agents.training.hyperparams import PPOConfig, check_algo

CHECKPOINTS = "checkpoints"
LATEST = "latest"  # a file naming the newest complete checkpoint folder
MANIFEST = "manifest.json"  # written last into a checkpoint: size and checksum of every file
CHECKPOINT_FILES = ("model.zip", "env.pkl", "rng.pkl", "episodes.csv", "state.json")
LSTM_FILE = "lstm.pkl"  # RecurrentPPO's LSTM states at the checkpoint
REPLAY_FILE = "replay.pkl"  # SAC's and TQC's replay buffer at the checkpoint
KEEP = 2  # checkpoints kept: the newest and the one before it, to fall back on
EPISODE_FIELDS = ("timesteps", "return", "length")


class CheckpointError(UserError):
    """A run has checkpoints but none of them can be loaded."""


class _RolloutStartRNG:
    """Remembers the RNG states at the start of each rollout collection.

    With gSDE, collection begins by drawing the exploration matrix (before any callback
    runs), so a checkpoint taken at the rollout's start must restore the RNGs as they were
    before that draw for the resumed run to draw the same matrix."""

    def collect_rollouts(self, *args, **kwargs):
        self.rng_at_rollout_start = rng_state()
        reset = getattr(self.policy, "reset_held_noise", None)
        if reset is not None:  # held noise is drawn afresh at a rollout's start, where checkpoints are taken
            reset()
        return super().collect_rollouts(*args, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return super()._excluded_save_params() + ["rng_at_rollout_start"]


class CheckpointedPPO(_RolloutStartRNG, PPO):
    """PPO whose checkpoints at a rollout's start resume exactly."""


class CheckpointedRecurrentPPO(_RolloutStartRNG, RecurrentPPO):
    """sb3-contrib's RecurrentPPO whose checkpoints at a rollout's start resume exactly."""


class CheckpointedSAC(_RolloutStartRNG, SAC):
    """SAC whose checkpoints at a rollout's start (before its gSDE noise) resume exactly."""


class CheckpointedTQC(_RolloutStartRNG, TQC):
    """sb3-contrib's TQC whose checkpoints at a rollout's start resume exactly."""


ALGORITHMS = {"ppo": CheckpointedPPO, "recurrent-ppo": CheckpointedRecurrentPPO, "sac": CheckpointedSAC,
              "tqc": CheckpointedTQC}
BASES = {"ppo": PPO, "recurrent-ppo": RecurrentPPO, "sac": SAC, "tqc": TQC}  # what a model .zip loads as
TB_NAMES = {"ppo": "PPO", "recurrent-ppo": "RecurrentPPO", "sac": "SAC", "tqc": "TQC"}
# The module a saved policy class comes from says which algorithm saved a model .zip.
POLICY_MODULES = {"sb3_contrib.common.recurrent": "recurrent-ppo", "sb3_contrib.tqc": "tqc",
                  "stable_baselines3.sac": "sac"}


def wrap_env(venv, cfg: PPOConfig):
    """VecMonitor (episode returns for the logs) and, if the config asks, VecNormalize."""
    venv = VecMonitor(venv)
    if cfg.normalize:
        venv = VecNormalize(venv, gamma=cfg.gamma, **cfg.normalize)
    return venv


def build_model(cfg: PPOConfig, venv, seed: int, device: str, tensorboard_log: str | None, algo: str = "ppo"):
    """A fresh model of ``algo`` on ``venv`` (already wrapped by :func:`wrap_env`); the
    config as :meth:`PPOConfig.for_spaces` adapts it to the observation space."""
    cls = ALGORITHMS[check_algo(algo)]
    cfg = cfg.for_spaces(algo, venv.observation_space)
    kwargs = cfg.algo_kwargs(algo, venv.observation_space)
    policy = cfg.policy
    if getattr(cfg, "noise_hold", 1) > 1:
        from agents.training.held_noise import POLICIES

        if algo != "ppo":
            raise ValueError(f"noise_hold={cfg.noise_hold} is PPO's; {algo} samples its own noise: remove it")
        policy = POLICIES[cfg.policy]
        kwargs["policy_kwargs"] = {**kwargs.get("policy_kwargs", {}), "noise_hold": cfg.noise_hold}
    return cls(policy, venv, seed=seed, device=device, tensorboard_log=tensorboard_log, verbose=0, **kwargs)


def algo_of(model) -> str:
    # none of the four derives from another (RecurrentPPO is not a PPO, nor TQC a SAC);
    # anything else acts as PPO's model does
    return next((name for name, cls in BASES.items() if isinstance(model, cls)), "ppo")


def algo_of_zip(zip_path: Path) -> str:
    """Which algorithm saved ``zip_path``: the module of its policy class says."""
    import zipfile

    try:
        with zipfile.ZipFile(zip_path) as z:
            data = json.loads(z.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as e:
        raise UserError(f"{str(zip_path)!r} is not a model .zip that stable-baselines3 saved ({e})") from None
    module = data.get("policy_class", {}).get("__module__", "")
    return next((algo for prefix, algo in POLICY_MODULES.items() if module.startswith(prefix)), "ppo")


def _lstm_to_cpu(states) -> tuple:
    return tuple(tuple(t.detach().cpu().clone() for t in pair) for pair in states)


# -- the env stack, pickled piece by piece (VecMonitor itself does not pickle) ------------
def _layers(venv):
    norm = venv if isinstance(venv, VecNormalize) else None
    monitor = norm.venv if norm is not None else venv
    return norm, monitor, monitor.venv


def env_snapshot(venv) -> dict:
    norm, monitor, inner = _layers(venv)
    return {
        "env": inner,
        "monitor": {k: getattr(monitor, k) for k in ("episode_returns", "episode_lengths", "episode_count")},
        "normalize": norm,  # VecNormalize pickles without its venv and its running returns
        "returns": None if norm is None else norm.returns,
    }


def env_restore(snap: dict):
    monitor = VecMonitor(snap["env"])
    for k, v in snap["monitor"].items():
        setattr(monitor, k, v)
    norm = snap["normalize"]
    if norm is None:
        return monitor
    norm.set_venv(monitor)
    norm.returns = snap["returns"]
    return norm


def rng_state() -> dict:
    return {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])


def write_episodes(path: Path, episodes: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, EPISODE_FIELDS)
        w.writeheader()
        w.writerows(episodes)


def read_episodes(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return [{"timesteps": int(r["timesteps"]), "return": float(r["return"]), "length": int(r["length"])}
                for r in csv.DictReader(fh)]


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def manifest_entry(path: Path) -> dict:
    """What a checkpoint's manifest records of one of its files: its size and checksum."""
    return {"bytes": path.stat().st_size, "sha256": _sha256(path)}


def _step_of(path: Path) -> int | None:
    tail = path.name.split("-", 1)[1] if "-" in path.name else ""
    return int(tail) if tail.isdigit() else None


def save_checkpoint(run_dir: Path, model: PPO, episodes: list[dict], extra: dict,
                    at_rollout_start: bool = False) -> Path:
    """Write checkpoint ``step-<n>`` completely (its files, synced to disk, then a manifest
    of their sizes and checksums, in a ``.tmp`` folder renamed into place), point
    ``latest`` at it, and only then delete the checkpoints but it and the newest one
    before it: a kill at any moment leaves a whole checkpoint. A whole checkpoint of the
    same step is kept as it is (it holds the same training state)."""
    root = Path(run_dir) / CHECKPOINTS
    root.mkdir(parents=True, exist_ok=True)
    name = f"step-{model.num_timesteps:09d}"
    final = root / name
    if checkpoint_problem(final) is not None:
        tmp = root / (name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        model.save(tmp / "model.zip")
        with open(tmp / "env.pkl", "wb") as fh:
            pickle.dump(env_snapshot(model.get_env()), fh)
        with open(tmp / "rng.pkl", "wb") as fh:
            # inside a rollout's start the states from before its first draws; at the end the current ones
            pickle.dump(getattr(model, "rng_at_rollout_start", None) if at_rollout_start else rng_state(), fh)
        write_episodes(tmp / "episodes.csv", episodes)
        if isinstance(model, RecurrentPPO):
            with open(tmp / LSTM_FILE, "wb") as fh:
                pickle.dump(_lstm_to_cpu(model._last_lstm_states), fh)
        if isinstance(model, OffPolicyAlgorithm):
            model.save_replay_buffer(tmp / REPLAY_FILE)
        # the episode count also marks a checkpoint written with a manifest (see checkpoint_problem)
        (tmp / "state.json").write_text(json.dumps({"num_timesteps": model.num_timesteps, "episodes": len(episodes),
                                                    **extra}, indent=2))
        files = {}
        for p in sorted(tmp.iterdir()):
            _fsync(p)
            files[p.name] = manifest_entry(p)
        (tmp / MANIFEST).write_text(json.dumps(files, indent=2))
        _fsync(tmp / MANIFEST)
        shutil.rmtree(final, ignore_errors=True)  # not whole (checked above): nothing is lost
        os.replace(tmp, final)
    write_text(root / LATEST, name)  # synced with the folder, so the renamed checkpoint is on disk too
    older = [p for p in checkpoints(run_dir) if _step_of(p) < model.num_timesteps and checkpoint_problem(p) is None]
    keep = {final} | set(older[:KEEP - 1])
    for p in root.iterdir():
        if p.is_dir() and p.name.startswith("step-") and p not in keep:
            shutil.rmtree(p, ignore_errors=True)
    return final


def checkpoint_problem(path: Path) -> str | None:
    """Why the checkpoint folder ``path`` cannot be used (a missing or truncated file, a
    checksum that differs from its manifest, a manifest missing), or None when it is whole."""
    if not path.is_dir():
        return "missing"
    manifest = path / MANIFEST
    if not manifest.exists():
        if not all((path / f).exists() for f in CHECKPOINT_FILES):
            return "files missing"
        try:
            state = json.loads((path / "state.json").read_text())
        except (OSError, ValueError) as e:
            return f"state.json unreadable ({e})"
        # a checkpoint whose state.json counts its episodes was written with a manifest: without
        # it nothing shows whether a file was cut short. One written before manifests (no count)
        # has loading as its only test.
        return f"{MANIFEST} missing" if isinstance(state, dict) and "episodes" in state else None
    try:
        files = json.loads(manifest.read_text())
    except (OSError, ValueError) as e:
        return f"{MANIFEST} unreadable ({e})"
    for name, want in files.items():
        p = path / name
        if not p.exists():
            return f"{name} missing"
        if p.stat().st_size != want["bytes"]:
            return f"{name} has {p.stat().st_size} bytes, {want['bytes']} were written"
        if _sha256(p) != want["sha256"]:
            return f"{name} differs from what was written (checksum)"
    return None


def checkpoints(run_dir: Path) -> list[Path]:
    """The run's checkpoint folders, newest first: the one ``latest`` names, then the
    others by step."""
    root = Path(run_dir) / CHECKPOINTS
    found = sorted((p for p in root.glob("step-*") if p.is_dir() and _step_of(p) is not None),
                   key=_step_of, reverse=True)
    pointer = root / LATEST
    named = root / pointer.read_text().strip() if pointer.exists() else None
    named = named if named is not None and _step_of(named) is not None else None
    return ([named] if named is not None else []) + [p for p in found if p != named]


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The newest whole checkpoint of the run (None when it has none)."""
    return next((p for p in checkpoints(run_dir) if checkpoint_problem(p) is None), None)


def finished_steps(run_dir: Path) -> int | None:
    """The env steps of a run that train.py finished (its train.json), else None."""
    try:
        return int(json.loads((Path(run_dir) / "train.json").read_text())["timesteps"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def load_checkpoint(path: Path, device: str, tensorboard_log: str | None) -> tuple[PPO, list[dict], dict]:
    """The model with its env and RNGs as they were at the checkpoint ``path``, the
    episodes logged so far and the checkpoint's state.json."""
    with open(path / "env.pkl", "rb") as fh:
        venv = env_restore(pickle.load(fh))
    cls = ALGORITHMS[algo_of_zip(path / "model.zip")]
    # force_reset=False keeps the saved last observation: the env continues mid-episode
    model = cls.load(path / "model.zip", env=venv, device=device, force_reset=False)
    if isinstance(model, OffPolicyAlgorithm):
        if not (path / REPLAY_FILE).exists():
            raise CheckpointError(f"{path} has no {REPLAY_FILE}: the replay buffer of an off-policy run")
        # the members continue their episodes: HER must not cut the last ones short
        model.load_replay_buffer(path / REPLAY_FILE, truncate_last_traj=False)
    if isinstance(model, RecurrentPPO):
        with open(path / LSTM_FILE, "rb") as fh:
            saved = pickle.load(fh)
        from sb3_contrib.common.recurrent.type_aliases import RNNStates

        model._last_lstm_states = RNNStates(*(tuple(t.to(model.device) for t in pair) for pair in saved))
    model.tensorboard_log = tensorboard_log
    state = json.loads((path / "state.json").read_text())
    episodes = read_episodes(path / "episodes.csv")
    if "episodes" in state and len(episodes) != state["episodes"]:
        raise CheckpointError(f"{path / 'episodes.csv'} holds {len(episodes)} episodes, the checkpoint logged "
                              f"{state['episodes']}")
    with open(path / "rng.pkl", "rb") as fh:
        set_rng_state(pickle.load(fh))  # after loading: building the policy draws weights
    return model, episodes, state


def load_latest(run_dir: Path, device: str, tensorboard_log: str | None, log=print):
    """The newest checkpoint of the run that loads, as :func:`load_checkpoint` gives it,
    and its path; an unusable one (missing, truncated, corrupt) is reported through
    ``log`` and the previous one tried. None when the run has no checkpoint; a
    :class:`CheckpointError` when it has some and none loads."""
    problems = []
    for path in checkpoints(run_dir):
        problem = checkpoint_problem(path)
        if problem is None:
            try:
                return (*load_checkpoint(path, device, tensorboard_log), path)
            except Exception as e:  # noqa: BLE001  (a file that checks out but does not load: say so, go on)
                problem = f"{type(e).__name__}: {e}"
        problems.append(f"{path.name}: {problem}")
        log(f"checkpoint {path.name} is unusable ({problem})")
    if problems:
        raise CheckpointError(f"no checkpoint of {run_dir} is usable ({'; '.join(problems)})")
    return None
