"""The v1 environments: the API checkers, registration, vector == singles bitwise, the SB3
adapter with its registered limits, folding, the goal-conditioned shape task (its reward
from the goals, its seeded switching), bad keywords, and v0 left as it was."""
from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import drop_env  # noqa: F401  (registers the ids)
from drop_env.envs import REACHABLE_LOBES, REACHABLE_RATIOS, v1
from drop_env.envs.shape import DropShapeEnv
from env_checkers import gymnasium_check, her_sac, sb3_check
from info_checks import assert_same_info, flat

V1 = ["drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1"]
SHORT_HOLDS = dict(hold_range=(8.0, 20.0))  # 2 to 5 steps: switches within a short test


@pytest.mark.parametrize("env_id", V1)
def test_gymnasium_check_env(env_id):
    gymnasium_check(env_id)


@pytest.mark.parametrize("env_id", V1)
def test_sb3_check_env(env_id):
    sb3_check(env_id)


def test_registration_and_the_v1_configuration():
    steps = {"drop_env/DropPolygon-v1": v1.MAX_EPISODE_STEPS["polygon"],
             "drop_env/DropLocking-v1": v1.MAX_EPISODE_STEPS["locking"],
             "drop_env/DropShape-v1": v1.MAX_EPISODE_STEPS["shape"]}
    for env_id, n in steps.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == n != 200
        assert spec.vector_entry_point.endswith("VectorEnv")
        cfg = gym.make(env_id).unwrapped.core.config
        assert (cfg.a_range, cfg.f_range, cfg.dt, cfg.integrator) == (v1.A_RANGE, v1.F_RANGE, v1.DT, "rk4")
        assert cfg.control_interval == v1.CONTROL_INTERVAL and cfg.stability.detect_folding
        assert n * cfg.n_substeps * cfg.dt == v1.EPISODE_TIME[env_id.split("Drop")[1].split("-")[0].lower()]
    assert gym.make(V1[0]).unwrapped.core.task.task.target_lobes == v1.POLYGON["target_lobes"]
    assert gym.make(V1[1]).unwrapped.core.task.task.target_ratio == v1.LOCKING["target_ratio"]
    assert 2 in REACHABLE_RATIOS and 8 in REACHABLE_LOBES and len(REACHABLE_LOBES) >= 4
    # a keyword still overrides the version's default
    assert gym.make(V1[0], dt=0.02, control_interval=2.0).unwrapped.core.config.n_substeps == 100


@pytest.mark.parametrize("env_id", V1)
def test_sb3_adapter_uses_the_registered_limit(env_id):
    from drop_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(env_id, num_envs=2, seed=0)
    assert venv.venv.max_episode_steps == gym.spec(env_id).max_episode_steps
    assert make_sb3_vec_env(env_id, num_envs=2, max_episode_steps=7).venv.max_episode_steps == 7
    assert make_sb3_vec_env(env_id, num_envs=2, max_episode_steps=None).venv.max_episode_steps is None


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=lambda m: m.name)
@pytest.mark.parametrize("env_id", V1)
def test_vector_equals_single_envs_bitwise(env_id, mode):
    """One kernel call for n members equals SyncVectorEnv over n single envs seeded s, s+1,
    ...: observations (Dict for the shape task), rewards, flags, every info entry and mask,
    across time limits and autoresets."""
    n, limit, steps, seed = 3, 4, 10, 5
    kw = SHORT_HOLDS if "Shape" in env_id else {}
    ours = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=limit,
                        autoreset_mode=mode, **kw)
    theirs = SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=limit, **kw)] * n, autoreset_mode=mode)
    assert ours.single_observation_space == theirs.single_observation_space
    o1, _ = ours.reset(seed=seed)
    o2, _ = theirs.reset(seed=seed)
    assert flat(o1) == flat(o2)
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    for t in range(steps):
        r1, r2 = ours.step(actions[t]), theirs.step(actions[t])
        assert flat(r1[0]) == flat(r2[0]), t
        for k in (1, 2, 3):
            assert r1[k].dtype == r2[k].dtype and r1[k].tobytes() == r2[k].tobytes(), (t, k)
        assert_same_info(r1[4], r2[4], t)


