"""The v1 study's plan: its knobs as the command line gives them, recorded in every JSON
it writes, and what each cached result depends on."""
from __future__ import annotations

import argparse
import json
import shlex
from dataclasses import dataclass, field
from pathlib import Path

from agents.evaluation.env_factory import UserError, parse_env_kwargs
from agents.policies.grid import STUDY_GRID, STUDY_GRID_EPISODES
from agents.studies.cache import short

IDS = ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1")
LEARNERS = ("ppo", "recurrent-ppo")
QUENCH_PATIENCE = (25, 50, 100)  # the quench controller's patience candidates (steps)
QUENCH_EPISODES = 4  # training episodes that choose among them


@dataclass
class Plan:
    """The study's knobs (the command line's), recorded in every JSON."""

    ids: tuple[str, ...] = IDS
    seeds: int = 5
    episodes: int = 8
    timesteps: int = 40960
    jobs: int = 2
    learners: tuple[str, ...] = LEARNERS
    grid: tuple[int, int] = STUDY_GRID
    grid_episodes: int = STUDY_GRID_EPISODES
    segments: int = 8
    cma_popsize: int = 12
    cma_episodes: int = 2
    cma_generations: int = 15
    # the step size in action units: the tongues are narrow (a step of 0.3 from the best
    # constant loses most of its return), so CMA-ES searches close to its start
    cma_sigma: float = 0.05
    env_kwargs: dict = field(default_factory=dict)
    cache: str = "runs/results/v1"  # a relative path is from the working folder
    timesteps_recurrent: int | None = None  # RecurrentPPO's budget per run (None: timesteps)

    def budget(self, algo: str) -> int:
        """Env steps per training run of ``algo``."""
        return self.timesteps_recurrent or self.timesteps if algo == "recurrent-ppo" else self.timesteps

    def argv(self) -> list[str]:
        """The command-line arguments that give this plan."""
        return ["--set", "v1", "--ids", *self.ids, "--seeds", str(self.seeds), "--episodes", str(self.episodes),
                "--timesteps", str(self.timesteps), "--jobs", str(self.jobs), "--learners", *self.learners,
                "--grid", f"{self.grid[0]}x{self.grid[1]}", "--grid-episodes", str(self.grid_episodes),
                "--segments", str(self.segments), "--cma-popsize", str(self.cma_popsize),
                "--cma-episodes", str(self.cma_episodes), "--cma-generations", str(self.cma_generations),
                "--cma-sigma", str(self.cma_sigma),
                "--env-kwargs", json.dumps(self.env_kwargs), "--cache", self.cache,
                "--timesteps-recurrent", str(self.timesteps_recurrent or 0)]

    @property
    def folder(self) -> Path:
        return Path(self.cache)

    def command(self) -> str:
        return "python -m agents.results " + " ".join(shlex.quote(a) for a in self.argv())

    @classmethod
    def from_dict(cls, d: dict) -> "Plan":
        """The plan of :func:`dataclasses.asdict` (JSON's lists back to tuples)."""
        from agents.evaluation.env_factory import parse_env_kwargs

        return cls(**{**d, "ids": tuple(d["ids"]), "learners": tuple(d["learners"]), "grid": tuple(d["grid"]),
                      "env_kwargs": parse_env_kwargs(d["env_kwargs"])})


def run_dir(plan: Plan, env_id: str, algo: str, seed: int) -> Path:
    return plan.folder / short(env_id) / f"{algo}-s{seed}"


def baseline_keys(plan: Plan) -> dict[str, dict]:
    """The knobs each baseline result depends on: ``grid`` (the grid search), ``test``
    (a test evaluation), ``cma`` (the CMA-ES search), ``cma-test`` (its evaluation)."""
    grid = {"grid": list(plan.grid), "grid_episodes": plan.grid_episodes, "env_kwargs": plan.env_kwargs}
    test = {**grid, "seeds": plan.seeds, "episodes": plan.episodes}
    cma = {**grid, "segments": plan.segments, "cma_popsize": plan.cma_popsize, "cma_episodes": plan.cma_episodes,
           "cma_generations": plan.cma_generations, "cma_sigma": plan.cma_sigma}
    return {"grid": grid, "test": test, "cma": cma, "cma-test": {**cma, **test},
            "quench": {**test, "patience": list(QUENCH_PATIENCE), "quench_episodes": QUENCH_EPISODES}}


