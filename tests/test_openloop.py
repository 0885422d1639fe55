"""Goal-conditioned baselines on a tiny fake env with DropShape-v1's info keys
(tests/fake_shape.py): the current target from obs and info, schedules indexed by the time
since a switch, the grid's per-target oracle, CMA-ES, and time to target end to end."""
from __future__ import annotations

import numpy as np
import pytest

from agents import policies as B
from agents.evaluation.scoring import evaluate
from agents.evaluation.goals import decode_goal, goal_of
from agents.policies.openloop import optimise
from agents.evaluation import time_to_target as ttt
from fake_shape import GOALS, SPOT, SWITCH_AT, register_fake

FAKE = register_fake()
SHORT = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}


def test_goal_of_reads_the_observation_then_info():
    one_hot = {"desired_goal": np.array([[0, 0, 1, 0, 0], [1, 0, 0, 0, 0]], np.float32)}
    assert goal_of(one_hot, {}, 2, goals=(4, 5, 8, 9, 10)).tolist() == [8, 4]
    assert goal_of(one_hot, {}, 2).tolist() == [3, 1]  # no goals given: lobe counts 1..d
    info = {"desired_lobes": np.array([4, 5]), "_desired_lobes": np.array([True, False])}
    # the observation holds the next step's target, the info the last step's: obs wins
    assert goal_of(one_hot, info, 2, goals=(4, 5, 8, 9, 10)).tolist() == [8, 4]
    assert goal_of(np.zeros((2, 3)), info, 2).tolist() == [4, -1]
    assert goal_of(np.zeros((2, 3)), {}, 2).tolist() == [-1, -1]  # no goal
    assert decode_goal(np.array([[3.0], [5.0]])).tolist() == [3, 5]
    with pytest.raises(ValueError, match="desired_goal has 5 entries but goals=\\(4, 5\\) has 2"):
        decode_goal(one_hot["desired_goal"], (4, 5))


def test_schedule_is_indexed_by_the_time_since_the_switch():
    table = np.zeros((1, 2, 3, 2), np.float32)
    table[0, 0, :, 0] = [0.1, 0.2, 0.3]  # target 2
    table[0, 1, :, 0] = [-0.1, -0.2, -0.3]  # target 3
    p = B.SchedulePolicy(table, goals=(2, 3), segment_steps=2)
    p.start(1)
    seen = []
    for step in range(8):
        goal = 2 if step < 4 else 3  # announced by the observation the step before
        info = {"target_switched": np.array([step == 5])} if step else {}  # a step late: ignored
        seen.append(p.act({"desired_goal": np.array([[goal]])}, info)[0, 0])
    # target 2 from the reset, then target 3 from its first step, in segments of 2 steps
    assert np.round(np.asarray(seen, float), 3).tolist() == [0.1, 0.1, 0.2, 0.2, -0.1, -0.1, -0.2, -0.2]
    with pytest.raises(ValueError, match="must be \\(candidates, max\\(1, len\\(goals\\)\\)=2"):
        B.SchedulePolicy(np.zeros((1, 1, 3, 2)), goals=(2, 3))
    with pytest.raises(ValueError, match="outside \\[-1, 1\\]"):
        B.SchedulePolicy.constant((2.0, 0.0))


def test_grid_finds_each_targets_constant_and_the_oracle_reaches_it():
    g = B.grid_search(FAKE, na=5, nf=5, episodes=2)
    assert g.goals_seen == GOALS
    for k in GOALS:
        assert g.actions[g.best_for(k)].tolist() == SPOT[k].tolist()
    assert g.forcing[g.best_for(2)].tolist() == [4.5, 0.6625]  # the env's own mapping
    oracle = B.SchedulePolicy.per_goal({k: tuple(g.actions[g.best_for(k)]) for k in GOALS})
    r = evaluate(FAKE, [oracle] * 2, 3, time_to_target=True)
    segs = r["segments"][0]
    assert [s["step"] for s in segs] == [0, SWITCH_AT] * 3
    # 2 steps of 0.5 from the reset and from a switch (the observation announces it)
    assert [s["time"] for s in segs] == [1.0, 1.0] * 3
    s = ttt.summarize(r["segments"])
    assert (s["median"]["value"], s["p90"]["value"], s["never"]["value"]) == (1.0, 1.0, 0.0)
    single = B.SchedulePolicy.constant(g.actions[g.best()])
    never = ttt.summarize(evaluate(FAKE, [single] * 2, 3, time_to_target=True)["segments"])
    assert never["never"]["value"] == 0.5  # one constant serves only one of the two targets


