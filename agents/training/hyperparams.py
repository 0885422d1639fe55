"""PPO hyperparameters of one env id and algorithm, read from a YAML file of blocks.

    cfg = PPOConfig.from_file("agents/training/hyperparams.yml", "drop_env/DropLocking-v0")
    cfg = PPOConfig.from_file("agents/training/hyperparams.yml", "drop_env/DropLocking-v0", algo="recurrent-ppo")
    PPO(cfg.policy, venv, **cfg.ppo_kwargs())

The file follows rl-baselines3-zoo: the PPO blocks are keyed by env id (``default`` serves
ids without a block), so ``python -m rl_zoo3.train -conf agents/training/hyperparams.yml`` reads
them; the RecurrentPPO blocks (sb3-contrib) are keyed ``recurrent-ppo:<env id>`` (and
``recurrent-ppo:default``), keys rl_zoo3 never looks up. Each block holds the algorithm's
keyword arguments plus ``n_envs``, ``n_timesteps``, ``normalize`` and ``env_kwargs``.
"""
from __future__ import annotations

import numbers
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

DEFAULT_FILE = Path(__file__).with_name("hyperparams.yml")
DEFAULT_BLOCK = "default"
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon", "norm_obs_keys")
ALGOS = ("ppo", "recurrent-ppo")
# The policy of each algorithm for a Box observation and for a Dict one (goal-conditioned).
POLICIES = {"ppo": ("MlpPolicy", "MultiInputPolicy"), "recurrent-ppo": ("MlpLstmPolicy", "MultiInputLstmPolicy")}
# Of a Dict observation only this key is normalised: the goals are one-hots, whose
# running mean and variance would turn them into something else.
NORMALISED_DICT_KEYS = ("observation",)


def check_algo(algo: str) -> str:
    if algo not in ALGOS:
        raise ValueError(f"--algo {algo!r} is not one of {list(ALGOS)}")
    return algo


def block_keys(env_id: str, algo: str = "ppo") -> tuple[str, str]:
    """The block of ``env_id`` for ``algo`` and the block it falls back on."""
    check_algo(algo)
    if algo == "ppo":
        return env_id, DEFAULT_BLOCK
    return f"{algo}:{env_id}", f"{algo}:{DEFAULT_BLOCK}"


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
    """What PPO and its vector env are built from (see agents/training/hyperparams.yml)."""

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

    def for_spaces(self, algo: str, observation_space) -> "PPOConfig":
        """The config as ``algo`` runs it on ``observation_space``: the algorithm's Dict
        policy for a Dict observation (MultiInputPolicy, MultiInputLstmPolicy), with only
        its ``observation`` key normalised unless ``norm_obs_keys`` says otherwise; a
        ValueError for a policy that is not the algorithm's."""
        import gymnasium as gym

        box, multi = POLICIES[check_algo(algo)]
        if self.policy not in (box, multi):
            raise ValueError(f"policy={self.policy!r} is not a policy of {algo}; use {box} (or {multi} for a Dict "
                             f"observation: it is picked by itself)")
        if not isinstance(observation_space, gym.spaces.Dict):
            if self.policy == multi:
                raise ValueError(f"policy={multi!r} needs a Dict observation space, not {observation_space}; use {box}")
            return self
        normalize = self.normalize
        if normalize and normalize.get("norm_obs", True) and "norm_obs_keys" not in normalize:
            normalize = {**normalize, "norm_obs_keys": list(NORMALISED_DICT_KEYS)}
        return replace(self, policy=multi, normalize=normalize)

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
    def from_file(cls, path: str | Path, env_id: str, algo: str = "ppo") -> "PPOConfig":
        """The block of ``env_id`` for ``algo`` of the YAML file ``path``, else its
        default block (``default``, ``recurrent-ppo:default``)."""
        import yaml

        own, fallback = block_keys(env_id, algo)

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"--config {str(path)!r} is not a file; give a YAML file like {DEFAULT_FILE}")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as e:
            raise ValueError(f"--config {str(path)!r} is not valid YAML: {e}") from None
        if not isinstance(data, dict):
            raise ValueError(f"--config {str(path)!r} must map env ids to blocks of hyperparameters")
        for key in (own, fallback):
            if key in data:
                return cls.from_dict(data[key], f"block {key!r} of {path}")
        raise ValueError(f"{path} has no block {own!r} and no {fallback!r} block; add one (its blocks: {sorted(data)})")
