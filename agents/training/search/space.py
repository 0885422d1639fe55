"""The search space of the hyperparameter search, one definition for both executors.

A space maps a hyperparameter to its distribution: ``{loguniform: [lo, hi]}``,
``{uniform: [lo, hi]}`` or ``{choice: [a, b, ...]}`` (the same in a ``--space`` YAML
file). A name is a field of the hyperparameter block (:class:`PPOConfig`, but
``n_timesteps`` and ``env_kwargs``) or one of ``POLICY_KWARGS``, which go into the
block's ``policy_kwargs``. A draw is one value per name; :func:`block` puts it into the
env's block, the block a trial trains with.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from agents.evaluation.env_factory import UserError
from agents.training.hyperparams import PPOConfig

DISTRIBUTIONS = ("loguniform", "uniform", "choice")
POLICY_KWARGS = ("log_std_init", "lstm_hidden_size")  # names that go into policy_kwargs
FIXED = ("n_timesteps", "env_kwargs")  # the budget is the search's, the env the block's
# The step size, the horizon, the entropy bonus, the clipping, the initial exploration
# width, and for RecurrentPPO the LSTM's width.
COMMON = {
    "learning_rate": {"loguniform": [1.0e-4, 3.0e-3]},
    "gamma": {"choice": [0.9, 0.95, 0.98, 0.99]},
    "ent_coef": {"choice": [0.0, 1.0e-3, 1.0e-2]},
    "clip_range": {"choice": [0.1, 0.2, 0.3]},
    "log_std_init": {"uniform": [-2.0, 0.0]},
}
SPACES = {"ppo": COMMON, "recurrent-ppo": {**COMMON, "lstm_hidden_size": {"choice": [16, 32, 64]}}}


def names() -> list[str]:
    """The names a space may hold."""
    return sorted(set(PPOConfig.__dataclass_fields__) - set(FIXED) | set(POLICY_KWARGS))


def read_space(path: str | None, algo: str = "ppo") -> dict:
    """The search space: ``SPACES[algo]``, or the YAML file ``path``, checked."""
    if path is None:
        return SPACES[algo]
    try:
        space = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise UserError(f"--space {path!r}: {e}") from None
    if not isinstance(space, dict) or not space:
        raise UserError(f"--space {path!r} must map hyperparameters to distributions, e.g. "
                        "learning_rate: {loguniform: [1.0e-4, 1.0e-3]}")
    for name, dist in space.items():
        if name not in names():
            raise UserError(f"--space: {name!r} is not a PPO hyperparameter of agents/training/hyperparams.yml "
                            f"(accepted: {names()})")
        if not (isinstance(dist, dict) and len(dist) == 1 and next(iter(dist)) in DISTRIBUTIONS):
            raise UserError(f"--space: {name}: {dist!r} must be one of {{loguniform: [lo, hi]}}, "
                            "{uniform: [lo, hi]}, {choice: [a, b, ...]}")
        kind, values = next(iter(dist.items()))
        ok = isinstance(values, list) and (len(values) >= 1 if kind == "choice" else len(values) == 2)
        if not ok or (kind != "choice" and not all(isinstance(v, (int, float)) for v in values)):
            raise UserError(f"--space: {name}: {kind} takes {'a list of values' if kind == 'choice' else '[lo, hi]'}, "
                            f"not {values!r}")
    return space


def block(base: PPOConfig, draw: dict) -> dict:
    """The hyperparameter block of a draw: ``base`` with the drawn values put in."""
    plain = {k: v for k, v in draw.items() if k not in POLICY_KWARGS}
    policy_kwargs = {**base.policy_kwargs, **{k: v for k, v in draw.items() if k in POLICY_KWARGS}}
    return base.override(policy_kwargs=policy_kwargs, **plain).to_dict()


def check_space(base: PPOConfig, space: dict) -> None:
    """Every value of ``space`` (each choice, each end of a range) must make a valid block
    with the rest of ``base``: a bad one is a message now, not a failed trial later."""
    for name, dist in space.items():
        for kind, values in dist.items():
            for v in values:
                try:
                    block(base, {name: v})
                except (TypeError, ValueError) as e:
                    raise UserError(f"--space: {name} = {v!r} ({kind}) does not fit the env's block: {e}") from None
