"""train.py --algo sac and --algo tqc: a tiny run end to end (SAC on a Box observation, TQC
with HER's replay buffer on the goal-conditioned DropShape-v1), a killed run resumed from
its checkpoint (replay buffer included) equal to an uninterrupted one, a trained run as a
policy, the blocks of hyperparams.yml, and the one-line errors."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.training import callbacks, ppo, train, trained_policy  # noqa: E402
from agents.training.hyperparams import DEFAULT_FILE, OffPolicyConfig, config_class  # noqa: E402
from agents.training.validation import read_rows  # noqa: E402

SHAPE, LOCKING = "drop_env/DropShape-v1", "drop_env/DropLocking-v1"
# 2 members, 10-step episodes of 0.1 time units on the numpy backend (no compilation):
# an update after every 2 steps of both members (4 env steps), from env step 40 on, when
# the members' first episodes have ended (HER samples finished episodes only)
DROP_KWARGS = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}
TINY = {"n_envs": 2, "n_timesteps": 200, "buffer_size": 400, "learning_starts": 40, "batch_size": 16,
        "train_freq": 2, "gradient_steps": 1, "policy_kwargs": {"net_arch": [16]},
        "normalize": {"norm_obs": True, "norm_reward": False}, "env_kwargs": DROP_KWARGS}
TQC_NET = {"policy_kwargs": {"net_arch": [16], "n_quantiles": 5}, "top_quantiles_to_drop_per_net": 1}
UPDATE = 4  # env steps from one update to the next (train_freq x n_envs)


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({f"sac:{LOCKING}": TINY, f"tqc:{SHAPE}": {**TINY, **TQC_NET}}))
    return path


def _args(config: Path, out: Path, algo: str, env: str, *extra) -> list[str]:
    return ["--env", env, "--algo", algo, "--config", str(config), "--out", str(out), "--checkpoint-every", "64",
            "--eval-episodes", "2", "--val-episodes", "2", "--no-progress", "--no-baseline", *extra]


def _params(path: Path) -> dict:
    policy = trained_policy.load_policy(path)
    return {k: v.detach().numpy().copy() for k, v in policy.model.policy.state_dict().items()}


@pytest.mark.parametrize("algo, env", [("sac", LOCKING), ("tqc", SHAPE)])
def test_tiny_run_writes_what_ppo_writes(algo, env, tmp_path):
    config = _config(tmp_path)
    out = tmp_path / "run"
    assert train.main(_args(config, out, algo, env)) == 0
    summary = json.loads((out / "train.json").read_text())
    assert summary["algo"] == algo and summary["timesteps"] == 200
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "eval.json", "episodes.csv", "validation.csv",
                 "learning_curve.png", "best/model.zip", "best/best.json"):
        assert (out / name).is_file(), name
    # 20 episodes of 10 steps; two validations (every_default: at most a quarter of the env calls)
    assert len(ppo.read_episodes(out / "episodes.csv")) == 20
    assert [r["steps"] for r in read_rows(out / "validation.csv")] == [100, 200]
    ckpt = ppo.latest_checkpoint(out)
    assert ckpt.name == f"step-{200:09d}" and ppo.checkpoint_problem(ckpt) is None
    assert ppo.REPLAY_FILE in json.loads((ckpt / ppo.MANIFEST).read_text())
    policy = trained_policy.load_policy(out)
    assert policy.name == algo and type(policy.model).__name__ == algo.upper()
    loaded, *_ = ppo.load_checkpoint(ckpt, "cpu", None)
    assert loaded.replay_buffer.size() == 200 // 2  # rows of both members
    if algo == "tqc":
        from stable_baselines3 import HerReplayBuffer

        assert isinstance(loaded.replay_buffer, HerReplayBuffer) and loaded.replay_buffer.copy_info_dict
        assert "MultiInput" in type(policy.model.policy).__name__
        assert set(policy.normalize.obs_rms) == {"observation"}
        assert loaded.top_quantiles_to_drop_per_net == 1
    # the evaluation reproduces what train.py wrote, from the run folder as a policy
    from agents.evaluation.scoring import evaluate

    assert evaluate(env, [policy], 2, DROP_KWARGS)["returns"] == json.loads((out / "eval.json").read_text())["returns"]


@pytest.mark.parametrize("algo, env", [("sac", LOCKING), ("tqc", SHAPE)])
def test_resume_equals_an_uninterrupted_run(algo, env, tmp_path, monkeypatch):
    """Killed 15 steps into the update after step 128 (mid-episode), resumed from the
    checkpoint at 128: the model, the episodes and the validations are those of a run
    never stopped, the HER buffer's unfinished episodes continued, not cut."""
    config = _config(tmp_path)
    straight, out = tmp_path / "straight", tmp_path / "interrupted"
    assert train.main(_args(config, straight, algo, env)) == 0
    real_step = callbacks.TrainingCallback._on_step

    def interrupting(self):
        if self.num_timesteps >= 128 + 15:
            raise KeyboardInterrupt
        return real_step(self)

    with monkeypatch.context() as m:
        m.setattr(callbacks.TrainingCallback, "_on_step", interrupting)
        assert train.main(_args(config, out, algo, env)) == 130
    assert not (out / "train.json").exists()
    ckpt = ppo.latest_checkpoint(out)
    assert ckpt.name == f"step-{128:09d}"
    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    a, b = _params(straight / "model.zip"), _params(out / "model.zip")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert ppo.read_episodes(out / "episodes.csv") == ppo.read_episodes(straight / "episodes.csv")
    assert (out / "validation.csv").read_text() == (straight / "validation.csv").read_text()


