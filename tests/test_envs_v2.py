"""The v2 environments: the API checkers, registration, the held constants against the
tongue map, starts (relaxed, held, random: seeded, cached, refused when unknown), the
interval observation and its phase parts, goals of one kind, dynamics that vary (their
ranges refused when empty, negative or not finite; impulses that blow the network up end
the episode with the reason), and vector envs equal to single envs bitwise."""
from __future__ import annotations

import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import drop_env  # noqa: F401  (registers the ids)
from drop_env.envs import v1, v2
from drop_env.envs.interval import phase_parts
from drop_env.kernel.reading import power_sums
from drop_env.envs.shape import DropShapeV2Env
from drop_env.envs.starts import CACHE_ENV, HeldProtocol, build_pool
from env_checkers import gymnasium_check, her_sac, sb3_check
from info_checks import assert_same_info, flat

V2 = ["drop_env/DropPolygon-v2", "drop_env/DropLocking-v2", "drop_env/DropShape-v2"]
SHORT_HOLDS = dict(hold_range=(8.0, 20.0))
MAP = Path(__file__).resolve().parents[1] / "docs" / "data" / "tongues" / "tongues.npz"
# A pool that is quick to build: only the 8-lobed drop (it holds from the first steps).
QUICK = dict(held_constants=((8, 6.0, 0.65),), held_protocol=HeldProtocol(settle=40.0, window=8.0, seeds=2, snapshots=4))


@pytest.fixture(scope="module", autouse=True)
def held_cache(request, tmp_path_factory):
    """The default held pool is built once per machine, in pytest's own cache folder (a
    pool is checksummed and keyed by everything it depends on, so reusing it is safe)."""
    old = os.environ.get(CACHE_ENV)
    cache = getattr(request.config, "cache", None)
    folder = cache.mkdir("drop_env") if cache is not None else tmp_path_factory.mktemp("drop_env")
    os.environ[CACHE_ENV] = str(folder)
    yield folder
    if old is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = old


def action(a, f):
    """The action that maps to (a′, f′) in the v1/v2 box."""
    (a_lo, a_hi), (f_lo, f_hi) = v1.A_RANGE, v1.F_RANGE
    return np.array([2 * (a - a_lo) / (a_hi - a_lo) - 1, 2 * (f - f_lo) / (f_hi - f_lo) - 1], np.float32)


HOLD = {n: action(a, f) for n, a, f in v2.HELD_CONSTANTS}


@pytest.mark.parametrize("env_id", V2)
def test_gymnasium_check_env(env_id):
    gymnasium_check(env_id)


@pytest.mark.parametrize("env_id", V2)
def test_sb3_check_env(env_id):
    sb3_check(env_id)


def test_her_trains_through_gym_make():
    model, _ = her_sac("drop_env/DropShape-v2")
    # a relabelled goal, an achieved share vector, scores its overlap: all of it when reached
    shares = np.array([[0.1, 0.2, 0.0, 0.6, 0.05, 0.0]])
    got = model.get_env().env_method("compute_reward", shares, shares, [{}], indices=[0])[0]
    assert got.tolist() == [shares.astype(np.float32).astype(np.float64).sum()]


def test_registration_and_the_v2_configuration():
    for env_id, task in zip(V2, ("polygon", "locking", "shape")):
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == v2.MAX_EPISODE_STEPS[task] == v1.MAX_EPISODE_STEPS[task]
        cfg = gym.make(env_id).unwrapped.core.config
        assert (cfg.a_range, cfg.f_range, cfg.dt, cfg.n_substeps) == (v1.A_RANGE, v1.F_RANGE, v1.DT, 100)
        assert cfg.obs_mode == "interval" and cfg.held_constants == v2.HELD_CONSTANTS
    polygon, locking, shape = (gym.make(i).unwrapped.core.config for i in V2)
    assert polygon.start == shape.start == "random" and locking.start == "relaxed"
    assert (polygon.b_range, polygon.stiffness_range) == (v2.B_RANGE, v2.STIFFNESS_RANGE)
    assert locking.impulse_rate == v2.IMPULSE_RATE > 0 and shape.impulse_rate == polygon.impulse_rate == 0
    assert gym.make(V2[2]).unwrapped.core.task.task.goal_reward == "overlap"
    # a keyword still overrides the version's default
    assert gym.make(V2[0], start="relaxed", b_range=None).unwrapped.core.config.b_range is None


