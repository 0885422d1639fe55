"""Exploration noise held for k steps: PPO's Gaussian policy with its noise drawn afresh
only every ``noise_hold`` env steps (and at each rollout's start) instead of at every step.

A locked drop is destroyed by forcing that jitters from step to step, and kept by forcing
held for a while (docs/BASELINES.md, the locking trap): a policy exploring with fresh
noise at every step never sees a lock form. Here the action is mean(s) + std · ε with ε
per member held for ``noise_hold`` steps, so every held stretch tries one forcing offset
the way a constant does, while the mean still follows the state. The log-probabilities
PPO's ratio uses are those of the Gaussian at each step, as with correlated-noise PPO
elsewhere (Hollenstein et al. 2024, "Colored Noise in PPO"). ``noise_hold = 1`` is
SB3's own sampling.

Redrawing at each rollout's start keeps a checkpoint (taken there) exact on resume: the
noise is then drawn from the RNG state the checkpoint restores.
"""
from __future__ import annotations

import torch as th
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy
from stable_baselines3.common.preprocessing import get_action_dim


class HeldNoiseGaussian(DiagGaussianDistribution):
    """A diagonal Gaussian whose samples share one standard-normal draw for ``hold`` calls."""

    def __init__(self, action_dim: int, hold: int):
        super().__init__(action_dim)
        self.hold = hold
        self.reset_noise()

    def reset_noise(self) -> None:
        """Draw afresh at the next sample."""
        self.noise, self.calls = None, 0

    def sample(self) -> th.Tensor:
        mean, std = self.distribution.mean, self.distribution.stddev
        if self.noise is None or self.noise.shape != mean.shape or self.calls % self.hold == 0:
            self.noise = th.randn_like(mean)
        self.calls += 1
        return mean + std * self.noise


class _HeldNoise:
    """Swaps the policy's Gaussian for :class:`HeldNoiseGaussian` (Box actions, no gSDE)."""

    def __init__(self, *args, noise_hold: int = 1, **kwargs):
        if isinstance(noise_hold, bool) or not isinstance(noise_hold, int) or noise_hold < 1:
            raise ValueError(f"noise_hold={noise_hold!r} must be an integer >= 1 (env steps a noise draw is held)")
        super().__init__(*args, **kwargs)
        if self.use_sde:
            raise ValueError("noise_hold holds the Gaussian's noise; gSDE has noise of its own: set use_sde: false")
        self.noise_hold = noise_hold
        self.action_dist = HeldNoiseGaussian(get_action_dim(self.action_space), noise_hold)

    def reset_held_noise(self) -> None:
        self.action_dist.reset_noise()

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "noise_hold": self.noise_hold}


class HeldNoiseMlpPolicy(_HeldNoise, ActorCriticPolicy):
    """MlpPolicy with held exploration noise."""


class HeldNoiseMultiInputPolicy(_HeldNoise, MultiInputActorCriticPolicy):
    """MultiInputPolicy with held exploration noise."""


POLICIES = {"MlpPolicy": HeldNoiseMlpPolicy, "MultiInputPolicy": HeldNoiseMultiInputPolicy}
