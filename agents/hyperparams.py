"""PPO hyperparameters of one env id, read from a YAML file with a block per env id.

    cfg = PPOConfig.from_file("agents/hyperparams.yml", "drop_env/DropLocking-v0")
    PPO(cfg.policy, venv, **cfg.ppo_kwargs())

The file follows rl-baselines3-zoo: top-level keys are env ids (``default`` serves ids
without a block), each block holds PPO's keyword arguments plus ``n_envs``,
``n_timesteps``, ``normalize`` and ``env_kwargs``.
"""
from __future__ import annotations

import numbers
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

DEFAULT_FILE = Path(__file__).with_name("hyperparams.yml")
DEFAULT_BLOCK = "default"
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")


def _positive(name, value, kind=numbers.Real):
    if not (isinstance(value, kind) and not isinstance(value, bool) and value > 0):
        raise ValueError(f"{name}={value!r} must be a positive {'integer' if kind is numbers.Integral else 'number'}")
    return int(value) if kind is numbers.Integral else float(value)


def _fraction(name, value):
    if not (isinstance(value, numbers.Real) and not isinstance(value, bool) and 0 <= value <= 1):
        raise ValueError(f"{name}={value!r} must be a number in [0, 1]")
    return float(value)


@dataclass(frozen=True)
class PPOConfig:
    """What PPO and its vector env are built from (see agents/hyperparams.yml)."""

    policy: str = "MlpPolicy"
    n_envs: int = 16
    n_timesteps: int = 40960
    n_steps: int = 128
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3.0e-4
    gamma: float = 0.95
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    use_sde: bool = False
    sde_sample_freq: int = -1
    policy_kwargs: dict = field(default_factory=dict)
    normalize: dict | bool = False
    env_kwargs: dict = field(default_factory=dict)

    def __post_init__(self):
        # numbers stored as plain int / float (numpy scalars accepted): they go to YAML and SB3
        for name in ("n_envs", "n_timesteps", "n_steps", "batch_size", "n_epochs"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), numbers.Integral))
        for name in ("learning_rate", "clip_range", "max_grad_norm"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("gamma", "gae_lambda"):
            object.__setattr__(self, name, _fraction(name, getattr(self, name)))
        if not (isinstance(self.ent_coef, numbers.Real) and not isinstance(self.ent_coef, bool) and self.ent_coef >= 0):
            raise ValueError(f"ent_coef={self.ent_coef!r} must be a number >= 0")
        if self.batch_size > self.n_steps * self.n_envs:
            raise ValueError(f"batch_size={self.batch_size} exceeds a rollout of n_steps * n_envs = "
                             f"{self.n_steps * self.n_envs}; lower batch_size or raise n_steps")
        if self.normalize is True:
            object.__setattr__(self, "normalize", {"norm_obs": True, "norm_reward": True})
        if isinstance(self.normalize, dict):
            unknown = sorted(set(self.normalize) - set(NORMALIZE_KEYS))
            if unknown:
                raise ValueError(f"normalize has unknown key(s) {unknown}; VecNormalize accepts {list(NORMALIZE_KEYS)}")
        elif self.normalize is not False:
            raise ValueError(f"normalize={self.normalize!r} must be false, true or a mapping of VecNormalize options")
        for name in ("policy_kwargs", "env_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"{name}={getattr(self, name)!r} must be a mapping")

    @property
    def rollout_steps(self) -> int:
        """Env steps per PPO rollout (all members)."""
        return self.n_steps * self.n_envs

    def ppo_kwargs(self) -> dict:
        """The keyword arguments of ``stable_baselines3.PPO`` (all but the policy)."""
        skip = {"policy", "n_envs", "n_timesteps", "normalize", "env_kwargs"}
        return {k: v for k, v in asdict(self).items() if k not in skip}

    def to_dict(self) -> dict:
        return asdict(self)

    def override(self, **changes) -> "PPOConfig":
        """A copy with the given fields changed (None values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    @classmethod
    def from_dict(cls, block: dict, where: str = "the config") -> "PPOConfig":
        if not isinstance(block, dict):
            raise ValueError(f"{where} must be a mapping of hyperparameters, not {block!r}")
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(block) - set(names))
        if unknown:
            raise ValueError(f"{where} has unknown key(s) {unknown}; accepted: {names}")
        return cls(**block)

    @classmethod
    def from_file(cls, path: str | Path, env_id: str) -> "PPOConfig":
        """The block of ``env_id`` (or ``default``) of the YAML file ``path``."""
        import yaml

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"--config {str(path)!r} is not a file; give a YAML file like {DEFAULT_FILE}")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as e:
            raise ValueError(f"--config {str(path)!r} is not valid YAML: {e}") from None
        if not isinstance(data, dict):
            raise ValueError(f"--config {str(path)!r} must map env ids to blocks of hyperparameters")
        if env_id in data:
            return cls.from_dict(data[env_id], f"block {env_id!r} of {path}")
        if DEFAULT_BLOCK in data:
            return cls.from_dict(data[DEFAULT_BLOCK], f"block {DEFAULT_BLOCK!r} of {path}")
        raise ValueError(f"{path} has no block for {env_id!r} and no {DEFAULT_BLOCK!r} block; "
                         f"add one (its blocks: {sorted(data)})")
