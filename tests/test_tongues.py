"""The tongue map: what constant forcing builds from the environments' reset state."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import drop_env  # noqa: F401 (registers the env ids)
from drop_env import Network, NetworkSpec, build_kernel
from dataclasses import replace
from drop_env.analysis import tongues
from drop_env.analysis.modes import linear_modes
from drop_env.analysis.tongues import (RATIOS, TongueProtocol, choose_donors, grid_cells, load_tongue_map,
                                       run_cells, tongue_map, tongue_scene)
from drop_env.envs.polygon_task import PolygonTask

SCENE = tongue_scene(0.04)  # the maps' step
SHORT = TongueProtocol(duration=40.0, window=20.0, chunk=3)


def _same(x, y):
    return all(np.array_equal(np.asarray(x[k]), np.asarray(y[k]), equal_nan=True) for k in x)


def test_first_start_is_the_env_reset_state():
    env = gym.make("drop_env/DropPolygon-v0")
    env.reset(seed=SHORT.seed)
    core = env.unwrapped.core
    k = build_kernel(replace(SCENE, dt=core.config.dt))
    start = k.initial_state(1, perturbation=SHORT.perturbation, rng=SHORT.seed)
    assert np.array_equal(start.positions, core.state.positions)
    assert np.array_equal(core.equilibrium, k.start_positions)
    cfg = core.config
    for name in ("damping", "b", "integrator", "start"):
        assert getattr(cfg, name) == getattr(SCENE, name)
    assert cfg.perturbation == SHORT.perturbation and cfg.rule == SCENE.network.rule
    env.close()


def test_window_share_is_the_polygon_reward_over_the_window():
    # run_cells' share of the dominant lobe count is PolygonTask's score over the same
    # samples (the reward with the window as one control interval).
    a, f = np.array([4.0, 8.0]), np.array([0.76, 1.2])
    out = run_cells(SCENE, SHORT, a, f)
    assert set(out) == {*tongues.FIELDS, "lobe_shares", "positions", "velocities", "phase"}
    every = round(SHORT.window_sample / SCENE.dt)
    k = build_kernel(replace(SCENE, record=("positions",), record_every=every))
    st = k.initial_state(1, perturbation=SHORT.perturbation, rng=SHORT.seed)
    st = k.initial_state(2, positions=np.repeat(st.positions, 2, axis=0))
    st = k.advance(st, round((SHORT.duration - SHORT.window) / SCENE.dt) // every * every, a, f).state
    samples = k.advance(st, round(SHORT.window / SCENE.dt), a, f).record["positions"]
    for b in range(2):
        task = PolygonTask(target_lobes=int(out["dominant"][b]), deform_floor=SHORT.deform_floor)
        run = task.bind(k.network, np.array(k.start_positions))
        T = samples.shape[1]
        sums = run.reading.of_samples(samples[b:b + 1], np.zeros((1, T)), st.positions[b:b + 1], np.zeros(1))
        score, info = run.evaluate(sums, T, None)
        assert score[0] == pytest.approx(out["share"][b], rel=1e-12)
        np.testing.assert_allclose(info["lobe_shares"][0], out["lobe_shares"][b], rtol=1e-12)


def test_block_shares_and_buildup_are_exact():
    # Lobe 3 carries all the power from t = 10.0 on; before, lobe 1. At f′ = 0.5 a block
    # is 3 forcing periods (6 time units >= block 5): blocks start at 0, 6, 12, ...; the
    # block [6, 12) has share 2/6 of its time in lobe 3, so lobe 3 holds from t = 12.
    p = TongueProtocol(duration=60.0, window=20.0, sample=0.2, window_sample=0.04, block=5.0)
    t = 0.2 * np.arange(1, 301)
    power = np.zeros((1, 300, 4))
    power[0, t <= 10.0 + 1e-9, 0] = 1.0
    power[0, t > 10.0 + 1e-9, 2] = 1.0
    shares, starts, valid = tongues._block_shares(power, np.array([0.5]), p)
    assert valid.sum() == 10 and np.allclose(starts[0, :10], 6.0 * np.arange(10))
    assert shares[0, 1, 2] == pytest.approx(10 / (30 + 30 * 1e-4))
    assert tongues._buildup(shares[:, :, 2], starts, valid, 0.5, 40.0)[0] == pytest.approx(12.0)
    # holding only from the last block on is not settled
    assert np.isnan(tongues._buildup(shares[:, :, 2], starts, valid, 0.5, 6.0)[0])
    assert np.isnan(tongues._buildup(shares[:, :, 0], starts, valid, 0.5, 40.0)[0])


def test_donors_are_the_nearest_settled_neighbour_in_another_lobe_count():
    a = np.array([1.0, 1.0, 1.0, 1.0, 2.0])
    f = np.array([0.70, 0.71, 0.72, 0.80, 0.71])
    first = {"dominant": np.array([8, 8, 4, 9, 4]), "buildup": np.array([0.0, 0.0, 50.0, 10.0, 0.0]),
             "ratio": np.array([1, 1, 2, 3, 2])}
    donor = choose_donors(a, f, first, reach=0.05)
    # 0.71 (8) -> 0.72 (4); 0.72 (4) -> 0.71 (8, the nearer of 0.71 and 0.80); 0.80 is
    # 0.08 from everything else; a′ = 2 has no neighbour
    assert donor.tolist() == [2, 2, 1, -1, -1]


def test_parametric_resonance_cell_responds_at_half_the_forcing():
    # The class-4 mode whose outer-ring content is 4 lobes, at f = 0.4564: forced at
    # f′ = 2 f it builds up a 4-lobed shape, locked at f′/2, from the reset state.
    modes = linear_modes(Network.from_spec(NetworkSpec()))
    i = int(np.argmin(np.abs(modes.frequencies - 0.4564)))
    assert modes.dominant_lobes(-1)[i] == 4 and modes.symmetry_class[i] == 4
    f = 2 * modes.frequencies[i]
    out = run_cells(SCENE, TongueProtocol(duration=400.0, window=100.0), [4.0], [f])
    assert out["status"][0] == 0 and out["dominant"][0] == 4 and RATIOS[out["ratio"][0]] == "1/2"
    assert out["share"][0] > 0.7
    assert out["response_frequency"][0] == pytest.approx(f / 2, rel=1e-3)
    assert 50.0 < out["buildup"][0] < 300.0


def test_map_is_reproducible_and_the_same_in_any_chunking(tmp_path):
    a, f = grid_cells((2.0, 4.0), 2, (0.70, 0.80), 3)
    m1 = tongue_map(SCENE, a, f, SHORT, progress=False)
    m2 = tongue_map(SCENE, a, f, replace(SHORT, chunk=6), progress=False)
    m3 = tongue_map(SCENE, a, f, SHORT, progress=False)
    for m in (m2, m3):
        assert _same(m1.first, m.first) and _same(m1.second, m.second)
        assert np.array_equal(m1.donor, m.donor)
    # the cells are independent: a sub-list gives the same rows
    m4 = tongue_map(SCENE, a[2:5], f[2:5], SHORT, progress=False)
    assert _same({k: v[2:5] for k, v in m1.first.items()}, m4.first)
    # saved and loaded (fields as float32 / int16)
    back = load_tongue_map(m1.save(tmp_path / "map.npz"))
    assert back.scene == m1.scene and back.protocol == m1.protocol
    np.testing.assert_allclose(back.first["share"], m1.first["share"], rtol=1e-6)
    assert np.array_equal(back.first["dominant"], m1.first["dominant"])
    assert np.array_equal(back.multistable, m1.multistable)


def test_map_resumes_from_its_cache_after_an_interruption(tmp_path, monkeypatch):
    a, f = grid_cells((4.0, 4.0), 1, (0.70, 0.80), 6)  # two chunks of 3 per start
    calls = []
    real = tongues.run_cells

    def interrupted(*args):
        if len(calls) == 1:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(tongues, "run_cells", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tongue_map(SCENE, a, f, SHORT, cache_dir=tmp_path, progress=False)
    assert len(list(tmp_path.glob("*.npz"))) == 1

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(tongues, "run_cells", counted)
    calls.clear()
    resumed = tongue_map(SCENE, a, f, SHORT, cache_dir=tmp_path, progress=False)
    assert len(calls) == 3  # the missing first-start chunk and both second-start chunks
    fresh = tongue_map(SCENE, a, f, SHORT, progress=False)
    assert _same(resumed.first, fresh.first) and _same(resumed.second, fresh.second)


def test_cli_writes_the_map_and_its_figures(tmp_path):
    from drop_env.cli import main

    code = main(["tongues", "--out", str(tmp_path), "--a-range", "4,4", "--f-range", "0.74,0.78", "--f-step", "0.02",
                 "--duration", "40", "--window", "20", "--no-progress"])
    assert code == 0
    for name in ("tongues.npz", "summary.json", "summary.md", "tongues.png", "tongues_details.png"):
        assert (tmp_path / name).stat().st_size > 0
    m = load_tongue_map(tmp_path / "tongues.npz")
    assert m.a.size == 3 and np.allclose(m.f, [0.74, 0.76, 0.78])
    assert main(["tongues", "--out", str(tmp_path), "--f-range", "0.2,0.25", "--f-step", "0.02"]) == 2


def test_protocol_rejects_bad_values():
    with pytest.raises(ValueError, match="window"):
        TongueProtocol(duration=10.0, window=20.0)
    with pytest.raises(ValueError, match="multiple"):
        TongueProtocol(sample=0.1, window_sample=0.04)
    with pytest.raises(ValueError, match="hold"):
        TongueProtocol(hold=1.5)
    with pytest.raises(ValueError, match="whole number of steps"):
        run_cells(tongue_scene(0.03), SHORT, [1.0], [1.0])


def test_a_folding_cell_is_marked_folded_from_the_kernels_stop():
    # Slow strong forcing turns the network inside out: the kernel stops the member as
    # FOLDED, and the map marks the cell folded, not as a large polygon.
    from drop_env.physics.stability import FOLDED

    assert SCENE.stability.detect_folding
    a, f = np.array([4.0, 4.0]), np.array([0.30, 0.76])
    m = tongue_map(SCENE, a, f, SHORT, progress=False)
    assert m.first["status"].tolist() == [FOLDED, 0]
    assert m.folded[0].tolist() == [True, False] and not m.blown_up.any()
    assert m.first["dominant"][0] == 0 and np.isnan(m.first["share"][0])
    assert 0 < m.first["fail_time"][0] < SHORT.duration and np.isnan(m.first["fail_time"][1])
    assert m.first["dominant"][1] == 8 and m.settled[0].tolist() == [False, True]
