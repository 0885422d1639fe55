"""A sampling planner: the cross-entropy method over piecewise-constant (a′, f′) schedules,
rolled out on exact clones of the controlled env.

Every ``every``-th step, for all members of the controlled vector env at once, the
planner snapshots them (``env.snapshot``), restores each into ``batch`` members of a
planning env (same id and keyword arguments, built once at ``start``), and rolls
``batch`` candidate schedules ``horizon`` steps forward, one batched kernel call per
step for all members' candidates. A schedule holds one action per piece of ``every``
steps; its score is the env's own reward summed over the horizon (a candidate that
blows up keeps its penalty and earns nothing after it; steps past the controlled
episode's time limit do not count). The method samples around a mean, keeps the best
``elite`` fraction, refits mean and spread and repeats ``iterations`` times; the best
schedule seen is applied for its first piece, and the next decision starts from that
schedule shifted by one piece. The model is the env itself, its RNGs included, so with
k = H the return predicted for the schedule applied is the return the env then gives.

``decision_seconds`` (one entry a decision) and ``member_steps`` count what the decisions
cost, over every episode the planner has controlled since it was made.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

from drop_env.checks import integer, real


# The setting the studies run (docs/PLANNER.md, its headline): B candidates, an H-step
# horizon, a decision every k steps, 3 CEM rounds.
HEADLINE = {"batch": 32, "horizon": 20, "every": 5, "iterations": 3}


def available_memory() -> int:
    """Bytes of memory available to a new allocation (Linux MemAvailable, else free pages)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