def test_held_constants_are_the_tongue_maps():
    """v2.HELD_CONSTANTS is data; the rule that chose them, run on the stored map, gives them."""
    from drop_env.analysis import load_tongue_map
    from drop_env.analysis.tongue_report import holding_constants

    assert holding_constants(load_tongue_map(MAP), v1.A_RANGE, v1.F_RANGE) == v2.HELD_CONSTANTS
    assert set(v2.HELD_LOBES) == set(v1.REACHABLE_LOBES)


def test_held_pool_holds_its_shapes_at_spread_phases():
    env = gym.make("drop_env/DropShape-v2").unwrapped
    pool = env.core.held_pool
    protocol = env.core.config.held_protocol
    assert pool.shapes == v2.HELD_LOBES
    counts = [int((pool.lobes == n).sum()) for n in pool.shapes]
    assert counts == [protocol.seeds * protocol.snapshots] * len(pool.shapes)  # every run settled
    for n in pool.shapes:
        phase = np.sort(pool.phase[pool.lobes == n])
        # the forcing phases of a shape's states cover the circle: no gap of an eighth of it
        gaps = np.diff(np.concatenate([phase, phase[:1] + 2 * np.pi]))
        assert gaps.max() < np.pi / 4, (n, gaps.max())
    assert np.all(np.isfinite(pool.positions)) and np.all(np.isfinite(pool.velocities))


@pytest.mark.parametrize("lobes", v2.HELD_LOBES)
def test_a_held_start_is_in_its_shape(lobes):
    """From "held:N", N's holding constant keeps N's share >= 0.5 from the first step, and
    the interval part of the observation shows that share."""
    env = gym.make("drop_env/DropPolygon-v2", start=f"held:{lobes}", b_range=None, stiffness_range=None)
    obs, info = env.reset(seed=1)
    assert info == {"start_lobes": lobes}
    assert np.all(obs[30:] == 0)  # nothing measured yet
    obs, _, terminated, _, info = env.step(HOLD[lobes])
    assert not terminated
    assert info["lobe_shares"][lobes - 1] >= 0.5
    np.testing.assert_array_equal(obs[30:42], info["lobe_shares"].astype(np.float32))


def test_starts_are_seeded_and_options_override_the_default():
    env = gym.make("drop_env/DropShape-v2")
    starts = [env.reset(seed=s)[1]["start_lobes"] for s in range(24)]
    assert set(starts) == set(v2.HELD_LOBES)  # "random" draws every held shape
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    c, _ = env.reset(seed=6)
    assert flat(a) == flat(b) != flat(c)
    obs, info = env.reset(seed=5, options={"start": "relaxed"})
    assert info == {"start_lobes": 0}
    assert np.abs(obs["observation"][6:26]).max() < 0.05  # round: only the reset's small displacement
    assert env.reset(options={"start": "held:9"})[1] == {"start_lobes": 9}
    assert env.reset()[1]["start_lobes"] in v2.HELD_LOBES  # the option held for one reset only
    venv = gym.make_vec("drop_env/DropShape-v2", num_envs=3, vectorization_mode="vector_entry_point")
    _, info = venv.reset(seed=0, options={"start": "held:4"})
    assert info["start_lobes"].tolist() == [4, 4, 4] and info["_start_lobes"].all()
    _, info = venv.reset(options={"start": "held:7", "reset_mask": np.array([False, True, False])})
    assert info["start_lobes"].tolist() == [0, 7, 0] and info["_start_lobes"].tolist() == [False, True, False]


