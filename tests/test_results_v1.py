"""The v1 study end to end on a short v0 id: every baseline and PPO scored, the per-id JSON
and the report written, and a rerun that finds everything cached (slow: ~1.5 min)."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"control_interval": 0.1, "max_episode_steps": 10, "backend": "numpy"}


@pytest.mark.slow
def test_v1_study_runs_caches_and_rebuilds_its_report(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "BASELINES.md").write_text("# v0\n")
    args = [sys.executable, "-m", "agents.results", "--set", "v1", "--ids", "drop_env/DropPolygon-v0", "--seeds", "2",
            "--episodes", "2", "--timesteps", "2048", "--jobs", "2", "--learners", "ppo", "--grid", "2x2",
            "--cma-generations", "1", "--cma-popsize", "2", "--cma-episodes", "1", "--env-kwargs", json.dumps(SHORT),
            "--cache", str(tmp_path / "cache"), "--data", str(tmp_path / "data"),
            "--doc", str(tmp_path / "docs" / "BASELINES.md")]
    subprocess.run(args, cwd=ROOT, check=True, capture_output=True)
    data = json.loads((tmp_path / "data" / "DropPolygon-v0.json").read_text())
    assert sorted(data["policies"]) == ["best-constant", "open-loop-cma", "ppo", "quench-reenter", "random"]
    for p in data["policies"].values():
        assert len(p["returns"]) == 2 and len(p["returns"][0]) == 2 and len(p["segments"][0]) == 2
    assert [r["seed"] for r in data["training"]["ppo"]] == [0, 1] and data["curves"]["ppo"]["returns"]
    assert data["command"].startswith("python -m agents.results --set v1 --ids drop_env/DropPolygon-v0")
    doc = (tmp_path / "docs" / "BASELINES.md").read_text()
    assert "**Verdict:** PPO" in doc and doc.rstrip().endswith("# v0")
    assert (tmp_path / "docs" / "figures" / "baselines_v1_DropPolygon-v0.png").exists()
    # a rerun trains nothing; --report-only rebuilds the same document from the JSON
    rerun = subprocess.run(args, cwd=ROOT, check=True, capture_output=True, text=True)
    assert "train DropPolygon" not in rerun.stderr
    same = lambda text: re.sub(r"data written [^)]*\)", "", text)  # noqa: E731  (but for the minute)
    assert same((tmp_path / "docs" / "BASELINES.md").read_text()) == same(doc)
    subprocess.run(args + ["--report-only"], cwd=ROOT, check=True, capture_output=True)
    assert same((tmp_path / "docs" / "BASELINES.md").read_text()) == same(doc)
    # without the cache, from the JSON alone
    shutil.rmtree(tmp_path / "cache")
    subprocess.run(args + ["--report-only"], cwd=ROOT, check=True, capture_output=True)
    assert same((tmp_path / "docs" / "BASELINES.md").read_text()) == same(doc)
