"""The single drop environments: API checkers, seeding, actions, keywords, blow-ups,
pickling, and exact facts of the rewards."""
from __future__ import annotations

import pickle

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import drop_env  # noqa: F401  (registers the ids)
from drop_env.envs import DropLockingEnv, DropPolygonEnv

IDS = ["drop_env/DropPolygon-v0", "drop_env/DropLocking-v0"]
FAST = dict(control_interval=0.1)  # 100 substeps a step keeps the suite quick


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for u in actions:
        obs, r, *_ = env.step(u)
        out.append(obs)
        rewards.append(r)
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(env_id, **FAST).unwrapped, skip_render_check=False)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(env_id, **FAST).unwrapped, warn=True)


def test_registration_and_time_limit():
    env = gym.make(IDS[0], **FAST)
    assert env.spec.max_episode_steps == drop_env.envs.MAX_EPISODE_STEPS == 200
    assert env.spec.vector_entry_point == "drop_env.envs.polygon:DropPolygonVectorEnv"
    env = gym.make(IDS[1], max_episode_steps=3, **FAST)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_rollout_bitwise(env_id):
    actions = np.random.default_rng(5).uniform(-1, 1, (6, 2)).astype(np.float32)
    o1, r1 = rollout(gym.make(env_id, **FAST), 7, actions)
    o2, r2 = rollout(gym.make(env_id, **FAST), 7, actions)
    assert o1.tobytes() == o2.tobytes() and r1.tobytes() == r2.tobytes()
    o3, _ = rollout(gym.make(env_id, **FAST), 8, actions)
    assert not np.array_equal(o1[0], o3[0])


def test_reset_draws_the_documented_perturbation():
    p = 0.02
    env = DropPolygonEnv(obs_mode="full", perturbation=p, **FAST)
    obs, _ = env.reset(seed=11)
    N = env.network.n_masses
    positions = obs[: 2 * N].reshape(N, 2)
    expected = env.core.equilibrium.copy()
    expected[1:] += seeding.np_random(11)[0].normal(0.0, p, size=(N - 1, 2))
    np.testing.assert_array_equal(positions, expected.astype(np.float32))
    assert np.all(obs[2 * N: 4 * N] == 0)  # at rest
    np.testing.assert_array_equal(obs[-4:], [0.0, 1.0, 0.0, 0.0])  # sin φ, cos φ, a′, f′
    # reset() without a seed continues the env's RNG: a new draw
    assert not np.array_equal(env.reset()[0], obs)


def test_feature_observation_layout():
    env = DropLockingEnv(**FAST)
    assert env.observation_space.shape == (30,) and env.observation_space.dtype == np.float32
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.array([1.0, -1.0], np.float32))
    np.testing.assert_allclose(obs[-2:], [8.0, 1.0])  # a′ = a_max, f′ = f_min
    phase = env.core.state.phase[0]
    np.testing.assert_allclose(obs[-4:-2], [np.sin(phase), np.cos(phase)], rtol=1e-6)
    assert abs(phase - np.mod(2 * np.pi * 1.0 * 0.1, 2 * np.pi)) < 1e-9  # f′ t over one interval