def test_the_pool_is_cached_checksummed_and_keyed_by_the_scene(tmp_path):
    env = gym.make("drop_env/DropShape-v2", cache_dir=tmp_path, **QUICK).unwrapped
    pool = env.core.held_pool
    files = list((tmp_path / "held").glob("held-*.npz"))
    assert len(files) == 1 and pool.shapes == (8,) and len(pool.lobes) == 2 * 4
    c = env.core.config
    # read back in a fresh folder key: the file's arrays, bit for bit
    again = build_pool(c.scene, c.held_constants, c.held_protocol, c.perturbation, "numba", tmp_path)
    assert again is pool  # this process reads it once
    from drop_env.analysis.chunks import load_chunk

    stored = load_chunk(files[0])
    assert stored["positions"].tobytes() == pool.positions.tobytes()
    # another scene (damping) is another pool, beside the first
    gym.make("drop_env/DropShape-v2", cache_dir=tmp_path, b=0.9, **QUICK).unwrapped.core.held_pool
    assert len(list((tmp_path / "held").glob("held-*.npz"))) == 2
    # a damaged file is set aside and computed again, with a warning naming it
    files[0].write_bytes(b"not a pool")
    other = tmp_path / "other"
    other.mkdir()
    (other / "held").mkdir()
    (other / "held" / files[0].name).write_bytes(b"not a pool")
    with pytest.warns(RuntimeWarning, match=r"is bad: unreadable"):
        rebuilt = build_pool(c.scene, c.held_constants, c.held_protocol, c.perturbation, "numba", other)
    assert rebuilt.positions.tobytes() == pool.positions.tobytes()
    assert len(list((other / "held").glob("*.bad-1"))) == 1


def test_the_cache_folder_follows_the_environment_variable(tmp_path, monkeypatch):
    from drop_env.envs.starts import cache_folder

    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "x"))
    assert cache_folder() == tmp_path / "x" and cache_folder(tmp_path / "y") == tmp_path / "y"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_folder() == tmp_path / "xdg" / "drop_env"


def test_a_shape_that_does_not_settle_is_refused(tmp_path):
    """A constant that holds 8 lobes cannot hold 4: the pool refuses the shape by name."""
    env = gym.make("drop_env/DropShape-v2", cache_dir=tmp_path, held_constants=((4, 6.0, 0.65),),
                   held_protocol=QUICK["held_protocol"], start="held:4")
    with pytest.raises(ValueError, match=r"^held:4: the constant a′=6, f′=0.65 holds 4 lobes in none of its 2 runs "
                                         r"of this scene \(best share [\d.e-]+ < hold=0\.5 after 40 time units\); give "
                                         r"held_constants a constant that holds it, or leave 4 out$"):
        env.reset(seed=0)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(start="held"), ValueError, r"^start='held' is not a start; use 'relaxed' or 'lattice', 'random' or "
                                     r"'held:N' with N one of \(4, 5, 7, 8, 9, 10\)$"),
    (dict(start="held:3"), ValueError, r"^start='held:3': no constant in the action box holds 3 lobes \(held shapes: "
                                       r"\(4, 5, 7, 8, 9, 10\)\); use"),
    (dict(start="held:four"), ValueError, r"^start='held:four': 'four' is not a lobe count; use"),
    (dict(start=4), TypeError, r"^start=4 must be a string"),
    (dict(held_constants=((4, 7.0, 0.91),)), ValueError, r"^held_constants entry \(4, 7, 0.91\) lies outside the "
                                                         r"action box a_range=\(0.0, 6.0\), f_range=\(0.55, 1.0\)"),
    (dict(held_constants=((4, 2.0, 0.9), (4, 3.0, 0.9))), ValueError, r"names a lobe count twice"),
    (dict(held_constants=((4, 2.0),)), ValueError, r"held_constants\[0\]=\(4, 2.0\) must be a triple"),
    (dict(held_protocol=HeldProtocol(spacing=0.5)), ValueError, r"held_protocol.spacing=0.5 is not a whole number of "
                                                                r"steps dt=0.04"),
    (dict(b_range=(2.0, 0.5)), ValueError, r"^b_range=\(2.0, 0.5\) is empty \(lo > hi\); give lo <= hi"),
    (dict(b_range=(-1.0, 1.0)), ValueError, r"^b_range\[0\]=-1.0 must be a finite number in \[0, inf\)"),
    (dict(stiffness_range=(0.0, 1.0)), ValueError, r"^stiffness_range\[0\]=0.0 must be a finite number in \(0, inf\)"),
    (dict(stiffness_range=(1.0, float("inf"))), ValueError, r"^stiffness_range\[1\]=inf must be a finite number"),
    (dict(stiffness_range=1.0), ValueError, r"^stiffness_range=1.0 must be a pair \(lo, hi\) or None"),
    (dict(impulse_size=(0.1, float("nan"))), ValueError, r"^impulse_size\[1\]=nan must be a finite number"),
    (dict(impulse_size=(0.3, 0.1)), ValueError, r"^impulse_size=\(0.3, 0.1\) is empty"),
    (dict(impulse_rate=-0.1), ValueError, r"^impulse_rate=-0.1 must be a finite number in \[0, inf\)"),
    (dict(goal_reward="cosine"), ValueError, r"^goal_reward='cosine' is not one of \('dot', 'overlap'\)"),
])
def test_bad_v2_keywords_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        DropShapeV2Env(**kwargs)


