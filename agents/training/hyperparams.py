"""Hyperparameters of one env id and algorithm, read from a YAML file of blocks.

    cfg = PPOConfig.from_file("agents/training/hyperparams.yml", "drop_env/DropLocking-v0")
    cfg = PPOConfig.from_file("agents/training/hyperparams.yml", "drop_env/DropLocking-v0", algo="recurrent-ppo")
    PPO(cfg.policy, venv, **cfg.ppo_kwargs())
    cfg = config_class("sac").from_file("agents/training/hyperparams.yml", "drop_env/DropShape-v1", algo="sac")

The file follows rl-baselines3-zoo: the PPO blocks are keyed by env id (``default`` serves
ids without a block), so ``python -m rl_zoo3.train -conf agents/training/hyperparams.yml`` reads
them; the RecurrentPPO blocks (sb3-contrib) are keyed ``recurrent-ppo:<env id>`` (and
``recurrent-ppo:default``), keys rl_zoo3 never looks up; SAC's and TQC's likewise
``sac:<env id>`` and ``tqc:<env id>`` (:class:`OffPolicyConfig`, which adds ``her``: the
options of SB3's HerReplayBuffer on a goal-conditioned env). Each block holds the
algorithm's keyword arguments plus ``n_envs``, ``n_timesteps``, ``normalize`` and ``env_kwargs``.
"""
from __future__ import annotations

import numbers
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

DEFAULT_FILE = Path(__file__).with_name("hyperparams.yml")
DEFAULT_BLOCK = "default"
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon", "norm_obs_keys")
ON_POLICY = ("ppo", "recurrent-ppo")
OFF_POLICY = ("sac", "tqc")  # SB3's SAC and sb3-contrib's TQC, replay buffers (HER on goal envs)
ALGOS = ON_POLICY + OFF_POLICY
# The policy of each algorithm for a Box observation and for a Dict one (goal-conditioned).
POLICIES = {"ppo": ("MlpPolicy", "MultiInputPolicy"), "recurrent-ppo": ("MlpLstmPolicy", "MultiInputLstmPolicy"),
            "sac": ("MlpPolicy", "MultiInputPolicy"), "tqc": ("MlpPolicy", "MultiInputPolicy")}
# What a goal-conditioned (Dict) observation holds besides ``observation``: HER relabels with these.
GOAL_KEYS = ("achieved_goal", "desired_goal")
# HerReplayBuffer's options where a block says ``her: true``. copy_info_dict keeps each
# step's info, from which compute_reward takes the control cost and the penalty: without
# it a relabelled transition's reward would leave them out.
HER_DEFAULTS = {"n_sampled_goal": 4, "goal_selection_strategy": "future", "copy_info_dict": True}
HER_KEYS = ("n_sampled_goal", "goal_selection_strategy", "copy_info_dict")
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
    if algo == "ppo":  # rl_zoo3's keys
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


class _Block:
    """Reading, checking and copying a block: shared by the configs of every algorithm."""

    def override(self, **changes):
        """A copy with the given fields changed (None values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def rollout_steps(self) -> int:
        """Env steps (all members) from one update to the next: where checkpoints and
        validations are taken."""
        raise NotImplementedError

    @classmethod
    def from_dict(cls, block: dict, where: str = "the config"):
        if not isinstance(block, dict):
            raise ValueError(f"{where} must be a mapping of hyperparameters, not {block!r}")
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(block) - set(names))
        if unknown:
            raise ValueError(f"{where} has unknown key(s) {unknown}; accepted: {names}")
        return cls(**block)

    @classmethod
    def from_file(cls, path: str | Path, env_id: str, algo: str = "ppo"):
        """The block of ``env_id`` for ``algo`` of the YAML file ``path``, else its
        default block (``default``, ``recurrent-ppo:default``, ``sac:default``, ...)."""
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


def _check_normalize(normalize):
    """``normalize`` as VecNormalize's options (True: observations and rewards), or False."""
    if normalize is True:
        return {"norm_obs": True, "norm_reward": True}
    if isinstance(normalize, dict):
        unknown = sorted(set(normalize) - set(NORMALIZE_KEYS))
        if unknown:
            raise ValueError(f"normalize has unknown key(s) {unknown}; VecNormalize accepts {list(NORMALIZE_KEYS)}")
        return normalize
    if normalize is not False:
        raise ValueError(f"normalize={normalize!r} must be false, true or a mapping of VecNormalize options")
    return normalize


def _check_env_and_policy(cfg) -> None:
    """What every algorithm's block shares: its ``normalize`` options (made VecNormalize's),
    and ``policy_kwargs`` and ``env_kwargs`` mappings."""
    object.__setattr__(cfg, "normalize", _check_normalize(cfg.normalize))
    for name in ("policy_kwargs", "env_kwargs"):
        if not isinstance(getattr(cfg, name), dict):
            raise ValueError(f"{name}={getattr(cfg, name)!r} must be a mapping")


