"""The grid search over constant forcings: every cell of a grid over the action box held
for whole training episodes, all cells on the same episodes, in ONE vector env.

    g = grid_search("drop_env/DropPolygon-v1", na=7, nf=10, episodes=2)
    g.policy                      # the best constant (highest mean return), as a policy
    g.best_for(4)                 # the cell of the best constant for target 4 (goal-conditioned ids)

It serves the best constant forcing (``python -m agents.evaluate --policy best-constant``,
the reference train.py prints against) and the studies' grids with their per-target
oracle constants.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drop_env.checks import integer

from agents.evaluation.rollouts import run_episodes
from agents.policies.basic import ConstantPolicy

# The baselines study's grid (points over a′, over f′) and training episodes per cell: its
# best constant is the reference every learner is read against, train.py's included.
STUDY_GRID = (7, 10)
STUDY_GRID_EPISODES = 2


@dataclass
class GridPolicy:
    """Member i holds ``actions[i]``: a whole grid of constant forcings in one batch."""

    actions: np.ndarray
    name: str = "grid"

    def start(self, n: int, env=None) -> None:
        if n != len(self.actions):
            raise ValueError(f"GridPolicy has {len(self.actions)} actions for {n} members")
        # the env's own mapping says which (a′, f′) each cell is
        self.forcing = env.unwrapped.core.map_actions(self.actions)

    def act(self, obs, info) -> np.ndarray:
        return self.actions


@dataclass(frozen=True)
class Grid:
    """Constant forcings held for whole training episodes: cell c = i·nf + j holds
    ``actions[c]`` ((a′, f′) = ``forcing[c]`` = (``a[i]``, ``f[j]``)) on each of the same m
    episodes, ``episode_returns`` (cells, m). ``goal_scores[g]`` (cells,) is, for each
    lobe count g the env reports shares of, the cell's mean per-step share of g minus its
    control cost: the reward it would earn with g as the target throughout."""

    actions: np.ndarray
    forcing: np.ndarray
    a: np.ndarray
    f: np.ndarray
    episode_returns: np.ndarray
    goal_scores: dict
    goals_seen: tuple[int, ...]

    @property
    def returns(self) -> np.ndarray:
        """The mean return of each cell over its episodes, shaped (len(a), len(f))."""
        return self.episode_returns.mean(axis=1).reshape(len(self.a), len(self.f))

    def best(self) -> int:
        return int(np.argmax(self.episode_returns.mean(axis=1)))

    def best_for(self, goal: int) -> int:
        return int(np.argmax(self.goal_scores[goal]))

    @property
    def best_a(self) -> float:
        return float(self.forcing[self.best(), 0])

    @property
    def best_f(self) -> float:
        return float(self.forcing[self.best(), 1])

    @property
    def best_return(self) -> float:
        return float(self.episode_returns[self.best()].mean())

    @property
    def policy(self) -> ConstantPolicy:
        """The best cell as a policy (``best-constant``)."""
        u = self.actions[self.best()]
        return ConstantPolicy((float(u[0]), float(u[1])), name="best-constant", forcing=(self.best_a, self.best_f))


def grid_search(env_id: str, env_kwargs: dict | None = None, na: int = 9, nf: int = 11, episodes: int = 1,
                seed: int = 0, progress: bool = False) -> Grid:
    """Hold each of na × nf actions spanning the action box on the same ``episodes``
    training episodes (seeds ``seed`` .., far from the test seeds), all na·nf·episodes
    members in ONE vector env."""
    na, nf = integer("na", na, low=1, hint="grid points over a′"), integer("nf", nf, low=1, hint="grid points over f′")
    m = integer("episodes", episodes, low=1, hint="training episodes per cell")
    ua, uf = np.meshgrid(np.linspace(-1, 1, na), np.linspace(-1, 1, nf), indexing="ij")
    cells = np.stack([ua.ravel(), uf.ravel()], axis=-1).astype(np.float32)
    members = np.repeat(cells, m, axis=0)  # member c·m + j: cell c on episode j
    policy = GridPolicy(members, name=f"grid {na}×{nf}")
    ep = run_episodes(env_id, policy, len(members), [seed + j for j in range(m)] * len(cells), env_kwargs, progress,
                      trace=True, sum_keys=("lobe_shares", "reward_control"))
    a_all, f_all = policy.forcing
    forcing = np.stack([a_all, f_all], axis=-1)[::m]
    goal_scores = {}
    if ep.sums and "lobe_shares" in ep.sums:
        per_step = (ep.sums["lobe_shares"] + ep.sums["reward_control"][:, None]) / np.maximum(ep.lengths, 1)[:, None]
        per_cell = per_step.reshape(len(cells), m, -1).mean(axis=1)
        goal_scores = {g: per_cell[:, g - 1] for g in range(1, per_cell.shape[1] + 1)}
    goals = ep.trace["goal"]
    seen = tuple(sorted(int(g) for g in np.unique(goals[goals >= 1])))
    return Grid(cells, forcing, forcing[::nf, 0].copy(), forcing[:nf, 1].copy(), ep.returns.reshape(len(cells), m),
                goal_scores, seen)
