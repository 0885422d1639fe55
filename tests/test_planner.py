"""The sampling planner: deterministic per seed, exact in its prediction (its model is the
env), working on every drop id, and refusing bad settings in one line."""
import gymnasium as gym
import numpy as np
import pytest

import drop_env  # noqa: F401
from agents.evaluation.rollouts import run_episodes
from agents.policies.planner import CEMPlanner
from drop_env.envs import rollout

ALL_IDS = sorted(i for i in gym.registry if i.startswith("drop_env/"))


def make(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def actions_of(env_id, planner, steps, seed=5, n=2):
    env = make(env_id, n, max_episode_steps=steps)
    taken = []

    class Recording:
        name = planner.name

        def start(self, n, env):
            planner.start(n, env)

        def act(self, obs, info):
            u = planner.act(obs, info)
            taken.append(u)
            return u

    ep = rollout.run(env, Recording(), seed)
    env.close()
    return np.array(taken), ep.returns


def test_deterministic_per_seed():
    a1, r1 = actions_of("drop_env/DropShape-v2", CEMPlanner(batch=6, horizon=3, every=2, iterations=2, seed=7), 6)
    a2, r2 = actions_of("drop_env/DropShape-v2", CEMPlanner(batch=6, horizon=3, every=2, iterations=2, seed=7), 6)
    a3, _ = actions_of("drop_env/DropShape-v2", CEMPlanner(batch=6, horizon=3, every=2, iterations=2, seed=8), 6)
    assert np.array_equal(a1, a2) and np.array_equal(r1, r2)
    assert not np.array_equal(a1, a3)  # the seed is what the candidates are drawn from


@pytest.mark.parametrize("env_id", ["drop_env/DropShape-v2", "drop_env/DropLocking-v2"])
def test_prediction_is_the_return_the_env_gives(env_id):
    """With k = H the planner applies its best schedule for the whole horizon: the return
    it predicted on the clones is the one the env then gives, exactly."""
    H = 3
    planner = CEMPlanner(batch=5, horizon=H, every=H, iterations=2, seed=1)
    env = make(env_id, 2, max_episode_steps=50)
    obs, info = env.reset(seed=3)
    planner.start(2, env)
    for _ in range(H):  # a decision made on a drop that has run a while
        obs, _, _, _, info = env.step(planner.act(obs, info))
    got = np.zeros(2)
    for t in range(H):
        u = planner.act(obs, info)
        if t == 0:
            predicted = planner.predicted.copy()
        obs, reward, terminated, truncated, info = env.step(u)
        assert not (terminated.any() or truncated.any())
        got += reward
    assert np.array_equal(got, predicted)
    assert np.all(predicted > -np.inf)


def test_beats_the_constant_it_starts_from():
    """The planner's first candidate is its warm start, the centre action held: the best
    of its candidates can only do better on the first decision, and here does."""
    steps = 8
    planner = CEMPlanner(batch=8, horizon=steps, every=steps, iterations=2, seed=0)
    _, planned = actions_of("drop_env/DropShape-v2", planner, steps, n=1)
    _, constant = actions_of("drop_env/DropShape-v2", _Constant(), steps, n=1)
    assert planned[0] > constant[0]


class _Constant:
    name = "centre"

    def start(self, n, env):
        self.n = n

    def act(self, obs, info):
        return np.zeros((self.n, 2), np.float32)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_works_on_every_id(env_id):
    planner = CEMPlanner(batch=2, horizon=2, every=1, iterations=1)
    ep = run_episodes(env_id, planner, 2, 0, {"max_episode_steps": 2})
    assert ep.lengths.tolist() == [2, 2] and np.all(np.isfinite(ep.returns))
    # 2 members × 2 candidates: 2 steps at the first decision, 1 at the second (the time limit's)
    assert len(planner.decision_seconds) == 2 and planner.member_steps == (2 * 2) * (2 + 1)


@pytest.mark.parametrize("kwargs,match", [
    ({"batch": 0}, "batch=0 must be an integer >= 1"),
    ({"horizon": 2.5}, "horizon=2.5 must be an integer"),
    ({"every": -1}, "every=-1 must be an integer >= 1"),
    ({"iterations": "3"}, "iterations='3' must be an integer"),
    ({"elite": 0.0}, "elite=0"),
    ({"initial": (0.5, 1.5)}, r"initial=\(0.5, 1.5\) must be an action"),
    ({"initial": (float("nan"), 0.0)}, "must be an action"),
])
def test_bad_settings_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as e:
        CEMPlanner(**kwargs)
    assert "\n" not in str(e.value)


def test_one_candidate_applies_the_initial_mean():
    # B = 1: the only candidate is the mean, so the first decision applies the initial action
    planner = CEMPlanner(batch=1, horizon=2, every=2, iterations=1, initial=(0.25, -0.5))
    env = make("drop_env/DropPolygon-v1", 2, max_episode_steps=4)
    obs, info = env.reset(seed=0)
    planner.start(2, env)
    np.testing.assert_array_equal(planner.act(obs, info), np.float32([[0.25, -0.5]] * 2))


def test_too_much_memory_one_line():
    env = make("drop_env/DropShape-v2", 2)
    env.reset(seed=0)
    planner = CEMPlanner(batch=10**9, horizon=20)
    with pytest.raises(ValueError, match=r"batch=1000000000 × horizon=20 for 2 members needs about .* GiB.*lower batch") \
            as e:
        planner.start(2, env)
    assert "\n" not in str(e.value)
    assert planner.memory_estimate(env) > 10**9 * 2 * env.unwrapped.core.snapshot(0).nbytes
    with pytest.raises(ValueError, match="start\\(n, env\\)"):
        CEMPlanner().start(2, None)


def test_sweep_is_cached_and_resumes(tmp_path, capsys):
    import json

    from agents.studies import planner_sweep

    argv = ["--out", str(tmp_path), "--id", "drop_env/DropShape-v2", "--seeds", "1", "--steps", "3",
            "--centre", "2", "2", "1", "--batches", "3", "--horizons", "1", "--everies", "2"]
    planner_sweep.main(argv)
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    files = sorted((tmp_path / "cache").iterdir())
    assert len(files) == 4  # the centre and one change of each knob
    stamps = [f.stat().st_mtime_ns for f in files]
    planner_sweep.main(argv)
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [f.stat().st_mtime_ns for f in files] == stamps  # read back, not run again
    assert again["drop_env/DropShape-v2"] == first["drop_env/DropShape-v2"]
    assert set(first["drop_env/DropShape-v2"]) == {"B2-H2-k1", "B3-H2-k1", "B2-H1-k1", "B2-H2-k2"}
    assert (tmp_path / "planner_sweep.md").read_text().count("| DropShape-v2 |") == 4


def test_sweep_bad_input_exits_2(tmp_path, capsys):
    from agents.studies import planner_sweep

    with pytest.raises(SystemExit) as e:
        planner_sweep.main(["--out", str(tmp_path), "--seeds", "0"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err == "planner_sweep: --seeds=0 must be >= 1"