def _dict_policy(cfg, algo: str, observation_space):
    """``cfg`` as ``algo`` runs it on ``observation_space``: the algorithm's Dict policy
    for a Dict observation, with only its ``observation`` key normalised unless
    ``norm_obs_keys`` says otherwise; a ValueError for a policy that is not the algorithm's."""
    import gymnasium as gym

    box, multi = POLICIES[check_algo(algo)]
    if cfg.policy not in (box, multi):
        raise ValueError(f"policy={cfg.policy!r} is not a policy of {algo}; use {box} (or {multi} for a Dict "
                         f"observation: it is picked by itself)")
    if not isinstance(observation_space, gym.spaces.Dict):
        if cfg.policy == multi:
            raise ValueError(f"policy={multi!r} needs a Dict observation space, not {observation_space}; use {box}")
        return cfg
    normalize = cfg.normalize
    if normalize and normalize.get("norm_obs", True) and "norm_obs_keys" not in normalize:
        normalize = {**normalize, "norm_obs_keys": list(NORMALISED_DICT_KEYS)}
    return replace(cfg, policy=multi, normalize=normalize)


@dataclass(frozen=True)
class PPOConfig(_Block):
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
    # env steps each draw of the Gaussian's exploration noise is held (1: a fresh draw every
    # step, as SB3 samples; agents.training.held_noise)
    noise_hold: int = 1
    policy_kwargs: dict = field(default_factory=dict)
    normalize: dict | bool = False
    env_kwargs: dict = field(default_factory=dict)

    def __post_init__(self):
        # numbers stored as plain int / float (numpy scalars accepted): they go to YAML and SB3
        for name in ("n_envs", "n_timesteps", "n_steps", "batch_size", "n_epochs", "noise_hold"):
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
        if self.noise_hold > 1 and self.use_sde:
            raise ValueError(f"noise_hold={self.noise_hold} holds the Gaussian's noise, and use_sde replaces it with "
                             "gSDE's; choose one")
        _check_env_and_policy(self)

    @property
    def rollout_steps(self) -> int:
        """Env steps per PPO rollout (all members)."""
        return self.n_steps * self.n_envs

    def ppo_kwargs(self) -> dict:
        """The keyword arguments of ``stable_baselines3.PPO`` (all but the policy)."""
        skip = {"policy", "n_envs", "n_timesteps", "normalize", "env_kwargs", "noise_hold"}
        return {k: v for k, v in asdict(self).items() if k not in skip}

    def algo_kwargs(self, algo: str = "ppo", observation_space=None) -> dict:
        """The keyword arguments of ``algo`` (PPO's and RecurrentPPO's are the same)."""
        return self.ppo_kwargs()

    def for_spaces(self, algo: str, observation_space) -> "PPOConfig":
        """The config as ``algo`` runs it on ``observation_space``: the algorithm's Dict
        policy for a Dict observation (MultiInputPolicy, MultiInputLstmPolicy), with only
        its ``observation`` key normalised unless ``norm_obs_keys`` says otherwise; a
        ValueError for a policy that is not the algorithm's."""
        if check_algo(algo) not in ON_POLICY:
            raise ValueError(f"a PPO block cannot run {algo}; give a {algo}: block")
        return _dict_policy(self, algo, observation_space)


