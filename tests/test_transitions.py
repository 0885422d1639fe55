"""python -m agents.transitions: a 2-pair, 1-seed run on a tiny budget into tmp_path, its
files and keys, a rerun that computes nothing, and bad input in one line."""
from __future__ import annotations

import json

import pytest

from agents import transitions as cli
from agents.studies import transition_controllers as controllers
from agents.studies import transitions as tr

RUN = ["--pairs", "8:4", "relaxed:5", "--seeds", "1", "--grid", "2", "2", "--map-seeds", "1", "--steps", "6",
       "--generations", "1", "--popsize", "2", "--episodes", "1", "--segments", "2",
       "--controllers", "best-constant,searched-constant,quench,cmaes", "--no-progress"]
SUMMARY_KEYS = {"pairs", "pairs_reached_by_best_constant", "pairs_reached_by_searched_constant",
                "pairs_reached_by_quench", "pairs_reached_by_cmaes", "pairs_reached_by_planner",
                "pairs_reached_by_all", "median_time_to_target", "median_steps_to_target"}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("transitions")
    assert cli.main(RUN + ["--out", str(out)]) == 0
    return out, json.loads((out / "data" / "transitions" / "transitions.json").read_text())


def test_a_run_writes_its_data_figure_and_doc(first_run):
    out, result = first_run
    assert set(result["summary"]) == SUMMARY_KEYS
    s = result["summary"]
    assert s["pairs"] == 2 and s["pairs_reached_by_planner"] is None
    assert set(s["median_time_to_target"]) == {"best-constant", "searched-constant", "quench", "cmaes"}
    for name in ("best_constant", "searched_constant", "quench", "cmaes"):
        assert s[f"pairs_reached_by_{name}"] in (0, 1, 2)
    assert result["pairs"] == ["8->4", "relaxed->5"]
    assert (out / "figures" / "transitions.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = (out / "TRANSITIONS.md").read_text()
    assert doc.startswith("# Transitions between held shapes") and "| 8->4 |" in doc
    for entry in result["results"].values():
        for c in result["controllers"]:
            r = entry[c]
            assert r["seeds"] == 1 and len(r["times"]) == 1 and r["built"] == sum(t is not None for t in r["times"])
            assert r["reached"] == (r["median_time"] is not None)
        assert entry["cmaes_search"]["evaluations"] == 1 * (1 + 2 * 1)
        assert len(entry["cmaes"]["schedule"]) == 2


def test_from_the_round_drop_the_two_constants_are_one_and_share_their_runs(first_run):
    _, result = first_run
    rest = result["results"]["relaxed->5"]
    assert rest["best-constant"] == rest["searched-constant"]


def test_a_rerun_computes_nothing(first_run, capsys, monkeypatch):
    out, result = first_run
    before = {p: p.stat().st_mtime_ns for p in (out / "cache").rglob("*.npz")}

    def nothing(*args):
        raise AssertionError("a cached chunk was computed again")

    for name in ("map_run", "search_run", "episode_run"):
        monkeypatch.setattr(tr, name, nothing)
    assert cli.main(RUN + ["--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out.strip().splitlines()[-1]) == result["summary"]  # the last line: the summary
    again = json.loads((out / "data" / "transitions" / "transitions.json").read_text())
    assert again["results"] == result["results"]
    assert "left to compute: 0 map episodes, 0 CMA-ES searches (0 episodes), 0 single episodes" in captured.err
    assert {p: p.stat().st_mtime_ns for p in (out / "cache").rglob("*.npz")} == before


@pytest.mark.parametrize("argv, names", [
    (["--controllers", "best-constant,oracle"], "oracle"),
    (["--pairs", "3:4"], "3 lobes"),
    (["--pairs", "relaxed:6"], "6 lobes"),
    (["--pairs", "4:4"], "goes nowhere"),
    (["--pairs", "8-4"], "FROM:TO"),
    (["--seeds", "0"], "--seeds 0"),
    (["--seeds", "two"], "two"),
])
def test_bad_input_is_one_line_and_exit_2(argv, names, capsys, tmp_path):
    with pytest.raises(SystemExit) as stop:
        cli.main(argv + ["--out", str(tmp_path)])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and names in err
    assert not any(tmp_path.iterdir())  # nothing written


def test_controllers_are_parsed_in_order_once_each():
    assert controllers.parse_controllers("quench,planner,quench") == ["quench", "planner"]


@pytest.mark.slow
def test_the_ray_executor_gives_the_local_results(first_run, tmp_path):
    pytest.importorskip("ray")
    _, local = first_run
    assert cli.main(RUN + ["--out", str(tmp_path), "--executor", "ray"]) == 0
    on_ray = json.loads((tmp_path / "data" / "transitions" / "transitions.json").read_text())
    assert on_ray["results"] == local["results"] and on_ray["summary"] == local["summary"]
