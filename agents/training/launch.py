"""The command that starts a training run in a process of its own, for the studies and the
Ray Tune trials: ``python -m agents.training.train`` (what ``python train.py`` runs) with
this process's interpreter, never a script found by a path.

The child imports the same agents as this process: its folder goes first on the child's
PYTHONPATH, so a checkout that is not installed works from any working folder (a Ray
trial runs in a folder of its own).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path


def train_command(*args: str) -> list[str]:
    """The argv of a training run with the arguments of train.py."""
    return [sys.executable, "-m", "agents.training.train", *args]


def child_env(**extra: str) -> dict[str, str]:
    """This process's environment, with its import root of agents first on PYTHONPATH."""
    root = str(Path(__file__).resolve().parents[2])  # the folder that holds this agents package
    rest = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    return {**os.environ, "PYTHONPATH": os.pathsep.join([root, *rest]), **extra}
