"""train.py --algo recurrent-ppo: a resumed run equals an uninterrupted one (LSTM states and
episode starts are in the checkpoint); Dict observations get the MultiInput policies with
only ``observation`` normalised; agents.training.trained_policy.load_policy acts over a batch for both
algorithms; the hyperparameter blocks per algorithm."""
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

from agents.training import callbacks, ppo, trained_policy  # noqa: E402
from agents.evaluation.scoring import evaluate  # noqa: E402
from agents.training.hyperparams import DEFAULT_FILE, PPOConfig, block_keys  # noqa: E402
from agents.training.validation import read_rows  # noqa: E402

ENV = "drop_env/DropLocking-v0"
GOAL = goal_env.register()
# 4 members x 16 steps = 64 env steps a rollout; 10-step episodes of 0.1 time units on
# the numpy reference backend (no compilation): see tests/test_train.py
TINY = {"n_envs": 4, "n_timesteps": 192, "n_steps": 16, "batch_size": 32, "n_epochs": 2,
        "normalize": {"norm_obs": True, "norm_reward": True}}
DROP_KWARGS = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}
LSTM = {"policy": "MlpLstmPolicy", "policy_kwargs": {"net_arch": [16], "lstm_hidden_size": 8}}
MLP = {"policy": "MlpPolicy", "policy_kwargs": {"net_arch": [16]}}
ROLLOUT = 64


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({
        ENV: {**TINY, **MLP, "env_kwargs": DROP_KWARGS},
        f"recurrent-ppo:{ENV}": {**TINY, **LSTM, "env_kwargs": DROP_KWARGS},
        GOAL: {**TINY, **MLP},
        f"recurrent-ppo:{GOAL}": {**TINY, **LSTM},
    }))
    return path


def _args(config: Path, out: Path, algo: str, env: str = ENV, *extra) -> list[str]:
    return ["--env", env, "--algo", algo, "--config", str(config), "--out", str(out), "--checkpoint-every",
            str(ROLLOUT), "--eval-episodes", "2", "--val-episodes", "2", "--no-progress", "--no-baseline", *extra]


def _params(zip_path: Path) -> dict:
    policy = trained_policy.load_policy(zip_path)
    return {k: v.detach().numpy().copy() for k, v in policy.model.policy.state_dict().items()}


def _assert_same_parameters(a: Path, b: Path) -> None:
    pa, pb = _params(a), _params(b)
    assert pa.keys() == pb.keys()
    for k in pa:
        np.testing.assert_array_equal(pa[k], pb[k], err_msg=k)


def test_recurrent_ppo_resume_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    config = _config(tmp_path)
    straight, out = tmp_path / "straight", tmp_path / "interrupted"
    # validating every rollout: the resumed run redoes the validations after its checkpoint
    assert train.main(_args(config, straight, "recurrent-ppo", ENV, "--eval-every", "64")) == 0
    real_step = callbacks.TrainingCallback._on_step

    def interrupting(self):
        if self.num_timesteps >= 2 * ROLLOUT + 20:  # 20 steps into the third rollout
            raise KeyboardInterrupt
        return real_step(self)

    with monkeypatch.context() as m:
        m.setattr(callbacks.TrainingCallback, "_on_step", interrupting)
        assert train.main(_args(config, out, "recurrent-ppo", ENV, "--eval-every", "64")) == 130
    assert [r["steps"] for r in read_rows(out / "validation.csv")] == [64, 128]
    ckpt = ppo.latest_checkpoint(out)
    assert ckpt.name == f"step-{2 * ROLLOUT:09d}" and (ckpt / ppo.LSTM_FILE).exists()
    # mid-episode (10-step episodes, 16-step rollouts): the LSTM states are not zero
    import pickle

    with open(ckpt / ppo.LSTM_FILE, "rb") as fh:
        assert float(pickle.load(fh)[0][0].abs().sum()) > 0
    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    assert json.loads((out / "train.json").read_text())["algo"] == "recurrent-ppo"
    _assert_same_parameters(straight / "model.zip", out / "model.zip")
    assert ppo.read_episodes(out / "episodes.csv") == ppo.read_episodes(straight / "episodes.csv")
    assert (out / "validation.csv").read_text() == (straight / "validation.csv").read_text()
    assert [r["steps"] for r in read_rows(out / "validation.csv")] == [64, 128, 192]


