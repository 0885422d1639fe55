"""A tiny goal-conditioned vector env with the info keys of DropShape-v1, for testing the
evaluation's goal logic without physics.

Targets are lobe counts 2 and 3. The share of lobe k rises by 0.4 a step while the action
lies within 0.25 (max-norm) of ``SPOT[k]`` and falls by half otherwise, so the oracle
constant of target k is ``SPOT[k]`` and reaches a share >= 0.5 after 2 steps. The target
is drawn at reset and switched for step ``SWITCH_AT`` (to the other lobe count: the same
seed gives the same targets whatever the policy does). As in DropShape-v1 the
observation's ``desired_goal`` is a one-hot over ``GOALS`` holding the NEXT step's target,
and the info of a step its own target and whether it switched at that step's start. Each
step lasts 0.5 time units.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import register, registry
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

ID = "tests/FakeShape-v0"
STEPS = 12
SWITCH_AT = 6
GOALS = (2, 3)
SPOT = {2: np.array([0.5, -0.5]), 3: np.array([-0.5, 0.5])}
DT = 0.5


class _Task:
    goals = np.array(GOALS)


class _Core:
    """What the baselines and the achievability survey read off the env: the action mapping
    (a′ = 3 + 3u, f′ = 0.775 + 0.225u), its box, the task's goals, a step's length and the
    control cost (0.01 ((u₀ + 1) / 2)² a step)."""

    task = _Task()
    config = SimpleNamespace(a_range=(0.0, 6.0), f_range=(0.55, 1.0), n_substeps=1, dt=DT, control_cost=0.01)

    @staticmethod
    def map_actions(u):
        u = np.clip(np.asarray(u, float), -1, 1)
        return 3.0 + 3.0 * u[:, 0], 0.775 + 0.225 * u[:, 1]


class FakeShapeVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, **kwargs):
        self.num_envs, self.max_episode_steps, self.core = num_envs, STEPS, _Core()
        single = spaces.Dict({"observation": spaces.Box(-1, 1, (3,), np.float32),
                              "achieved_goal": spaces.Box(0, 1, (1,), np.float32),
                              "desired_goal": spaces.Box(0, 1, (len(GOALS),), np.float32)})
        self.single_observation_space, self.observation_space = single, batch_space(single, num_envs)
        self.single_action_space = spaces.Box(-1, 1, (2,), np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def _obs(self):
        share = self.shares[np.arange(self.num_envs), self.goal - 1]
        return {"observation": np.stack([share, self.last[:, 0], self.last[:, 1]], -1).astype(np.float32),
                "achieved_goal": share[:, None].astype(np.float32),
                "desired_goal": (np.array(GOALS)[None, :] == self.goal[:, None]).astype(np.float32)}

    def reset(self, *, seed=None, options=None):
        n = self.num_envs
        seeds = [seed + i for i in range(n)] if np.ndim(seed) == 0 and seed is not None else list(seed)
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.goal = np.array([GOALS[r.integers(2)] for r in self.rngs])
        self.shares = np.zeros((n, 4))
        self.last = np.zeros((n, 2))
        self.t = 0
        return self._obs(), {}

    def step(self, actions):
        n = self.num_envs
        u = np.clip(np.asarray(actions, float), -1, 1)
        self.t += 1
        switched = np.full(n, self.t == SWITCH_AT + 1)  # step SWITCH_AT (from 0) has the new target
        for k, spot in SPOT.items():
            near = np.max(np.abs(u - spot), axis=1) <= 0.25
            self.shares[:, k - 1] = np.where(near, np.minimum(1.0, self.shares[:, k - 1] + 0.4),
                                             0.5 * self.shares[:, k - 1])
        self.last = u
        share = self.shares[np.arange(n), self.goal - 1]
        control = -0.01 * ((u[:, 0] + 1) / 2) ** 2
        info = {"desired_lobes": self.goal.copy(), "target_switched": switched, "target_share": share.copy(),
                "lobe_shares": self.shares.copy(), "reward_task": share.copy(), "reward_control": control,
                "time": np.full(n, DT * self.t), "is_success": share >= 0.5}
        if self.t == SWITCH_AT:  # the next step's target, announced by this observation
            self.goal = np.array([GOALS[1 - GOALS.index(g)] for g in self.goal])
        done = np.full(n, self.t >= STEPS)
        return self._obs(), share + control, np.zeros(n, bool), done, info


def register_fake() -> str:
    if ID not in registry:
        register(id=ID, vector_entry_point=FakeShapeVectorEnv, max_episode_steps=STEPS)
    return ID
