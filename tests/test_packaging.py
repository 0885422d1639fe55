"""What ships and how it installs: the wheel carries the files the code reads at run time,
`make test` installs again only when pyproject.toml changed, and rl-baselines3-zoo trains
on the registered ids with agents/training/hyperparams.yml."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_carries_the_package_data(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", ".venv", "runs", "build", "*.egg-info",
                                                                "__pycache__", ".cache", "docs", "benchmarks"))
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w",
                           str(tmp_path / "dist"), str(src)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "deprecated" not in proc.stderr  # e.g. project.license as a table
    (wheel,) = (tmp_path / "dist").glob("drop_env-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for data in ("agents/training/hyperparams.yml", "agents/studies/results_report.md", "agents/studies/results_notes.md",
                 "drop_env/analysis/reproduce_report.md"):
        assert data in names, data


def test_make_installs_only_when_pyproject_changes(tmp_path):
    if shutil.which("make") is None:
        pytest.skip("no make here")
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    bin_ = tmp_path / "venv" / "bin"
    bin_.mkdir(parents=True)
    for tool in ("python", "pip"):  # stand-ins that only say what they were asked to do
        (bin_ / tool).write_text(f'#!/bin/sh\necho {tool} "$@"\n')
        (bin_ / tool).chmod(0o755)

    def make_test() -> str:
        return subprocess.run(["make", "-s", "test", "VENV=venv"], cwd=tmp_path, capture_output=True, text=True,
                              check=True).stdout

    assert "pip install -e .[dev]" in make_test()
    assert make_test() == "python -m pytest -q\n"
    later = time.time() + 2  # newer than the stamp whatever the file system's time resolution
    os.utime(tmp_path / "pyproject.toml", (later, later))
    assert "pip install -e .[dev]" in make_test()


@pytest.mark.slow
def test_rl_zoo3_trains_on_the_registered_ids(tmp_path):
    pytest.importorskip("rl_zoo3", reason="the zoo extra (pip install 'drop_env[zoo]') is not installed")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--gym-packages", "drop_env", "--env", "drop_env/DropLocking-v0",
           "-conf", str(ROOT / "agents" / "training" / "hyperparams.yml"), "-n", "64", "--eval-freq", "-1", "--seed", "0",
           "-params", "n_envs:2", "n_steps:32", "batch_size:32", "n_epochs:1",
           "--env-kwargs", "control_interval:0.1", "--log-folder", str(tmp_path)]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert list(tmp_path.glob("ppo/drop_env-DropLocking-v0_1/drop_env-DropLocking-v0.zip"))