@pytest.mark.parametrize("bad", [np.array([np.nan, 0.0]), np.array([0.0, np.inf]), np.zeros(3), np.zeros((1, 2))])
def test_bad_actions_raise(bad):
    env = DropPolygonEnv(**FAST)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_range_actions_are_clipped():
    a = DropPolygonEnv(**FAST)
    b = DropPolygonEnv(**FAST)
    a.reset(seed=3)
    b.reset(seed=3)
    oa, ra, *_, ia = a.step(np.array([5.0, -7.0]))
    ob, rb, *_, ib = b.step(np.array([1.0, -1.0]))
    assert oa.tobytes() == ob.tobytes() and ra == rb
    assert ia["a"] == 8.0 and ia["f"] == 1.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(dt=-1.0), "dt"),
    (dict(damping="viscous"), "damping"),
    (dict(rule="hexagonal"), "rule"),
    (dict(layers=(1, 2)), "layers"),
    (dict(a_range=(3.0, 1.0)), "a_range"),
    (dict(f_range=(1.0, float("nan"))), "f_range"),
    (dict(control_interval=0.0), "control_interval"),
    (dict(control_interval=0.105), "sample_every"),
    (dict(sample_every=0), "sample_every"),
    (dict(perturbation=-0.1), "perturbation"),
    (dict(obs_mode="pixels"), "obs_mode"),
    (dict(control_cost=-1.0), "control_cost"),
    (dict(backend="cuda"), "backend"),
    (dict(render_mode="ansi"), "render_mode"),
    (dict(f_range=(1.0, 60.0)), "sample_every"),
    (dict(target_lobes=13), "target_lobes"),
    (dict(target_lobes=0), "target_lobes"),
    (dict(layer=0), "layer"),
])
def test_bad_polygon_keywords_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DropPolygonEnv(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(target_ratio=0), "target_ratio"),
    (dict(target_ratio=8, lock_periods=8), "lock_periods"),
    (dict(lock_tolerance=0.0), "lock_tolerance"),
    (dict(response_floor=-1.0), "response_floor"),
    (dict(control_interval=10.0, lock_periods=4), "lock_periods"),
])
def test_bad_locking_keywords_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DropLockingEnv(**kwargs)


def test_unknown_keyword_raises():
    with pytest.raises(TypeError, match="target_lobs"):
        gym.make(IDS[0], target_lobs=4)
    with pytest.raises(TypeError, match="target_lobes"):  # a polygon keyword on the locking env
        DropLockingEnv(target_lobes=4)


@pytest.mark.parametrize("cls", [DropPolygonEnv, DropLockingEnv])
def test_blow_up_terminates_cleanly(cls):
    env = cls(dt=0.01, a_range=(2000.0, 2000.0), sample_every=2, control_interval=0.2,
              instability_penalty=7.5, control_cost=0.5)
    env.reset(seed=0)
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        if terminated:
            break
    assert terminated and not truncated
    assert np.all(np.isfinite(obs))
    assert info["instability"] and "at substep" in info["instability"]
    assert info["reward_instability"] == -7.5 and info["reward_task"] == 0.0
    assert reward == -7.5 - 0.5  # penalty and the control cost of a′ = a_max


def test_round_drop_earns_nothing():
    """No perturbation, no forcing: the drop stays at its equilibrium, the deformation is
    exactly zero, and the floor makes the share 0 rather than 0/0."""
    env = DropPolygonEnv(perturbation=0.0, target_lobes=8, **FAST)
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.array([-1.0, 0.0], np.float32))  # a′ = a_min = 0
    assert reward == 0.0 and info["deformation"] == 0.0


def test_symmetric_drop_deforms_only_in_multiples_of_eight():
    """Forcing an unperturbed drop keeps the 8-fold symmetry of the lattice: all its
    deformation of the outer ring lies in lobe count 8 (lobes 1..12, multiples of 8: 8)."""
    env = DropPolygonEnv(perturbation=0.0, target_lobes=8, **FAST)
    env.reset(seed=0)
    for _ in range(3):
        _, reward, *_, info = env.step(np.array([0.2, 0.0], np.float32))
    shares = info["lobe_shares"]
    assert info["dominant_lobes"] == 8 and info["deformation"] > 1e-3
    assert np.all(np.delete(shares, 7) < 1e-20)
    assert reward == shares[7] > 0.5


@pytest.mark.parametrize("env_id", IDS)
def test_pickled_env_continues_identically(env_id):
    env = gym.make(env_id, **FAST)
    env.reset(seed=2)
    env.step(np.array([0.3, -0.2], np.float32))
    for dumps in (pickle.dumps, cloudpickle.dumps):
        copy = pickle.loads(dumps(env))
        u = np.array([-0.5, 0.7], np.float32)
        a, b = env.unwrapped, copy.unwrapped
        sa, sb = a.core.state, b.core.state
        assert sa.positions.tobytes() == sb.positions.tobytes()
        oa = a.step(u)
        ob = b.step(u)
        assert oa[0].tobytes() == ob[0].tobytes() and oa[1] == ob[1]
        a.reset(seed=2)
        a.step(np.array([0.3, -0.2], np.float32))


