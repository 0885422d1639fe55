"""agents/: evaluation statistics on known numbers, argument parsing, hyperparameter
files, and every baseline run on short episodes."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import policies as baselines
from agents.evaluation.env_factory import UserError, check_env_id, parse_env_kwargs
from agents.evaluate import main as evaluate_main
from agents.evaluation.rollouts import run_episodes
from agents.evaluation.scoring import evaluate, summarize
from agents.evaluation.stats import iqm
from agents.training.hyperparams import DEFAULT_FILE, PPOConfig

# Short episodes: 10 control intervals of 0.1 (100 substeps, a multiple of both tasks'
# sample_every), so a baseline's whole evaluation is a few thousand substeps per member;
# the numpy reference backend needs no compilation, which at this size costs more than
# the run (the numba kernel is tested in test_backends.py).
SHORT = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}
LOCK, POLY = "drop_env/DropLocking-v0", "drop_env/DropPolygon-v0"
STUDY_DATA = Path(__file__).resolve().parents[1] / "docs" / "data" / "baselines"  # the study's, in the checkout


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == 4.5  # 3, 4, 5, 6 remain
    assert iqm([[8, 1], [7, 2], [3, 6], [5, 4]]) == 4.5  # order and shape do not matter


def test_summarize_known_numbers():
    s = summarize([[1, 2, 3, 4], [5, 6, 7, 100]])
    assert s["mean"] == 16.0
    assert s["iqm"] == 4.5
    assert s["median"] == 4.5
    assert s["seed_means"] == [2.5, 29.5]
    assert s["seed_std"] == 13.5
    assert s["std"] == pytest.approx(np.std([1, 2, 3, 4, 5, 6, 7, 100]), rel=1e-15)
    assert (s["seeds"], s["episodes"], s["min"], s["max"]) == (2, 4, 1.0, 100.0)
    with pytest.raises(ValueError, match="seeds, episodes"):
        summarize([1.0, 2.0])


def test_parse_env_kwargs_forms():
    assert parse_env_kwargs('{"target_ratio": 4, "a_range": [0, 6]}') == {"target_ratio": 4, "a_range": (0, 6)}
    assert parse_env_kwargs("target_ratio=4 control_cost=0.1,damping=relative a_range=[0, 6]") == {
        "target_ratio": 4, "control_cost": 0.1, "damping": "relative", "a_range": (0, 6)}
    assert parse_env_kwargs("") == {}
    with pytest.raises(UserError, match="not valid JSON"):
        parse_env_kwargs("{target_ratio: 4}")
    with pytest.raises(UserError, match="'target_ratio' is not key=value"):
        parse_env_kwargs("target_ratio")


def test_unknown_env_id_names_the_registered_ones():
    with pytest.raises(UserError, match=r"'drop_env/Nope-v0' is not a registered.*drop_env/DropLocking-v0"):
        check_env_id("drop_env/Nope-v0")


def test_hyperparameter_file_blocks_and_errors(tmp_path):
    cfg = PPOConfig.from_file(DEFAULT_FILE, LOCK)
    assert cfg.normalize == {"norm_obs": True, "norm_reward": False}
    assert cfg.rollout_steps == cfg.n_steps * cfg.n_envs
    assert "n_envs" not in cfg.ppo_kwargs() and cfg.ppo_kwargs()["gamma"] == cfg.gamma
    # an id without a block of its own gets the default block; an id's block overrides it
    default = PPOConfig.from_dict(yaml.safe_load(DEFAULT_FILE.read_text())["default"])
    assert PPOConfig.from_file(DEFAULT_FILE, "CartPole-v1") == default
    assert cfg.use_sde and not default.use_sde
    bad = tmp_path / "bad.yml"
    bad.write_text("drop_env/DropLocking-v0:\n  learning_rat: 0.001\n")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['learning_rat'\]"):
        PPOConfig.from_file(bad, LOCK)
    with pytest.raises(ValueError, match="batch_size=4096 exceeds a rollout"):
        PPOConfig(n_envs=2, n_steps=8, batch_size=4096)
    with pytest.raises(ValueError, match="gamma=1.5"):
        PPOConfig(gamma=1.5)


def test_run_episodes_counts_each_member_once():
    ep = run_episodes(LOCK, baselines.ConstantPolicy((0.0, 0.0)), 3, seed=5, env_kwargs=SHORT)
    assert ep.lengths.tolist() == [10, 10, 10]
    assert np.all(np.isfinite(ep.returns)) and not ep.blew_up.any()
    # the return is the sum of the per-step rewards: at most 1 per step without a penalty
    assert np.all(ep.returns <= 10.0) and np.all(ep.returns >= 0.0)


def test_constant_forcing_maps_back_to_the_env_action():
    # the env maps u in [-1, 1] linearly onto a_range (0, 8) and f_range (1, 2)
    u = baselines.forcing_to_action(LOCK, 6.0, 1.25)
    assert u.tolist() == [0.5, -0.5]
    with pytest.raises(ValueError, match="a′=9.0 is outside"):
        baselines.forcing_to_action(LOCK, 9.0, 1.5)
    # a v1 id maps its own box, a′ ∈ [0, 6] × f′ ∈ [0.55, 1.0], not v0's
    np.testing.assert_allclose(baselines.forcing_to_action("drop_env/DropPolygon-v1", 2.5, 0.825),
                               [-1 / 6, 2 / 9], rtol=1e-6)


def test_grid_search_returns_the_best_cell():
    g = baselines.grid_search(POLY, SHORT, na=2, nf=3)
    assert g.a.tolist() == [0.0, 8.0] and g.f.tolist() == [1.0, 1.5, 2.0]
    assert g.returns.shape == (2, 3)
    i, j = np.unravel_index(np.argmax(g.returns), g.returns.shape)
    assert (g.best_a, g.best_f, g.best_return) == (g.a[i], g.f[j], g.returns[i, j])


def test_every_baseline_evaluates():
    policies = [baselines.RandomPolicy(), baselines.ConstantPolicy.from_forcing(LOCK, 4.0, 1.5),
                baselines.SweepHoldController(dwell=2, patience=1)]
    for p in policies:
        r = evaluate(LOCK, [p, p], 2, SHORT)
        assert (r["seeds"], r["episodes"], r["mean_length"]) == (2, 2, 10.0)
        assert np.array(r["returns"]).shape == (2, 2)
        assert r["policy"] == p.name


def test_sweep_hold_moves_on_when_the_score_stays_low_and_holds_when_high_or_rising():
    c = baselines.SweepHoldController(a_levels=(0.0,), f_levels=(-1.0, 0.0, 1.0), dwell=2, patience=1, threshold=0.5)
    c.start(3)
    assert c.act(None, {}).tolist() == [[0.0, -1.0]] * 3
    c.act(None, {"reward_task": np.array([0.0, 0.9, 0.1])})  # one step at the first candidate: stay (dwell 2)
    u = c.act(None, {"reward_task": np.array([0.0, 0.9, 0.2])})
    # dwell reached: member 0 (flat, low) moves on, 1 (high) holds, 2 (low but rising) waits
    assert u.tolist() == [[0.0, 0.0], [0.0, -1.0], [0.0, -1.0]]
    u = c.act(None, {"reward_task": np.array([0.0, 0.9, 0.2])})  # member 2 stalls: it moves on too
    assert u.tolist() == [[0.0, 0.0], [0.0, -1.0], [0.0, 0.0]]


def test_evaluate_command_writes_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = evaluate_main(["--env", LOCK, "--policy", "constant:4,1.5", "--episodes", "2", "--seeds", "1",
                        "--env-kwargs", json.dumps(SHORT), "--json", str(out)])
    assert rc == 0
    r = json.loads(out.read_text())
    assert r["policy"] == "constant" and len(r["returns"]) == 1 and len(r["returns"][0]) == 2
    assert "IQM" in capsys.readouterr().out
    assert evaluate_main(["--env", "drop_env/Nope-v0"]) == 2
    assert "is not a registered" in capsys.readouterr().err


def test_constant_policy_out_of_range_is_one_line(capsys):
    assert evaluate_main(["--env", LOCK, "--policy", "constant:9,1.0", "--episodes", "1", "--seeds", "1",
                          "--env-kwargs", json.dumps(SHORT)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--policy 'constant:9,1.0': a′=9.0 is outside the env's a_range [0.0, 8.0]" in err


def test_best_constant_says_which_forcing_it_chose(capsys):
    rc = evaluate_main(["--env", POLY, "--policy", "best-constant", "--episodes", "1", "--seeds", "1",
                        "--env-kwargs", json.dumps(SHORT)])
    assert rc == 0
    captured = capsys.readouterr()
    assert "best-constant: a′ = " in captured.err and "× 11 grid" in captured.err
    assert "best-constant (a′ = " in captured.out


def test_progress_bars_have_a_total(capsys):
    run_episodes(LOCK, baselines.ConstantPolicy((0.0, 0.0)), 2, seed=5, env_kwargs=SHORT, progress=True)
    err = capsys.readouterr().err
    assert "0/10 [" in err  # the time limit is the bar's total


def test_agents_take_numpy_numbers():
    p = baselines.ConstantPolicy((np.float32(0.5), np.float64(-0.5)))
    assert p.action == (0.5, -0.5)
    c = baselines.SweepHoldController(dwell=np.int64(2), patience=np.int32(1))
    assert (c.dwell, c.patience) == (2, 1)
    r = evaluate(LOCK, [p], np.int64(1), SHORT)
    assert r["episodes"] == 1
    g = baselines.grid_search(POLY, SHORT, na=np.int64(1), nf=np.int64(2))
    assert g.returns.shape == (1, 2) and g.policy.forcing == (g.best_a, g.best_f)
    assert PPOConfig(n_envs=np.int64(2), n_steps=8, batch_size=16, gamma=np.float32(0.5)).n_envs == 2


def test_baselines_report_renders_from_cached_runs(tmp_path):
    """docs/BASELINES.md's prose comes from agents/studies/results_report.md: every section of it
    renders from a cache of runs (synthetic numbers here)."""
    from agents.studies import report_v0 as R
    from agents.training.ppo import write_episodes

    cache = tmp_path / "cache"
    ev = {"mean": 10.0, "std": 1.5, "iqm": 9.5, "median": 9.0, "seed_means": [9.0, 11.0], "seeds": 2, "episodes": 8,
          "returns": [[1.0] * 8] * 2, "task_per_step": 0.05, "blow_ups": 0, "seconds": 12.3}
    eps = [{"timesteps": 100 * k, "return": float(k), "length": 200} for k in range(1, 30)]
    train_json = json.dumps({"wall_s": 40.0, "env_steps_per_s": 1000.0, "timesteps": 40960, "device": "cpu"})
    for env_id in R.IDS:
        d, sd = cache / R.short(env_id), cache / "sweep" / R.short(env_id)
        d.mkdir(parents=True)
        (d / "grid.json").write_text(json.dumps({"a": [0, 8], "f": [1.0, 2.0], "best_a": 8.0, "best_f": 1.0,
                                                 "best_return": 120.3, "seconds": 44.0}))
        for name in R.BASELINES + ("ppo", "ppo-tuned"):
            (d / f"eval-{name}.json").write_text(json.dumps(ev))
        (d / "tuned.json").write_text(json.dumps({"variant": "gamma 0.99"}))
        (d / "onset.json").write_text(json.dumps({"first_above_0.01": 57, "first_above_0.5": 60}))
        for run in [d / f"ppo-s{s}" for s in range(2)] + [d / "ppo-tuned-s1"] + [sd / n.replace(" ", "-") for n in R.SWEEP]:
            run.mkdir(parents=True)
            write_episodes(run / "episodes.csv", eps)
            (run / "train.json").write_text(train_json)
        for name in R.SWEEP:
            (sd / f"eval-{name.replace(' ', '-')}.json").write_text(json.dumps(ev))
    text = R.report(cache, 2, tmp_path / "figures")
    for piece in ("# Baselines: PPO against random", "## drop_env/DropLocking-v0 (default target: target_ratio=1)",
                  "| best constant (a′=8.00, f′=1.00) | 10.0 ± 1.5 |", "PPO, tuned: gamma 0.99 (2 seeds)",
                  "first exceeds 0.01 at step 57", "The grid search held each of 2 × 2 constant forcings",
                  "PPO training: 40960 env steps per seed, wall time 40–40 s", "Tuned PPO (gamma 0.99): wall time",
                  "**Verdict:** at this budget PPO tuned (gamma 0.99) does NOT beat",
                  "### Tuning sweep on drop_env/DropPolygon-v0", "![tuning sweep](figures/baselines_sweep_DropPolygon-v0.png)"):
        assert piece in text, piece
    assert "{" not in text and "<!--" not in text


def test_every_baseline_follows_the_policy_protocol():
    from agents.policies import Policy

    policies = [baselines.RandomPolicy(), baselines.ConstantPolicy((0.0, 0.0)), baselines.GridPolicy(np.zeros((1, 2))),
                baselines.SweepHoldController(), baselines.SchedulePolicy.constant((0.0, 0.0)),
                baselines.QuenchController({-1: (0.0, 0.0)})]
    assert all(isinstance(p, Policy) for p in policies)

    class NoStart:
        name = "no-start"

        def act(self, obs, info):
            return np.zeros((1, 2))

    assert not isinstance(NoStart(), Policy)


# -- the best constant train.py prints against (agents/policies/constant_reference.py) ---
def test_the_reference_is_the_studys_best_constant_for_the_default_id(tmp_path, monkeypatch):
    """train.py's verdict is against the constant docs/BASELINES.md reports, read from the
    study's JSON (no grid runs) and held as the action of the study's grid cell."""
    import agents.evaluation.scoring
    import agents.policies.grid
    from agents.evaluation.env_factory import DEFAULT_ENV
    from agents.policies import constant_reference

    study = json.loads((STUDY_DATA / f"{DEFAULT_ENV.split('/')[-1]}.json").read_text())
    assert study["env"] == DEFAULT_ENV and study["plan"]["env_kwargs"] == {}  # train.py's default kwargs

    def no_grid(*args, **kwargs):
        raise AssertionError("the grid ran")

    held = []

    def scored(env_id, policies, episodes, env_kwargs=None, progress=False):
        held.append(policies[0])
        return {"env_kwargs": {}, "mean": 1.0, "std": 0.0, "iqm": 1.0, "episodes": episodes,
                "returns": [[1.0] * episodes], "task_per_step": 0.0}

    monkeypatch.setattr(agents.policies.grid, "grid_search", no_grid)
    monkeypatch.setattr(agents.evaluation.scoring, "evaluate", scored)
    ref = constant_reference.best_constant(DEFAULT_ENV, {}, 3, tmp_path, study_data=STUDY_DATA)
    want = study["policies"]["best-constant"]["forcing"]
    assert (ref["a"], ref["f"]) == held[0].forcing == (want["a"], want["f"])
    assert ref["source"] == f"the study's, {STUDY_DATA / DEFAULT_ENV.split('/')[-1]}.json"
    i, j = study["grid"]["a"].index(want["a"]), study["grid"]["f"].index(want["f"])
    na, nf = study["plan"]["grid"]
    cell = np.array([np.linspace(-1, 1, na)[i], np.linspace(-1, 1, nf)[j]], np.float32)  # as grid_search held it
    np.testing.assert_array_equal(np.float32(held[0].action), cell)
    assert ref["episodes"] == 3 and ref["train_return"] == study["policies"]["best-constant"]["training_return"]


def test_the_fallback_grid_is_at_least_as_fine_as_the_studys():
    """Without the study's data (a wheel install) or for other env kwargs, the grid search
    has at least the study's points and training episodes; and the study's constant is the
    best cell of its grid, the cell that search picks on the study's settings."""
    from agents.policies import constant_reference
    from agents.studies.v1_plan import Plan

    na, nf, m = constant_reference.study_grid()
    assert (na, nf, m) == (*Plan().grid, Plan().grid_episodes)
    for path in (STUDY_DATA / f"{env_id.split('/')[-1]}.json" for env_id in Plan().ids):
        study = json.loads(path.read_text())
        (sa, sf), sm = study["plan"]["grid"], study["plan"]["grid_episodes"]
        assert na >= sa and nf >= sf and m >= sm, path.name
        best = int(np.argmax(np.mean(study["grid"]["returns"], axis=1)))
        i, j = divmod(best, sf)
        forcing = study["policies"]["best-constant"]["forcing"]
        assert (study["grid"]["a"][i], study["grid"]["f"][j]) == (forcing["a"], forcing["f"]), path.name


