"""The vector drop environments and the SB3 adapter: one kernel call for n members, equal
to Gymnasium's own SyncVectorEnv of n single envs step by step (bitwise: observations,
rewards, flags, every info entry and its mask) in each autoreset mode, Gymnasium's vector
wrappers on top, time limits, seeds, and the SB3 adapter's infos and options."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import drop_env  # noqa: F401
from info_checks import assert_same_info

IDS = ["drop_env/DropPolygon-v0", "drop_env/DropLocking-v0"]
FAST = dict(control_interval=0.1)


def make_vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **FAST, **kw)


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_declares_autoreset_and_spaces(env_id):
    env = make_vec(env_id, 3)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP  # Gymnasium's default
    assert make_vec(env_id, 3, autoreset_mode="SameStep").metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert env.num_envs == 3
    assert env.observation_space.shape == (3, 30) and env.action_space.shape == (3, 2)
    assert env.metadata["render_fps"] == 10
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 30) and obs.dtype == np.float32
    with pytest.raises(ValueError, match="autoreset_mode='sometimes'"):
        make_vec(env_id, 3, autoreset_mode="sometimes")


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=lambda m: m.name)
@pytest.mark.parametrize("env_id", IDS)
def test_vector_equals_gymnasiums_sync_vector_env(env_id, mode):
    """Seeded s, the batched env equals SyncVectorEnv over single envs seeded s, s+1, ...:
    observations, rewards, flags and the whole info (with final_obs / final_info and every
    ``_key`` mask), across time-limit truncations and the autoresets that follow. The
    final info of a member reset in the step holds the forcing its last step applied."""
    n, limit, steps, seed = 3, 4, 10, 21
    ours = make_vec(env_id, n, max_episode_steps=limit, autoreset_mode=mode)
    theirs = SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=limit, **FAST)] * n, autoreset_mode=mode)
    o1, i1 = ours.reset(seed=seed)
    o2, i2 = theirs.reset(seed=seed)
    assert o1.tobytes() == o2.tobytes() and i1 == i2 == {}
    actions = np.random.default_rng(1).uniform(-1.2, 1.2, (steps, n, 2)).astype(np.float32)
    ended = 0
    for t in range(steps):
        r1, r2 = ours.step(actions[t]), theirs.step(actions[t])
        for k, (x, y) in enumerate(zip(r1[:4], r2[:4])):
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), (t, k)
        assert_same_info(r1[4], r2[4], t)
        ended += int((r1[2] | r1[3]).sum())
        if mode is AutoresetMode.SAME_STEP and "final_info" in r1[4]:
            np.testing.assert_array_equal(r1[4]["final_info"]["a"], np.where(r1[3], r2[4]["final_info"]["a"], 0.0))
            assert np.all(r1[4]["final_info"]["a"][r1[3]] > 0)  # the a′ the last step applied, not the reset's 0
    assert ended == 2 * n  # every member crossed two time limits


def test_gymnasium_vector_wrappers_accept_the_env():
    from gymnasium.wrappers import vector as W

    env = make_vec(IDS[1], 2, max_episode_steps=3)
    env = W.RecordEpisodeStatistics(W.FlattenObservation(W.NormalizeObservation(env)))
    env = W.TransformObservation(env, lambda o: 2 * o, env.observation_space)
    env = W.DictInfoToList(W.ClipReward(W.NormalizeReward(env), -5.0, 5.0))
    obs, infos = env.reset(seed=0)
    assert obs.shape == (2, 30) and infos == [{}, {}]
    episodes = 0
    for _ in range(8):
        obs, reward, term, trunc, infos = env.step(np.zeros((2, 2), np.float32))
        assert np.all(np.isfinite(obs)) and len(infos) == 2
        episodes += sum("episode" in d for d in infos)
    assert episodes == 4  # 8 steps = 2 × (3 steps + 1 reset step) per member


def test_disabled_autoreset_leaves_resets_to_the_user():
    env = make_vec(IDS[0], 2, max_episode_steps=2, autoreset_mode=AutoresetMode.DISABLED)
    env.reset(seed=0)
    u = np.zeros((2, 2), np.float32)
    env.step(u)
    *_, trunc, info = env.step(u)
    assert trunc.all() and "final_obs" not in info
    with pytest.raises(ValueError, match=r"members \[0, 1\] ended.*reset_mask"):
        env.step(u)
    env.reset(options={"reset_mask": np.array([True, True])})
    assert not env.step(u)[3].any()


def test_vector_blow_up_resets_only_that_member():
    venv = gym.make_vec(IDS[0], num_envs=2, vectorization_mode="vector_entry_point", dt=0.01, sample_every=2,
                        control_interval=0.2, a_range=(0.0, 2000.0), autoreset_mode=AutoresetMode.SAME_STEP)
    venv.reset(seed=0)
    u = np.array([[1.0, 0.0], [-1.0, 0.0]], np.float32)  # member 0 at a′ = 2000, member 1 unforced
    for _ in range(20):
        obs, r, term, trunc, info = venv.step(u)
        if term.any():
            break
    assert term.tolist() == [True, False]
    final = info["final_info"]
    assert final["_instability"].tolist() == [True, False] and "at substep" in final["instability"][0]
    assert info["_instability"].tolist() == [False, True] and info["instability"][1] == ""
    assert r[0] == -10.0 and final["reward_instability"][0] == -10.0
    assert np.all(np.isfinite(info["final_obs"][0]))
    assert venv.unwrapped.core.elapsed[0] == 0 and venv.unwrapped.core.state.alive.all()
    np.testing.assert_array_equal(obs[0, -2:], [0.0, 0.0])  # a fresh episode: forcing off


def test_vector_reset_mask_and_seeds():
    venv = make_vec(IDS[1], 3)
    obs, _ = venv.reset(seed=[5, 6, 7])
    single = gym.make(IDS[1], **FAST)
    assert obs[1].tobytes() == single.reset(seed=6)[0].tobytes()
    assert venv.reset(seed=np.int64(5))[0].tobytes() == obs.tobytes()  # 5, 6, 7 again
    venv.step(np.zeros((3, 2), np.float32))
    before = venv.unwrapped.core.state.positions.copy()
    venv.reset(options={"reset_mask": np.array([False, True, False])})
    after = venv.unwrapped.core.state.positions
    assert np.array_equal(before[0], after[0]) and not np.array_equal(before[1], after[1])
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([True])})
    with pytest.raises(TypeError, match="reset_mask.*boolean"):
        venv.reset(options={"reset_mask": np.array([0, 1, 0])})
    with pytest.raises(ValueError, match="action"):
        venv.step(np.zeros((2, 2)))


def test_reset_takes_the_known_options_only():
    """An unknown ``reset(options=...)`` key is refused, naming the known ones: none for a
    single env, ``reset_mask`` for a vector env; Gymnasium's SyncVectorEnv takes the mask
    itself and hands the single envs what is left."""
    single = gym.make(IDS[0], **FAST)
    single.reset(seed=0, options={})
    with pytest.raises(ValueError, match=r"^reset\(options=...\) has unknown key\(s\) \['start'\]; this env takes "
                                         r"no options: give None or \{\}$"):
        single.reset(options={"start": "lattice"})
    with pytest.raises(TypeError, match=r"^options=5 must be a dict or None$"):
        single.reset(options=5)
    venv = make_vec(IDS[0], 2)
    venv.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(ValueError, match=r"^reset\(options=...\) has unknown key\(s\) \['reset_masks'\]; the known "
                                         r"keys are \['reset_mask'\]$"):
        venv.reset(options={"reset_masks": np.array([True, False])})
    with pytest.raises(TypeError, match=r"^options=5 must be a dict or None \(keys: \['reset_mask'\]\)$"):
        venv.reset(options=5)
    sync = SyncVectorEnv([lambda: gym.make(IDS[0], **FAST)] * 2)
    sync.reset(seed=0)
    assert sync.reset(options={"reset_mask": np.array([False, True])})[0].shape == (2, 30)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['start'\]"):
        sync.reset(options={"start": "lattice"})


@pytest.mark.parametrize("seed, error, match", [
    (1.5, TypeError, r"seed=1\.5 must be an integer >= 0"),
    ("7", TypeError, r"seed='7' must be an integer"),
    (-1, ValueError, r"seed=-1 must be an integer >= 0"),
    ([1, 2.5, 3], TypeError, r"seed\[1\]=2\.5"),
    ([1, 2], ValueError, r"seed has 2 entries; give one per env \(3\)"),
])
def test_bad_vector_seeds_name_the_value(seed, error, match):
    venv = make_vec(IDS[0], 3)
    with pytest.raises(error, match=match):
        venv.reset(seed=seed)


def test_sb3_adapter_matches_single_envs_and_reports_the_last_step():
    """The adapter's infos of a member that ended carry that step's entries (the a′ and f′
    it applied) and its last observation, as single envs give them."""
    from drop_env.envs.sb3 import make_sb3_vec_env

    n, limit = 2, 3
    sb3 = make_sb3_vec_env(IDS[0], num_envs=n, seed=4, max_episode_steps=limit, **FAST)
    singles = [gym.make(IDS[0], max_episode_steps=limit, **FAST) for _ in range(n)]
    o1 = sb3.reset()
    for i, e in enumerate(singles):
        assert o1[i].tobytes() == e.reset(seed=4 + i)[0].tobytes()
    u = np.array([[1.0, 1.0], [0.25, -0.5]], np.float32)
    for t in range(limit):
        o1, r1, d1, infos = sb3.step(u)
        for i, e in enumerate(singles):
            o, r, term, trunc, info = e.step(u[i])
            assert np.float32(r) == r1[i] and d1[i] == (term or trunc)
            assert sorted(infos[i]) == sorted(list(info) + ["TimeLimit.truncated"]
                                              + (["terminal_observation"] if d1[i] else []))
            for k, v in info.items():
                assert np.array_equal(infos[i][k], v), (t, i, k)
            if d1[i]:
                assert infos[i]["terminal_observation"].tobytes() == o.tobytes()
                assert infos[i]["TimeLimit.truncated"] is True
                o, _ = e.reset()
            assert o1[i].tobytes() == o.tobytes()
    assert d1.all() and infos[0]["a"] == 8.0 and infos[0]["f"] == 2.0
    assert sb3.get_attr("num_envs") == [n, n]
    assert sb3.env_is_wrapped(gym.Wrapper) == [False, False]


def test_sb3_reset_keeps_the_options_of_set_options():
    from drop_env.envs.sb3 import make_sb3_vec_env

    sb3 = make_sb3_vec_env(IDS[1], num_envs=2, seed=0, max_episode_steps=5, **FAST)
    sb3.reset()
    sb3.step(np.ones((2, 2), np.float32))
    before = sb3.venv.core.state.positions.copy()
    sb3.set_options({"reset_mask": np.array([False, True])})
    sb3.reset()
    after = sb3.venv.core.state.positions
    assert np.array_equal(before[0], after[0]) and not np.array_equal(before[1], after[1])
    sb3.set_options([{"reset_mask": np.array([True, False])}, {}])
    with pytest.raises(ValueError, match="one options dict for all members"):
        sb3.reset()


def test_sb3_adapter_needs_same_step():
    from drop_env.envs.sb3 import DropSB3VecEnv

    with pytest.raises(ValueError, match="SAME_STEP"):
        DropSB3VecEnv(make_vec(IDS[0], 2).unwrapped)


def test_sb3_ppo_runs_on_the_adapter():
    from stable_baselines3 import PPO

    from drop_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(IDS[1], num_envs=4, seed=0, max_episode_steps=8, **FAST)
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=32)
    assert model.num_timesteps == 32