def test_render_fps_follows_the_control_interval():
    assert DropPolygonEnv().metadata["render_fps"] == 2
    assert DropPolygonEnv(control_interval=0.1).metadata["render_fps"] == 10
    assert DropPolygonEnv(control_interval=4.0).metadata["render_fps"] == 1
    assert DropPolygonEnv.metadata["render_fps"] == 2  # the class default is the registered setting


def test_reset_restores_every_state_field_bitwise_with_adaptive_stepping():
    """A used env reset with a seed is bitwise a fresh one seeded alike, the adaptive
    integrator's carried step size and the force-evaluation count included."""
    kw = dict(integrator="dopri5", adaptive=True, dt=0.05, rtol=1e-10, sample_every=2, backend="numpy")
    actions = np.random.default_rng(3).uniform(-1, 1, (40, 2)).astype(np.float32)
    used = DropPolygonEnv(**kw)
    rollout(used, 5, actions[:7])
    fresh = DropPolygonEnv(**kw)
    o_used, r_used = rollout(used, 123, actions)
    o_fresh, r_fresh = rollout(fresh, 123, actions)
    assert o_used.tobytes() == o_fresh.tobytes() and r_used.tobytes() == r_fresh.tobytes()
    from dataclasses import fields

    for f in fields(type(used.core.state)):
        a, b = getattr(used.core.state, f.name), getattr(fresh.core.state, f.name)
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f.name


@pytest.mark.parametrize("env_id", IDS)
def test_closed_env_refuses_step_and_reset(env_id):
    from gymnasium.error import ClosedEnvironmentError

    env = gym.make(env_id, **FAST)
    env.reset(seed=0)
    env.close()
    env.close()  # closing twice is allowed
    with pytest.raises(ClosedEnvironmentError, match="closed"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ClosedEnvironmentError, match="closed"):
        env.reset(seed=0)
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **FAST)
    venv.reset(seed=0)
    venv.close()
    with pytest.raises(ClosedEnvironmentError, match="closed"):
        venv.step(np.zeros((2, 2), np.float32))
    with pytest.raises(ClosedEnvironmentError, match="closed"):
        venv.reset()


def test_copy_is_independent_of_the_original():
    import copy

    for env in (DropLockingEnv(**FAST),
                gym.make_vec(IDS[1], num_envs=2, vectorization_mode="vector_entry_point", **FAST)):
        vector = hasattr(env, "num_envs")
        u = np.full((2, 2) if vector else (2,), 0.5, np.float32)
        env.reset(seed=1)
        env.step(u)
        twin = copy.copy(env)
        before = env.core.state.positions.copy()
        o_twin = twin.step(u)[0]
        assert np.array_equal(env.core.state.positions, before)  # the copy stepped alone
        assert env.step(u)[0].tobytes() == o_twin.tobytes()  # and as the original would


def test_pickled_env_carries_no_compiled_code():
    """An unpickled env rebuilds its kernel from the config: a numba dispatcher pickled by
    value would be compiled again, without the cache, in the process that loads it (what
    made resumed trainings slow)."""
    from numba.core.dispatcher import Dispatcher

    found = []

    class Spy(pickle.Pickler):
        def reducer_override(self, obj):
            if isinstance(obj, Dispatcher):
                found.append(obj)
            return NotImplemented

    env = gym.make(IDS[1], **FAST)
    env.reset(seed=0)
    import io

    Spy(io.BytesIO()).dump(env)
    assert found == []
    twin = pickle.loads(pickle.dumps(env))
    assert type(twin.unwrapped.core.kernel) is type(env.unwrapped.core.kernel)
    assert twin.unwrapped.core.kernel.scene == env.unwrapped.core.config.scene


