"""agents.search: a fixed budget of train.py trials drawn by a seeded TPE sampler, scored on
the validation seeds; the same command gives the same trials, and a killed search
continues (its interrupted trial resumed) to the same result."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import goal_env  # noqa: E402

from agents.training import callbacks, ppo, trained_policy  # noqa: E402
from agents.training.search import optuna_executor as search  # noqa: E402
from agents.training.validation import read_rows  # noqa: E402

GOAL = goal_env.register()
TINY = {"policy": "MlpPolicy", "n_envs": 4, "n_timesteps": 128, "n_steps": 16, "batch_size": 32, "n_epochs": 1,
        "policy_kwargs": {"net_arch": [8]}, "normalize": {"norm_obs": True, "norm_reward": False}}


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({GOAL: TINY}))
    return path


def _strip(summary: dict) -> list:
    """What must agree between two searches: each trial's draw, score and validations."""
    return [(t["number"], t["state"], t["params"], t["score"], [{k: v for k, v in r.items()} for r in t["validation"]])
            for t in summary["trials"]]


def test_search_runs_its_budget_and_names_the_winner(tmp_path, capsys):
    config = _config(tmp_path)
    assert search.main(["--id", GOAL, "--trials", "3", "--timesteps", "128", "--config", str(config), "--out",
                        str(tmp_path / "s"), "--val-episodes", "2", "--no-progress"]) == 0
    summary = json.loads((tmp_path / "s" / f"{search.slug(GOAL, 'ppo')}.json").read_text())
    assert [t["state"] for t in summary["trials"]] == ["COMPLETE"] * 3
    for t in summary["trials"]:
        run = Path(t["run"])
        assert json.loads((run / "train.json").read_text())["timesteps"] == 128
        # the score is the best validation's mean return, on the validation seeds
        assert t["score"] == max(r["mean_return"] for r in read_rows(run / "validation.csv"))
        assert not (run / "eval.json").exists()  # the test seeds stay unseen
        assert t["hyperparams"]["learning_rate"] == t["params"]["learning_rate"]
        assert t["hyperparams"]["policy_kwargs"]["log_std_init"] == t["params"]["log_std_init"]
    w = summary["winner"]
    assert w["score"] == max(t["score"] for t in summary["trials"])
    assert trained_policy.load_policy(w["best_model"]).name == "ppo"
    assert set(w["block"]) == {GOAL}
    out = capsys.readouterr().out
    assert f"winner trial {w['number']}" in out and GOAL + ":" in out
    # a second call finds the budget spent: nothing more runs
    again = search.run_search(GOAL, "ppo", 3, 128, out=tmp_path / "s", config=config, val_episodes=2, progress=False)
    assert _strip(again) == _strip(summary)
    # the same command elsewhere: the same trials
    other = search.run_search(GOAL, "ppo", 3, 128, out=tmp_path / "t", config=config, val_episodes=2, progress=False)
    assert _strip(other) == _strip(summary)
    with pytest.raises(search.UserError, match="holds a search with"):
        search.run_search(GOAL, "ppo", 3, 256, out=tmp_path / "s", config=config, val_episodes=2, progress=False)


def test_a_killed_search_continues_to_the_same_result(tmp_path, monkeypatch):
    config = _config(tmp_path)
    straight = search.run_search(GOAL, "ppo", 2, 128, out=tmp_path / "a", config=config, val_episodes=2,
                                 progress=False)
    real_step = callbacks.TrainingCallback._on_step
    calls = {"n": 0}

    def interrupting(self):
        # trial 1, 20 steps into its third rollout (after its checkpoint at 64)
        if "trial-001" in str(self.run_dir) and self.num_timesteps >= 84:
            raise KeyboardInterrupt
        calls["n"] += 1
        return real_step(self)

    with monkeypatch.context() as m:
        m.setattr(callbacks.TrainingCallback, "_on_step", interrupting)
        with pytest.raises(KeyboardInterrupt):
            search.run_search(GOAL, "ppo", 2, 128, out=tmp_path / "b", config=config, val_episodes=2, progress=False)
    assert ppo.latest_checkpoint(tmp_path / "b" / search.slug(GOAL, "ppo") / "trial-001") is not None
    resumed = search.run_search(GOAL, "ppo", 2, 128, out=tmp_path / "b", config=config, val_episodes=2,
                                progress=False)
    assert _strip(resumed) == _strip(straight)


def test_bad_search_input_is_one_line(tmp_path, capsys):
    assert search.main(["--id", "drop_env/Nope-v0", "--trials", "1", "--out", str(tmp_path)]) == 2
    assert search.main(["--id", GOAL, "--trials", "0", "--out", str(tmp_path)]) == 2
    assert search.main(["--id", GOAL, "--algo", "dqn", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not a registered Gymnasium id" in err and "--trials 0 must be an integer >= 1" in err
    assert "--algo 'dqn' is not one of" in err and "Traceback" not in err
