"""A policy that times its own decisions: what acting costs, beside what it earns."""
from __future__ import annotations

import time

import numpy as np


class TimedPolicy:
    """Wraps a policy (:mod:`agents.policies.protocol`) and adds up the wall time of its
    ``act`` calls and the member decisions they made (a call decides for all n members)."""

    def __init__(self, policy):
        self.policy = policy
        self.name = policy.name
        self.seconds = 0.0
        self.decisions = 0

    def start(self, n: int, env=None) -> None:
        self.policy.start(n, env)

    def act(self, obs, info) -> np.ndarray:
        t0 = time.perf_counter()
        action = self.policy.act(obs, info)
        self.seconds += time.perf_counter() - t0
        self.decisions += len(action)
        return action

    @property
    def seconds_per_decision(self) -> float:
        """Wall seconds per member decision (batched: a call's time over its members)."""
        return self.seconds / self.decisions if self.decisions else float("nan")
