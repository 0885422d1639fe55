"""Sweeps and tuning on a Ray cluster (a local one on 2 CPUs, started once for this
module): the same map and the same cache as the local run, bit for bit; a killed driver
resumes from the cache computing only what is missing; a killed worker's chunk is run
again; each task runs as many numba threads as it has CPUs; a Tune run of 2 variants x 2
seeds lands in the results. An address that cannot be joined is one line of error, a
local start that fails leaves no process behind, and without an address a run starts a
cluster of its own. And nothing imports ray unless asked."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from drop_env import Scene  # noqa: E402
from drop_env.analysis.chunks import Chunk, load_chunk, run_chunks  # noqa: E402
from drop_env.analysis.regime_map import FIELDS, Sweep, sweep_regimes  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
# 32 points in 8 chunks of 4, three classes and folds: on the cluster (1 CPU per task) a
# chunk runs its 4 members as one vector on one thread, locally (2 threads) one by one,
# two at a time.
SCENE = Scene(start="relaxed", dt=1e-2)
SWEEP = Sweep(a=(0.5, 6.0, 8), f=(0.3, 1.6, 4), transient=40.0, window=40.0, ramp=20.0, perturbation=0.0,
              chunk=4, sample_every=0.02)
N_CHUNKS = 8

# the chunk functions below travel by value: the workers cannot import this test module
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


@pytest.fixture(scope="module")
def local_map(tmp_path_factory):
    cache = tmp_path_factory.mktemp("local")
    return sweep_regimes(SCENE, SWEEP, cache_dir=cache, progress=False), cache


def _cached(cache: Path) -> dict[str, tuple[int, int]]:
    """The finished chunks in ``cache``: name -> (inode, mtime_ns). (A chunk being written
    is a hidden ``.NAME.npz.<pid>.<random>.tmp``, which this glob does not match.)"""
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in cache.glob("*.npz")}


def _assert_same_map(m, ref):
    for name in FIELDS:
        np.testing.assert_array_equal(m.data[name], ref.data[name], err_msg=name, strict=True)


# -- connecting -------------------------------------------------------------------------------
# Port 1 (tcpmux) is closed on any machine that runs these tests: the connection is refused.
TONGUES = ["-m", "drop_env", "tongues", "--a-range", "1,1", "--f-range", "1,1", "--no-progress", "--executor", "ray"]


@pytest.mark.parametrize("command, address, prefix", [
    (TONGUES, "127.0.0.1:1", "drop-env tongues: error: "),
    (TONGUES, "ray://127.0.0.1:1", "drop-env tongues: error: "),
    (["-m", "agents.search", "--executor", "ray"], "127.0.0.1:1", "error: "),
])
def test_an_address_where_nothing_listens_is_one_line_of_error(tmp_path, command, address, prefix):
    out = tmp_path / "out"
    # the timeout only keeps a regression from hanging the suite; the assertions are on the error
    run = subprocess.run([sys.executable, *command, "--out", str(out), "--address", address], capture_output=True,
                         text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert run.returncode == 2, run.stderr[-2000:]
    assert re.fullmatch(re.escape(f"{prefix}Ray address {address!r}: nothing accepts a connection at ")
                        + r"\S+:1 \(Connection refused\); start the cluster \(ray start --head\) .*\n", run.stderr)
    assert run.stdout == ""
    assert not (out / "tune.json").exists() and not (out / "ray").exists()


@pytest.mark.parametrize("address, message", [
    ("ray://127.0.0.1:1", "Ray address 'ray://127.0.0.1:1' goes through Ray Client, which is not installed: "
                          "pip install 'ray[client]'"),
    ("http://127.0.0.1:1", "Ray address 'http://127.0.0.1:1': the only scheme is ray:// (Ray Client); "
                           "give ray://HOST:PORT, HOST:PORT or auto"),
    ("head", "Ray address 'head' is not auto, HOST:PORT or ray://HOST:PORT"),
    ("ray://head", "Ray address 'ray://head': 'head' is not HOST:PORT with a port in 1..65535"),
])
def test_a_bad_address_is_named_before_ray_is_asked(monkeypatch, address, message):
    from drop_env.analysis import ray_executor

    monkeypatch.setattr(ray, "is_initialized", lambda: False)  # as a process not yet connected
    monkeypatch.setattr(ray, "init", lambda *a, **k: pytest.fail(f"ray.init{a, k} was called"))
    monkeypatch.setitem(sys.modules, "grpc", None)  # Ray Client's transport missing (a minimal Ray)
    with pytest.raises(ray_executor.RayConnectError) as err:
        ray_executor.connect(address)
    assert str(err.value) == message


# A node whose start fails at its last step, all its processes up: ray.init leaves ray
# nothing to shut down (it never got the node), so only connect can stop them.
FAILED_START = textwrap.dedent("""
    import json
    import ray
    from ray._private.node import Node
    from drop_env.analysis.ray_executor import RayConnectError, connect
    import psutil  # Ray's own copy

    started = []

    def fail(self):
        started.extend((p.pid, p.create_time(), p.name()) for p in psutil.Process().children(recursive=True))
        raise RuntimeError("the node failed (simulated)")

    assert hasattr(Node, "_record_stats"), "the start's last step moved: simulate the failure elsewhere"
    Node._record_stats = fail
    try:
        connect()
        error = None
    except RayConnectError as e:
        error = str(e)

    def running(pid, t):
        try:
            p = psutil.Process(pid)
            return p.create_time() == t and p.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    print(json.dumps({"error": error, "started": [n for _, _, n in started],
                      "left": [n for pid, t, n in started if running(pid, t)], "connected": ray.is_initialized()}))