def test_bad_start_options_raise():
    env = gym.make("drop_env/DropShape-v2")
    with pytest.raises(ValueError, match=r"^options\['start'\]='lattice' is not a start; use 'relaxed', 'random' or "
                                         r"'held:N' with N one of \(4, 5, 7, 8, 9, 10\)$"):
        env.reset(options={"start": "lattice"})
    with pytest.raises(ValueError, match=r"^options\['start'\]='held:6': no constant in the action box holds 6 lobes"):
        env.reset(options={"start": "held:6"})
    v1_env = gym.make("drop_env/DropPolygon-v1")
    with pytest.raises(ValueError, match=r"^options\['start'\]='random' needs a held shape, and this env has none"):
        v1_env.reset(options={"start": "random"})
    assert v1_env.reset(seed=0, options={"start": "relaxed"})[1] == {}  # v1's reset info, unchanged


def test_mode_phase_parts_of_a_power_swinging_at_the_forcing():
    """P(t) = P0 (1 + cos(φ + δ)) / 2 over whole forcing periods: the fit gives
    (−sin δ, cos δ) P0/2 / (P0/2 + floor²) exactly; a constant power gives zeros, and
    so does an interval too short for the phase to turn half a cycle."""
    T, floor = 75, 0.01

    def parts_of(power, phases):
        return phase_parts(power_sums(power, phases), T, floor)

    phi = np.linspace(0, 3 * 2 * np.pi, T, endpoint=False)[None] % (2 * np.pi)
    deltas = np.array([0.0, 0.7, 2.0, -2.5])
    p0 = np.array([0.2, 0.05, 1e-3, 0.4])
    power = (p0 * (1 + np.cos(phi[0][:, None] + deltas)) / 2)[None]  # (1, T, K)
    parts = parts_of(power, phi)
    scale = (p0 / 2) / (p0 / 2 + floor**2)
    np.testing.assert_allclose(parts[0, 0], -np.sin(deltas) * scale, atol=1e-12)
    np.testing.assert_allclose(parts[0, 1], np.cos(deltas) * scale, atol=1e-12)
    assert np.abs(parts_of(np.full((1, T, 2), 0.3), phi)).max() < 1e-12
    short = np.linspace(0, 0.4 * 2 * np.pi, T)[None]  # 0.4 of a cycle
    assert not parts_of(power, short).any()
    frozen = np.full((1, T), 1.0)  # a phase that does not move gives zeros, not NaN
    assert not parts_of(power, frozen).any()


