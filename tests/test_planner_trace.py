"""The traced transition: one planned episode and the constant beside it, written and summed up."""
from __future__ import annotations

import json

import pytest

from agents.studies import planner_trace


def test_a_traced_transition_writes_its_trace_figure_and_summary(tmp_path, capsys):
    tmap = tmp_path / "transitions.json"
    tmap.write_text(json.dumps({"results": {"8->4": {"best-constant": {"constant": [2.75, 0.825]}}}}))
    planner_trace.main(["--out", str(tmp_path), "--pair", "8:4", "--steps", "3", "--batch", "2", "--horizon", "2",
                        "--every", "1", "--map", str(tmap)])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(summary) == {"planner B=2 H=2 k=1", "constant from rest (2.75, 0.825)"}
    data = json.loads((tmp_path / "planner_trace-8-4.json").read_text())
    for trace in data["traces"].values():
        assert len(trace["a"]) == len(trace["share_to"]) == len(trace["phase_from"]) == 3
        assert all(0.0 <= s <= 1.0 for s in trace["share_to"] + trace["share_from"])
    constant = data["traces"]["constant from rest (2.75, 0.825)"]
    assert constant["a"] == pytest.approx([2.75] * 3) and constant["f"] == pytest.approx([0.825] * 3)
    assert (tmp_path / "planner_trace-8-4.png").stat().st_size > 0


@pytest.mark.parametrize("argv, message", [
    (["--pair", "8:6"], "planner_trace: "),
    (["--horizon", "0"], "planner_trace: horizon=0"),
    (["--steps", "0"], "planner_trace: --steps 0 must be a positive number of env steps"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as stop:
        planner_trace.main(["--out", str(tmp_path)] + argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.startswith(message) and err.count("\n") == 1
