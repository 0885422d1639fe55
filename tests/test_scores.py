"""The reference score tables (docs/data/scores): regenerated exactly from the studies' data
by agents.studies.scores, each id's registered reward_threshold the table's best constant,
and python -m agents.score on a table's test episodes with its one-line errors."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import drop_env  # noqa: E402,F401
from agents import score  # noqa: E402
from agents.evaluation import score_tables  # noqa: E402
from agents.studies import scores  # noqa: E402

TABLES = ROOT / score_tables.FOLDER


def _committed() -> dict[str, dict]:
    return {t["id"]: t for t in (json.loads(p.read_text()) for p in sorted(TABLES.glob("*.json")))}


def test_every_v1_and_v2_id_has_a_table_and_registers_its_threshold():
    tables = _committed()
    ids = [i for i in gym.registry if i.startswith("drop_env/") and not i.endswith("-v0")]
    assert sorted(tables) == sorted(ids)
    for env_id, table in tables.items():
        best = table["policies"][score_tables.THRESHOLD_POLICY]
        assert table["reward_threshold"] == best["mean"]
        assert gym.spec(env_id).reward_threshold == table["reward_threshold"], env_id
    # v0 has no table, so no threshold
    assert gym.spec("drop_env/DropPolygon-v0").reward_threshold is None


def test_tables_are_what_the_converter_writes_from_the_data(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # the sources' paths are recorded relative to the checkout
    assert scores.main(["--out", str(tmp_path)]) == 0
    written = {p.name: p.read_text() for p in tmp_path.glob("*.json")}
    assert written == {p.name: p.read_text() for p in TABLES.glob("*.json")}


def test_a_v1_table_keeps_every_episode_its_seed_and_its_times():
    source = ROOT / scores.BASELINES / "DropShape-v1.json"
    data = json.loads(source.read_text())
    table = scores.v1_table(data, source)
    assert table["format"] == score_tables.FORMAT and table["version"] == 1 and table["seeds"]["groups"] == 5
    for name, p in table["policies"].items():
        assert p["returns"] == data["policies"][name]["returns"]
        assert p["seeds"][2][3] == 1_000_000 + 1000 * 2 + 3
        assert p["mean"] == pytest.approx(np.mean(p["returns"]), rel=1e-12)
        # every segment's time, in its seed and episode
        assert sum(len(t) for row in p["times_to_target"] for t in row) == \
            sum(len(s) for s in data["policies"][name]["segments"])
    first = data["policies"]["best-constant"]["segments"][0][0]
    assert table["policies"]["best-constant"]["times_to_target"][0][first["episode"]][0] == first["time"]


# A table of a tiny DropPolygon-v1 (10 steps of 0.1 time units, numpy backend): two seed
# groups of three episodes; its references made here by the scorer's own episode runner.
TINY = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}
ENV = "drop_env/DropPolygon-v1"
FORCING = {"a": 3.0, "f": 0.8}


def _tiny_table(folder: Path) -> dict:
    from agents.evaluation.rollouts import run_episodes
    from agents.policies import ConstantPolicy, RandomPolicy

    seeds = [[1_000_000 + 1000 * s + e for e in range(3)] for s in range(2)]
    policies = {}
    for name, policy in (("best-constant", ConstantPolicy.from_forcing(ENV, FORCING["a"], FORCING["f"], TINY)),
                         ("random", RandomPolicy())):
        returns = [run_episodes(ENV, policy, 3, row, TINY).returns.tolist() for row in seeds]
        policies[name] = {"returns": returns, "seeds": seeds, "mean": float(np.mean(returns)),
                          "times_to_target": None}
    policies["best-constant"]["forcing"] = FORCING
    # a reference on the first two episodes of the first group only
    policies["short"] = {"returns": [[5.0, 6.0]], "seeds": [seeds[0][:2]], "mean": 5.5, "times_to_target": None}
    table = scores._table(ENV, {}, {"groups": 2, "episodes": 3, "rule": "test"}, TINY, policies, None,
                          {"file": "test"})
    folder.mkdir(parents=True, exist_ok=True)
    score_tables.table_path(ENV, folder).write_text(json.dumps(table))
    return table


def test_score_pairs_the_policy_with_each_reference_on_its_episodes(tmp_path, capsys):
    table = _tiny_table(tmp_path)
    args = ["--id", ENV, "--scores", str(tmp_path), "--no-progress"]
    assert score.main(["--policy", "best-constant", *args]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    result = json.loads(out[-1])
    assert result["episodes"] == 6 and result["policy"] == "constant"
    best = table["policies"]["best-constant"]
    assert result["mean"]["value"] == pytest.approx(best["mean"], rel=1e-12)
    assert result["references"]["best-constant"]["verdict"] == "equals"
    rand = result["references"]["random"]
    assert rand["episodes"] == 6 and rand["mean"] == table["policies"]["random"]["mean"]
    assert rand["difference"]["paired"] and rand["difference"]["lo"] <= rand["difference"]["value"] \
        <= rand["difference"]["hi"]
    # the short reference is read on its own two episodes
    short = result["references"]["short"]
    got = np.array(best["returns"][0][:2])
    assert short["episodes"] == 2 and short["difference"]["value"] == pytest.approx(got.mean() - 5.5, rel=1e-9)
    assert out[0].startswith(f"best-constant on {ENV}: mean return ")
    # --episodes 1: the first episode of each group
    assert score.main(["--policy", "best-constant", "--episodes", "1", *args]) == 0
    one = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert one["episodes"] == 2 and one["references"]["short"]["episodes"] == 1


@pytest.mark.parametrize("extra, message", [
    (["--policy", "random", "--id", "drop_env/Nope-v9"], "error: --env 'drop_env/Nope-v9' is not a registered"),
    (["--policy", "random", "--id", "drop_env/DropPolygon-v0"], "error: 'drop_env/DropPolygon-v0' has no score table"),
    (["--policy", "random", "--id", ENV, "--episodes", "4"], "error: --episodes 4 must be in 1 .. 3"),
    (["--policy", "runs/none", "--id", ENV], "error: --policy 'runs/none' is neither a path nor a baseline"),
    (["--policy", "constant:x", "--id", ENV], "error: --policy 'constant:x': write constant:A,F"),
    (["--policy", "planner:32,20", "--id", ENV], "error: --policy 'planner:32,20': write planner:B,H,K"),
    (["--policy", "planner:0,20,5", "--id", ENV], "error: --policy 'planner:0,20,5': batch=0 must be an integer"),
])
def test_bad_input_is_one_line(extra, message, tmp_path, capsys):
    _tiny_table(tmp_path)
    assert score.main([*extra, "--scores", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


def test_a_table_of_another_format_is_refused(tmp_path):
    table = _tiny_table(tmp_path)
    score_tables.table_path(ENV, tmp_path).write_text(json.dumps({**table, "format": 0}))
    with pytest.raises(score_tables.UserError, match="is not a format-1 score table"):
        score_tables.read_table(ENV, tmp_path)


def test_v2_tables_keep_the_references_episodes_and_seeds():
    source = ROOT / scores.REFERENCES
    data = json.loads(source.read_text())
    tables = {t["id"]: t for t in scores.v2_tables(data, source, {})}
    assert sorted(tables) == sorted(scores.V2_POLICIES)
    shape = tables["drop_env/DropShape-v2"]
    ref = data["drop_env/DropShape-v2"]
    assert shape["reward_threshold"] == ref["best_single_constant"]["mean"]
    assert shape["policies"]["start-aware-oracle"]["returns"] == [ref["start_aware"]["per_seed"]]
    assert shape["policies"]["best-constant"]["seeds"] == [[2_000_000 + k for k in range(data["seeds"])]]
    assert len(shape["policies"]["per-target-oracle"]["seeds"][0]) == data["oracle_seeds"]
    assert shape["seeds"]["episodes"] == data["oracle_seeds"]
    polygon = tables["drop_env/DropPolygon-v2"]["policies"]["best-constant"]
    assert polygon["constant"] == data["drop_env/DropPolygon-v2"]["targets"]["4"]["constant"]


def test_tables_take_the_planners_runs_as_they_were_cached():
    from agents.studies.planner_baselines import planner_file

    tables = _committed()
    with_planner = [t for t in tables.values() if "planner" in t["policies"]]
    assert len(with_planner) == len(tables)  # the planner ran on every id with a table
    for t in with_planner:
        run = json.loads((ROOT / scores.PLANNER / t["id"].split("/")[-1] / planner_file()).read_text())
        row = t["policies"]["planner"]
        assert row["returns"] == run["returns"] and row["seeds"] == run["seeds"]
        assert sum(len(x) for g in row["times_to_target"] for x in g) == sum(len(g) for g in run["segments"])
