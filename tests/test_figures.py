"""The paper's figures draw every case a study can produce, a stopped run included."""
from __future__ import annotations

from drop_env import Scene
from drop_env.analysis import figures
from drop_env.analysis.case_runs import CaseRun, run_cases
from drop_env.analysis.paper_cases import PaperCase


def test_a_folded_case_is_drawn_and_says_it_stopped(tmp_path):
    # Slow strong forcing folds the network within a few time units (Fig. 2's point read
    # with f′ as an angular frequency): the window then repeats the last good state.
    case = PaperCase("folds", 4.8, 1.38 / 6.283185307179586, "test", "1/2", True, "a folding point")
    ok = PaperCase("runs", 0.5, 1.33, "test", "quasi-periodic", True, "a gentle point")
    folded, running = run_cases(Scene(dt=0.02), [case, ok], CaseRun(transient=20.0, window=4.0, sample_every=0.04))
    assert folded.status.startswith("folded") and running.status == "ok"
    path = tmp_path / "fig.png"
    figures.figure_radii_spectra_polygons([folded, running], path, "a folded case beside a running one")
    assert path.stat().st_size > 0
    figures.figure_spectrum(folded, tmp_path / "spectrum.png", "a folded case")
    assert (tmp_path / "spectrum.png").stat().st_size > 0
