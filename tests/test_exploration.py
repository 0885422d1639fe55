"""The exploration study's variants (agents.studies.exploration): each is the id's base
block with its changes and loads as a PPO config; the registered locking blocks are the
variant the study chose; bad input is one line; a
timed policy counts every member decision."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.policies.timed import TimedPolicy  # noqa: E402
from agents.studies import exploration  # noqa: E402
from agents.training.hyperparams import DEFAULT_FILE, PPOConfig  # noqa: E402


@pytest.mark.parametrize("env_id", exploration.IDS)
@pytest.mark.parametrize("variant", list(exploration.VARIANTS))
def test_a_variant_is_the_base_block_with_its_changes(env_id, variant, tmp_path):
    own = yaml.safe_load(exploration.BASE.read_text())[env_id]
    block = exploration.variant_block(env_id, exploration.VARIANTS[variant], exploration.BASE)
    changes = dict(exploration.VARIANTS[variant])
    if "log_std_init" in changes:
        assert block["policy_kwargs"] == {**own.get("policy_kwargs", {}), "log_std_init": changes.pop("log_std_init")}
    for key, value in changes.items():
        assert block[key] == value
    untouched = set(own) - set(changes) - {"policy_kwargs", "sde_sample_freq"}
    assert {k: block[k] for k in untouched} == {k: own[k] for k in untouched}
    path = tmp_path / "v.yml"
    path.write_text(yaml.safe_dump({env_id: block}))
    cfg = PPOConfig.from_file(path, env_id)
    assert cfg.noise_hold == block.get("noise_hold", 1) and cfg.use_sde == bool(block.get("use_sde"))


@pytest.mark.parametrize("env_id", exploration.IDS)
def test_the_registered_locking_blocks_are_the_chosen_variant(env_id):
    chosen = exploration.variant_block(env_id, exploration.VARIANTS["held-rollout-slow"], exploration.BASE)
    assert PPOConfig.from_file(DEFAULT_FILE, env_id) == PPOConfig.from_dict(chosen)


@pytest.mark.parametrize("argv, message", [
    (["--variants", "nope"], "exploration: unknown variant(s) nope; use some of previous"),
    (["--seeds", "0"], "exploration: --seeds 0 must be >= 1"),
    (["--timesteps", "0"], "exploration: --timesteps 0 must be >= 1"),
])
def test_bad_input_is_one_line(argv, message, capsys, tmp_path):
    assert exploration.main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


def test_a_timed_policy_counts_member_decisions():
    class Zero:
        name = "zero"

        def start(self, n, env=None):
            self.n = n

        def act(self, obs, info):
            return np.zeros((self.n, 2), np.float32)

    timed = TimedPolicy(Zero())
    timed.start(3)
    for _ in range(4):
        timed.act(None, {})
    assert timed.decisions == 12 and timed.name == "zero" and timed.seconds_per_decision >= 0
