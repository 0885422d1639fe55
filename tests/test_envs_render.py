"""Rendering of the drop environments: RGB frames, "human" mode refused without a window
(and a human env moved to a headless backend), RecordVideo."""
from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import drop_env  # noqa: F401
from drop_env.envs import DropLockingEnv, DropPolygonEnv

FAST = dict(control_interval=0.1)


def test_rgb_array_frame():
    env = DropPolygonEnv(render_mode="rgb_array", render_size=(160, 120), **FAST)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    for _ in range(3):
        env.step(np.array([0.5, 0.0], np.float32))
    later = env.render()
    assert later.shape == first.shape and not np.array_equal(first, later)  # the drop and dial moved
    assert len(np.unique(later.reshape(-1, 3), axis=0)) > 10  # springs coloured by strain, not one flat colour


def test_no_render_mode_warns_and_returns_none():
    env = DropPolygonEnv(**FAST)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_human_mode_without_a_window_is_refused_naming_the_modes():
    """On matplotlib's Agg backend (no display) "human" could show nothing: it is refused,
    naming the modes that work, by the env, gym.make and Gymnasium's SyncVectorEnv alike;
    the env's metadata lists only those modes (so gymnasium's check_env tries only them)."""
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"
    message = (r"^render_mode='human' is not supported here: it needs a window and matplotlib's backend '[Aa]gg' "
               r"opens none; use None or one of \['rgb_array'\], or run with a display and a window backend "
               r"\(MPLBACKEND=TkAgg\)$")
    with pytest.raises(ValueError, match=message):
        DropLockingEnv(render_mode="human", **FAST)
    with pytest.raises(ValueError, match=message):
        gym.make("drop_env/DropShape-v1", render_mode="human")
    with pytest.raises(ValueError, match=message):
        gym.make_vec("drop_env/DropPolygon-v1", num_envs=2, vectorization_mode="sync", render_mode="human")
    with pytest.raises(ValueError, match=r"^render_mode='human' is not supported; use None or one of \['rgb_array'\]$"):
        gym.make_vec("drop_env/DropPolygon-v1", num_envs=2, vectorization_mode="vector_entry_point",
                     render_mode="human")
    assert DropLockingEnv(**FAST).metadata["render_modes"] == ["rgb_array"]
    assert DropLockingEnv.metadata["render_modes"] == ["rgb_array", "human"]  # where windows open


def test_making_an_env_tells_windows_apart_without_importing_pyplot():
    """In a fresh process (pyplot not imported, which takes seconds): no display refuses
    "human", MPLBACKEND=agg too, a display lists it; and making the envs imported no pyplot."""
    import os
    import subprocess
    import sys

    code = """
import os, sys
from drop_env.envs import DropLockingEnv
for var in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND"):
    os.environ.pop(var, None)
def modes():
    return DropLockingEnv(control_interval=0.1).metadata["render_modes"]
def refusal():
    try:
        DropLockingEnv(render_mode="human", control_interval=0.1)
    except ValueError as e:
        return str(e).split("; use None")[0]
print(modes(), refusal())
os.environ["DISPLAY"] = ":0"
print(modes())
os.environ["MPLBACKEND"] = "Agg"
print(modes(), refusal())
print("matplotlib.pyplot" in sys.modules)
"""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    assert out.splitlines() == [
        "['rgb_array'] render_mode='human' is not supported here: it needs a window and there is no display "
        "(DISPLAY and WAYLAND_DISPLAY are unset)",
        "['rgb_array', 'human']",
        "['rgb_array'] render_mode='human' is not supported here: it needs a window and matplotlib's backend 'Agg' "
        "opens none",
        "False",
    ]


def test_human_env_on_a_headless_backend_warns_once(monkeypatch):
    """An env made where windows open and run where they do not (unpickled on a server,
    say) warns once and shows nothing."""
    from drop_env.envs import base

    monkeypatch.setattr(base, "_no_window", lambda: "")
    env = DropLockingEnv(render_mode="human", **FAST)
    monkeypatch.undo()
    with pytest.warns(UserWarning, match="interactive matplotlib backend"):
        env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a second warning would fail here
        env.step(np.zeros(2, np.float32))
        assert env.render() is None
    env.close()


def test_vector_env_renders_every_member():
    venv = gym.make_vec("drop_env/DropPolygon-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        render_mode="rgb_array", render_size=(64, 64), **FAST)
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and all(f.shape == (64, 64, 3) for f in frames)


def test_record_video(tmp_path):
    pytest.importorskip("moviepy", reason="gymnasium.wrappers.RecordVideo needs moviepy (pip install moviepy)")
    env = gym.make("drop_env/DropPolygon-v0", render_mode="rgb_array", render_size=(96, 96),
                   max_episode_steps=5, **FAST)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