def test_resume_without_the_lstm_states_is_not_exact(tmp_path, monkeypatch):
    """The LSTM file matters: zeroed states (what sb3-contrib's load gives) change the run."""
    config = _config(tmp_path)
    straight, out = tmp_path / "straight", tmp_path / "interrupted"
    assert train.main(_args(config, straight, "recurrent-ppo")) == 0
    real_step = callbacks.TrainingCallback._on_step

    def interrupting(self):
        if self.num_timesteps >= 2 * ROLLOUT + 20:
            raise KeyboardInterrupt
        return real_step(self)

    with monkeypatch.context() as m:
        m.setattr(callbacks.TrainingCallback, "_on_step", interrupting)
        assert train.main(_args(config, out, "recurrent-ppo")) == 130
    import pickle

    ckpt = ppo.latest_checkpoint(out)
    with open(ckpt / ppo.LSTM_FILE, "rb") as fh:
        states = pickle.load(fh)
    with open(ckpt / ppo.LSTM_FILE, "wb") as fh:
        pickle.dump(tuple(tuple(t * 0 for t in pair) for pair in states), fh)
    # the manifest would (rightly) reject the edited file: record the edit in it, as if written so
    manifest = json.loads((ckpt / ppo.MANIFEST).read_text())
    manifest[ppo.LSTM_FILE] = ppo.manifest_entry(ckpt / ppo.LSTM_FILE)
    (ckpt / ppo.MANIFEST).write_text(json.dumps(manifest, indent=2))
    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    a, b = _params(straight / "model.zip"), _params(out / "model.zip")
    assert any(not np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("algo, policy", [("ppo", "MultiInputPolicy"), ("recurrent-ppo", "MultiInputLstmPolicy")])
def test_dict_observations_get_the_multi_input_policy_and_only_observation_normalised(algo, policy, tmp_path):
    config = _config(tmp_path)
    out = tmp_path / "run"
    assert train.main(_args(config, out, algo, GOAL)) == 0
    loaded = trained_policy.load_policy(out)
    assert type(loaded.model.policy).__name__ == {"ppo": "MultiInputActorCriticPolicy",
                                                  "recurrent-ppo": "RecurrentMultiInputActorCriticPolicy"}[algo]
    assert PPOConfig.from_file(config, GOAL, algo).for_spaces(algo, loaded.model.observation_space).policy == policy
    assert loaded.normalize.norm_obs_keys == ["observation"] and set(loaded.normalize.obs_rms) == {"observation"}
    # the goal one-hots pass through unchanged; the observation (x 100) is scaled
    obs = {"observation": np.full((3, 2), 50.0, np.float32), "achieved_goal": np.eye(2, dtype=np.float32)[[0, 1, 0]],
           "desired_goal": np.eye(2, dtype=np.float32)[[1, 1, 0]]}
    normed = loaded.normalize.normalize_obs(obs)
    np.testing.assert_array_equal(normed["desired_goal"], obs["desired_goal"])
    assert not np.allclose(normed["observation"], obs["observation"])
    loaded.start(3)
    assert loaded.act(obs, {}).shape == (3, 2)
    # the evaluation reproduces what train.py wrote, through the same policy object
    again = evaluate(GOAL, [trained_policy.load_policy(out)], 2, {})
    assert again["returns"] == json.loads((out / "eval.json").read_text())["returns"]
    # the default: four validations a run in whole rollouts (every 64 steps of 192) and the final model's
    rows = (out / "validation.csv").read_text().splitlines()
    assert rows[0] == "steps,mean_return,std_return,task_score,success_rate,blow_ups"
    assert [int(r.split(",")[0]) for r in rows[1:]] == [64, 128, 192]


def test_recurrent_policy_carries_its_state_and_restarts_it(tmp_path):
    config = _config(tmp_path)
    out = tmp_path / "run"
    assert train.main(_args(config, out, "recurrent-ppo", GOAL, "--timesteps", "64")) == 0
    policy = trained_policy.load_policy(out / "best")
    assert policy.recurrent and policy.name == "recurrent-ppo"
    rng = np.random.default_rng(0)
    seq = [{"observation": rng.normal(0, 100, (3, 2)).astype(np.float32),
            "achieved_goal": np.eye(2, dtype=np.float32)[[0, 1, 0]],
            "desired_goal": np.eye(2, dtype=np.float32)[[1, 0, 0]]} for _ in range(4)]
    policy.start(3)
    first = [policy.act(o, {}) for o in seq]
    policy.start(3)
    assert all(np.array_equal(a, policy.act(o, {})) for a, o in zip(first, seq))
    # the state matters: the last observation alone (a fresh state) acts differently
    policy.start(3)
    assert not np.array_equal(policy.act(seq[3], {}), first[3])
    # a member restarted by episode_start acts as in a fresh batch, the others go on
    policy.start(3)
    for o in seq[:3]:
        policy.act(o, {})
    fresh = trained_policy.load_policy(out / "best")
    fresh.start(3)
    restarted = policy.act(seq[3], {}, episode_start=np.array([False, True, False]))
    np.testing.assert_array_equal(restarted[1], fresh.act(seq[3], {})[1])
    np.testing.assert_array_equal(restarted[[0, 2]], first[3][[0, 2]])


def test_hyperparameter_blocks_per_algorithm(tmp_path):
    data = yaml.safe_load(DEFAULT_FILE.read_text())
    rec = PPOConfig.from_file(DEFAULT_FILE, ENV, "recurrent-ppo")
    assert rec.policy == "MlpLstmPolicy"
    assert PPOConfig.from_file(DEFAULT_FILE, "CartPole-v1", "recurrent-ppo") == \
        PPOConfig.from_dict(data["recurrent-ppo:default"])
    # rl_zoo3 reads the PPO blocks: none of them names a recurrent policy or a key PPO lacks
    for key, block in data.items():
        if not key.startswith("recurrent-ppo:"):
            assert "Lstm" not in block["policy"], key
    with pytest.raises(ValueError, match="'MlpPolicy' is not a policy of recurrent-ppo"):
        PPOConfig().for_spaces("recurrent-ppo", None)
    with pytest.raises(ValueError, match="--algo 'a2c' is not one of"):
        PPOConfig.from_file(DEFAULT_FILE, ENV, "a2c")


def test_unknown_algo_exits_2(capsys):
    assert train.main(["--algo", "a2c", "--no-progress"]) == 2
    assert capsys.readouterr().err == "error: --algo 'a2c' is not one of ['ppo', 'recurrent-ppo', 'sac', 'tqc']\n"


def test_v1_blocks_and_the_default_env():
    from agents.evaluation.env_factory import DEFAULT_ENV

    assert DEFAULT_ENV == "drop_env/DropPolygon-v1"
    for algo, policy in (("ppo", "MultiInputPolicy"), ("recurrent-ppo", "MultiInputLstmPolicy")):
        shape = PPOConfig.from_file(DEFAULT_FILE, "drop_env/DropShape-v1", algo)
        assert shape.policy == policy and shape.normalize["norm_obs_keys"] == ["observation"]
        lock = PPOConfig.from_file(DEFAULT_FILE, "drop_env/DropLocking-v1", algo)
        # PPO explores with held noise (docs/EXPLORATION.md), RecurrentPPO with gSDE
        assert (lock.noise_hold, lock.use_sde) == ((128, False) if algo == "ppo" else (1, True))
    # every v1 id has its own tuned block for both algorithms, not the default block
    blocks = yaml.safe_load(DEFAULT_FILE.read_text())
    for env_id in ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1"):
        for algo in ("ppo", "recurrent-ppo"):
            assert block_keys(env_id, algo)[0] in blocks


@pytest.mark.parametrize("algo", ["ppo", "recurrent-ppo"])
def test_goal_conditioned_drop_env_trains_and_logs_its_goal_scalars(algo, tmp_path):
    """DropShape-v1 (Dict observation, target_share and is_success in info) through train.py,
    on 8-step episodes of 0.4 time units."""
    config = tmp_path / "shape.yml"
    shape = {**TINY, "n_timesteps": 64, "env_kwargs": {"control_interval": 0.4, "max_episode_steps": 8}}
    policy = {"ppo": MLP, "recurrent-ppo": LSTM}[algo]
    config.write_text(yaml.safe_dump({("" if algo == "ppo" else "recurrent-ppo:") + "drop_env/DropShape-v1":
                                      {**shape, **policy}}))
    out = tmp_path / "run"
    assert train.main(_args(config, out, algo, "drop_env/DropShape-v1")) == 0
    loaded = trained_policy.load_policy(out)
    assert "MultiInput" in type(loaded.model.policy).__name__
    assert set(loaded.normalize.obs_rms) == {"observation"}
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for events in (out / "tb").rglob("events.out.tfevents.*"):
        acc = EventAccumulator(str(events))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    assert {"task/score", "task/success_rate", "validation/mean_return", "validation/success_rate"} <= tags