def test_a_held_polygon_swings_at_the_forcing_in_the_phase_parts():
    """A held 4-lobed drop responds at f′/2, so its 4-lobe power swings fully at f′: under
    its holding constant the 4-lobe phase parts have length near 1, and the same angle
    from every start (the response is locked to the forcing)."""
    env = gym.make("drop_env/DropPolygon-v2", start="held:4", b_range=None, stiffness_range=None)
    K = 12
    lengths, angles = [], []
    for seed in range(6):
        env.reset(seed=seed)
        obs = env.step(HOLD[4])[0]
        i_part, q_part = obs[42 + 3], obs[42 + K + 3]  # lobe count 4
        lengths.append(np.hypot(i_part, q_part))
        angles.append(np.arctan2(i_part, q_part))
    assert 0.8 < min(lengths) and max(lengths) < 1.05, lengths
    assert np.ptp(np.unwrap(angles)) < np.radians(15), angles


def test_shape_v2_reward_is_compute_reward_bitwise_with_terminated_and_truncated():
    env = gym.make("drop_env/DropShape-v2", control_cost=0.3, **SHORT_HOLDS)
    obs, _ = env.reset(seed=1)
    for u in np.random.default_rng(3).uniform(-1, 1, (8, 2)).astype(np.float32):
        desired = obs["desired_goal"]
        obs, r, terminated, truncated, info = env.step(u)
        assert env.unwrapped.compute_reward(obs["achieved_goal"], desired, info) == r
        assert env.unwrapped.compute_terminated(obs["achieved_goal"], desired, info) is terminated is False
        assert env.unwrapped.compute_truncated(obs["achieved_goal"], desired, info) is False
    shares = np.array([[0.1, 0.3, 0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 0.9, 0.0, 0.0, 0.05]])
    one_hot = np.eye(6)[[3, 2]]
    blown = [{"instability": ""}, {"instability": "folded: a triangle of the network turned over at substep 9"}]
    u = env.unwrapped
    assert u.compute_reward(shares, one_hot, {}).tolist() == [np.float32(0.5), np.float32(0.9)]
    assert u.compute_reward(shares, shares, {}).tolist() == shares.astype(np.float32).astype(np.float64).sum(1).tolist()
    assert u.compute_terminated(shares, one_hot, blown).tolist() == [False, True]
    assert u.compute_truncated(shares, one_hot, blown).tolist() == [False, False]
    assert u.compute_terminated(shares, one_hot, {"instability": np.array(["", "x"], object)}).tolist() == [False, True]


def test_shape_v2_blow_up_is_terminated_by_compute_terminated():
    env = gym.make("drop_env/DropShape-v2", start="relaxed")
    obs, _ = env.reset(seed=0)
    for _ in range(60):
        desired = obs["desired_goal"]
        obs, r, terminated, _, info = env.step(action(6.0, 0.55))  # folds (the v1 test)
        if terminated:
            break
    assert terminated and info["instability"].startswith("folded")
    assert env.unwrapped.compute_terminated(obs["achieved_goal"], desired, info) is True


def test_impulses_are_seeded_and_disturb():
    kw = dict(impulse_rate=0.1, impulse_size=(0.1, 0.2))
    env = gym.make("drop_env/DropLocking-v2", **kw)

    def run(seed):
        env.reset(seed=seed)
        out = [env.step(action(4.25, 0.75)) for _ in range(10)]
        return [i["impulse"] for *_, i in out], [flat(o) for o, *_ in out]

    sizes, obs = run(3)
    assert run(3) == (sizes, obs) and run(4)[0] != sizes
    # about rate · interval = 0.4 impulses a step, each of a size in the range
    kicked = [s for s in sizes if s > 0]
    assert 1 <= len(kicked) <= 9 and all(0.1 <= s <= 0.2 for s in kicked)
    quiet = gym.make("drop_env/DropLocking-v2", impulse_rate=0.0)
    quiet.reset(seed=3)
    assert "impulse" not in quiet.step(action(4.25, 0.75))[4]


