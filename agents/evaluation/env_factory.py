"""Env ids and env keyword arguments as users type them, checked, and the vector env PPO
trains on: the drop ids get the batched SB3 adapter (one kernel call per step for all
members), any other registered id SB3's ``DummyVecEnv``."""
from __future__ import annotations

import json

import gymnasium as gym

import drop_env  # noqa: F401  (registers the drop ids)

DEFAULT_ENV = "drop_env/DropPolygon-v1"


class UserError(ValueError):
    """Bad command-line input: printed as one line, without a traceback."""


def _tuples(value):
    # JSON has lists only; the env dataclasses hold tuples (layers, ranges, edges)
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def plain(value):
    """YAML/JSON-safe: tuples as lists."""
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def parse_env_kwargs(text: str | dict | None) -> dict:
    """``'{"target_ratio": 4}'`` (JSON) or ``'target_ratio=4 a_range=[0,6]'`` (key=value
    pairs, values read as JSON, else kept as strings) as a dict."""
    if text is None or text == "":
        return {}
    if isinstance(text, dict):
        return _tuples(dict(text))
    text = text.strip()
    if text.startswith("{"):
        try:
            value = json.loads(text)
        except json.JSONDecodeError as e:
            raise UserError(f"--env-kwargs {text!r} is not valid JSON ({e.msg}); "
                            "write e.g. '{\"target_ratio\": 4}' or target_ratio=4") from None
        return _tuples(value)
    out = {}
    for pair in _split_pairs(text):
        key, sep, raw = pair.partition("=")
        if not sep or not key.isidentifier():
            raise UserError(f"--env-kwargs: {pair!r} is not key=value; write e.g. target_ratio=4 control_cost=0.1 "
                            "or a JSON object")
        try:
            out[key] = _tuples(json.loads(raw))
        except json.JSONDecodeError:
            out[key] = raw
    return out


def _split_pairs(text: str) -> list[str]:
    """Split on spaces and commas outside brackets, so a_range=[0, 6] stays one pair."""
    pairs, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch in " ," and depth == 0:
            if cur:
                pairs.append(cur)
            cur = ""
        else:
            cur += ch
    return pairs + ([cur] if cur else [])


def drop_ids() -> list[str]:
    return sorted(i for i in gym.registry if i.startswith("drop_env/"))


def check_env_id(env_id: str) -> gym.envs.registration.EnvSpec:
    """The spec of a registered id, or a UserError listing the drop ids."""
    if env_id not in gym.registry:
        raise UserError(f"--env {env_id!r} is not a registered Gymnasium id; use one of {drop_ids()} "
                        "(or any id gymnasium.make accepts)")
    return gym.spec(env_id)


def is_batched(env_id: str) -> bool:
    """Whether the id has a vector entry point (the drop ids: one kernel call per step)."""
    return check_env_id(env_id).vector_entry_point is not None


def episode_steps(env_id: str, env_kwargs: dict | None = None) -> int:
    """The steps of a full episode: the ``max_episode_steps`` given, else the id's limit."""
    steps = (env_kwargs or {}).get("max_episode_steps") or gym.spec(env_id).max_episode_steps
    if not steps:
        raise ValueError(f"{env_id} has no time limit; give max_episode_steps in the env kwargs")
    return int(steps)


def make_vec_env(env_id: str, n_envs: int, seed: int | None, env_kwargs: dict):
    """The SB3 VecEnv of ``n_envs`` members, seeded seed, seed+1, ...; a bad keyword
    argument becomes a UserError naming it."""
    check_env_id(env_id)
    try:
        if is_batched(env_id):
            from drop_env.envs.sb3 import make_sb3_vec_env

            return make_sb3_vec_env(env_id, num_envs=n_envs, seed=seed, **env_kwargs)
        from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

        return sb3_make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    except (TypeError, ValueError) as e:
        raise UserError(f"--env-kwargs {env_kwargs!r} rejected by {env_id}: {e}") from None


def make_eval_env(env_id: str, n: int, env_kwargs: dict):
    """A Gymnasium vector env of ``n`` members for evaluation (batched where possible)."""
    mode = "vector_entry_point" if is_batched(env_id) else "sync"
    try:
        return gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **env_kwargs)
    except (TypeError, ValueError) as e:
        raise UserError(f"--env-kwargs {env_kwargs!r} rejected by {env_id}: {e}") from None
