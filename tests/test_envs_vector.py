"""The vector drop environments and the SB3 adapter: one kernel call for n members, equal
to n single envs step by step (bitwise), SAME_STEP autoreset, time limits."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import drop_env  # noqa: F401

IDS = ["drop_env/DropPolygon-v0", "drop_env/DropLocking-v0"]
FAST = dict(control_interval=0.1)


def make_vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **FAST, **kw)


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_declares_autoreset_and_spaces(env_id):
    env = make_vec(env_id, 3)
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert env.num_envs == 3
    assert env.observation_space.shape == (3, 30) and env.action_space.shape == (3, 2)
    assert env.metadata["render_fps"] == 10
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 30) and obs.dtype == np.float32


@pytest.mark.parametrize("env_id", IDS)
def test_vector_equals_single_envs_through_autoreset(env_id):
    """Seeded s, member i equals a single env seeded s + i: rewards, observations, flags
    and infos, across a time-limit truncation and the SAME_STEP reset that follows."""
    n, limit, steps, seed = 3, 4, 7, 21
    venv = make_vec(env_id, n, max_episode_steps=limit)
    singles = [gym.make(env_id, max_episode_steps=limit, **FAST) for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    for i in range(n):
        assert vobs[i].tobytes() == sobs[i].tobytes()
    actions = np.random.default_rng(1).uniform(-1.2, 1.2, (steps, n, 2)).astype(np.float32)
    score = "polygon_share" if "Polygon" in env_id else "lock_score"
    truncations = 0
    for t in range(steps):
        vobs, vr, vterm, vtrunc, vinfo = venv.step(actions[t])
        truncations += int(vtrunc.sum())
        for i, e in enumerate(singles):
            o, r, term, trunc, info = e.step(actions[t, i])
            assert (vterm[i], vtrunc[i]) == (term, trunc)
            assert vr[i] == r and vinfo[score][i] == info[score]
            if term or trunc:
                assert vinfo["_final_obs"][i]
                assert vinfo["final_obs"][i].tobytes() == o.tobytes()
                o, _ = e.reset()  # the single env continues its RNG, as the member does
            assert vobs[i].tobytes() == o.tobytes(), (t, i)
    assert truncations == n  # every member crossed one time limit


def test_vector_blow_up_resets_only_that_member():
    venv = gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point",
                        dt=0.01, sample_every=2, control_interval=0.2, a_range=(0.0, 2000.0))
    venv.reset(seed=0)
    u = np.array([[1.0, 0.0], [-1.0, 0.0]], np.float32)  # member 0 at a′ = 2000, member 1 unforced
    for _ in range(20):
        obs, r, term, trunc, info = venv.step(u)
        if term.any():
            break
    assert term.tolist() == [True, False]
    assert info["instability"][0] and info["instability"][1] == ""
    assert r[0] == -10.0
    assert np.all(np.isfinite(info["final_obs"][0]))
    assert venv.unwrapped.core.elapsed[0] == 0 and venv.unwrapped.core.state.alive.all()
    np.testing.assert_array_equal(obs[0, -2:], [0.0, 0.0])  # a fresh episode: forcing off


def test_vector_reset_mask_and_seed_list():
    venv = make_vec(IDS[1], 3)
    obs, _ = venv.reset(seed=[5, 6, 7])
    single = gym.make(IDS[1], **FAST)
    assert obs[1].tobytes() == single.reset(seed=6)[0].tobytes()
    venv.step(np.zeros((3, 2), np.float32))
    before = venv.unwrapped.core.state.positions.copy()
    venv.reset(options={"reset_mask": np.array([False, True, False])})
    after = venv.unwrapped.core.state.positions
    assert np.array_equal(before[0], after[0]) and not np.array_equal(before[1], after[1])
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(ValueError, match="action"):
        venv.step(np.zeros((2, 2)))


def test_sb3_adapter_matches_the_vector_env():
    from drop_env.envs.sb3 import make_sb3_vec_env

    n, limit = 2, 3
    sb3 = make_sb3_vec_env(IDS[0], num_envs=n, seed=4, max_episode_steps=limit, **FAST)
    venv = make_vec(IDS[0], n, max_episode_steps=limit)
    o1 = sb3.reset()
    o2, _ = venv.reset(seed=4)
    assert o1.tobytes() == o2.tobytes()
    u = np.full((n, 2), 0.25, np.float32)
    for t in range(limit):
        o1, r1, d1, infos = sb3.step(u)
        o2, r2, te, tr, info = venv.step(u)
        assert o1.tobytes() == o2.tobytes() and np.array_equal(r1, r2.astype(np.float32))
        assert d1.tolist() == (te | tr).tolist()
    assert d1.all()
    for i in range(n):
        assert infos[i]["TimeLimit.truncated"] is True
        assert infos[i]["terminal_observation"].tobytes() == info["final_obs"][i].tobytes()
    assert sb3.get_attr("num_envs") == [n, n]
    assert sb3.env_is_wrapped(gym.Wrapper) == [False, False]


def test_sb3_ppo_runs_on_the_adapter():
    from stable_baselines3 import PPO

    from drop_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(IDS[1], num_envs=4, seed=0, max_episode_steps=8, **FAST)
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=32)
    assert model.num_timesteps == 32