def test_a_checkpoint_without_its_replay_buffer_is_refused(tmp_path, capsys):
    config = _config(tmp_path)
    out = tmp_path / "run"
    assert train.main(_args(config, out, "sac", LOCKING, "--timesteps", "100")) == 0
    for ckpt in ppo.checkpoints(out):
        (ckpt / ppo.REPLAY_FILE).unlink()
    capsys.readouterr()
    assert train.main(["--resume", str(out), "--timesteps", "200", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: no checkpoint of") and f"{ppo.REPLAY_FILE} missing" in err[-1]


def test_her_refuses_updates_before_the_first_episodes_end(tmp_path, capsys):
    config = tmp_path / "early.yml"
    config.write_text(yaml.safe_dump({f"tqc:{SHAPE}": {**TINY, **TQC_NET, "learning_starts": 19}}))
    assert train.main(_args(config, tmp_path / "run", "tqc", SHAPE)) == 2
    assert capsys.readouterr().err == (
        "error: learning_starts=19 is below n_envs * max_episode_steps = 2 * 10: HER samples only finished "
        "episodes, the first of which end there; give learning_starts >= 20\n")
    assert not (tmp_path / "run").exists()


def test_off_policy_blocks(tmp_path):
    data = yaml.safe_load(DEFAULT_FILE.read_text())
    for algo in ("sac", "tqc"):
        assert config_class(algo) is OffPolicyConfig
        assert OffPolicyConfig.from_file(DEFAULT_FILE, "CartPole-v1", algo) == \
            OffPolicyConfig.from_dict(data[f"{algo}:default"])
        for env_id in ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1",
                       "drop_env/DropPolygon-v2", "drop_env/DropLocking-v2", "drop_env/DropShape-v2"):
            assert f"{algo}:{env_id}" in data, (algo, env_id)
            cfg = OffPolicyConfig.from_file(DEFAULT_FILE, env_id, algo)
            import gymnasium as gym

            steps = gym.spec(env_id).max_episode_steps
            if "Shape" in env_id:  # HER's updates start once the members' first episodes have ended
                assert cfg.her and cfg.learning_starts >= cfg.n_envs * steps
    with pytest.raises(ValueError, match="top_quantiles_to_drop_per_net is TQC's"):
        OffPolicyConfig(top_quantiles_to_drop_per_net=2).for_spaces("sac", None)
    with pytest.raises(ValueError, match="a sac/tqc block cannot run ppo"):
        OffPolicyConfig().for_spaces("ppo", None)
    with pytest.raises(ValueError, match=r"her has unknown key\(s\) \['goals'\]"):
        OffPolicyConfig(her={"goals": 2})
    with pytest.raises(ValueError, match="gradient_steps=0 must be an integer >= 1, or -1"):
        OffPolicyConfig(gradient_steps=0)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['n_steps'\]"):
        OffPolicyConfig.from_dict({"n_steps": 128})