@pytest.mark.parametrize("env_id", V1[:2])
def test_is_success_is_the_task_score_reaching_one_half(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    for u in np.random.default_rng(0).uniform(-1, 1, (4, 2)).astype(np.float32):
        _, r, _, _, info = env.step(u)
        assert info["is_success"] == (info["reward_task"] >= 0.5)
        assert r == info["reward_task"] + info["reward_control"] + info["reward_instability"]


def test_folding_at_the_box_edge_terminates_with_the_penalty():
    """a′ = 6, f′ = 0.55 (the box's corner) lies below the folding line of the tongue map:
    the network turns inside out, the kernel stops it, and the episode ends there."""
    for env_id in V1:
        env = gym.make(env_id)
        obs, _ = env.reset(seed=0)
        for step in range(60):
            prev_desired = obs["desired_goal"] if isinstance(obs, dict) else None
            obs, r, terminated, truncated, info = env.step(np.array([1.0, -1.0], np.float32))
            if terminated:
                break
        assert terminated and not truncated, env_id
        assert info["instability"].startswith("folded"), info["instability"]
        assert r == -v1.POLYGON["instability_penalty"] + info["reward_control"] and info["reward_task"] == 0.0
        assert info["is_success"] is False or not info["is_success"]
        assert np.all(np.isfinite(obs["observation"] if isinstance(obs, dict) else obs))
        if "Shape" in env_id:
            assert not obs["achieved_goal"].any()
            assert env.unwrapped.compute_reward(obs["achieved_goal"], prev_desired, info) == r


FOLD = np.array([1.0, -1.0], np.float32)  # a′ = 6, f′ = 0.55: folds within 60 steps (the test above)


def _fold_step(env_id, seed) -> int:
    """The step at which constant FOLD folds a single env reset with ``seed``."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    for step in range(1, 61):
        if env.step(FOLD)[2]:
            return step
    raise AssertionError(f"{env_id} seed {seed} did not fold in 60 steps")


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=lambda m: m.name)
def test_a_fold_on_the_limit_step_is_terminated_and_truncated_as_under_time_limit(mode):
    """A member that folds exactly on its time limit's step: Gymnasium's TimeLimit sets
    truncated whatever terminated says, so the vector env gives both flags True there,
    bitwise as SyncVectorEnv over single envs (a member reaching the limit intact is
    truncated only), and the autoreset after it is theirs too."""
    env_id, seed = "drop_env/DropPolygon-v1", 0
    limit = _fold_step(env_id, seed)
    assert limit >= 2
    actions = np.stack([FOLD, np.zeros(2, np.float32)])  # member 1 is not forced to fold
    ours = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=limit,
                        autoreset_mode=mode)
    theirs = SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=limit)] * 2, autoreset_mode=mode)
    assert flat(ours.reset(seed=seed)[0]) == flat(theirs.reset(seed=seed)[0])
    for t in range(1, limit + 2):  # through the limit's step and the one after it
        r1, r2 = ours.step(actions), theirs.step(actions)
        assert flat(r1[0]) == flat(r2[0]), t
        for k in (1, 2, 3):
            assert r1[k].dtype == r2[k].dtype and r1[k].tobytes() == r2[k].tobytes(), (t, k)
        assert_same_info(r1[4], r2[4], t)
        if t < limit:
            assert not (r1[2] | r1[3]).any(), t
        elif t == limit:
            assert r1[2].tolist() == [True, False] and r1[3].tolist() == [True, True]
            info = r1[4]["final_info"] if mode is AutoresetMode.SAME_STEP else r1[4]
            assert info["instability"][0].startswith("folded")


def test_sb3_adapter_reports_a_fold_on_the_limit_step_as_sb3s_own_vec_env():
    """SB3 counts an episode that terminates on its limit's step as terminated
    (``TimeLimit.truncated`` False, so it does not bootstrap): the adapter gives what
    SB3's DummyVecEnv gives over single envs under TimeLimit."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from drop_env.envs.sb3 import make_sb3_vec_env

    env_id, seed = "drop_env/DropPolygon-v1", 0
    limit = _fold_step(env_id, seed)
    actions = np.stack([FOLD, np.zeros(2, np.float32)])
    ours = make_sb3_vec_env(env_id, num_envs=2, seed=seed, max_episode_steps=limit)
    theirs = DummyVecEnv([lambda: gym.make(env_id, max_episode_steps=limit)] * 2)
    theirs.seed(seed)
    assert ours.reset().tobytes() == theirs.reset().tobytes()
    for t in range(1, limit + 1):
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(actions), theirs.step(actions)
        assert o1.tobytes() == o2.tobytes() and r1.tobytes() == r2.tobytes() and d1.tolist() == d2.tolist(), t
        assert [d["TimeLimit.truncated"] for d in i1] == [d["TimeLimit.truncated"] for d in i2], t
    assert d1.tolist() == [True, True] and [d["TimeLimit.truncated"] for d in i1] == [False, True]
    assert all(a["terminal_observation"].tobytes() == b["terminal_observation"].tobytes() for a, b in zip(i1, i2))


@pytest.mark.parametrize("env_id", V1)
def test_gymnasiums_vector_envs_stack_the_bool_info_entries_as_bool_arrays(env_id):
    """A single env's booleans are Python bools, which Gymnasium's SyncVectorEnv stacks
    into bool arrays (a numpy bool would give an object array); the drop vector env's are
    bool arrays too. Only the instability strings are objects."""
    kw = SHORT_HOLDS if "Shape" in env_id else {}
    bools = ["is_success"] + (["target_switched"] if "Shape" in env_id else [])
    single = gym.make(env_id, **kw)
    single.reset(seed=0)
    info = single.step(np.zeros(2, np.float32))[4]
    assert all(type(info[k]) is bool for k in bools)
    for mode in ("sync", "vector_entry_point"):
        venv = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode, **kw)
        venv.reset(seed=0)
        info = venv.step(np.zeros((2, 2), np.float32))[4]
        assert all(info[k].dtype == bool and info[k].shape == (2,) for k in bools), mode
        assert [k for k, v in info.items() if v.dtype == object] == ["instability"], mode