@dataclass(frozen=True)
class OffPolicyConfig(_Block):
    """What SAC (stable-baselines3) or TQC (sb3-contrib), their replay buffer and their
    vector env are built from (the ``sac:`` and ``tqc:`` blocks of hyperparams.yml).

    ``her``: on a goal-conditioned env (a Dict observation with ``achieved_goal`` and
    ``desired_goal``) the replay buffer is SB3's HerReplayBuffer with these options
    (``true``: :data:`HER_DEFAULTS`; ``false``: a plain Dict replay buffer); elsewhere it
    has no goals to relabel and is ignored. ``train_freq`` env steps per member, then
    ``gradient_steps`` updates (-1: as many as env steps were collected, all members)."""

    policy: str = "MlpPolicy"
    n_envs: int = 8
    n_timesteps: int = 40960
    learning_rate: float = 3.0e-4
    buffer_size: int = 40960
    learning_starts: int = 1200
    batch_size: int = 256
    tau: float = 0.02
    gamma: float = 0.95
    train_freq: int = 1
    gradient_steps: int = 2
    ent_coef: str | float = "auto"
    target_entropy: str | float = "auto"
    use_sde: bool = False
    sde_sample_freq: int = -1
    top_quantiles_to_drop_per_net: int | None = None  # TQC's (default 2 there); not SAC's
    policy_kwargs: dict = field(default_factory=dict)
    her: dict | bool = True
    normalize: dict | bool = False
    env_kwargs: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("n_envs", "n_timesteps", "buffer_size", "batch_size", "train_freq"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), numbers.Integral))
        if not (isinstance(self.learning_starts, numbers.Integral) and not isinstance(self.learning_starts, bool)
                and self.learning_starts >= 0):
            raise ValueError(f"learning_starts={self.learning_starts!r} must be an integer >= 0")
        object.__setattr__(self, "learning_starts", int(self.learning_starts))
        g = self.gradient_steps
        if not (isinstance(g, numbers.Integral) and not isinstance(g, bool) and (g >= 1 or g == -1)):
            raise ValueError(f"gradient_steps={g!r} must be an integer >= 1, or -1 (as many as env steps collected)")
        object.__setattr__(self, "gradient_steps", int(g))
        object.__setattr__(self, "learning_rate", _positive("learning_rate", self.learning_rate))
        for name in ("gamma", "tau"):
            object.__setattr__(self, name, _fraction(name, getattr(self, name)))
        for name in ("ent_coef", "target_entropy"):
            v = getattr(self, name)
            ok = (isinstance(v, str) and (v == "auto" or v.startswith("auto_"))) if name == "ent_coef" else v == "auto"
            if not (ok or isinstance(v, numbers.Real) and not isinstance(v, bool)
                    and (name == "target_entropy" or v > 0)):
                raise ValueError(f"{name}={v!r} must be 'auto'{', auto_<start>' if name == 'ent_coef' else ''} "
                                 f"or a {'positive ' if name == 'ent_coef' else ''}number")
        q = self.top_quantiles_to_drop_per_net
        if q is not None and not (isinstance(q, numbers.Integral) and not isinstance(q, bool) and q >= 0):
            raise ValueError(f"top_quantiles_to_drop_per_net={q!r} must be an integer >= 0")
        if self.her is True:
            object.__setattr__(self, "her", dict(HER_DEFAULTS))
        elif isinstance(self.her, dict):
            unknown = sorted(set(self.her) - set(HER_KEYS))
            if unknown:
                raise ValueError(f"her has unknown key(s) {unknown}; HerReplayBuffer takes {list(HER_KEYS)}")
            object.__setattr__(self, "her", {**HER_DEFAULTS, **self.her})
        elif self.her is not False:
            raise ValueError(f"her={self.her!r} must be true, false or a mapping of HerReplayBuffer options")
        _check_env_and_policy(self)

    @property
    def rollout_steps(self) -> int:
        return self.train_freq * self.n_envs

    def uses_her(self, observation_space) -> bool:
        import gymnasium as gym

        return bool(self.her) and isinstance(observation_space, gym.spaces.Dict) \
            and all(k in observation_space.spaces for k in GOAL_KEYS)

    def algo_kwargs(self, algo: str = "sac", observation_space=None) -> dict:
        """The keyword arguments of ``SAC`` or ``TQC`` (all but the policy), the replay
        buffer HerReplayBuffer where :meth:`uses_her`."""
        skip = {"policy", "n_envs", "n_timesteps", "normalize", "env_kwargs", "her", "top_quantiles_to_drop_per_net"}
        out = {k: v for k, v in asdict(self).items() if k not in skip}
        if algo == "tqc" and self.top_quantiles_to_drop_per_net is not None:
            out["top_quantiles_to_drop_per_net"] = self.top_quantiles_to_drop_per_net
        if observation_space is not None and self.uses_her(observation_space):
            from stable_baselines3 import HerReplayBuffer

            out.update(replay_buffer_class=HerReplayBuffer, replay_buffer_kwargs=dict(self.her))
        return out

    def for_spaces(self, algo: str, observation_space) -> "OffPolicyConfig":
        """As :meth:`PPOConfig.for_spaces`; a ValueError for an on-policy algorithm or for
        TQC's quantile option in a SAC block."""
        if check_algo(algo) not in OFF_POLICY:
            raise ValueError(f"a {'/'.join(OFF_POLICY)} block cannot run {algo}; give a PPO block")
        if algo == "sac" and self.top_quantiles_to_drop_per_net is not None:
            raise ValueError("top_quantiles_to_drop_per_net is TQC's; remove it from the sac block")
        return _dict_policy(self, algo, observation_space)

    def check_episodes(self, observation_space, episode_steps: int | None) -> None:
        """HER samples finished episodes only, and the members' first episodes end together
        at ``n_envs * episode_steps`` env steps: updates starting earlier would fail."""
        if episode_steps and self.uses_her(observation_space) and self.learning_starts < self.n_envs * episode_steps:
            raise ValueError(f"learning_starts={self.learning_starts} is below n_envs * max_episode_steps = "
                             f"{self.n_envs} * {episode_steps}: HER samples only finished episodes, the first of "
                             f"which end there; give learning_starts >= {self.n_envs * episode_steps}")


def config_class(algo: str) -> type:
    """The config of ``algo``'s blocks: :class:`PPOConfig` or :class:`OffPolicyConfig`."""
    return OffPolicyConfig if check_algo(algo) in OFF_POLICY else PPOConfig