def test_an_impulse_that_blows_the_network_up_ends_the_episode_with_its_reason():
    """Kicks of sizes up to 1e308: each ends its episode at that step (terminated, the
    penalty), ``info["instability"]`` names the reason and the impulse, and the
    observation, the info and the state are finite."""
    for size, reason in [(5.0, "after an impulse of size 5"), (1e200, "after an impulse of size 1e+200"),
                         (1e308, "non-finite state (NaN or inf in positions or velocities) at substep 0 after an "
                                 "impulse of size 1e+308")]:
        env = gym.make("drop_env/DropLocking-v2", impulse_rate=1e3, impulse_size=(size, size))
        env.reset(seed=0)
        obs, r, terminated, truncated, info = env.step(action(1.0, 0.8))
        assert terminated and not truncated and info["impulse"] == size
        assert info["instability"].endswith(reason), info["instability"]
        assert r == -10.0 + info["reward_control"]
        assert np.all(np.isfinite(obs))
        assert all(np.all(np.isfinite(v)) for v in info.values() if isinstance(v, (float, np.ndarray)))
        state = env.unwrapped.core.state
        assert np.all(np.isfinite(state.positions)) and np.all(np.isfinite(state.velocities))


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=lambda m: m.name)
@pytest.mark.parametrize("env_id, kw", [
    ("drop_env/DropShape-v2", SHORT_HOLDS),
    ("drop_env/DropLocking-v2", dict(impulse_rate=0.1, start="random")),
    ("drop_env/DropPolygon-v2", {}),
])
def test_vector_equals_single_envs_bitwise(env_id, kw, mode):
    """Held starts, impulses, per-episode damping and stiffness: one kernel call for n
    members equals SyncVectorEnv over n single envs seeded s, s+1, ..., reset infos too."""
    n, limit, steps, seed = 3, 4, 10, 5
    ours = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=limit,
                        autoreset_mode=mode, **kw)
    theirs = SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=limit, **kw)] * n, autoreset_mode=mode)
    (o1, i1), (o2, i2) = ours.reset(seed=seed), theirs.reset(seed=seed)
    assert flat(o1) == flat(o2)
    assert_same_info(i1, i2, "reset")
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    for t in range(steps):
        r1, r2 = ours.step(actions[t]), theirs.step(actions[t])
        assert flat(r1[0]) == flat(r2[0]), t
        for k in (1, 2, 3):
            assert r1[k].dtype == r2[k].dtype and r1[k].tobytes() == r2[k].tobytes(), (t, k)
        assert_same_info(r1[4], r2[4], t)


@pytest.mark.parametrize("env_id", V2)
def test_pickled_and_copied_v2_envs_continue_identically(env_id):
    import copy
    import pickle

    env = gym.make(env_id).unwrapped
    env.reset(seed=3)
    for _ in range(2):
        env.step(np.zeros(2, np.float32))
    twins = [env, pickle.loads(pickle.dumps(env)), copy.copy(env)]
    runs = []
    for e in twins:
        runs.append([(flat(o), r) for o, r, *_ in (e.step(u) for u in
                     np.random.default_rng(0).uniform(-1, 1, (4, 2)).astype(np.float32))])
    assert runs[0] == runs[1] == runs[2]


