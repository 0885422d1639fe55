"""Polygon modes and the paper's shape classes on synthetic configurations whose lobe
count, quadrant counts and inversion are known by construction."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Network, NetworkSpec
from drop_env.analysis import polygon_modes
from drop_env.analysis.shapes import inverted_polygons, is_symmetric, quadrant_counts, symmetry_of_run

NET = Network.from_spec(NetworkSpec())  # 1-8-16-24


def _polygon(k: int, amp: float, phase: float = 0.0, rot: float = 0.0) -> np.ndarray:
    """The lattice with every ring's radius modulated as r_L (1 + amp cos(k θ − phase)),
    all angles turned by ``rot``."""
    p = np.zeros((NET.n_masses, 2))
    for L, (sl, n) in enumerate(zip(NET.layer_slices, NET.layers)):
        if L == 0:
            continue
        th = 2 * np.pi * np.arange(n) / n + rot
        r = L * (1 + amp * np.cos(k * th - phase))
        p[sl] = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    return p


@pytest.mark.parametrize("k", [2, 3, 4, 5, 7])
def test_polygon_modes_find_the_lobe_count(k):
    pm = polygon_modes(_polygon(k, 0.05, phase=0.4, rot=0.1), NET, 3)
    assert pm.dominant == k
    assert pm.amplitude[k - 1] == pytest.approx(3 * 0.05, rel=1e-9)  # r_L amp, L = 3
    assert pm.share(k) == pytest.approx(1.0, abs=1e-12)
    assert pm.phase[k - 1] == pytest.approx(0.4, abs=1e-9)


def test_lattice_is_symmetric_with_axis_masses_split():
    c = quadrant_counts(NET.positions)
    # 48 free masses, 12 of them on an axis (split in halves), the centre split in quarters
    np.testing.assert_array_equal(c, [12.25] * 4)
    assert is_symmetric(NET.positions)


def test_an_axis_mass_counts_half_on_each_side():
    p = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    np.testing.assert_array_equal(quadrant_counts(p), [2.0, 0.5, 0.0, 0.5])


def test_a_shifted_network_is_asymmetric():
    p = NET.positions + np.array([0.3, 0.0])
    c = quadrant_counts(p)
    assert c[0] + c[3] > c[1] + c[2]
    assert not is_symmetric(p)


def test_symmetry_of_run_counts_the_symmetric_states():
    series = np.stack([NET.positions, NET.positions + [0.3, 0.0], NET.positions])
    s = symmetry_of_run(series)
    assert not s.symmetric
    assert s.fraction_symmetric == pytest.approx(2 / 3)
    assert s.max_imbalance > 0


def test_inverted_polygons_over_a_cycle():
    # breathing plus a 4-lobed pattern that flips sign over the cycle
    phases = np.linspace(0, 2 * np.pi, 41)
    series = np.stack([_polygon(4, 0.05 * np.cos(w)) * (1 + 0.02 * np.sin(w)) for w in phases])
    inv = inverted_polygons(series, NET, 3)
    assert inv.found and inv.lobes == 4
    assert inv.correlation == pytest.approx(-1.0, abs=1e-6)
    # the two shapes are half a cycle apart
    assert abs(inv.first - inv.second) == 20


def test_pure_breathing_has_no_inverted_polygon():
    phases = np.linspace(0, 2 * np.pi, 41)
    series = np.stack([NET.positions * (1 + 0.05 * np.sin(w)) for w in phases])
    assert not inverted_polygons(series, NET, 3).found
