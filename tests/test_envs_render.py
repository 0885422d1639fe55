"""Rendering of the drop environments: RGB frames, headless "human" mode, RecordVideo."""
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


def test_human_mode_on_a_headless_backend_warns_once():
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"
    env = DropLockingEnv(render_mode="human", **FAST)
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