class CEMPlanner:
    """Plan by the cross-entropy method on clones of the controlled env (module doc).

    Args:
        batch: candidate schedules per member and iteration (the planning env has
            batch × n members).
        horizon: steps each candidate is rolled forward.
        every: steps between decisions, and the length of a schedule's pieces.
        iterations: sampling rounds per decision.
        elite: the fraction of candidates the mean and spread are refitted to.
        spread: the sampling spread (actions in [-1, 1]) each decision starts from;
            ``min_spread`` the least it shrinks to.
        seed: of the planner's own generator, drawn afresh at ``start``.
        initial: the action (a pair in [-1, 1]) the first decision's mean holds
            throughout its horizon, e.g. a task's best constant (default: the box's
            centre, (0, 0)).
    """

    def __init__(self, batch: int = 64, horizon: int = 10, every: int = 5, iterations: int = 3,
                 elite: float = 0.125, spread: float = 0.5, min_spread: float = 0.05, seed: int = 0,
                 name: str | None = None, initial=(0.0, 0.0)):
        self.batch = integer("batch", batch, low=1, hint="candidate schedules per member, e.g. 64")
        self.horizon = integer("horizon", horizon, low=1, hint="steps a candidate is rolled forward, e.g. 10")
        self.every = integer("every", every, low=1, hint="steps between decisions, e.g. 5")
        self.iterations = integer("iterations", iterations, low=1, hint="sampling rounds per decision, e.g. 3")
        self.elite = real("elite", elite, low=0.0, high=1.0, low_open=True, hint="a fraction, e.g. 0.125")
        self.spread = real("spread", spread, low=0.0, low_open=True, hint="in action units, e.g. 0.5")
        self.min_spread = real("min_spread", min_spread, low=0.0, hint="in action units, e.g. 0.05")
        self.seed = integer("seed", seed, low=0, hint="e.g. 0")
        self.pieces = math.ceil(self.horizon / self.every)
        self.initial = np.asarray(initial, float)
        if self.initial.shape != (2,) or not np.all(np.abs(self.initial) <= 1):
            raise ValueError(f"initial={initial!r} must be an action (a′, f′) in [-1, 1]², e.g. (0, 0)")
        self.name = name or f"cem-B{self.batch}-H{self.horizon}-k{self.every}"
        self.planning = None
        self.decision_seconds: list[float] = []
        self.member_steps = 0

    # -- memory ---------------------------------------------------------------------
    def memory_estimate(self, env) -> int:
        """Bytes the planning for the n members of ``env`` takes: the planning env's
        members (a member's state, as its snapshot, and one step's records of the
        kernel) times batch × n, plus the candidates' schedules and returns per step."""
        core = env.unwrapped.core
        n = core.batch
        member = core.snapshot(0).nbytes
        c = core.config
        samples = c.n_substeps // max(1, c.sample_every) + 1
        record = samples * (core.network.n_masses * 2 + 1) * 8 * 2  # positions and phase, and their reading
        plans = self.horizon * (2 * 8 + 8) * self.iterations
        return n * self.batch * (member + record + plans)

    def _check_memory(self, env) -> None:
        need, have = self.memory_estimate(env), available_memory()
        if need > have:
            n = env.unwrapped.core.batch
            raise ValueError(f"batch={self.batch} × horizon={self.horizon} for {n} members needs about "
                             f"{need / 2**30:.2f} GiB, more than the {have / 2**30:.2f} GiB available; lower batch "
                             "or horizon, or control fewer members at once")

    # -- the policy protocol ----------------------------------------------------------
    def start(self, n: int, env=None) -> None:
        if env is None:
            raise ValueError(f"{self.name} plans on clones of the env it controls; call start(n, env) with that env")
        self._check_memory(env)
        self.env = env.unwrapped
        core = self.env.core
        if self.planning is None or self.planning.core.batch != n * self.batch or \
                self.planning.core.config != core.config or self.planning.core.task_spec != core.task_spec:
            self.planning = _planning_env(self.env, n * self.batch)
        self.rng = np.random.default_rng(self.seed)
        self.n = n
        self.t = 0
        self.mean = np.broadcast_to(self.initial, (n, self.pieces, 2)).copy()
        self.action = np.zeros((n, 2), np.float32)
        self.predicted = np.zeros(n)

    def act(self, obs, info) -> np.ndarray:
        if self.t % self.every == 0:
            t0 = time.perf_counter()
            best, self.predicted = self.plan()
            self.action = best[:, 0].astype(np.float32)
            self.mean = np.concatenate([best[:, 1:], best[:, -1:]], axis=1)  # the warm start: shifted by a piece
            self.decision_seconds.append(time.perf_counter() - t0)
        self.t += 1
        return self.action.copy()

    # -- planning -----------------------------------------------------------------------
    def plan(self) -> tuple[np.ndarray, np.ndarray]:
        """The best schedule (n, pieces, 2) for every member from its present state, and
        the return predicted for it over the horizon."""
        n, B = self.n, self.batch
        snap = self.env.snapshot(np.arange(n))
        core = self.env.core
        limit = self.env.max_episode_steps
        steps = np.full(n, self.horizon) if limit is None else np.clip(limit - core.elapsed, 0, self.horizon)
        mean, spread = self.mean.copy(), np.full((n, self.pieces, 2), self.spread)
        best, best_return = mean.copy(), np.full(n, -np.inf)
        n_elite = max(1, round(self.elite * B))
        for it in range(self.iterations):
            noise = self.rng.standard_normal((n, B, self.pieces, 2))
            cand = np.clip(mean[:, None] + spread[:, None] * noise, -1.0, 1.0)
            cand[:, 0] = np.clip(mean, -1.0, 1.0)  # the mean itself, the warm start at first
            if it > 0 and B > 1:
                cand[:, 1] = best  # the best so far competes again (its return is exact: the same)
            returns = self.rollout(snap, cand, steps)
            top = np.argmax(returns, axis=1)
            better = returns[np.arange(n), top] > best_return
            best[better] = cand[better, top[better]]
            best_return[better] = returns[better, top[better]]
            elite = np.argsort(-returns, axis=1, kind="stable")[:, :n_elite]
            chosen = np.take_along_axis(cand, elite[:, :, None, None], axis=1)
            mean = chosen.mean(axis=1)
            spread = np.maximum(chosen.std(axis=1), self.min_spread)
        return best, best_return

    def rollout(self, snap, cand: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """The returns (n, B) of the candidate schedules (n, B, pieces, 2) from the
        snapshot's members, over the first ``steps`` (n,) steps each."""
        n, B = cand.shape[:2]
        planning = self.planning.core
        planning.restore(snap, np.arange(n * B), np.repeat(np.arange(n), B))
        flat = cand.reshape(n * B, self.pieces, 2).astype(np.float32)
        counted = np.repeat(steps, B)
        alive = np.ones(n * B, bool)
        total = np.zeros(n * B)
        for t in range(int(steps.max(initial=0))):
            # the core, not the vector env around it: a candidate that blows up stays
            # stopped with its penalty, where the vector env would reset it
            _, reward, terminated, _ = planning.step(flat[:, t // self.every])
            counts = alive & (t < counted)
            total += np.where(counts, reward, 0.0)
            alive &= ~terminated
            self.member_steps += n * B
        return total.reshape(n, B)


def _planning_env(env, members: int):
    """A vector env of ``members`` members of ``env``'s class and keyword arguments."""
    spec_kwargs = dict(env.spec.kwargs) if getattr(env, "spec", None) is not None else {}
    for key in ("num_envs", "vectorization_mode", "max_episode_steps", "render_mode", "autoreset_mode"):
        spec_kwargs.pop(key, None)
    planning = type(env)(num_envs=members, **spec_kwargs)
    core = planning.core
    if core.config != env.core.config or core.task_spec != env.core.task_spec:
        from drop_env.envs.snapshot import check_identity

        check_identity(core, env.core.snapshot(0))  # names what differs
    return planning
