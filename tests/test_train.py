"""train.py end to end on a tiny budget, its outputs, resume after an interruption (the
step count and the parameters equal an uninterrupted run's), and its input errors."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # train.py is a top-level script, not a package module

import train  # noqa: E402

from agents import ppo  # noqa: E402
from agents.evaluate import evaluate  # noqa: E402

ENV = "drop_env/DropLocking-v0"
# 4 members x 16 steps = 64 env steps a rollout; each step is 0.1 time units (100
# substeps) and episodes last 10 steps, so a rollout holds whole episodes. The numpy
# reference backend needs no compilation, which would cost more than these runs.
TINY = {"policy": "MlpPolicy", "n_envs": 4, "n_timesteps": 192, "n_steps": 16, "batch_size": 32, "n_epochs": 2,
        "policy_kwargs": {"net_arch": [16]}, "normalize": {"norm_obs": True, "norm_reward": True},
        "env_kwargs": {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}}
ROLLOUT = 64


def _config(tmp_path: Path, use_sde: bool = False) -> Path:
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({ENV: {**TINY, "use_sde": use_sde}}))
    return path


def _args(config: Path, out: Path, *extra) -> list[str]:
    return ["--env", ENV, "--config", str(config), "--out", str(out), "--checkpoint-every", str(ROLLOUT),
            "--eval-episodes", "2", "--no-progress", *extra]


def _params(path: Path) -> dict:
    model = ppo.PPO.load(path, device="cpu")
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def test_train_end_to_end_subprocess(tmp_path):
    tiny_config = _config(tmp_path)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), *_args(tiny_config, out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "episodes.csv", "learning_curve.png",
                 "eval.json", "train.json", "checkpoints/latest"):
        assert (out / name).exists(), name
    assert list((out / "tb").rglob("events.out.tfevents.*"))
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["hyperparams"]["n_steps"] == 16 and config["env_kwargs"]["max_episode_steps"] == 10
    summary = json.loads((out / "train.json").read_text())
    assert summary["timesteps"] == 192
    # 192 steps of 4 members with 10-step episodes: 4 members x 4 whole episodes (160 steps)
    episodes = ppo.read_episodes(out / "episodes.csv")
    assert len(episodes) == 16 and all(e["length"] == 10 for e in episodes)
    # the saved model reloads and evaluates to the numbers train.py wrote
    policy = ppo.load_policy(out)
    again = evaluate(ENV, [policy], 2, TINY["env_kwargs"])
    assert again["returns"] == json.loads((out / "eval.json").read_text())["returns"]
    assert f"-> {out}" in proc.stdout


@pytest.mark.parametrize("use_sde", [False, True], ids=["gaussian", "gSDE"])
def test_resume_after_interruption_equals_an_uninterrupted_run(use_sde, tmp_path, monkeypatch):
    # gSDE draws its noise at each rollout's start, before any callback: the case a
    # checkpoint taken there must get right
    tiny_config = _config(tmp_path, use_sde)
    straight = tmp_path / "straight"
    assert train.main(_args(tiny_config, straight)) == 0

    # Interrupt the second run 20 steps into its third rollout (after the checkpoint at 128)
    out = tmp_path / "interrupted"
    real_step = ppo.TrainingCallback._on_step

    def interrupting(self):
        if self.num_timesteps >= 2 * ROLLOUT + 20:
            raise KeyboardInterrupt
        return real_step(self)

    monkeypatch.setattr(ppo.TrainingCallback, "_on_step", interrupting)
    assert train.main(_args(tiny_config, out)) == 130
    assert ppo.latest_checkpoint(out).name == f"step-{2 * ROLLOUT:09d}"
    assert not (out / "model.zip").exists()
    monkeypatch.setattr(ppo.TrainingCallback, "_on_step", real_step)

    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    assert json.loads((out / "train.json").read_text())["timesteps"] == 192
    a, b = _params(straight / "model.zip"), _params(out / "model.zip")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    # the training log holds each episode once, as the uninterrupted run's does
    assert ppo.read_episodes(out / "episodes.csv") == ppo.read_episodes(straight / "episodes.csv")

    # a finished run extends with a larger total, counting on from its step count
    assert train.main(["--resume", str(out), "--timesteps", "256", "--no-progress"]) == 0
    assert json.loads((out / "train.json").read_text())["timesteps"] == 256


@pytest.mark.parametrize("extra, message", [
    (["--env", "drop_env/Nope-v0"], "--env 'drop_env/Nope-v0' is not a registered Gymnasium id"),
    (["--env-kwargs", "target_ratio=0"], "target_ratio=0 must be an integer >= 1"),
    (["--env-kwargs", "{bad json"], "is not valid JSON"),
    (["--env-kwargs", "no_such_option=1"], "unknown keyword argument(s) ['no_such_option']"),
    (["--config", "/no/such.yml"], "--config '/no/such.yml' is not a file"),
    (["--n-envs", "0"], "n_envs=0 must be a positive integer"),
])
def test_bad_input_exits_2_with_a_clear_message(extra, message, tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), "--out", str(tmp_path / "x"), *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()
