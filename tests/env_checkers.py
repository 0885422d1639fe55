"""What the env tests of every version share: Gymnasium's and SB3's env checkers on an id,
and SAC with HER's replay buffer trained a few steps through ``gym.make``."""
from __future__ import annotations

import gymnasium as gym


def gymnasium_check(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(env_id).unwrapped, skip_render_check=False)


def sb3_check(env_id: str) -> None:
    """SB3's checker on ``env.unwrapped``: Gymnasium's wrappers do not forward a goal env's
    ``compute_reward``, which the checker calls."""
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(env_id).unwrapped, warn=True)


def her_sac(env_id: str, steps: int = 20):
    """SAC with HerReplayBuffer trained ``steps`` env steps on ``gym.make(env_id)`` with
    six-step episodes; returns the model and the env. It has trained the steps and kept them all."""
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make(env_id, max_episode_steps=6)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future"),
                learning_starts=12, batch_size=8, seed=0, device="cpu")
    model.learn(total_timesteps=steps)
    assert model.num_timesteps == steps and model.replay_buffer.size() == steps
    return model, env