def _shape_rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = []
    for u in actions:
        desired = obs["desired_goal"]
        obs, r, term, trunc, info = env.step(u)
        out.append((desired, obs, r, info))
        if term or trunc:
            break
    return out


def test_shape_reward_is_compute_reward_bitwise():
    """Each step's reward is compute_reward(achieved goal after the step, desired goal
    before it, the step's info), for single transitions, a batch of them with a list of
    infos (SB3's HER) and the vector env's dict of arrays; with a control cost too."""
    env = gym.make("drop_env/DropShape-v1", control_cost=0.3, **SHORT_HOLDS)
    actions = np.random.default_rng(3).uniform(-1, 1, (12, 2)).astype(np.float32)
    steps = _shape_rollout(env, 1, actions)
    assert any(info["target_switched"] for *_, info in steps)
    for desired, obs, r, info in steps:
        got = env.unwrapped.compute_reward(obs["achieved_goal"], desired, info)
        assert isinstance(got, float) and got == r
        assert info["target_share"] == obs["achieved_goal"] @ desired
        assert info["desired_lobes"] == REACHABLE_LOBES[int(np.argmax(desired))]
        assert info["is_success"] == (info["target_share"] >= 0.5)
    achieved = np.stack([o["achieved_goal"] for _, o, _, _ in steps])
    desired = np.stack([d for d, *_ in steps])
    infos = np.array([i for *_, i in steps], dtype=object)
    rewards = np.array([r for _, _, r, _ in steps])
    assert env.unwrapped.compute_reward(achieved, desired, infos).tobytes() == rewards.tobytes()
    assert len(REACHABLE_LOBES) == 6
    with pytest.raises(ValueError, match=r"desired_goal has shape \(3,\); the goals have 6 entries"):
        env.unwrapped.compute_reward(achieved[0], np.ones(3), steps[0][3])
    with pytest.raises(TypeError, match=r"desired_goal=None must be an array of real numbers"):
        env.unwrapped.compute_reward(achieved[0], None, steps[0][3])
    venv = gym.make_vec("drop_env/DropShape-v1", num_envs=3, vectorization_mode="vector_entry_point",
                        control_cost=0.3, **SHORT_HOLDS)
    obs, _ = venv.reset(seed=0)
    for u in np.random.default_rng(4).uniform(-1, 1, (5, 3, 2)).astype(np.float32):
        desired = obs["desired_goal"]
        obs, r, _, _, info = venv.step(u)
        assert venv.unwrapped.compute_reward(obs["achieved_goal"], desired, info).tobytes() == r.tobytes()


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_compute_reward_refuses_non_finite_goals_and_reward_terms(bad):
    env = DropShapeEnv()
    one_hot = np.eye(6, dtype=np.float32)[[0, 1]]
    broken = one_hot.copy()
    broken[1, 3] = bad  # one entry of one transition in a batch
    with pytest.raises(ValueError, match=r"^achieved_goal holds NaN or inf; give finite goals"):
        env.compute_reward(broken, one_hot, {})
    with pytest.raises(ValueError, match=r"^desired_goal holds NaN or inf; give finite goals"):
        env.compute_reward(one_hot, broken, {})
    with pytest.raises(ValueError, match=r"^info\['reward_control'\] holds NaN or inf; give the info the env returned"):
        env.compute_reward(one_hot, one_hot, [{"reward_control": 0.0}, {"reward_control": bad}])
    assert env.compute_reward(one_hot, one_hot, {}).tolist() == [1.0, 1.0]