def test_references_command_writes_only_to_out(tmp_path, held_cache, capsys):
    """A tiny run of every stage: its last line is JSON, references.json holds every
    figure, the paired difference is the mean of the per-seed ones, and nothing is
    written outside --out (its cache holds two chunks per start of the map: the grid's
    and the holding constants')."""
    import json

    from drop_env.envs import references

    out = tmp_path / "out"
    references.main(["--id", "drop_env/DropShape-v2", "--id", "drop_env/DropLocking-v2", "--grid", "2", "2",
                     "--seeds", "2", "--map-seeds", "1", "--steps", "3", "--out", str(out),
                     "--pool-cache", str(held_cache), "--json"])
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == ["cache", "references.json"]
    stored = json.loads((out / "references.json").read_text())
    assert stored == printed
    shape = stored["drop_env/DropShape-v2"]
    diff = np.subtract(shape["start_aware"]["per_seed"], shape["per_target"]["per_seed"])
    assert shape["start_aware_minus_per_target"]["mean"] == pytest.approx(diff.mean(), abs=1e-3)
    lo, hi = shape["start_aware_minus_per_target"]["interval"]
    assert lo <= shape["start_aware_minus_per_target"]["mean"] <= hi
    assert set(stored["transition_map"]["reached"]) == set(references.STARTS)
    assert len(list((out / "cache").glob("transition-held-*.npz"))) == len(references.STARTS)
    assert len(list((out / "cache").glob("transition-*.npz"))) == 2 * len(references.STARTS)
    assert stored["drop_env/DropLocking-v2"]["default_target"] == 2


def test_bootstrap_interval_of_a_mean():
    from drop_env.envs.references import bootstrap_mean

    rng = np.random.default_rng(0)
    assert bootstrap_mean([2.0] * 8, rng) == [2.0, 2.0]
    lo, hi = bootstrap_mean(np.arange(32.0), rng)
    assert lo < 15.5 < hi and hi - lo < 10  # the mean's spread is about sd / sqrt(n) = 1.6


@pytest.mark.parametrize("args, message", [
    (["--id", "drop_env/DropShape-v1"], "unknown id(s) ['drop_env/DropShape-v1']"),
    (["--seeds", "0"], "--seeds=0 must be >= 1"),
    (["--grid", "1", "5"], "--grid 1 5 needs at least 2 points each way"),
])
def test_references_refuses_bad_arguments_in_one_line(args, message, capsys):
    from drop_env.envs import references

    with pytest.raises(SystemExit) as exit_:
        references.main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err == f"references: {message}" + ("; use some of ['drop_env/DropPolygon-v2', 'drop_env/DropLocking-v2', "
                                                "'drop_env/DropShape-v2']" if "unknown" in message else "")


def test_damping_and_stiffness_are_drawn_per_episode_and_act():
    """Each reset draws b′ and k in their ranges from the member's RNG (reported in
    info); an env whose ranges are the drawn points runs bitwise the same episode, so
    the drawn values are the ones the kernel runs with, and other values run another."""
    env = gym.make("drop_env/DropPolygon-v2", start="held:8")
    drawn = []
    for seed in range(6):
        env.reset(seed=seed)
        info = env.step(HOLD[8])[4]
        drawn.append((info["b"], info["stiffness"]))
    b, k = np.array(drawn).T
    assert np.all((v2.B_RANGE[0] <= b) & (b <= v2.B_RANGE[1])) and len(set(b)) == 6
    assert np.all((v2.STIFFNESS_RANGE[0] <= k) & (k <= v2.STIFFNESS_RANGE[1])) and len(set(k)) == 6

    def rollout(**kw):
        e = gym.make("drop_env/DropPolygon-v2", start="held:8", **kw)
        e.reset(seed=3)
        return [flat(e.step(u)[0]) for u in np.random.default_rng(1).uniform(-1, 1, (4, 2)).astype(np.float32)]

    b3, k3 = drawn[3]
    assert rollout() == rollout(b_range=(b3, b3), stiffness_range=(k3, k3))
    assert rollout() != rollout(b_range=(b3, b3), stiffness_range=(k3 * 1.01, k3 * 1.01))