@pytest.mark.parametrize("action, error, match", [
    (np.array([0.5 + 1j, 0.0]), TypeError, r"dtype complex128; give real numbers"),
    (np.array(["a", "b"]), TypeError, r"dtype <U1; give real numbers"),
    (np.array([True, False]), TypeError, r"dtype bool"),
])
def test_actions_of_the_wrong_type_raise(action, error, match):
    import warnings

    env = DropPolygonEnv(**FAST)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way
        with pytest.raises(error, match=match):
            env.step(action)


def test_numpy_scalars_are_accepted_as_numbers():
    env = DropPolygonEnv(target_lobes=np.int64(4), dt=np.float64(1e-3), control_interval=np.float32(0.125),
                         sample_every=np.int32(25), perturbation=np.float64(0.02), a_range=(np.int64(0), np.float32(6)),
                         layers=(1, np.int64(8), 16, 24), render_size=(np.int64(64), 64))
    assert env.core.task.task.target_lobes == 4 and type(env.core.task.task.target_lobes) is int
    cfg = env.core.config
    assert (type(cfg.control_interval), type(cfg.sample_every), cfg.a_range, cfg.layers) == (float, int, (0.0, 6.0),
                                                                                            (1, 8, 16, 24))
    env.reset(seed=np.int64(3))
    assert DropLockingEnv(target_ratio=np.int64(2), lock_periods=np.uint8(16), **FAST).core.task.task.target_ratio == 2
    venv = gym.make_vec(IDS[0], num_envs=np.int64(2), vectorization_mode="vector_entry_point",
                        max_episode_steps=np.int64(3), **FAST)
    assert venv.num_envs == 2 and venv.action_space.shape == (2, 2)


@pytest.mark.parametrize("cls, kwargs, error, match", [
    (DropPolygonEnv, dict(deform_floor="x"), TypeError, r"deform_floor='x' must be a real number"),
    (DropPolygonEnv, dict(target_lobes=4.0), TypeError, r"target_lobes=4\.0 must be an integer"),
    (DropPolygonEnv, dict(target_lobes=True), TypeError, r"target_lobes=True must be an integer"),
    (DropPolygonEnv, dict(perturbation="0.1"), TypeError, r"perturbation='0\.1' must be a real number"),
    (DropPolygonEnv, dict(control_cost=np.nan), ValueError, r"control_cost=nan must be a finite number"),
    (DropPolygonEnv, dict(adaptive="yes"), TypeError, r"adaptive='yes' must be True or False"),
    (DropPolygonEnv, dict(stability=0.1), TypeError, r"stability=0\.1 must be a drop_env\.Stability"),
    (DropPolygonEnv, dict(render_size=(64.5, 64)), TypeError, r"render_size\[0\]=64\.5 must be an integer"),
    (DropLockingEnv, dict(lock_tolerance="tight"), TypeError, r"lock_tolerance='tight' must be a real number"),
    (DropLockingEnv, dict(layer=1.0), TypeError, r"layer=1\.0 must be an integer"),
])
def test_keywords_of_the_wrong_type_name_the_value(cls, kwargs, error, match):
    with pytest.raises(error, match=match):
        cls(**kwargs)


def test_bad_seed_and_num_envs_name_the_value():
    env = DropPolygonEnv(**FAST)
    with pytest.raises(TypeError, match=r"seed=1\.5 must be an integer"):
        env.reset(seed=1.5)
    with pytest.raises(TypeError, match=r"num_envs=2\.0 must be an integer"):
        gym.make_vec(IDS[0], num_envs=2.0, vectorization_mode="vector_entry_point", **FAST)


def test_config_builds_its_scene_once():
    from drop_env.envs.config import EnvConfig

    cfg = EnvConfig()
    assert cfg.scene is cfg.scene
    assert pickle.loads(pickle.dumps(cfg)) == cfg
