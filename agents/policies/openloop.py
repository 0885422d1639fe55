"""Open-loop forcing schedules optimised by CMA-ES (the ``cma`` package).

A schedule is piecewise constant: ``segments`` actions, each held ``segment_steps`` steps
(the episode's length split evenly); for a goal-conditioned env one such schedule per
target, indexed by the time since that target was set (:class:`agents.policies.schedule.SchedulePolicy`):
it knows the current target, nothing of the drop's state. CMA-ES searches the 2 ×
segments (× targets) actions within [-1, 1] (its ``bounds``), starting from a given
schedule (the best constant, or the per-target oracle constant: CMA-ES then looks for
what changing the forcing adds to it) with step size ``sigma0``.

Each generation evaluates its whole population as ONE batched vector env: popsize ×
episodes members, candidate c on the same ``episodes`` training episodes (seeds ``seed``
.., common to all candidates, far from the test seeds), its fitness the mean return. The
result is the best candidate seen on the training episodes (the start included, so the
schedule never scores below it there); it is scored on the test seeds like any policy.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from drop_env.checks import integer

from agents.evaluation.env_factory import episode_steps
from agents.policies.schedule import SchedulePolicy


@dataclass(frozen=True)
class OpenLoopResult:
    policy: SchedulePolicy
    best_return: float  # the mean return of the chosen schedule on the training episodes
    start_return: float  # the same for the start schedule
    history: list  # per generation: best and mean fitness (mean return), and sigma
    evaluations: int  # episodes simulated in all


def optimise(env_id: str, start: SchedulePolicy, segments: int = 8, env_kwargs: dict | None = None,
             popsize: int = 8, episodes: int = 2, generations: int = 10, sigma0: float = 0.3, seed: int = 0,
             progress: bool = False, name: str = "open-loop-cma") -> OpenLoopResult:
    """CMA-ES over a piecewise-constant schedule of ``segments`` segments per target,
    started from ``start`` (a schedule over the same targets; any number of segments:
    its actions are spread over the new ones)."""
    import cma

    from agents.evaluation.rollouts import run_episodes

    segments = integer("segments", segments, low=1, hint="segments per episode, e.g. 8")
    popsize = integer("popsize", popsize, low=2, hint="candidates per generation, e.g. 8")
    episodes = integer("episodes", episodes, low=1, hint="training episodes per candidate, e.g. 2")
    generations = integer("generations", generations, low=0, hint="CMA-ES generations, e.g. 10")
    if not (isinstance(sigma0, (int, float)) and 0 < sigma0 <= 2):
        raise ValueError(f"sigma0={sigma0!r} must lie in (0, 2] (action units)")
    goals = start.goals
    n_goals = max(1, len(goals))
    seg_steps = math.ceil(episode_steps(env_id, env_kwargs) / segments)
    # the start's segments spread over the new ones (a constant start: every segment the same)
    idx = np.minimum((np.arange(segments) * seg_steps) // start.segment_steps, start.table.shape[2] - 1)
    x0 = start.table[0][:, idx].reshape(-1).astype(float)
    seeds = [seed + j for j in range(episodes)]

    def fitness(xs: np.ndarray) -> np.ndarray:
        table = np.clip(np.asarray(xs, np.float32), -1, 1).reshape(len(xs), n_goals, segments, 2)
        pol = SchedulePolicy(table, goals, seg_steps, name=f"{name} population",
                             which=np.repeat(np.arange(len(xs)), episodes))
        ep = run_episodes(env_id, pol, len(xs) * episodes, seeds * len(xs), env_kwargs)
        return ep.returns.reshape(len(xs), episodes).mean(axis=1)

    es = cma.CMAEvolutionStrategy(x0, sigma0, {"popsize": popsize, "bounds": [-1, 1], "seed": seed + 1,
                                               "verbose": -9, "CMA_stds": None})
    start_return = float(fitness(x0[None])[0])
    best_x, best_f = x0.copy(), start_return
    history = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=generations, desc=f"CMA-ES on {env_id} ({popsize} × {episodes} episodes a generation)",
                   unit="gen", file=sys.stderr)
    for _ in range(generations):
        xs = np.asarray(es.ask())
        f = fitness(xs)
        es.tell(list(xs), list(-f))
        i = int(np.argmax(f))
        if f[i] > best_f:
            best_x, best_f = xs[i].copy(), float(f[i])
        history.append({"best": float(f.max()), "mean": float(f.mean()), "sigma": float(es.sigma)})
        if bar is not None:
            bar.update()
            bar.set_postfix(best=f"{best_f:.2f}", refresh=False)
    if bar is not None:
        bar.close()
    table = np.clip(best_x, -1, 1).astype(np.float32).reshape(1, n_goals, segments, 2)
    return OpenLoopResult(SchedulePolicy(table, goals, seg_steps, name=name), best_f, start_return, history,
                          episodes * (1 + popsize * generations))