@pytest.mark.parametrize("env_id, kw", [
    ("drop_env/DropPolygon-v2", dict(start="held:4")),
    ("drop_env/DropLocking-v2", dict(impulse_rate=0.2, b_range=(0.5, 2.0), stiffness_range=(0.9, 1.1))),
])
def test_v2_dynamics_agree_across_backends_member_by_member(env_id, kw):
    """Per-episode b′ and k, impulses: the numba and the torch backends give the numpy
    reference's observations and rewards, member by member, to round-off."""
    pytest.importorskip("torch")
    n = 3
    actions = np.random.default_rng(5).uniform(-1, 1, (4, n, 2)).astype(np.float32)
    runs = {}
    for backend in ("numpy", "numba", "torch"):
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", backend=backend, **kw)
        venv.reset(seed=11)
        runs[backend] = [venv.step(u)[:2] for u in actions]
    for backend in ("numba", "torch"):
        for (o1, r1), (o2, r2) in zip(runs["numpy"], runs[backend]):
            np.testing.assert_allclose(o2, o1, rtol=1e-6, atol=1e-7)  # float32 observations
            np.testing.assert_allclose(r2, r1, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("env_id", ["drop_env/DropPolygon-v0", "drop_env/DropLocking-v1", "drop_env/DropShape-v1",
                                    "drop_env/DropPolygon-v2", "drop_env/DropLocking-v2", "drop_env/DropShape-v2"])
def test_info_names_are_the_keys_of_the_info_and_info_keys_keeps_those_asked(env_id):
    """``core.info_names`` is the step info's keys exactly; with ``info_keys`` the info
    holds those keys only, with the same values, and the rest of the step is unchanged."""
    actions = np.random.default_rng(2).uniform(-1, 1, (3, 2, 2)).astype(np.float32)

    def run(**kw):
        venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kw)
        venv.reset(seed=4)
        return venv, [venv.step(u) for u in actions]

    full_env, full = run()
    names = full_env.core.info_names
    assert {k for k in full[0][4] if not k.startswith("_")} == set(names)
    keep = (names[0], "reward_control")
    _, lean = run(info_keys=keep)
    for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(full, lean):
        assert {k for k in i2 if not k.startswith("_")} == set(keep)
        for k in keep:
            np.testing.assert_array_equal(i2[k], i1[k])
        np.testing.assert_array_equal(r2, r1)
        assert flat(o2) == flat(o1) and np.array_equal(t2, t1) and np.array_equal(u2, u1)


def test_unknown_info_keys_are_refused():
    with pytest.raises(ValueError, match=r"^info_keys=\('reward_task', 'shares'\) names \['shares'\], not keys of this "
                                         r"env's info; choose from \('polygon_share', "):
        gym.make("drop_env/DropPolygon-v1", info_keys=("reward_task", "shares"))
    with pytest.raises(ValueError, match=r"^info_keys=\(1,\) must be None or a sequence of info key names"):
        gym.make("drop_env/DropPolygon-v1", info_keys=(1,))


def test_max_slew_limits_how_far_the_applied_action_moves_in_a_step():
    """From a′ at the bottom of its range the action +1 is reached in steps of max_slew;
    the first step after a reset is applied as given; off by default; bad values refused."""
    env = gym.make("drop_env/DropPolygon-v1", max_slew=0.25)
    env.reset(seed=0)
    (a_lo, a_hi), (f_lo, f_hi) = env.unwrapped.core.config.a_range, env.unwrapped.core.config.f_range
    a_of = lambda u: a_lo + 0.5 * (u + 1.0) * (a_hi - a_lo)  # noqa: E731
    seen = [env.step(np.array([-1.0, 0.5], np.float32))[4]["a"]]
    seen += [env.step(np.array([1.0, 0.5], np.float32))[4]["a"] for _ in range(3)]
    np.testing.assert_allclose(seen, [a_of(u) for u in (-1.0, -0.75, -0.5, -0.25)], rtol=1e-12)
    env.reset(seed=1)
    assert env.step(np.array([1.0, 0.5], np.float32))[4]["a"] == pytest.approx(a_hi)
    free = gym.make("drop_env/DropPolygon-v1")
    free.reset(seed=0)
    free.step(np.array([-1.0, 0.5], np.float32))
    assert free.step(np.array([1.0, 0.5], np.float32))[4]["a"] == pytest.approx(a_hi)
    with pytest.raises(ValueError, match=r"^max_slew=0.0 must be a finite number in \(0, inf\); the most an action"):
        gym.make("drop_env/DropPolygon-v1", max_slew=0.0)
