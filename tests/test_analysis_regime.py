"""Real simulations read end to end: a short run whose regime is known (small a′ with a
ramped switch-on: breathing, f_n = f_p, symmetric), and a small regime map with its
on-disk cache (an interrupted sweep resumes; a changed sweep does not reuse results)."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Scene
from drop_env.analysis.case_runs import CaseRun, run_cases
from drop_env.analysis.paper_cases import PAPER_CASES, PaperCase, case
from drop_env.analysis.regime_map import Sweep, plot_regime_map, sweep_regimes


def test_small_forcing_gives_breathing_end_to_end():
    c = PaperCase("small", 0.5, 1.0, "-", "1", True, "breathing")
    (r,) = run_cases(Scene(start="relaxed"), [c], CaseRun(transient=60.0, window=40.0, ramp=40.0,
                                                          perturbation=0.0, sample_every=0.02))
    assert r.status == "ok"
    assert r.locking.kind == "1" and r.locking.label == 1
    assert r.locking.f_n == pytest.approx(1.0)
    assert r.agrees
    # no symmetry breaking without a perturbation: the quadrant counts stay equal
    assert r.symmetry.symmetric and r.symmetry.max_imbalance == 0
    # a breathing lattice is not circular, but its shape never inverts at this amplitude
    assert r.amplitude < 0.05


def test_small_regime_map_and_its_cache(tmp_path):
    sweep = Sweep(a=(0.5, 2.0, 2), f=(0.8, 1.6, 2), transient=30.0, window=30.0, ramp=20.0,
                  perturbation=0.0, chunk=3, sample_every=0.02)
    scene = Scene(start="relaxed", dt=2e-3)
    m = sweep_regimes(scene, sweep, cache_dir=tmp_path, progress=False)
    assert m.label.shape == (2, 2)
    np.testing.assert_array_equal(m.label, 1)  # breathing everywhere on this small patch
    np.testing.assert_array_equal(m.kinds, [["1", "1"], ["1", "1"]])
    files = sorted(tmp_path.glob("*.npz"))
    assert len(files) == 2  # 4 points in chunks of 3
    # resume: a lost chunk is recomputed, the kept one read back, and the map is the same
    files[1].unlink()
    again = sweep_regimes(scene, sweep, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(again.label, m.label)
    np.testing.assert_allclose(again.amplitude, m.amplitude, rtol=1e-12)
    assert len(list(tmp_path.glob("*.npz"))) == 2
    # another sweep never reads these chunks
    other = Sweep(a=(0.5, 2.0, 2), f=(0.8, 1.6, 2), transient=30.0, window=30.0, ramp=20.0,
                  perturbation=0.0, chunk=3, sample_every=0.02, seed=1)
    sweep_regimes(scene, other, cache_dir=tmp_path, progress=False)
    assert len(list(tmp_path.glob("*.npz"))) == 4
    plot_regime_map(m, tmp_path / "map.png", marks=[(1.0, 1.2, "x")])
    assert (tmp_path / "map.png").stat().st_size > 1000


def test_paper_cases_are_the_papers():
    assert len(PAPER_CASES) == 8
    c = case("fig4-a7.12")
    assert (c.a, c.f, c.ratio) == (7.12, 1.22, "1/8")
    with pytest.raises(ValueError, match="unknown paper case"):
        case("fig9")


@pytest.mark.parametrize("bad", [dict(a=(1.0, 0.5, 3)), dict(f=(0.0, 1.0, 3)), dict(chunk=0),
                                 dict(ramp=500.0)])
def test_bad_sweep_names_the_value(bad):
    with pytest.raises(ValueError, match=list(bad)[0]):
        Sweep(**bad)


def test_a_folding_point_is_labelled_folded_not_blow_up():
    # Slow strong forcing folds the network (a triangle turns over): the map tells that
    # apart from a blow-up; a gentle point beside it reads as before.
    sweep = Sweep(a=(8.0, 8.0, 1), f=(0.25, 1.0, 2), transient=20.0, window=5.0, perturbation=0.01,
                  sample_every=0.04)
    m = sweep_regimes(Scene(start="relaxed", dt=0.02), sweep, progress=False)
    assert m.label[0, 0] == -2 and m.kinds[0, 0] == "folded"
    assert m.label[0, 1] >= 0
