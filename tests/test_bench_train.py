"""benchmarks/bench_train.py: a training run's time split into env, updates and the rest."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
LOCKING = "drop_env/DropLocking-v1"
DROP_KWARGS = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}


def test_bench_train_splits_a_run_into_env_updates_and_the_rest(tmp_path, capsys):
    """benchmarks/bench_train.py on a tiny PPO block: the env clock counts every vector
    step of the run, the update clock every update, and the shares add up to one."""
    spec = importlib.util.spec_from_file_location("bench_train", ROOT / "benchmarks" / "bench_train.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    config = tmp_path / "ppo.yml"
    config.write_text(yaml.safe_dump({LOCKING: {"n_envs": 4, "n_steps": 16, "batch_size": 32, "n_epochs": 2,
                                                "policy_kwargs": {"net_arch": [16]}, "env_kwargs": DROP_KWARGS}}))
    assert bench.main(["--id", LOCKING, "--config", str(config)]) == 0
    row = bench.bench(LOCKING, "ppo", 2, config=config)
    assert row["steps"] == 128 and row["env_calls"] == 128 // 4 and row["updates"] == 2
    assert 0 < row["env_s"] + row["update_s"] <= row["wall_s"]
    assert row["env_share"] + row["update_share"] + row["rest_share"] == pytest.approx(1.0)
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(last["train_env_steps_per_s"]) == set(last["env_share"]) == {LOCKING}