def test_cma_keeps_the_start_when_it_is_optimal_and_improves_a_poor_one():
    oracle = B.SchedulePolicy.per_goal({k: tuple(SPOT[k]) for k in GOALS})
    r = optimise(FAKE, oracle, segments=4, popsize=4, episodes=2, generations=2)
    assert r.best_return == r.start_return
    assert r.policy.table.shape == (1, 2, 4, 2) and r.policy.segment_steps == 3
    assert r.evaluations == 2 * (1 + 4 * 2)
    poor = B.SchedulePolicy.per_goal({2: (0.0, 0.0), 3: (0.0, 0.0)})
    r = optimise(FAKE, poor, segments=2, popsize=8, episodes=1, generations=6, sigma0=0.5, seed=3)
    assert r.start_return < 0.1 < r.best_return
    assert len(r.history) == 6 and all(h["sigma"] > 0 for h in r.history)


def test_schedule_and_constant_baselines_score_on_a_drop_env():
    poly = "drop_env/DropPolygon-v0"
    g = B.grid_search(poly, SHORT, na=2, nf=2, episodes=1)
    assert g.goals_seen == () and sorted(g.goal_scores) == list(range(1, 13))  # lobe counts of the outer ring
    start = B.SchedulePolicy.constant(g.actions[g.best()])
    r = optimise(poly, start, segments=8, env_kwargs=SHORT, popsize=2, episodes=1, generations=1)
    assert r.policy.segment_steps == 2 and r.best_return >= r.start_return
    out = evaluate(poly, [r.policy], 2, SHORT, time_to_target=True)
    assert len(out["segments"][0]) == 2  # one segment per episode: from the reset


def test_quench_controller_holds_what_takes_and_quenches_what_does_not():
    c = B.QuenchController({2: (0.5, -0.5), 3: (-0.5, 0.5)}, patience=2, quench=2, threshold=0.5, min_gain=0.05)
    c.start(2)
    goal = {"desired_goal": np.array([[2.0], [3.0]])}
    assert c.act(goal, {}).tolist() == [[0.5, -0.5], [-0.5, 0.5]]
    seen = []
    for score in ([0.6, 0.0], [0.7, 0.0], [0.7, 0.0], [0.7, 0.0], [0.7, 0.0], [0.7, 0.0]):
        seen.append(c.act(goal, {"reward_task": np.array(score)})[:, 0].tolist())
    # member 0 scores: it holds; member 1 never does: after 2 held steps without a gain it
    # switches the forcing off for 2 steps, then re-enters its constant
    assert seen == [[0.5, -0.5], [0.5, -1.0], [0.5, -1.0], [0.5, -0.5], [0.5, -0.5], [0.5, -1.0]]
    g = {"desired_goal": np.array([[2.0], [2.0]])}  # member 1's target switches: it jumps at once
    assert c.act(g, {"reward_task": np.array([0.7, 0.0])}).tolist() == [[0.5, -0.5], [0.5, -0.5]]


def test_quench_controller_scores_on_the_fake_env():
    c = B.QuenchController({k: tuple(SPOT[k]) for k in GOALS})
    r = evaluate(FAKE, [c], 2, time_to_target=True)
    assert [s["time"] for s in r["segments"][0]] == [1.0, 1.0] * 2  # as the oracle: the constants take
