"""The controllers of the transition map, by name, and the episodes they run.

A controller steers one pair (from, to): the drop starts held in ``from`` lobes (or round)
and the task rewards ``to``'s share. Each entry of :data:`CONTROLLERS` says what its policy
is made of for a pair (``inputs``: plain data, part of the cached run's key) and which
builder of :data:`POLICIES` makes the policy from it, inside the run (so that a run
pickles to another process). Two controllers that reduce to the same policy for a pair
(from the round drop the best constant from rest is the searched one) share their runs.

- ``best-constant``: ``to``'s best constant from rest, the map's cell of the best reward
  per step from the relaxed start (:func:`drop_env.envs.references.transition_map`).
- ``searched-constant``: the map's cell of the best reward per step from the ``from``
  state (references' start-aware constant).
- ``quench``: :class:`agents.policies.quench.QuenchController` on ``to``'s best constant
  from rest: where it does not take, the forcing is switched off and re-entered.
- ``cmaes``: the best piecewise-constant schedule CMA-ES finds on episodes that start
  from ``from`` (:func:`agents.policies.openloop.optimise`, started from the searched
  constant); it needs its search first (``search=True``).
- ``planner``: :class:`agents.policies.planner.CEMPlanner` at :data:`PLANNER`, the
  setting of the planner's headline (docs/PLANNER.md): it plans on clones of the episode's
  env, so it sees the held start and the target's reward.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from agents.policies.planner import HEADLINE as PLANNER


@dataclass(frozen=True)
class Controller:
    """``label`` names it in the docs; ``policy`` is its builder in :data:`POLICIES`;
    ``inputs(pair, tables)`` the data its policy is built from (``tables``: the map's
    constants and the searches' schedules, :func:`agents.studies.transitions.tables`);
    ``search``: whether it needs the CMA-ES search of the pair first."""

    name: str
    label: str
    policy: str
    inputs: Callable[[tuple, dict], dict]
    search: bool = False


def _from_rest(pair, tables) -> dict:
    return {"action": tables["from_rest"][pair[1]]}


def _searched(pair, tables) -> dict:
    return {"action": tables["searched"][pair]}


def _schedule(pair, tables) -> dict:
    return dict(tables["schedules"][pair])


def _planner(pair, tables) -> dict:
    return dict(PLANNER)


CONTROLLERS = {c.name: c for c in (
    Controller("best-constant", "(i) the target's best constant from rest", "constant", _from_rest),
    Controller("searched-constant", "(ii) the best constant searched from the start", "constant", _searched),
    Controller("quench", "(iii) quench and re-enter the best constant from rest", "quench", _from_rest),
    Controller("cmaes", "(iv) the best CMA-ES schedule from the start", "schedule", _schedule, search=True),
    Controller("planner", "(v) the sampling planner", "planner", _planner),
)}


def constant_policy(inputs):
    from agents.policies.schedule import SchedulePolicy

    return SchedulePolicy.constant(inputs["action"])


def quench_policy(inputs):
    from agents.policies.quench import QuenchController

    # DropPolygon-v2 announces no target in its observation: the controller's one row (-1)
    return QuenchController({-1: tuple(inputs["action"])})


def schedule_policy(inputs):
    from agents.policies.schedule import SchedulePolicy

    return SchedulePolicy(np.asarray(inputs["table"], np.float32)[None, None], (), int(inputs["segment_steps"]),
                          name="open-loop-cma")


def planner_policy(inputs):
    from agents.policies.planner import CEMPlanner

    return CEMPlanner(**inputs)


POLICIES = {"constant": constant_policy, "quench": quench_policy, "schedule": schedule_policy,
            "planner": planner_policy}


def parse_controllers(text: str) -> list[str]:
    """The controllers of ``--controllers`` (comma-separated names), in the order given;
    a ValueError names an unknown one and the known ones."""
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names:
        raise ValueError(f"--controllers {text!r} names no controller; give some of {','.join(CONTROLLERS)}")
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise ValueError(f"--controllers: unknown controller(s) {', '.join(unknown)}; use some of "
                         f"{','.join(CONTROLLERS)}")
    return list(dict.fromkeys(names))


def timed(compute, *args) -> dict:
    """``compute(*args)``'s arrays, and what it cost: ``seconds`` (the process's CPU time),
    ``wall`` (elapsed seconds) and the machine's ``load`` (1-minute load average) when it started, kept with the chunk so that
    a report read back from the cache still says what its runs cost."""
    t0, w0, load = time.process_time(), time.perf_counter(), os.getloadavg()[0]
    out = compute(*args)
    return {**out, "seconds": np.array(time.process_time() - t0), "wall": np.array(time.perf_counter() - w0),
            "load": np.array(load)}


def episode_run(env_id: str, env_kwargs: dict, policy: str, inputs: dict, seed: int) -> dict:
    """One episode of the policy ``POLICIES[policy](inputs)`` from ``seed`` (a chunk of
    :func:`drop_env.analysis.chunks.run_chunks`): per step the target's share and the
    simulated time (NaN after a blow-up), the return and whether it blew up, and its cost
    (:func:`timed`)."""
    return timed(_episode, env_id, env_kwargs, policy, inputs, seed)


def _episode(env_id, env_kwargs, policy, inputs, seed) -> dict:
    from agents.evaluation.rollouts import run_episodes

    ep = run_episodes(env_id, POLICIES[policy](inputs), 1, [int(seed)], env_kwargs, trace=True)
    return {"score": ep.trace["score"][0], "time": ep.trace["time"][0], "returns": ep.returns,
            "blew_up": ep.blew_up}


def search_run(env_id: str, env_kwargs: dict, action, budget: dict, seed: int) -> dict:
    """The CMA-ES search of one pair (a chunk): the best schedule's actions (segments, 2)
    and steps per segment, its and the start's mean return on the training episodes and
    per generation the best and mean fitness and sigma, and its cost (:func:`timed`)."""
    return timed(_search, env_id, env_kwargs, action, budget, seed)


def _search(env_id, env_kwargs, action, budget, seed) -> dict:
    from agents.policies.openloop import optimise
    from agents.policies.schedule import SchedulePolicy

    r = optimise(env_id, SchedulePolicy.constant(action), env_kwargs=env_kwargs, seed=int(seed), **budget)
    history = np.array([[h["best"], h["mean"], h["sigma"]] for h in r.history], float).reshape(-1, 3)
    return {"table": r.policy.table[0, 0], "segment_steps": np.array(r.policy.segment_steps),
            "best_return": np.array(r.best_return), "start_return": np.array(r.start_return), "history": history,
            "evaluations": np.array(r.evaluations)}