def test_a_hold_longer_than_any_episode_never_switches():
    """A hold as long as a step counter can count (1e18 time units, 2.5e17 steps) is valid:
    the target stays."""
    env = DropShapeEnv(hold_range=(1e18, 1e18))
    env.reset(seed=0)
    lobes = {env.step(np.zeros(2, np.float32))[4]["desired_lobes"] for _ in range(3)}
    assert len(lobes) == 1 and env.core.task.steps_left[0] == 250_000_000_000_000_000 - 3


def test_shape_switching_is_seeded_and_follows_the_holds():
    env = gym.make("drop_env/DropShape-v1", **SHORT_HOLDS)
    actions = np.zeros((40, 2), np.float32)
    a = _shape_rollout(env, 7, actions)
    b = _shape_rollout(env, 7, actions)
    c = _shape_rollout(env, 8, actions)
    lobes = [info["desired_lobes"] for *_, info in a]
    assert lobes == [info["desired_lobes"] for *_, info in b]
    assert [flat(o) for _, o, _, _ in a] == [flat(o) for _, o, _, _ in b]
    assert lobes != [info["desired_lobes"] for *_, info in c]
    switched = [bool(info["target_switched"]) for *_, info in a]
    assert not switched[0]
    # a switch exactly where the target changes, to another target, after 2 to 5 steps
    assert switched[1:] == [x != y for x, y in zip(lobes[1:], lobes[:-1])]
    starts = [0] + [t for t, s in enumerate(switched) if s]
    assert all(2 <= t1 - t0 <= 5 for t0, t1 in zip(starts, starts[1:])) and len(starts) >= 8
    assert set(lobes) <= set(REACHABLE_LOBES)


def test_shape_dict_spaces_through_the_sb3_adapter():
    from stable_baselines3 import PPO

    from drop_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("drop_env/DropShape-v1", num_envs=2, seed=0, max_episode_steps=4)
    obs = venv.reset()
    assert sorted(obs) == ["achieved_goal", "desired_goal", "observation"] and obs["desired_goal"].shape == (2, len(REACHABLE_LOBES))
    model = PPO("MultiInputPolicy", venv, n_steps=4, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=8)
    assert model.num_timesteps == 8
    venv.reset()
    for t in range(4):
        obs, _, done, infos = venv.step(np.zeros((2, 2), np.float32))
        assert done.tolist() == [t == 3] * 2
    last = infos[0]["terminal_observation"]
    assert sorted(last) == sorted(obs) and last["observation"].shape == (30,)
    assert not obs["achieved_goal"].any()  # the members were reset in the same step


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(goals=(4,)), ValueError, r"goals=\(4,\) must hold at least two"),
    (dict(goals=(4, 4)), ValueError, r"at least two different"),
    (dict(goals=[4, 13]), ValueError, r"goals=\(4, 13\) holds \[13\], more lobes than ring 3 \(24 masses\) can "
                                      r"show; give lobe counts from 1 to 12, e.g. REACHABLE_LOBES=\(4, 5, 7, 8, 9, 10\)$"),
    (dict(goals=(4, 8), layers=(1, 6, 12)), ValueError, r"goals=\(4, 8\) holds \[8\], more lobes than ring 2 "
                                                        r"\(12 masses\) can show; give lobe counts from 1 to 6$"),
    (dict(goals=4), TypeError, r"goals=4 must be a sequence"),
    (dict(goals=(4, 5.5)), TypeError, r"goals\[1\]=5.5 must be an integer"),
    (dict(hold_range=(10.0, 5.0)), ValueError, r"hold_range=\(10.0, 5.0\) has max < min"),
    (dict(hold_range=(0.0, 5.0)), ValueError, r"hold_range\[0\]=0.0 must be a finite number in \(0, inf\)"),
    (dict(hold_range=(1e300, 1e301)), ValueError, r"hold_range=\(1e\+300, 1e\+301\) holds a target for up to "
                                                  r"2.5e\+300 control intervals of 4, more than the 9223372036854775806 "
                                                  r"steps an episode can count; give holds below 3.69e\+19 time units"),
    (dict(success_threshold=None), ValueError, r"success_threshold=None"),
    (dict(success_threshold=1.5), ValueError, r"success_threshold=1.5 must be a finite number in \(0, 1\]"),
    (dict(target_lobes=4), TypeError, r"unknown keyword argument\(s\) \['target_lobes'\]"),
])
def test_bad_shape_keywords_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        DropShapeEnv(**kwargs)