""")


def test_a_failed_local_start_stops_what_it_started():
    run = subprocess.run([sys.executable, "-c", FAILED_START], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout.splitlines()[-1])
    assert out["error"] == "a local Ray cluster failed to start: the node failed (simulated)"
    assert {"gcs_server", "raylet"} <= set(out["started"]), out["started"]
    assert out["left"] == []
    assert out["connected"] is False


# agents.search --executor ray up to the point where it has connected: it prints the GCS it is on and stops
# before any trial
TUNE_CONNECTS = textwrap.dedent("""
    import sys
    import ray
    from ray import tune
    from agents.training.search.ray_executor import main

    def stop(cls, path):
        print(ray.get_runtime_context().gcs_address)
        raise SystemExit(0)

    tune.Tuner.can_restore = classmethod(stop)
    main(sys.argv[1:])
""")


def test_tune_without_an_address_starts_a_cluster_of_its_own(cluster, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "RAY_ADDRESS": cluster}  # a cluster running here, announced

    def gcs(*args) -> str:
        run = subprocess.run([sys.executable, "-c", TUNE_CONNECTS, "--out", str(tmp_path), *args], capture_output=True,
                             text=True, cwd=ROOT, env=env, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        return run.stdout.split()[-1]

    assert gcs("--address", "auto") == cluster  # asked for, it is joined
    assert gcs() not in (cluster, "")


def test_a_map_on_ray_equals_the_local_run_and_its_cache(cluster, local_map, tmp_path):
    ref, ref_cache = local_map
    assert len({*ref.label.ravel()}) >= 3  # a map whose labels say something
    m = sweep_regimes(SCENE, SWEEP, cache_dir=tmp_path, progress=False, executor="ray")
    _assert_same_map(m, ref)
    assert sorted(_cached(tmp_path)) == sorted(_cached(ref_cache))
    assert len(_cached(tmp_path)) == N_CHUNKS
    for name in _cached(ref_cache):
        a, b = load_chunk(ref_cache / name), load_chunk(tmp_path / name)
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], strict=True)


DRIVER = textwrap.dedent("""
    import sys
    from drop_env.analysis.regime_map import sweep_regimes
    from test_ray import SCENE, SWEEP
    sweep_regimes(SCENE, SWEEP, cache_dir=sys.argv[1], progress=False, executor="ray", address=sys.argv[2])
