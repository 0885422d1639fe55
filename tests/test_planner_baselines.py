"""The planner beside the open-loop rows of a score table (agents.studies.planner_baselines):
on a tiny DropPolygon-v2 table the constant row rerun gives the table's returns, the
planner's differences are paired over the table's episodes, the searched schedule is
scored on the same ones, and a rerun reads every run from its cache."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import drop_env  # noqa: E402,F401
from agents.evaluation import score_tables  # noqa: E402
from agents.studies import planner_baselines as pb  # noqa: E402
from agents.studies import scores  # noqa: E402

ENV = "drop_env/DropPolygon-v2"
TINY = {"control_interval": 0.1, "max_episode_steps": 6, "backend": "numpy", "start": "relaxed"}
FORCING = (3.0, 0.8)


@pytest.fixture
def table(tmp_path):
    from agents.evaluation.rollouts import run_episodes
    from agents.policies import ConstantPolicy

    seeds = [[2_000_000 + k for k in range(3)]]
    returns = [run_episodes(ENV, ConstantPolicy.from_forcing(ENV, *FORCING, TINY), 3, seeds[0], TINY).returns.tolist()]
    policies = {"best-constant": {"returns": returns, "seeds": seeds, "mean": float(np.mean(returns)),
                                  "times_to_target": None, "constant": list(FORCING)},
                "other": {"returns": [[1.0, 2.0, 3.0]], "seeds": seeds, "mean": 2.0, "times_to_target": None}}
    t = scores._table(ENV, {}, {"groups": 1, "episodes": 3, "rule": "test"}, TINY, policies, None, {"file": "test"})
    score_tables.table_path(ENV, tmp_path).write_text(json.dumps(t))
    return t


def test_rows_pair_the_planner_with_the_table_and_rerun_nothing_cached(table, tmp_path, monkeypatch):
    monkeypatch.setattr(pb, "CMA", {"segments": 2, "popsize": 2, "episodes": 1, "generations": 1, "sigma0": 0.05})
    runs = pb.runs_of(ENV, 2, (2, 2, 2), tmp_path / "cache", tmp_path, warm=True)
    assert runs["planner"]["seeds"] == [[2_000_000, 2_000_001]]
    # the constant row, rebuilt from the forcing the table records, is the table's row
    assert runs["best-constant"]["returns"][0] == table["policies"]["best-constant"]["returns"][0][:2]
    assert runs["open-loop-cma"]["start"] == "best-constant" and len(runs["open-loop-cma"]["returns"][0]) == 2
    assert runs["planner"]["decisions"] == 2 * 3  # 6 steps, a decision every 2, for each of 2 members
    rows = {r["policy"]: r for r in pb.rows_of(runs)}
    assert set(rows) == {"planner", "best-constant", "other", "open-loop-cma", pb.WARM}
    # the warm planner's first mean is the table's forcing, as an action
    assert runs[pb.WARM]["initial"] == list(pb.best_constant_action(table)) != [0.0, 0.0]
    mine = np.mean(runs["planner"]["returns"])
    assert rows["other"]["planner_minus"]["value"] == pytest.approx(mine - 1.5, rel=1e-12)
    assert rows["best-constant"]["rerun_minus_table"] == 0.0
    assert "median_time_to_target" in rows["best-constant"] and "median_time_to_target" not in rows["other"]
    # a rerun reads every run from the cache
    monkeypatch.setattr(pb, "_scored", lambda *a, **k: pytest.fail("recomputed a cached run"))
    assert pb.runs_of(ENV, 2, (2, 2, 2), tmp_path / "cache", tmp_path, warm=True)[pb.WARM] == runs[pb.WARM]


def test_bad_counts_are_one_line(capsys):
    assert pb.main(["--horizon", "0"]) == 2
    err = capsys.readouterr().err
    assert err == "planner_baselines: --horizon 0 must be an integer >= 1\n"
