"""Gymnasium environments on the drop model, registered on ``import drop_env``:
``drop_env/DropPolygon-v0``, ``drop_env/DropLocking-v0`` and, on the v1 configuration
(:mod:`drop_env.envs.v1`), ``drop_env/DropPolygon-v1``, ``drop_env/DropLocking-v1`` and
``drop_env/DropShape-v1`` (see docs/ENVIRONMENTS.md)."""
from gymnasium.envs.registration import register, registry

from . import v1
from .locking import DropLockingEnv, DropLockingV1Env, DropLockingV1VectorEnv, DropLockingVectorEnv
from .polygon import DropPolygonEnv, DropPolygonV1Env, DropPolygonV1VectorEnv, DropPolygonVectorEnv
from .shape import DropShapeEnv, DropShapeVectorEnv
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
}
for _id, (_entry, _vector, _steps) in _IDS.items():
    if _id not in registry:  # importing twice (e.g. reload) must not warn
        register(id=_id, entry_point=_entry, vector_entry_point=_vector, max_episode_steps=_steps)

__all__ = ["DropPolygonEnv", "DropPolygonVectorEnv", "DropLockingEnv", "DropLockingVectorEnv",
           "DropPolygonV1Env", "DropPolygonV1VectorEnv", "DropLockingV1Env", "DropLockingV1VectorEnv",
           "DropShapeEnv", "DropShapeVectorEnv", "REACHABLE_LOBES", "REACHABLE_RATIOS", "MAX_EPISODE_STEPS"]
