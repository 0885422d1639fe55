"""train.py end to end on a tiny budget, its outputs, resume after an interruption (the
step count and the parameters equal an uninterrupted run's), and its input errors."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # train.py is a top-level script, not a package module

from agents.training import train  # noqa: E402

from agents.training import callbacks, ppo, trained_policy  # noqa: E402
from agents.evaluation.scoring import evaluate  # noqa: E402

ENV = "drop_env/DropLocking-v0"
# 4 members x 16 steps = 64 env steps a rollout; each step is 0.1 time units (100
# substeps) and episodes last 10 steps, so a rollout holds whole episodes. The numpy
# reference backend needs no compilation, which would cost more than these runs.
TINY = {"policy": "MlpPolicy", "n_envs": 4, "n_timesteps": 192, "n_steps": 16, "batch_size": 32, "n_epochs": 2,
        "policy_kwargs": {"net_arch": [16]}, "normalize": {"norm_obs": True, "norm_reward": True},
        "env_kwargs": {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}}
ROLLOUT = 64


def _config(tmp_path: Path, **extra) -> Path:
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({ENV: {**TINY, **extra}}))
    return path


def _args(config: Path, out: Path, *extra) -> list[str]:
    return ["--env", ENV, "--config", str(config), "--out", str(out), "--checkpoint-every", str(ROLLOUT),
            "--eval-episodes", "2", "--no-progress", "--no-baseline", *extra]


def _params(path: Path) -> dict:
    model = ppo.PPO.load(path, device="cpu")
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def test_train_end_to_end_subprocess(tmp_path):
    tiny_config = _config(tmp_path)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), *_args(tiny_config, out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "episodes.csv", "learning_curve.png",
                 "eval.json", "train.json", "checkpoints/latest"):
        assert (out / name).exists(), name
    assert list((out / "tb").rglob("events.out.tfevents.*"))
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["hyperparams"]["n_steps"] == 16 and config["env_kwargs"]["max_episode_steps"] == 10
    summary = json.loads((out / "train.json").read_text())
    assert summary["timesteps"] == 192
    # 192 steps of 4 members with 10-step episodes: 4 members x 4 whole episodes (160 steps)
    episodes = ppo.read_episodes(out / "episodes.csv")
    assert len(episodes) == 16 and all(e["length"] == 10 for e in episodes)
    # the saved model reloads and evaluates to the numbers train.py wrote
    policy = trained_policy.load_policy(out)
    again = evaluate(ENV, [policy], 2, TINY["env_kwargs"])
    assert again["returns"] == json.loads((out / "eval.json").read_text())["returns"]
    assert f"-> {out}" in proc.stdout


def _interrupted_run(config: Path, out: Path, monkeypatch, at: int = 2 * ROLLOUT + 20) -> None:
    """A run interrupted ``at`` steps in (by default 20 steps into its third rollout, after
    the checkpoint at 128)."""
    real_step = callbacks.TrainingCallback._on_step

    def interrupting(self):
        if self.num_timesteps >= at:
            raise KeyboardInterrupt
        return real_step(self)

    with monkeypatch.context() as m:
        m.setattr(callbacks.TrainingCallback, "_on_step", interrupting)
        assert train.main(_args(config, out)) == 130


def _files(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*")) if p.is_file()}


def _assert_same_parameters(a_zip: Path, b_zip: Path) -> None:
    a, b = _params(a_zip), _params(b_zip)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """An uninterrupted run and one interrupted after its checkpoint at step 128 (Gaussian
    exploration): the runs the checkpoint tests copy and damage."""
    import _pytest.monkeypatch

    root = tmp_path_factory.mktemp("runs")
    config = _config(root)
    assert train.main(_args(config, root / "straight")) == 0
    mp = _pytest.monkeypatch.MonkeyPatch()
    try:
        _interrupted_run(config, root / "interrupted", mp)
    finally:
        mp.undo()
    return root


@pytest.mark.parametrize("exploration", [{}, {"use_sde": True}, {"noise_hold": 5}], ids=["gaussian", "gSDE", "held"])
def test_resume_after_interruption_equals_an_uninterrupted_run(exploration, tmp_path, monkeypatch, runs):
    # gSDE draws its noise at each rollout's start, before any callback, and held noise
    # carries its draw across steps: the cases a checkpoint taken there must get right
    if exploration:
        tiny_config = _config(tmp_path, **exploration)
        straight, out = tmp_path / "straight", tmp_path / "interrupted"
        assert train.main(_args(tiny_config, straight)) == 0
        _interrupted_run(tiny_config, out, monkeypatch)
    else:
        straight, out = runs / "straight", tmp_path / "interrupted"
        shutil.copytree(runs / "interrupted", out)
    assert ppo.latest_checkpoint(out).name == f"step-{2 * ROLLOUT:09d}"
    assert not (out / "model.zip").exists()

    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    assert json.loads((out / "train.json").read_text())["timesteps"] == 192
    _assert_same_parameters(straight / "model.zip", out / "model.zip")
    # the training log holds each episode once, as the uninterrupted run's does
    assert ppo.read_episodes(out / "episodes.csv") == ppo.read_episodes(straight / "episodes.csv")

    # a finished run extends with a larger total, counting on from its step count
    assert train.main(["--resume", str(out), "--timesteps", "256", "--no-progress"]) == 0
    assert json.loads((out / "train.json").read_text())["timesteps"] == 256
    assert yaml.safe_load((out / "config.yaml").read_text())["timesteps"] == 256
    # the last two checkpoints are kept
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["latest", f"step-{192:09d}", f"step-{256:09d}"]


def test_resume_of_a_finished_run_says_so_and_rewrites_nothing(runs, tmp_path, capsys):
    out = tmp_path / "done"
    shutil.copytree(runs / "straight", out)
    before = _files(out)
    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    assert "is finished (192 of 192 steps" in capsys.readouterr().err
    assert _files(out) == before


def _drop_last_episode(ckpt: Path) -> None:
    """episodes.csv of the checkpoint ``ckpt`` shortened by its last row (still a well-formed CSV)."""
    lines = (ckpt / "episodes.csv").read_text().splitlines(keepends=True)
    assert len(lines) > 2
    (ckpt / "episodes.csv").write_text("".join(lines[:-1]))


@pytest.mark.parametrize("damage", ["model.zip", "env.pkl", "rng.pkl", "state.json", "episodes.csv", "folder",
                                    "manifest.json"])
def test_resume_falls_back_to_the_previous_checkpoint(damage, runs, tmp_path, capsys):
    """A latest checkpoint that is missing (a kill while it was being replaced), holds a
    truncated file or has lost its manifest (here with a shortened episodes.csv, which
    nothing else would show): the resume says so, continues from the one before (step 64)
    and ends as the uninterrupted run does."""
    out = tmp_path / "run"
    shutil.copytree(runs / "interrupted", out)
    latest = out / "checkpoints" / f"step-{2 * ROLLOUT:09d}"
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["latest", f"step-{ROLLOUT:09d}", latest.name]
    if damage == "folder":
        shutil.rmtree(latest)
    elif damage == "manifest.json":
        (latest / ppo.MANIFEST).unlink()
        _drop_last_episode(latest)
    else:
        data = (latest / damage).read_bytes()
        (latest / damage).write_bytes(data[: len(data) // 2])
    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"checkpoint {latest.name} is unusable (" + {"folder": "missing", "manifest.json": "manifest.json missing"}.get(
        damage, damage) in err
    assert f"from step-{ROLLOUT:09d}: {ROLLOUT} of 192 steps done" in err
    _assert_same_parameters(runs / "straight" / "model.zip", out / "model.zip")
    assert ppo.read_episodes(out / "episodes.csv") == ppo.read_episodes(runs / "straight" / "episodes.csv")


@pytest.mark.parametrize("damage, problem", [("rng.pkl", "rng.pkl has 0 bytes"),
                                             ("manifest.json", "manifest.json missing")])
def test_resume_without_a_usable_checkpoint_exits_2(damage, problem, runs, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(runs / "interrupted", out)
    for ckpt in (out / "checkpoints").glob("step-*"):
        if damage == "rng.pkl":
            (ckpt / "rng.pkl").write_bytes(b"")
        else:
            (ckpt / ppo.MANIFEST).unlink()
    before = _files(out)
    assert train.main(["--resume", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: no checkpoint of") and line.count(problem) == 2  # both checkpoints named
    assert _files(out) == before


def test_a_checkpoint_from_before_manifests_still_resumes(runs, tmp_path, capsys):
    """Without a manifest and without the episode count in its state.json (as checkpoints
    were written before both), loading is a checkpoint's only test: it resumes."""
    out = tmp_path / "run"
    shutil.copytree(runs / "interrupted", out)
    latest = out / "checkpoints" / f"step-{2 * ROLLOUT:09d}"
    (latest / ppo.MANIFEST).unlink()
    state = json.loads((latest / "state.json").read_text())
    del state["episodes"]
    (latest / "state.json").write_text(json.dumps(state))
    assert train.main(["--resume", str(out), "--no-progress"]) == 0
    assert f"from {latest.name}: {2 * ROLLOUT} of 192 steps done" in capsys.readouterr().err
    _assert_same_parameters(runs / "straight" / "model.zip", out / "model.zip")