""")


def test_a_killed_driver_resumes_from_the_cache(cluster, local_map, tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")])}
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(cache), cluster], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while len(_cached(cache)) < 2 and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    driver.send_signal(signal.SIGKILL)
    _, err = driver.communicate()
    assert driver.returncode == -signal.SIGKILL, err.decode()[-2000:]
    before = _cached(cache)
    assert 2 <= len(before) < N_CHUNKS, f"{len(before)} chunks cached when the driver was killed"
    m = sweep_regimes(SCENE, SWEEP, cache_dir=cache, progress=False, executor="ray")
    after = _cached(cache)
    assert len(after) == N_CHUNKS
    assert {k: after[k] for k in before} == before  # the finished chunks were read, not run again
    _assert_same_map(m, local_map[0])


def _die_once(marker: str, value: float) -> dict:
    if not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)  # the worker process dies, as on a lost node
    return {"value": np.array([value])}


def test_a_killed_worker_is_run_again(cluster, tmp_path):
    marker = tmp_path / "died"
    (out,) = run_chunks([Chunk("once", _die_once, (str(marker), 2.5))], executor="ray", progress=False)
    assert marker.exists()
    np.testing.assert_array_equal(out["value"], [2.5])


def _threads() -> dict:
    import numba

    return {"threads": np.array([numba.get_num_threads()])}


@pytest.mark.parametrize("cpus", [1, 2])
def test_a_task_runs_as_many_numba_threads_as_it_has_cpus(cluster, cpus):
    (out,) = run_chunks([Chunk("t", _threads, ())], executor="ray", task_cpus=cpus, progress=False)
    assert out["threads"][0] == cpus


def test_drop_env_agents_and_a_local_sweep_never_import_ray(tmp_path):
    code = textwrap.dedent(f"""
        import sys
        import drop_env, agents, agents.results, agents.search, agents.training.search.ray_executor, drop_env.cli
        from drop_env import Scene
        from drop_env.analysis.regime_map import Sweep, sweep_regimes
        from drop_env.analysis.case_runs import run_cases
        from drop_env.analysis.paper_cases import case
        sweep_regimes(Scene(dt=2e-2), Sweep(a=(1.0, 2.0, 2), f=(1.0, 1.5, 1), transient=2.0, window=2.0),
                      cache_dir={str(tmp_path)!r}, progress=False)
        run_cases(Scene(dt=2e-2), [case("fig2-a4.8")])
        loaded = sorted(m for m in sys.modules if m == "ray" or m.startswith("ray."))
        assert not loaded, loaded
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr[-2000:]


# -- PPO tuning on Tune ---------------------------------------------------------------------
ENV = "drop_env/DropLocking-v0"
# 4 members x 16 steps = 64 env steps a rollout, 10-step episodes of 0.1 time units, the
# numpy reference backend (no compilation): a trial of 192 steps takes seconds.
TINY = {"policy": "MlpPolicy", "n_envs": 4, "n_timesteps": 192, "n_steps": 16, "batch_size": 32, "n_epochs": 2,
        "policy_kwargs": {"net_arch": [16]}, "normalize": {"norm_obs": True, "norm_reward": False},
        "env_kwargs": {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}}


@pytest.mark.slow  # ~45 s: four train.py processes on 2 CPUs
def test_a_tune_run_of_two_variants_by_two_seeds_lands_in_the_results(cluster, tmp_path):
    import yaml

    from agents.training.ppo import read_episodes
    from agents.training.trained_policy import load_policy
    from agents.training.search.ray_executor import Setup, tune_ppo

    config = tmp_path / "tiny.yml"
    config.write_text(yaml.safe_dump({ENV: TINY}))
    setup = Setup(ENV, str(config), str(tmp_path / "tune"), timesteps=192, checkpoint_every=64, eval_episodes=2,
                  cpus=1)
    space = {"learning_rate": {"loguniform": [1e-4, 1e-3]}, "gamma": {"choice": [0.9, 0.99]}}
    report = tune_ppo(setup, space, samples=2, seeds=2, scheduler="asha", verbose=0)
    trials = report["trials"]
    assert len(trials) == 4 and {t["seed"] for t in trials} == {0, 1}
    assert len(report["variants"]) == 2
    for v in report["variants"]:  # both seeds of a variant ran its one draw
        assert [t["hyperparams"] for t in trials if t["variant"] == v["variant"]] == [v["hyperparams"]] * 2
    finished = [t for t in trials if t["finished"]]
    assert finished, "ASHA stops trailing trials, never all of them"
    for t in trials:
        run = Path(t["run"])
        assert run.parent == tmp_path / "tune" / "trials"
        if t["finished"]:  # a train.py run folder, read as any
            assert t["timesteps"] == 192 and np.isfinite(t["eval_mean"])
            assert json.loads((run / "train.json").read_text())["timesteps"] == 192
            assert read_episodes(run / "episodes.csv")
            load_policy(run)
        else:  # stopped by ASHA at a rung, its last checkpoint kept
            assert t["timesteps"] < 192 and not (run / "train.json").exists()
    assert json.loads((tmp_path / "tune" / "tune.json").read_text())["trials"] == trials


@pytest.mark.parametrize("space, message", [
    ("lr: {loguniform: [1.0e-4, 1.0e-3]}", "'lr' is not a PPO hyperparameter"),
    ("gamma: {normal: [0.9, 0.1]}", "must be one of"),
    ("gamma: {uniform: [0.9]}", "uniform takes \\[lo, hi\\]"),
    ("batch_size: {choice: [64, 100000]}", "batch_size = 100000 .* exceeds a rollout"),
])
def test_a_bad_search_space_is_a_message_naming_it(tmp_path, capsys, space, message):
    from agents.training.search.ray_executor import main

    path = tmp_path / "space.yml"
    path.write_text(space)
    assert main(["--space", str(path), "--out", str(tmp_path / "out")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "out").exists()