@pytest.mark.parametrize("env_id, kwargs, error, match", [
    ("drop_env/DropPolygon-v1", dict(success_threshold=0.0), ValueError, r"success_threshold=0.0"),
    ("drop_env/DropLocking-v1", dict(success_threshold="half"), TypeError, r"success_threshold='half'"),
    ("drop_env/DropPolygon-v1", dict(goals=(4, 5)), TypeError, r"unknown keyword argument\(s\) \['goals'\]"),
    ("drop_env/DropPolygon-v1", dict(control_interval=4.04), ValueError, r"not a multiple of sample_every"),
])
def test_bad_v1_keywords_raise(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make(env_id, **kwargs)


# Rollouts of the v0 envs stored as numbers (tests/data/v0_rollouts.json): v1 and later
# versions change none of v0's. Compared within a tolerance, not bitwise: CPUs round
# differently (FMA contraction, vector width), which can move a float32 observation by an
# ulp (1.2e-7 relative) and a float64 reward by a few 1e-16. 1e-5 is a hundred float32 ulps,
# while any change to the model, the action map or the reward moves them by far more.
V0_ROLLOUTS = json.loads((Path(__file__).parent / "data" / "v0_rollouts.json").read_text())["rollouts"]
V0_RTOL, V0_ATOL = 1e-5, 1e-6


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("env_id", sorted(V0_ROLLOUTS))
def test_v0_is_unchanged(env_id, backend):
    env = gym.make(env_id, control_interval=0.1, backend=backend)
    assert env.spec.max_episode_steps == 200
    obs, info = env.reset(seed=3)
    observations, rewards = [obs], []
    for u in np.random.default_rng(11).uniform(-1, 1, (5, 2)).astype(np.float32):
        obs, r, _, _, info = env.step(u)
        observations.append(obs)
        rewards.append(r)
    stored = V0_ROLLOUTS[env_id]
    np.testing.assert_allclose(np.array(observations, np.float64), stored["observations"], rtol=V0_RTOL, atol=V0_ATOL)
    np.testing.assert_allclose(rewards, stored["rewards"], rtol=V0_RTOL, atol=V0_ATOL)
    assert "is_success" not in info


def test_v0_rollouts_are_not_within_tolerance_of_each_other():
    """The stored rollouts move by far more than the tolerance, step to step and between the
    two ids, so the comparison above can fail."""
    stored = {k: np.array(v["observations"]) for k, v in V0_ROLLOUTS.items()}
    for obs in stored.values():
        assert np.abs(np.diff(obs, axis=0)).max() > 1e3 * (V0_ATOL + V0_RTOL * np.abs(obs).max())


# Rollouts of the v1 envs stored as numbers (tests/data/v1_rollouts.json), recorded before
# the v2 ids existed: later versions change none of v1's, within the v0 tolerance above.
V1_ROLLOUT_IDS = ("drop_env/DropPolygon-v1", "drop_env/DropLocking-v1", "drop_env/DropShape-v1")
V1_ROLLOUTS_FILE = Path(__file__).parent / "data" / "v1_rollouts.json"
# a′ = 4.5, f′ = 0.65, DropLocking-v1's held ratio-1 cell (docs/ENVIRONMENTS.md), as an action
LOCKING_RATIO_1 = tuple(2 * (x - lo) / (hi - lo) - 1 for x, (lo, hi) in zip((4.5, 0.65), (v1.A_RANGE, v1.F_RANGE)))


def v1_rollout(env_id: str, backend: str) -> dict:
    """The stored rollout of ``env_id``, run again on ``backend``: observations (a dict's
    per key), rewards and every step's scores of all targets."""
    kw = SHORT_HOLDS if "Shape" in env_id else {}
    env = gym.make(env_id, backend=backend, **kw)
    obs, _ = env.reset(seed=3)
    if "Locking" in env_id:
        actions = np.tile(np.array(LOCKING_RATIO_1, np.float32), (12, 1))
    else:
        actions = np.random.default_rng(11).uniform(-1, 1, (6, 2)).astype(np.float32)
    key = "lock_scores" if "Locking" in env_id else "lobe_shares"
    observations, rewards, scores = [obs], [], []
    for u in actions:
        obs, r, terminated, _, info = env.step(u)
        assert not terminated
        observations.append(obs)
        rewards.append(float(r))
        scores.append(np.asarray(info[key], np.float64).tolist())
    if isinstance(obs, dict):
        observations = {k: [np.asarray(o[k], np.float64).tolist() for o in observations] for k in sorted(obs)}
    else:
        observations = [np.asarray(o, np.float64).tolist() for o in observations]
    return {"observations": observations, "rewards": rewards, key: scores}


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("env_id", V1_ROLLOUT_IDS)
def test_v1_is_unchanged(env_id, backend):
    stored = json.loads(V1_ROLLOUTS_FILE.read_text())["rollouts"][env_id]
    got = v1_rollout(env_id, backend)
    assert sorted(got) == sorted(stored)
    for name, value in stored.items():
        if isinstance(value, dict):
            assert sorted(got[name]) == sorted(value)
            for k in value:
                np.testing.assert_allclose(got[name][k], value[k], rtol=V0_RTOL, atol=V0_ATOL, err_msg=k)
        else:
            np.testing.assert_allclose(got[name], value, rtol=V0_RTOL, atol=V0_ATOL, err_msg=name)


def test_v1_rollouts_move_beyond_the_tolerance():
    """Every stored series changes by far more than the tolerance along the rollout, so the
    comparison above can fail; the locking scores rise from 0 to a lock."""
    stored = json.loads(V1_ROLLOUTS_FILE.read_text())["rollouts"]
    for env_id, rollout in stored.items():
        obs = rollout["observations"]
        for series in (obs.values() if isinstance(obs, dict) else [obs]):
            x = np.array(series)
            assert np.abs(np.diff(x, axis=0)).max() > 1e3 * (V0_ATOL + V0_RTOL * np.abs(x).max()), env_id
    assert max(max(s) for s in stored["drop_env/DropLocking-v1"]["lock_scores"]) > 0.5
    assert len(set(map(tuple, stored["drop_env/DropShape-v1"]["observations"]["desired_goal"]))) >= 2


def test_achievability_v1_reports_its_json(capsys, monkeypatch):
    """The v1 survey end to end on a fake env whose answers are known (tests/fake_shape.py:
    the share of lobe k rises by 0.4 a step at the action SPOT[k] and halves elsewhere; the
    two targets 2 and 3 hold 6 steps each): the polygon survey finds each target's spot
    and no other lobe count, and on the goal-conditioned id the oracle earns both
    segments where the best single constant earns one."""
    import json

    from drop_env.envs import achievability as A
    from fake_shape import GOALS, STEPS, FakeShapeVectorEnv

    poly, shape = "tests/FakePolygon-v1", "tests/FakeShape-v1"
    for env_id in (poly, shape):
        if env_id not in gym.registry:
            gym.register(id=env_id, vector_entry_point=FakeShapeVectorEnv, max_episode_steps=STEPS)
    monkeypatch.setitem(A.TASKS, poly, ("lobe_shares", (1, 2, 3, 4), "target_lobes"))
    monkeypatch.setattr(A, "V1_IDS", (poly, shape))
    monkeypatch.setattr(A, "POLYGON_V1", poly)
    monkeypatch.setattr(A, "SHAPE_V1", shape)
    A.main(["--id", shape, "--na", "5", "--nf", "5", "--random", "2", "--seeds", "2", "--shape-grid", "5", "5",
            "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["reachable_polygon_targets"] == [2, 3]
    rows = {r["target_lobes"]: r for r in out["results"]["v1"][poly]["rows"]}
    # the spots u = (0.5, -0.5) and (-0.5, 0.5), cells of the 5 x 5 grid: a′ = 3 + 3u₀, f′ = 0.775 + 0.225u₁
    assert (rows[2]["held_a"], rows[2]["held_f"]) == pytest.approx((4.5, 0.6625), rel=1e-12)
    assert (rows[3]["held_a"], rows[3]["held_f"]) == pytest.approx((1.5, 0.8875), rel=1e-12)
    assert [rows[k]["best_last_quarter"] for k in (1, 2, 3, 4)] == [0.0, 1.0, 1.0, 0.0]
    assert [rows[k]["cells_reaching"] for k in (1, 2, 3, 4)] == [0, 1, 1, 0]
    # 12 steps at the spot: shares 0.4, 0.8, then 1
    assert rows[2]["best_constant"] == pytest.approx(11.2 / 12, rel=1e-12)
    assert out["results"]["v1"][poly]["time_units"] == 6.0  # 12 steps of 0.5
    s = out["results"]["v1"][shape]
    assert s["goals"] == [2, 3] and s["cells"] == 25 + 2 * 2
    # each target's 6 steps earn 0.4 + 0.8 + 4 x 1 at its spot; the control cost is 0.01 ((u₀ + 1) / 2)²
    cost = {2: 0.01 * 0.75**2, 3: 0.01 * 0.25**2}
    assert s["oracle_return_per_seed"] == pytest.approx([2 * 5.2 - 6 * (cost[2] + cost[3])] * 2, rel=1e-12)
    assert s["oracle_constants"] == {"2": pytest.approx([4.5, 0.6625]), "3": pytest.approx([1.5, 0.8875])}
    # one constant builds one lobe count: the cheaper spot's, which earns its target's
    # segment, and all 6 steps of it when that target comes second (the share is built)
    first = [GOALS[np.random.default_rng(seed).integers(2)] for seed in (0, 1)]  # drawn at reset
    assert sorted(first) == [2, 3]
    single = [(5.2 if f == 3 else 6.0) - 12 * cost[3] for f in first]
    assert s["best_single_constant"] == pytest.approx([1.5, 0.8875], rel=1e-12)
    assert s["best_single_constant_return_per_seed"] == pytest.approx(single, rel=1e-12)
    assert out["single_constant_over_oracle"] == pytest.approx(np.mean(single) / (10.4 - 6 * (cost[2] + cost[3])),
                                                               rel=1e-12)


@pytest.mark.slow
def test_v1_constants_hold_the_reachable_targets():
    """The held-best cells of the achievability table (docs/ENVIRONMENTS.md), seeded as the
    survey seeds them, hold their targets >= 0.5 over the last quarter of an episode:
    three lobe counts besides 8, and ratios 2 and 4."""
    def last_quarter(env_id, cells, key, column):
        (a_lo, a_hi), (f_lo, f_hi) = v1.A_RANGE, v1.F_RANGE
        u = np.array([[2 * (a - a_lo) / (a_hi - a_lo) - 1, 2 * (f - f_lo) / (f_hi - f_lo) - 1] for a, f, _ in cells],
                     np.float32)
        env = gym.make_vec(env_id, num_envs=len(cells), vectorization_mode="vector_entry_point")
        env.reset(seed=[s for *_, s in cells])
        steps = gym.spec(env_id).max_episode_steps
        held = []
        for t in range(steps):
            _, _, terminated, _, info = env.step(u)
            assert not terminated.any()
            if t >= steps - steps // 4:
                held.append([info[key][i, column(c)] for i, c in enumerate(cells)])
        return np.mean(held, axis=0)

    grid = lambda a, f: round(a / 0.25) * 19 + round((f - 0.55) / 0.025)  # the survey's member index = seed
    lobes = {4: (3.5, 0.9), 5: (2.0, 0.95), 9: (1.5, 0.7)}
    cells = [(a, f, grid(a, f)) for a, f in lobes.values()]
    shares = last_quarter("drop_env/DropPolygon-v1", cells, "lobe_shares",
                          lambda c: list(lobes)[cells.index(c)] - 1)
    assert np.all(shares >= 0.5), shares
    ratios = {2: (6.0, 0.675), 4: (4.75, 0.8)}
    cells = [(a, f, grid(a, f)) for a, f in ratios.values()]
    scores = last_quarter("drop_env/DropLocking-v1", cells, "lock_scores", lambda c: (1, 2, 4, 8).index(
        list(ratios)[cells.index(c)]))
    assert np.all(scores >= 0.5), scores


@pytest.mark.parametrize("env_id", V1)
def test_pickled_and_copied_v1_envs_continue_identically(env_id):
    """The shape task's schedule (its generators) travels with the env."""
    import copy
    import pickle

    kw = dict(hold_range=(8.0, 12.0)) if "Shape" in env_id else {}
    env = gym.make(env_id, **kw).unwrapped
    env.reset(seed=3)
    for _ in range(3):
        env.step(np.zeros(2, np.float32))
    twins = [env, pickle.loads(pickle.dumps(env)), copy.copy(env)]
    runs = []
    for e in twins:
        runs.append([(flat(o), r) for o, r, *_ in (e.step(u) for u in
                     np.random.default_rng(0).uniform(-1, 1, (6, 2)).astype(np.float32))])
    assert runs[0] == runs[1] == runs[2]


@pytest.mark.parametrize("copy_info_dict", [pytest.param(False, marks=pytest.mark.slow), True])
def test_shape_trains_with_sb3_her(copy_info_dict):
    """SB3's HerReplayBuffer relabels through the adapter's env_method("compute_reward"):
    with the stored infos (copy_info_dict=True) or without them (cost and penalty 0)."""
    from stable_baselines3 import SAC, HerReplayBuffer

    from drop_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("drop_env/DropShape-v1", num_envs=2, seed=0, max_episode_steps=6)
    model = SAC("MultiInputPolicy", venv, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future",
                                          copy_info_dict=copy_info_dict),
                learning_starts=12, batch_size=8, seed=0, device="cpu")
    model.learn(total_timesteps=20)
    assert model.num_timesteps == 20
    info = {"reward_task": 0.3}  # no cost or penalty entries: they count 0
    assert venv.env_method("compute_reward", np.eye(6)[[1]], np.eye(6)[[1, 2]], [info, {}], indices=[0])[0].tolist() \
        == [1.0, 0.0]


def test_her_trains_through_gym_make():
    """Through gym.make's wrappers (whose ``compute_reward`` SB3's check_env cannot see:
    it checks ``env.unwrapped``, test_sb3_check_env) SB3's HerReplayBuffer still reaches
    the env's compute_reward, and SAC trains on it."""
    model, env = her_sac("drop_env/DropShape-v1")
    achieved, desired = np.eye(6)[[1, 1]], np.eye(6)[[1, 2]]
    infos = [{"reward_control": -0.25}, {}]
    assert model.get_env().env_method("compute_reward", achieved, desired, infos, indices=[0])[0].tolist() \
        == env.unwrapped.compute_reward(achieved, desired, infos).tolist() == [0.75, 0.0]


def test_step_check_compares_the_same_members(capsys):
    """benchmarks/v1_step_check.py on two members for two steps: its JSON line holds the
    agreement of dt = 0.04 with dt = 0.001, which is tight this early."""
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "v1_step_check.py"
    spec = importlib.util.spec_from_file_location("v1_step_check", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["--ids", "drop_env/DropPolygon-v1", "--cells", "1", "--random", "1", "--steps", "2"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    row = out["ids"]["drop_env/DropPolygon-v1"]["0.04"]
    assert out["reference_dt"] == 0.001 and row["ended_at_one_dt_only"] == 0
    assert 0 < row["max_abs_d_mean_reward"] < 1e-3 < max(map(abs, row["mean_reward_range"]))