def test_load_checkpoint_refuses_episodes_that_disagree_with_its_state(runs, tmp_path):
    ckpt = tmp_path / "ckpt"
    shutil.copytree(runs / "interrupted" / "checkpoints" / f"step-{2 * ROLLOUT:09d}", ckpt)
    logged = json.loads((ckpt / "state.json").read_text())["episodes"]
    assert logged == len(ppo.read_episodes(ckpt / "episodes.csv")) == 12  # 4 members x 3 whole episodes by step 128
    _drop_last_episode(ckpt)
    with pytest.raises(ppo.CheckpointError, match=f"holds 11 episodes, the checkpoint logged {logged}"):
        ppo.load_checkpoint(ckpt, "cpu", None)


@pytest.mark.parametrize("extra, message", [
    (["--timesteps", "-5"], "--timesteps -5 must be >= 1"),
    (["--timesteps", "100"], "--timesteps 100 is below the 192 steps"),
    (["--device", "tpu"], "--device 'tpu': use auto, cpu, cuda or cuda:N"),
    (["--checkpoint-every", "0"], "--checkpoint-every 0 must be >= 1"),
    (["--seed", "3"], "--seed cannot change it"),
    (["--env-kwargs", "target_ratio=2", "--n-envs", "2"], "--env-kwargs, --n-envs cannot change it"),
])
def test_resume_options_are_checked(extra, message, runs, tmp_path, capsys):
    out = tmp_path / "done"
    shutil.copytree(runs / "straight", out)
    before = _files(out)
    assert train.main(["--resume", str(out), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert _files(out) == before


@pytest.mark.parametrize("extra, message", [
    (["--env", "drop_env/Nope-v0"], "--env 'drop_env/Nope-v0' is not a registered Gymnasium id"),
    (["--env-kwargs", "target_lobes=0"], "target_lobes=0 must be an integer >= 1"),  # of the default env, DropPolygon-v1
    (["--env", "drop_env/DropLocking-v1", "--env-kwargs", "target_ratio=0"], "target_ratio=0 must be an integer >= 1"),
    (["--env-kwargs", "{bad json"], "is not valid JSON"),
    (["--env-kwargs", "no_such_option=1"], "unknown keyword argument(s) ['no_such_option']"),
    (["--config", "/no/such.yml"], "--config '/no/such.yml' is not a file"),
    (["--n-envs", "0"], "n_envs=0 must be a positive integer"),
])
def test_bad_input_exits_2_with_a_clear_message(extra, message, tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "train.py"), "--out", str(tmp_path / "x"), *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()


def _no_set_up(*args, **kwargs):
    raise AssertionError("set-up ran before the options were checked")


@pytest.mark.parametrize("seed", ["-1", str(2**32)])
def test_a_seed_out_of_range_exits_2_before_any_set_up(seed, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(train, "make_vec_env", _no_set_up)
    assert train.main(["--seed", seed, "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    assert capsys.readouterr().err == (f"error: --seed {seed} must be in 0 .. 4294967295 (the range numpy's seeding "
                                       f"takes), e.g. --seed 0\n")
    assert not (tmp_path / "x").exists()
    # the ends of the range are seeds
    for edge in (0, 2**32 - 1):
        args, given = train.parse_args(["--seed", str(edge), "--out", str(tmp_path / "x")])
        assert train.resolve(args, given)["seed"] == edge


@pytest.mark.parametrize("where", ["a file", "beneath a file", "a read-only folder"])
def test_an_out_that_cannot_be_written_exits_2_before_any_set_up(where, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(train, "make_vec_env", _no_set_up)
    blocker = tmp_path / "blocker"
    if where == "a read-only folder":
        if os.geteuid() == 0:
            pytest.skip("root may write into any folder")
        blocker.mkdir()
        blocker.chmod(0o500)
        out, message = blocker / "run", f"{blocker} is not writable; give a folder you can write to"
    else:
        blocker.write_text("not a folder")
        out, message = ((blocker, "is a file; give a folder (new or empty)") if where == "a file" else
                        (blocker / "run", f"{blocker} is a file, so the folder cannot be made; give another folder"))
    before = sorted(tmp_path.rglob("*"))
    try:
        rc = train.main(["--out", str(out), "--no-progress"])
    finally:
        if blocker.is_dir():
            blocker.chmod(0o700)  # for pytest to clean up
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith(f"error: --out {str(out)!r}") and message in err
    assert sorted(tmp_path.rglob("*")) == before