def test_the_grid_stands_in_where_the_study_has_no_constant(tmp_path):
    from agents.evaluation.env_factory import DEFAULT_ENV
    from agents.policies import constant_reference

    assert constant_reference.study_constant(DEFAULT_ENV, {}, STUDY_DATA) is not None
    assert constant_reference.study_constant(DEFAULT_ENV, {}, tmp_path / "no-docs") is None  # a wheel install
    assert constant_reference.study_constant(DEFAULT_ENV, {}, None) is None
    assert constant_reference.study_constant(DEFAULT_ENV, SHORT, STUDY_DATA) is None  # other env kwargs
    assert constant_reference.study_constant(POLY, {}, STUDY_DATA) is None  # an id the study did not run
    ref = constant_reference.best_constant(DEFAULT_ENV, SHORT, 2, tmp_path, study_data=STUDY_DATA)
    na, nf, m = constant_reference.study_grid()
    assert ref["source"] == f"the best of a {na} × {nf} grid, {m} training episodes per cell"
    g = baselines.grid_search(DEFAULT_ENV, SHORT, na, nf, episodes=m)
    assert (ref["a"], ref["f"]) == tuple(float(v) for v in g.forcing[g.best()])
    assert ref["train_return"] == g.best_return
    again = evaluate(DEFAULT_ENV, [baselines.ConstantPolicy(tuple(ref["action"]))], 2, SHORT)
    assert ref["returns"] == again["returns"]
