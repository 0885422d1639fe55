"""A tiny goal-conditioned env with the Dict observation of Gymnasium-Robotics' GoalEnv (and
of the goal-conditioned drop env): the trainers' tests run on it without physics.

The agent moves a point x in the plane (x += 0.5 action); the goal is one of two corners,
a one-hot ``desired_goal``; ``achieved_goal`` is the one-hot of the nearer corner. The
observation is x at a large scale (x times 100), so normalisation has something to do.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np

ID = "drop_test/PointGoal-v0"
CORNERS = np.array([[1.0, 1.0], [-1.0, -1.0]])
STEPS = 8


class PointGoalEnv(gym.Env):
    def __init__(self, max_episode_steps: int = STEPS):
        self.steps = max_episode_steps
        self.observation_space = gym.spaces.Dict({
            "observation": gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
            "achieved_goal": gym.spaces.Box(0.0, 1.0, (2,), np.float32),
            "desired_goal": gym.spaces.Box(0.0, 1.0, (2,), np.float32),
        })
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def _obs(self):
        near = int(np.argmin(np.linalg.norm(CORNERS - self.x, axis=1)))
        return {"observation": (100.0 * self.x).astype(np.float32),
                "achieved_goal": np.eye(2, dtype=np.float32)[near],
                "desired_goal": np.eye(2, dtype=np.float32)[self.goal]}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-0.5, 0.5, 2)
        self.goal, self.t = int(self.np_random.integers(2)), 0
        return self._obs(), {}

    def step(self, action):
        self.x = self.x + 0.5 * np.clip(np.asarray(action, float), -1, 1)
        self.t += 1
        distance = float(np.linalg.norm(self.x - CORNERS[self.goal]))
        share = float(np.exp(-distance))
        info = {"target_share": share, "is_success": distance < 0.5, "desired_lobes": self.goal}
        return self._obs(), share, False, self.t >= self.steps, info


def register() -> str:
    if ID not in gym.registry:
        gym.register(id=ID, entry_point=PointGoalEnv)
    return ID
