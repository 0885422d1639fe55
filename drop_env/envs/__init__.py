"""Gymnasium environments on the drop model, registered on ``import drop_env``:
``drop_env/DropPolygon-v0``, ``drop_env/DropLocking-v0``; on the v1 configuration
(:mod:`drop_env.envs.v1`), ``drop_env/DropPolygon-v1``, ``drop_env/DropLocking-v1`` and
``drop_env/DropShape-v1``; on the v2 configuration (:mod:`drop_env.envs.v2`),
``drop_env/DropPolygon-v2``, ``drop_env/DropLocking-v2`` and ``drop_env/DropShape-v2``
(see docs/ENVIRONMENTS.md)."""
from gymnasium.envs.registration import register, registry

from . import v1, v2
from .locking import (DropLockingEnv, DropLockingV1Env, DropLockingV1VectorEnv, DropLockingV2Env,
                      DropLockingV2VectorEnv, DropLockingVectorEnv)
from .polygon import (DropPolygonEnv, DropPolygonV1Env, DropPolygonV1VectorEnv, DropPolygonV2Env,
                      DropPolygonV2VectorEnv, DropPolygonVectorEnv)
from .shape import DropShapeEnv, DropShapeV2Env, DropShapeV2VectorEnv, DropShapeVectorEnv
from .v1 import REACHABLE_LOBES, REACHABLE_RATIOS

MAX_EPISODE_STEPS = 200  # v0's

_IDS = {
    # id: (entry point, vector entry point, max_episode_steps)
    "drop_env/DropPolygon-v0": ("drop_env.envs.polygon:DropPolygonEnv", "drop_env.envs.polygon:DropPolygonVectorEnv",
                                MAX_EPISODE_STEPS),
    "drop_env/DropLocking-v0": ("drop_env.envs.locking:DropLockingEnv", "drop_env.envs.locking:DropLockingVectorEnv",
                                MAX_EPISODE_STEPS),
    "drop_env/DropPolygon-v1": ("drop_env.envs.polygon:DropPolygonV1Env",
                                "drop_env.envs.polygon:DropPolygonV1VectorEnv", v1.MAX_EPISODE_STEPS["polygon"]),
    "drop_env/DropLocking-v1": ("drop_env.envs.locking:DropLockingV1Env",
                                "drop_env.envs.locking:DropLockingV1VectorEnv", v1.MAX_EPISODE_STEPS["locking"]),
    "drop_env/DropShape-v1": ("drop_env.envs.shape:DropShapeEnv", "drop_env.envs.shape:DropShapeVectorEnv",
                              v1.MAX_EPISODE_STEPS["shape"]),
    "drop_env/DropPolygon-v2": ("drop_env.envs.polygon:DropPolygonV2Env",
                                "drop_env.envs.polygon:DropPolygonV2VectorEnv", v2.MAX_EPISODE_STEPS["polygon"]),
    "drop_env/DropLocking-v2": ("drop_env.envs.locking:DropLockingV2Env",
                                "drop_env.envs.locking:DropLockingV2VectorEnv", v2.MAX_EPISODE_STEPS["locking"]),
    "drop_env/DropShape-v2": ("drop_env.envs.shape:DropShapeV2Env", "drop_env.envs.shape:DropShapeV2VectorEnv",
                              v2.MAX_EPISODE_STEPS["shape"]),
}
# reward_threshold: the best constant forcing's mean return on the test episodes, so that
# "solved" means "beats open loop"; the numbers are docs/data/scores/<id>.json's
# (python -m agents.studies.scores), held equal to them by tests/test_scores.py.
REWARD_THRESHOLDS = {
    "drop_env/DropPolygon-v1": 73.0974814936597,
    "drop_env/DropLocking-v1": 125.5373089442821,
    "drop_env/DropShape-v1": 66.64933023494383,
    "drop_env/DropPolygon-v2": 60.567449370215975,
    "drop_env/DropLocking-v2": 81.99649820444174,
    "drop_env/DropShape-v2": 170.27319653267887,
}
for _id, (_entry, _vector, _steps) in _IDS.items():
    if _id not in registry:  # importing twice (e.g. reload) must not warn
        register(id=_id, entry_point=_entry, vector_entry_point=_vector, max_episode_steps=_steps,
                 reward_threshold=REWARD_THRESHOLDS.get(_id))

__all__ = ["DropPolygonEnv", "DropPolygonVectorEnv", "DropLockingEnv", "DropLockingVectorEnv",
           "DropPolygonV1Env", "DropPolygonV1VectorEnv", "DropLockingV1Env", "DropLockingV1VectorEnv",
           "DropShapeEnv", "DropShapeVectorEnv", "DropPolygonV2Env", "DropPolygonV2VectorEnv", "DropLockingV2Env",
           "DropLockingV2VectorEnv", "DropShapeV2Env", "DropShapeV2VectorEnv", "REACHABLE_LOBES", "REACHABLE_RATIOS",
           "MAX_EPISODE_STEPS"]
