"""The task's own scalars in a drop env's info, by name: what the evaluation, training's
logs and the validation read besides the return."""
from __future__ import annotations

# The env's task score, by the first of these keys its info holds: the goal-conditioned
# share of the current target (DropShape), the lock score, the polygon share; every drop
# env also reports its score as reward_task, which serves any other.
SCORE_KEYS = ("target_share", "lock_score", "polygon_share", "reward_task")
# Per-step scalars logged beside the task score where the info has them.
INFO_SCALARS = ("dominant_lobes", "measured_ratio")


def score_key(info: dict) -> str | None:
    return next((k for k in SCORE_KEYS if k in info), None)
