"""Held exploration noise (agents.training.held_noise): a draw is shared by ``noise_hold``
consecutive samples and redrawn at a rollout's start; in a PPO rollout every member's
standardised action noise is constant over each held stretch; bad settings are refused."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch as th

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.training.held_noise import HeldNoiseGaussian, HeldNoiseMlpPolicy  # noqa: E402
from agents.training.hyperparams import PPOConfig  # noqa: E402


def _noise(dist, mean, std):
    dist.proba_distribution(mean, th.log(std))
    return ((dist.sample() - mean) / std).numpy()


def test_a_draw_is_held_for_hold_samples_then_redrawn():
    th.manual_seed(0)
    dist = HeldNoiseGaussian(2, hold=3)
    std = th.full((4, 2), 0.5)
    eps = [_noise(dist, th.randn(4, 2), std) for _ in range(7)]
    for k in (1, 2):
        np.testing.assert_allclose(eps[k], eps[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(eps[3 + k], eps[3], rtol=0, atol=1e-6)
    assert np.all(eps[3] != eps[0]) and np.all(eps[6] != eps[3])
    dist.reset_noise()
    assert np.all(_noise(dist, th.zeros(4, 2), std) != eps[6])


def test_a_ppo_rollout_holds_each_members_noise(monkeypatch):
    from agents.evaluation.env_factory import make_vec_env
    from agents.training.ppo import build_model, wrap_env

    hold, n, steps = 4, 3, 12
    cfg = PPOConfig(n_envs=n, n_steps=steps, batch_size=n * steps, n_epochs=1, noise_hold=hold,
                    policy_kwargs={"net_arch": [8], "log_std_init": -1.0},
                    env_kwargs={"control_interval": 0.1, "max_episode_steps": 50, "backend": "numpy"})
    venv = wrap_env(make_vec_env("drop_env/DropPolygon-v1", n, 0, cfg.env_kwargs), cfg)
    model = build_model(cfg, venv, seed=0, device="cpu", tensorboard_log=None)
    assert isinstance(model.policy, HeldNoiseMlpPolicy) and model.policy.noise_hold == hold
    drawn = []
    real = HeldNoiseGaussian.sample

    def recording(self):
        action = real(self)
        drawn.append(((action - self.distribution.mean) / self.distribution.stddev).detach().numpy())
        return action

    monkeypatch.setattr(HeldNoiseGaussian, "sample", recording)
    model.learn(2 * n * steps)  # two rollouts of 12 steps
    eps = np.array(drawn)
    assert eps.shape == (2 * steps, n, 2)
    for start in range(0, 2 * steps, hold):  # held within a stretch, redrawn at the next
        np.testing.assert_allclose(eps[start:start + hold], np.broadcast_to(eps[start], (hold, n, 2)), atol=1e-5)
        if start:
            assert np.all(np.abs(eps[start] - eps[start - 1]) > 1e-6)


@pytest.mark.parametrize("kwargs, message", [
    ({"noise_hold": 0}, "noise_hold=0 must be a positive integer"),
    ({"noise_hold": 2.5}, "noise_hold=2.5 must be a positive integer"),
    ({"noise_hold": 4, "use_sde": True}, "noise_hold=4 holds the Gaussian's noise, and use_sde replaces it"),
])
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        PPOConfig(**kwargs)
