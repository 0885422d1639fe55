"""The task's own scalars in a drop env's info, by name: what training logs and
validation scores besides the return."""
from __future__ import annotations

# The env's task score, by the first of these keys its info holds (reward_task, what
# every drop env reports, otherwise): polygon share, lock score, target share (Shape).
TASK_SCORE_KEYS = ("polygon_share", "lock_score", "target_share", "reward_task")
# Per-step scalars logged beside the task score where the info has them.
INFO_SCALARS = ("dominant_lobes", "measured_ratio")


def task_score_key(info: dict) -> str | None:
    return next((k for k in TASK_SCORE_KEYS if k in info), None)
