"""The simulator CLI, its figure and the network drawing."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drop_env import Network, NetworkSpec, Scene, build_kernel
from drop_env.cli import SUBCOMMANDS, main
from drop_env.cli.simulate import scene_from_json
from drop_env.render import network_rgb

OPTIONS = ["--a", "--f", "--t", "--out", "--damping", "--b", "--rule", "--layers", "--integrator",
           "--dt", "--adaptive", "--rtol", "--atol", "--start", "--perturbation", "--seed", "--record-every", "--backend", "--no-forcing"]


def test_help_lists_every_option(capsys):
    assert main(["simulate", "--help"]) == 0
    text = capsys.readouterr().out
    for option in OPTIONS:
        assert option in text
    assert "cycles per unit" in text and "nondimensional time" in text


def test_subcommands_are_registered(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for name in SUBCOMMANDS:
        assert name in text


def test_end_to_end_subprocess(tmp_path):
    """``python -m drop_env`` on the default (numba) backend writes all three files."""
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "drop_env", "simulate", "--t", "1", "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["radii.png", "run.npz", "scene.json"]
    with np.load(out / "run.npz") as z:
        assert z["positions"].shape == (101, 49, 2)
        assert str(z["backend"]) == "numba"


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("short")
    argv = ["simulate", "--a", "4.8", "--f", "1.38", "--t", "2", "--record-every", "10", "--seed", "7",
            "--perturbation", "0.02", "--backend", "numpy", "--record-velocities", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    return out


def test_short_run_files(short_run):
    with np.load(short_run / "run.npz") as z:
        assert z["positions"].shape == (201, 49, 2)
        assert z["velocities"].shape == (201, 49, 2)
        assert z["energy"].shape == z["phase"].shape == z["times"].shape == (201,)
        np.testing.assert_array_equal(z["steps"], 10 * np.arange(201))
        np.testing.assert_allclose(z["times"], 0.01 * np.arange(201), rtol=0, atol=1e-12)
        for key in ("positions", "velocities", "energy", "phase", "final_positions", "final_velocities"):
            assert np.all(np.isfinite(z[key])), key
        assert int(z["status"]) == 0 and str(z["reason"]) == "ok" and int(z["final_step"]) == 2000
        assert float(z["a"]) == 4.8 and float(z["f"]) == 1.38
        assert z["edges"].shape == (120, 2)
        np.testing.assert_array_equal(z["layers"], [1, 8, 16, 24])
        np.testing.assert_array_equal(z["final_positions"], z["positions"][-1])
        scene_text = str(z["scene"])
    on_disk = json.loads((short_run / "scene.json").read_text())
    assert on_disk["run"] == {"a": 4.8, "f": 1.38, "t": 2.0, "perturbation": 0.02, "seed": 7, "backend": "numpy"}
    assert on_disk["scene"] == json.loads(scene_text)
    assert scene_from_json(scene_text) == Scene(record=("positions", "energy", "phase", "velocities"),
                                                record_every=10)
    png = (short_run / "radii.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_short_run_equals_direct_kernel_run(short_run):
    """The CLI's chunked run is the kernel's run: same seed, same positions, bit for bit."""
    scene = Scene(record=("positions", "energy", "phase"), record_every=10)
    kernel = build_kernel(scene, backend="numpy")
    state = kernel.initial_state(1, perturbation=0.02, rng=7)
    roll = kernel.advance(state, 2000, 4.8, 1.38)
    with np.load(short_run / "run.npz") as z:
        np.testing.assert_array_equal(z["positions"][0], state.positions[0])
        np.testing.assert_array_equal(z["positions"][1:], roll.record["positions"][0])
        np.testing.assert_array_equal(z["energy"][1:], roll.record["energy"][0])
        np.testing.assert_array_equal(z["final_velocities"], roll.state.velocities[0])


@pytest.mark.parametrize("argv, names", [
    (["--damping", "foo"], ["'foo'", "axial"]),
    (["--a", "nan"], ["--a", "nan"]),
    (["--f", "-1"], ["--f", "-1"]),
    (["--layers", "1,8,2"], ["layers=(1, 8, 2)", "at least 3"]),
    (["--dt", "0.5"], ["dt=0.5", "0.001"]),
    (["--t", "0.001"], ["t=0.001", "--record-every"]),
    (["--record-every", "0"], ["--record-every", "'0'"]),
])
def test_bad_option_names_the_value(tmp_path, capsys, argv, names):
    out = tmp_path / "never"
    assert main(["simulate", "--out", str(out), "--backend", "numpy", "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for name in names:
        assert name in err
    assert not out.exists()


def test_blow_up_is_reported_and_written(tmp_path, capsys):
    out = tmp_path / "blow"
    code = main(["simulate", "--dt", "0.1", "--a", "20", "--t", "5", "--record-every", "1",
                 "--backend", "numpy", "--quiet", "--out", str(out)])
    assert code == 1
    err = capsys.readouterr().err
    assert "blew up" in err and "at substep" in err
    with np.load(out / "run.npz") as z:
        assert int(z["status"]) != 0 and int(z["fail_step"]) > 0
        # Only the samples before the failure: the last one is the last good state.
        assert len(z["times"]) == int(z["fail_step"])
        np.testing.assert_array_equal(z["positions"][-1], z["final_positions"])
        for key in ("positions", "energy", "phase", "final_velocities"):
            assert np.all(np.isfinite(z[key])), key
    assert (out / "radii.png").exists()


def test_network_rgb_frames():
    net = Network.from_spec(NetworkSpec())
    img = network_rgb(net.positions, net, phase=1.0, a=4.8, size=(320, 240))
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    moved = net.positions * 1.2
    assert not np.array_equal(img, network_rgb(moved, net, phase=1.0, a=4.8, size=(320, 240)))
    # The cached figure is redrawn, not accumulated: the same state gives the same frame.
    np.testing.assert_array_equal(img, network_rgb(net.positions, net, phase=1.0, a=4.8, size=(320, 240)))
    with pytest.raises(ValueError, match="shape"):
        network_rgb(net.positions[:5], net)


def test_strains_of_the_lattice():
    """Spokes have rest length (λ = 1); a ring of n masses on radius k has sides 2k sin(π/n)."""
    from drop_env.render.network_plot import strains

    net = Network.from_spec(NetworkSpec())
    lam = strains(net.positions, net)
    spokes = net.edges[:, 0] == 0
    np.testing.assert_allclose(lam[spokes], 1.0, rtol=0, atol=1e-14)
    ring1 = (net.layer_of[net.edges[:, 0]] == 1) & (net.layer_of[net.edges[:, 1]] == 1)
    assert ring1.sum() == 8
    np.testing.assert_allclose(lam[ring1], 2 * np.sin(np.pi / 8), rtol=1e-14)


def test_draw_network_fixed_frame_and_bad_limits():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from drop_env.render import draw_network

    net = Network.from_spec(NetworkSpec())
    ax = Figure().add_subplot()
    artists = draw_network(ax, net.positions, net, phase=0.5, a=2.0)
    limits = (ax.get_xlim(), ax.get_ylim())
    artists.update(net.positions * 1.3, phase=1.5)
    assert (ax.get_xlim(), ax.get_ylim()) == limits
    assert limits[0] == pytest.approx((-4.8, 4.8), abs=1e-12) and limits[1] == limits[0]
    assert artists.label.get_text() == f"a′ sin φ = {2.0 * np.sin(1.5):+.2f}"
    with pytest.raises(ValueError, match="strain_limits"):
        draw_network(ax, net.positions, net, strain_limits=(1.1, 1.3))


@pytest.mark.parametrize("where", ["under-a-file", "proc"])
def test_unwritable_out_is_refused_before_running(tmp_path, capsys, monkeypatch, where):
    """An output folder that cannot be made is an input error (exit 2, one line), found
    before any simulation time is spent."""
    import drop_env.kernel

    if where == "proc":
        if not Path("/proc/self").exists():
            pytest.skip("no /proc here")
        out = Path("/proc/drop_env_no_such_dir/run")
    else:
        (tmp_path / "file").write_text("")
        out = tmp_path / "file" / "run"

    def never(*args, **kwargs):
        raise AssertionError("the run started although its output folder cannot be written")

    monkeypatch.setattr(drop_env.kernel, "build_kernel", never)
    assert main(["simulate", "--t", "1", "--backend", "numpy", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out {out} cannot be written" in err


def _wait_for_progress(stream) -> bool:
    """Read tqdm's bar from ``stream`` until it shows a non-zero count of substeps done;
    False if the stream ends first."""
    segment = ""
    while True:
        ch = stream.read(1)
        if not ch:
            return False
        if ch in "\r\n":
            done = re.search(r"\|\s*([0-9.]+)([kMG]?)/", segment)
            if done and float(done.group(1)) > 0:
                return True
            segment = ""
        else:
            segment += ch


def test_interrupted_run_writes_what_it_recorded(tmp_path):
    """Ctrl-C stops the run between kernel calls; the samples so far are written, marked
    interrupted, and the exit status is 130."""
    import signal

    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "drop_env", "simulate", "--t", "100000", "--record-every", "1000",
                             "--out", str(out)], stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().startswith("simulating")  # printed once the handler is in place
    # Wait until the progress bar reports a finished kernel call (samples recorded), however
    # long that takes on a loaded machine, then interrupt.
    assert _wait_for_progress(proc.stderr), "the run ended before its progress bar moved"
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 130, err
    assert "interrupted at t′ =" in err
    with np.load(out / "run.npz") as z:
        assert bool(z["interrupted"]) and int(z["status"]) == 0
        assert 1 < len(z["times"]) < 100_001
        np.testing.assert_array_equal(z["positions"][-1], z["final_positions"])
    assert json.loads((out / "scene.json").read_text())["interrupted"] is True
    assert (out / "radii.png").exists()


def test_reproduce_help_is_plain_text(capsys):
    assert main(["reproduce", "--help"]) == 0
    text = capsys.readouterr().out
    assert "``" not in text and ":func:" not in text
    assert "--quick" in text and "min" in text
