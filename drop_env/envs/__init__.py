"""Gymnasium environments on the drop model, registered on ``import drop_env``:
``drop_env/DropPolygon-v0`` and ``drop_env/DropLocking-v0`` (see docs/ENVIRONMENTS.md)."""
from gymnasium.envs.registration import register, registry

from .locking import DropLockingEnv, DropLockingVectorEnv
from .polygon import DropPolygonEnv, DropPolygonVectorEnv

MAX_EPISODE_STEPS = 200

_IDS = {
    "drop_env/DropPolygon-v0": ("drop_env.envs.polygon:DropPolygonEnv", "drop_env.envs.polygon:DropPolygonVectorEnv"),
    "drop_env/DropLocking-v0": ("drop_env.envs.locking:DropLockingEnv", "drop_env.envs.locking:DropLockingVectorEnv"),
}
for _id, (_entry, _vector) in _IDS.items():
    if _id not in registry:  # importing twice (e.g. reload) must not warn
        register(id=_id, entry_point=_entry, vector_entry_point=_vector, max_episode_steps=MAX_EPISODE_STEPS)

__all__ = ["DropPolygonEnv", "DropPolygonVectorEnv", "DropLockingEnv", "DropLockingVectorEnv", "MAX_EPISODE_STEPS"]
