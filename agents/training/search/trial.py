"""One trial of the hyperparameter search, for both executors: a training run of one
drawn block with one seed, in a run folder of its own.

:func:`arguments` gives train.py's arguments for it: a resume of its run where the run
started (a killed search, a lost Ray node), else the start, its block written to its
config file first. Optuna runs them in this process (``agents.training.train.main``),
Ray Tune in a process of its own (:func:`agents.training.launch.train_command`);
:func:`outcome` reads what the finished run wrote.
"""
from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import yaml

from drop_env.atomic import write_text
from agents.training.hyperparams import block_keys


@dataclass(frozen=True)
class Trial:
    """What a trial trains: ``block`` (the whole hyperparameter block, the draw put in)
    of ``algo`` on ``env`` with ``seed`` for ``timesteps`` env steps, in ``run_dir``, its
    block in ``config_file``; ``eval_episodes`` 0 leaves the test seeds unseen."""

    env: str
    algo: str
    block: dict
    seed: int
    run_dir: Path
    config_file: Path
    timesteps: int
    checkpoint_every: int
    eval_episodes: int = 0
    val_episodes: int = 8


def arguments(t: Trial) -> list[str]:
    """train.py's arguments: continue the trial's run, or start it."""
    run_dir = Path(t.run_dir)
    if (run_dir / "config.yaml").exists():
        return ["--resume", str(run_dir)]
    shutil.rmtree(run_dir, ignore_errors=True)  # a start that never got as far as its config
    cfg_file = Path(t.config_file)
    cfg_file.parent.mkdir(parents=True, exist_ok=True)
    # the seeds of one draw may write it at once: each writes a whole file of its own, then renames it
    write_text(cfg_file, yaml.safe_dump({block_keys(t.env, t.algo)[0]: t.block}, sort_keys=False))
    return ["--env", t.env, "--algo", t.algo, "--seed", str(t.seed), "--config", str(cfg_file), "--out", str(run_dir),
            "--timesteps", str(t.timesteps), "--checkpoint-every", str(t.checkpoint_every),
            "--val-episodes", str(t.val_episodes), "--eval-episodes", str(t.eval_episodes), "--no-baseline"]


def outcome(run_dir: Path) -> dict:
    """A finished trial's ``train`` (train.json), ``validation`` rows and, where it was
    evaluated on the test seeds, ``eval`` (eval.json)."""
    from agents.training.validation import VALIDATION_CSV, read_rows

    run_dir = Path(run_dir)
    evaluated = run_dir / "eval.json"
    return {"train": json.loads((run_dir / "train.json").read_text()), "validation": read_rows(run_dir / VALIDATION_CSV),
            "eval": json.loads(evaluated.read_text()) if evaluated.exists() else None}