def plan_from_args(args) -> Plan:
    try:
        na, nf = (int(v) for v in args.grid.lower().split("x"))
    except ValueError:
        raise UserError(f"--grid {args.grid!r}: write NAxNF, e.g. 7x10") from None
    for name in ("seeds", "episodes", "timesteps", "jobs", "grid_episodes", "segments", "cma_popsize",
                 "cma_episodes"):
        if getattr(args, name) < 1:
            raise UserError(f"--{name.replace('_', '-')} {getattr(args, name)} must be >= 1")
    unknown = set(args.learners) - set(LEARNERS)
    if unknown:
        raise UserError(f"--learners {sorted(unknown)}: choose from {LEARNERS}")
    if args.timesteps_recurrent < 0:
        raise UserError(f"--timesteps-recurrent {args.timesteps_recurrent} must be >= 0 (0: as --timesteps)")
    if not 0 < args.cma_sigma <= 2:
        raise UserError(f"--cma-sigma {args.cma_sigma} must lie in (0, 2] (action units)")
    return Plan(ids=tuple(args.ids), seeds=args.seeds, episodes=args.episodes, timesteps=args.timesteps,
                jobs=args.jobs, learners=tuple(args.learners), grid=(na, nf), grid_episodes=args.grid_episodes,
                segments=args.segments, cma_popsize=args.cma_popsize, cma_episodes=args.cma_episodes,
                cma_generations=args.cma_generations, cma_sigma=args.cma_sigma,
                env_kwargs=parse_env_kwargs(args.env_kwargs), cache=_relative(Path(args.cache)),
                timesteps_recurrent=args.timesteps_recurrent or None)


def _relative(path: Path) -> str:
    """The cache as the command should name it: relative to the working folder when inside it."""
    path, here = path.resolve(), Path.cwd().resolve()
    return str(path.relative_to(here)) if path.is_relative_to(here) else str(path)


def add_arguments(p: argparse.ArgumentParser) -> None:
    plan = Plan()
    p.add_argument("--ids", nargs="+", default=list(IDS), help="env ids of the v1 study")
    p.add_argument("--learners", nargs="+", default=list(LEARNERS), help="ppo and/or recurrent-ppo")
    p.add_argument("--jobs", type=int, default=plan.jobs, help="tasks (processes) at once")
    p.add_argument("--timesteps-recurrent", type=int, default=plan.timesteps_recurrent or 0,
                   help="RecurrentPPO's env steps per run (default 0: as --timesteps)")
    p.add_argument("--grid", default="x".join(map(str, plan.grid)), help="NAxNF constant forcings")
    p.add_argument("--grid-episodes", type=int, default=plan.grid_episodes, help="training episodes per grid cell")
    p.add_argument("--segments", type=int, default=plan.segments, help="segments of an open-loop schedule")
    p.add_argument("--cma-popsize", type=int, default=plan.cma_popsize, help="CMA-ES population")
    p.add_argument("--cma-episodes", type=int, default=plan.cma_episodes, help="training episodes per candidate")
    p.add_argument("--cma-generations", type=int, default=plan.cma_generations, help="CMA-ES generations")
    p.add_argument("--cma-sigma", type=float, default=plan.cma_sigma, help="CMA-ES initial step (action units)")
    p.add_argument("--env-kwargs", default="", help="env keyword arguments for every id (JSON or key=value)")
    p.add_argument("--estimate", action="store_true", help="measure steps/s and print the plan's wall time")
    p.add_argument("--baselines-only", action="store_true", help="run the baselines' tasks only (no training)")
    p.add_argument("--data", default=None, help="folder of the per-id JSONs (default OUT/data/baselines)")
