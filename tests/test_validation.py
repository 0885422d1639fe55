"""Validation during training (agents.training.validation): it leaves training unchanged, keeps the
best model in best/, and the task's scalars reach TensorBoard; the cached best constant
forcing train.py prints against."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import goal_env  # noqa: E402
from agents.training import train  # noqa: E402

from agents.policies import constant_reference  # noqa: E402
from agents.training import ppo, trained_policy, validation  # noqa: E402
from agents.evaluation.scoring import EVAL_SEED  # noqa: E402

ENV = "drop_env/DropLocking-v0"
GOAL = goal_env.register()
TINY = {"n_envs": 4, "n_timesteps": 192, "n_steps": 16, "batch_size": 32, "n_epochs": 2,
        "normalize": {"norm_obs": True, "norm_reward": True}, "policy_kwargs": {"net_arch": [16]}}
DROP_KWARGS = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yml"
    lstm = {"policy": "MlpLstmPolicy", "policy_kwargs": {"net_arch": [16], "lstm_hidden_size": 8}}
    path.write_text(yaml.safe_dump({
        ENV: {**TINY, "policy": "MlpPolicy", "env_kwargs": DROP_KWARGS},
        GOAL: {**TINY, "policy": "MlpPolicy"}, f"recurrent-ppo:{GOAL}": {**TINY, **lstm},
    }))
    return path


def _run(config: Path, out: Path, env: str, *extra) -> None:
    assert train.main(["--env", env, "--config", str(config), "--out", str(out), "--eval-episodes", "2",
                       "--val-episodes", "3", "--no-progress", "--no-baseline", *extra]) == 0


def _params(path: Path) -> dict:
    model = trained_policy.load_policy(path).model
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def test_validation_seeds_are_disjoint_from_training_and_test_seeds():
    assert validation.VALIDATION_SEED == 500_000 and EVAL_SEED == 1_000_000
    # members 0..E-1 of each: far apart for any E below 500 000
    assert validation.VALIDATION_SEED + 10_000 < EVAL_SEED


@pytest.mark.parametrize("algo", ["ppo", "recurrent-ppo"])
def test_validation_does_not_change_training(algo, tmp_path):
    """Validating after every rollout (64 steps) or only at the end: the same training."""
    config = _config(tmp_path)
    _run(config, tmp_path / "often", GOAL, "--algo", algo, "--eval-every", "64")
    _run(config, tmp_path / "once", GOAL, "--algo", algo, "--eval-every", "100000")
    often, once = _params(tmp_path / "often" / "model.zip"), _params(tmp_path / "once" / "model.zip")
    for k in often:
        np.testing.assert_array_equal(often[k], once[k], err_msg=k)
    assert ppo.read_episodes(tmp_path / "often" / "episodes.csv") == ppo.read_episodes(tmp_path / "once" / "episodes.csv")
    rows_often = validation.read_rows(tmp_path / "often" / "validation.csv")
    rows_once = validation.read_rows(tmp_path / "once" / "validation.csv")
    assert [r["steps"] for r in rows_often] == [64, 128, 192] and [r["steps"] for r in rows_once] == [192]
    # the same final model validated in both: the same row
    assert rows_often[-1] == rows_once[-1]


def test_best_model_is_the_best_validation_and_scores_its_row(tmp_path):
    config = _config(tmp_path)
    out = tmp_path / "run"
    _run(config, out, GOAL, "--eval-every", "64")
    rows = validation.read_rows(out / "validation.csv")
    best = max(rows, key=lambda r: r["mean_return"])
    assert json.loads((out / "best" / "best.json").read_text()) == best
    assert json.loads((out / "train.json").read_text())["best_validation"] == best
    # best/ loads as a policy and validates to its row again (deterministic, same seeds)
    again = validation.Validator(GOAL, {}, 3).run(trained_policy.load_policy(out / "best"))
    assert again == {k: v for k, v in best.items() if k != "steps"}
    # the goal env's success and task score reach the row
    assert 0 < best["task_score"] < 1 and 0 <= best["success_rate"] <= 1


class _Scripted:
    """A validator whose returns are given: tests the bookkeeping alone."""

    def __init__(self, returns):
        self.returns = list(returns)

    def run(self, policy):
        r = self.returns.pop(0)
        return {"mean_return": r, "std_return": 0.0, "task_score": r / 10, "success_rate": 0.0, "blow_ups": 0}


def test_best_is_replaced_only_by_a_strictly_higher_return(tmp_path, monkeypatch):
    saved = []
    monkeypatch.setattr(trained_policy, "save_final", lambda d, model: saved.append(model.num_timesteps))

    class Model:
        num_timesteps = 0
        logger = type("Logger", (), {"record": lambda *a: None})()

        def get_vec_normalize_env(self):
            return None

    cb = validation.ValidationCallback(_Scripted([1.0, 3.0, 3.0, 2.0]), tmp_path, every=10)
    cb.model = Model()
    for step in (10, 20, 30, 40):
        cb.model.num_timesteps = step
        cb.validate()
    assert saved == [10, 20]
    assert cb.best["steps"] == 20 and json.loads((tmp_path / "best" / "best.json").read_text())["steps"] == 20
    assert [r["steps"] for r in validation.read_rows(tmp_path / "validation.csv")] == [10, 20, 30, 40]
    cb.validate()  # the same step again: not validated twice
    assert len(cb.rows) == 4


def test_every_default_is_four_validations_in_whole_rollouts():
    assert validation.every_default(40960, 2048) == 10240
    assert validation.every_default(15000, 2048) == 4096
    assert validation.every_default(100, 2048) == 2048
    # DropPolygon-v1 (150-step episodes, 16 members): 4 validations cost 600 of training's 2560 env calls
    assert validation.every_default(40960, 2048, 16, 150) == 10240
    # DropShape-v1 (750 steps): one validation is already 29 % of 2560: only the final one
    assert validation.every_default(40960, 2048, 16, 750) == 40960
    assert validation.every_default(200_000, 2048, 16, 750) == 2048 * 25  # 4 of them in 12 500 calls


def _scalars(run_dir: Path) -> dict:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = {}
    for events in run_dir.rglob("events.out.tfevents.*"):
        acc = EventAccumulator(str(events))
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            out[tag] = [e.value for e in acc.Scalars(tag)]
    return out


def test_task_scalars_reach_tensorboard(tmp_path):
    config = _config(tmp_path)
    _run(config, tmp_path / "goal", GOAL, "--eval-every", "64")
    goal = _scalars(tmp_path / "goal")
    # 3 rollouts: task scalars per rollout; validations at 64, 128 and the final one
    assert len(goal["task/score"]) == 3 and all(0 < v < 1 for v in goal["task/score"])
    assert len(goal["task/success_rate"]) == 3
    assert len(goal["validation/mean_return"]) == 3
    assert "rollout/ep_rew_mean" in goal and "train/loss" in goal
    _run(config, tmp_path / "lock", ENV, "--timesteps", "64")
    lock = _scalars(tmp_path / "lock")
    # the locking env reports its lock score and measured ratio
    assert len(lock["task/score"]) == 1 and len(lock["task/measured_ratio"]) == 1
    assert "task/success_rate" not in lock


def test_best_constant_is_computed_once_then_read_from_the_cache(tmp_path, monkeypatch):
    ref = constant_reference.best_constant(ENV, DROP_KWARGS, 2, tmp_path, grid=(2, 2, 1))
    assert ref["episodes"] == 2 and len(ref["returns"][0]) == 2 and -1 <= ref["action"][0] <= 1
    assert ref["source"] == "the best of a 2 × 2 grid, 1 training episode per cell"
    import agents.policies.grid

    def fail(*a, **k):
        raise AssertionError("the grid ran again")

    monkeypatch.setattr(agents.policies.grid, "grid_search", fail)
    assert constant_reference.best_constant(ENV, DROP_KWARGS, 2, tmp_path, grid=(2, 2, 1)) == ref
    grid = {"grid": [2, 2, 1]}
    path = constant_reference.cache_path
    assert [p.name for p in tmp_path.iterdir()] == [path(ENV, DROP_KWARGS, 2, tmp_path, grid).name]
    # other settings, another entry
    assert path(ENV, DROP_KWARGS, 2, tmp_path, grid) != path(ENV, DROP_KWARGS, 4, tmp_path, grid)
    assert path(ENV, DROP_KWARGS, 2, tmp_path, grid) != path(ENV, {**DROP_KWARGS, "target_ratio": 3}, 2, tmp_path, grid)
    assert path(ENV, DROP_KWARGS, 2, tmp_path, grid) != path(ENV, DROP_KWARGS, 2, tmp_path, {"grid": [2, 2, 2]})


def test_train_ends_with_the_best_constant_forcing(tmp_path, capsys):
    config = _config(tmp_path)
    out = tmp_path / "runs" / "run"
    assert train.main(["--env", ENV, "--config", str(config), "--out", str(out), "--timesteps", "64",
                       "--eval-episodes", "2", "--val-episodes", "2", "--no-progress"]) == 0
    summary = json.loads((out / "train.json").read_text())
    cached = list((tmp_path / "runs" / "cache").glob("best-constant-DropLocking-v0-*.json"))
    assert len(cached) == 1
    ref = json.loads(cached[0].read_text())
    assert summary["best_constant"] == {k: ref[k] for k in ("a", "f", "source", "mean", "std", "iqm", "episodes")}
    # the study has no constant for a v0 id: its grid search runs here, and the line says so
    na, nf, m = constant_reference.study_grid()
    assert ref["source"] == f"the best of a {na} × {nf} grid, {m} training episodes per cell"
    assert (f"best constant forcing (a′ = {ref['a']:g}, f′ = {ref['f']:g}; {ref['source']}): eval return"
            in capsys.readouterr().out)
