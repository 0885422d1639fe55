"""The v0 study's plan: its ids, baselines and tuning sweep, its knobs, and which sweep
variant it carries on with."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from agents.studies.cache import short

IDS = ("drop_env/DropLocking-v0", "drop_env/DropPolygon-v0")
BASELINES = ("random", "best-constant", "sweep-hold", "sweep-hold-down")
# The tuning sweep: each variant changes one thing of the default block (seed 0 of the
# main runs is the "default" variant).
SWEEP = {
    # the reward of a forcing comes only after the response settles (tens of steps): a
    # longer horizon, and exploration that holds an action for longer, may matter
    "gamma 0.99": {"gamma": 0.99},
    "gSDE exploration": {"use_sde": True, "sde_sample_freq": -1},
    "log_std_init -1": {"policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0}},
}


# PPO's budget per run: the n_timesteps of agents/training/hyperparams.yml, so that every run of
# the comparison is what `python train.py` gives a user.
RESULTS_TIMESTEPS = 40960


@dataclass
class Plan:
    """The v0 study's knobs (the command line's)."""

    seeds: int = 3
    episodes: int = 8
    timesteps: int | None = RESULTS_TIMESTEPS
    sweep: bool = True
    jobs: int = 2
    cache: str = "runs/results"  # a relative path is from the working folder

    @property
    def folder(self) -> Path:
        return Path(self.cache)

    @classmethod
    def from_dict(cls, d: dict) -> "Plan":
        return cls(**d)


def plan_from_args(args) -> Plan:
    from agents.evaluation.env_factory import UserError

    for name in ("seeds", "episodes", "jobs"):
        if getattr(args, name) < 1:
            raise UserError(f"--{name} {getattr(args, name)} must be >= 1")
    return Plan(seeds=args.seeds, episodes=args.episodes, timesteps=args.timesteps, sweep=not args.no_sweep,
                jobs=args.jobs, cache=args.cache)


def add_arguments(p) -> None:
    """The v0 study's own options."""
    from agents.studies.document import NOTES

    p.add_argument("--no-sweep", action="store_true", help="skip the tuning sweep (v0)")
    p.add_argument("--notes", default=str(NOTES), help="a markdown file appended to the report (the discussion, v0)")


def selected_variant(cache: Path, env_id: str) -> str | None:
    """The sweep variant with the highest training return over the last 20 % of steps
    (chosen on training, not on the evaluation episodes); None when the default is best."""
    from agents.training.ppo import read_episodes

    d, sd = cache / short(env_id), cache / "sweep" / short(env_id)
    if not (d / "ppo-s0" / "episodes.csv").exists():
        return None
    scores = {None: late_return(read_episodes(d / "ppo-s0" / "episodes.csv"))}
    for name in SWEEP:
        path = sd / name.replace(" ", "-") / "episodes.csv"
        if path.exists():
            scores[name] = late_return(read_episodes(path))
    return max(scores, key=lambda k: scores[k])


def tuned_dirs(cache: Path, env_id: str, variant: str, seeds: int) -> list[Path]:
    """Seed 0 of the tuned PPO is the sweep's run of the variant; seeds 1.. are new runs."""
    tag = variant.replace(" ", "-")
    return [cache / "sweep" / short(env_id) / tag] + [cache / short(env_id) / f"ppo-tuned-s{s}"
                                                       for s in range(1, seeds)]


def late_return(episodes: list[dict]) -> float:
    if not episodes:
        return float("nan")
    t_max = max(e["timesteps"] for e in episodes)
    late = [e["return"] for e in episodes if e["timesteps"] >= 0.8 * t_max]
    return sum(late) / len(late)
