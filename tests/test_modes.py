"""The analytic Hessian and the linear modes of the network."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Network, NetworkSpec, relax
from drop_env.analysis.modes import linear_modes, ring_lobe_amplitudes, symmetry_class, write_modes
from drop_env.physics.forces import accelerations
from drop_env.physics.hessian import potential_hessian
from drop_env.observables import polygon_modes


def _forces(net, x):
    """Exact spring forces on every mass (N, 2) at positions x (N, 2), nothing fixed."""
    x = x[None]
    return accelerations(x, np.zeros_like(x), np.zeros(1), np.zeros(1), net.edges, net.rest_lengths,
                         np.zeros(net.n_masses, bool), "none", 0.0, False)[0]


def _fd_hessian(net, x, h=1e-4):
    """−∂F/∂x by the fourth-order central stencil (truncation ~h⁴, rounding ~1e-12)."""
    n = x.size
    H = np.empty((n, n))
    for k in range(n):
        def f(s):
            y = x.copy().ravel()
            y[k] += s
            return _forces(net, y.reshape(x.shape)).ravel()
        H[:, k] = -(-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)
    return H


@pytest.mark.parametrize("spec, state", [
    (NetworkSpec(), "relaxed"),
    (NetworkSpec(), "perturbed"),
    (NetworkSpec(rule="sparse"), "perturbed"),
    (NetworkSpec(rule="second-neighbours", layers=(1, 8, 16)), "lattice"),
    (NetworkSpec(rule="custom", layers=(1, 4), edges=((0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1))),
     "perturbed"),
])
def test_hessian_equals_finite_differences_of_the_forces(spec, state):
    net = Network.from_spec(spec)
    x = relax(net).positions if state != "lattice" else np.array(net.positions)
    if state == "perturbed":  # springs stretched and compressed by up to ~±30 %
        x = x + np.random.default_rng(3).normal(0.0, 0.1, x.shape)
    H = potential_hessian(x[None], net.edges, net.rest_lengths)[0]
    assert H.shape == (2 * net.n_masses,) * 2
    assert np.array_equal(H, H.T)
    np.testing.assert_allclose(H, _fd_hessian(net, x), rtol=0, atol=1e-9 * np.abs(H).max())


def test_hessian_is_batched_and_drops_fixed_masses():
    net = Network.from_spec(NetworkSpec())
    x = relax(net).positions + np.random.default_rng(0).normal(0.0, 0.05, (3, net.n_masses, 2))
    full = potential_hessian(x, net.edges, net.rest_lengths)
    free = potential_hessian(x, net.edges, net.rest_lengths, ~net.fixed)
    assert full.shape == (3, 98, 98) and free.shape == (3, 96, 96)
    assert np.array_equal(free, full[:, 2:, 2:])  # the centre is mass 0
    for b in range(3):
        assert np.array_equal(potential_hessian(x[b:b + 1], net.edges, net.rest_lengths)[0], full[b])
    # translation invariance of the unpinned network: H annihilates a rigid shift
    shift = np.tile([1.0, 0.0], net.n_masses)
    assert np.abs(full[0] @ shift).max() < 1e-12


@pytest.fixture(scope="module")
def modes():
    return linear_modes(Network.from_spec(NetworkSpec()))


def test_mode_count_zero_mode_and_orthogonality(modes):
    net = modes.network
    assert modes.n_modes == 2 * (net.n_masses - 1) == 96
    assert modes.zero_modes.tolist() == [0]
    f = modes.frequencies
    assert np.all(np.diff(modes.eigenvalues) >= 0) and modes.eigenvalues[1] > 0.1
    assert f[1] == pytest.approx(0.05554, abs=1e-5) and f[-1] == pytest.approx(0.67007, abs=1e-5)
    v = modes.vectors.reshape(modes.n_modes, -1)
    np.testing.assert_allclose(v @ v.T, np.eye(modes.n_modes), atol=1e-12)
    assert np.all(modes.vectors[:, net.fixed] == 0)
    # the zero mode is the rigid rotation about the pinned centre
    x = modes.equilibrium
    rot = np.stack([-x[:, 1], x[:, 0]], -1).ravel()
    assert abs(v[0] @ rot) / np.linalg.norm(rot) > 1 - 1e-9
    # each mode solves H ξ = ω² ξ
    H = potential_hessian(x[None], net.edges, net.rest_lengths, ~net.fixed)[0]
    free = v.reshape(modes.n_modes, net.n_masses, 2)[:, 1:].reshape(modes.n_modes, -1)
    np.testing.assert_allclose(free @ H, modes.eigenvalues[:, None] * free, atol=1e-11)


def test_lobe_content_follows_the_8_fold_symmetry(modes):
    # A mode of class m has lobe content only at n ≡ ±m (mod 8), on every ring.
    assert modes.symmetry_order == 8
    assert np.all(modes.class_purity > 1 - 1e-12)
    for r in range(1, 4):
        lobes = modes.ring_lobes(r)
        off_class = symmetry_class(lobes, 8)[None, :] != modes.symmetry_class[:, None]
        for shares in (modes.radial_shares, modes.tangential_shares):
            assert np.abs(shares[:, r - 1, lobes][off_class]).max() < 1e-12
            total = shares[:, r - 1].sum(axis=-1)
            assert np.all((np.abs(total - 1) < 1e-12) | (total == 0))
    # degenerate pairs (classes 1..3, standing waves cos and sin) and single modes (0, 4)
    counts = np.bincount(modes.symmetry_class, minlength=5)
    assert counts.tolist() == [12, 24, 24, 24, 12]
    # the lowest modes: n = 1, 2, 3 dominate the outer ring
    assert modes.dominant_lobes(-1)[[1, 3, 5]].tolist() == [1, 2, 3]


def test_ring_amplitudes_follow_polygon_modes_convention():
    # A radial pattern A cos(nθ − φ) has amplitude A (n = 0 and the Nyquist n included),
    # and equals polygon_modes' amplitude for a small displacement of the ring.
    uniform = 2 * np.pi * np.arange(24) / 24
    for n in (0, 3, 12):
        amp = ring_lobe_amplitudes(0.7 * np.cos(n * uniform - 0.3), uniform)
        assert amp[n] == pytest.approx(0.7 * (np.cos(0.3) if n in (0, 12) else 1.0), abs=1e-12)
        assert np.delete(amp, n).max() < 1e-12
    net = Network.from_spec(NetworkSpec())
    x = relax(net).positions
    sl = net.layer_slices[3]
    theta = np.arctan2(x[sl, 1], x[sl, 0])
    dr = 1e-7 * (np.cos(5 * theta) + 0.5 * np.cos(2 * theta + 1.0))
    y = x.copy()
    y[sl] *= (1 + dr / np.hypot(x[sl, 0], x[sl, 1]))[:, None]
    pm = polygon_modes(y, net, 3, reference=np.hypot(x[sl, 0], x[sl, 1]))
    np.testing.assert_allclose(ring_lobe_amplitudes(dr, theta)[1:], pm.amplitude, atol=1e-14)


def test_write_modes_tables_and_figure(modes, tmp_path):
    import csv
    import json

    paths = write_modes(modes, tmp_path)
    rows = list(csv.DictReader(open(paths["csv"])))
    assert len(rows) == 96 and float(rows[1]["frequency"]) == pytest.approx(modes.frequencies[1], rel=1e-12)
    assert sum(float(rows[5][f"ring3_radial_n{n}"]) for n in range(13)) == pytest.approx(1.0, abs=1e-9)
    doc = json.loads(paths["json"].read_text())
    assert doc["symmetry_order"] == 8 and len(doc["modes"][7]["rings"][2]["radial_shares"]) == 13
    assert "| 1 | 0.0555 |" in paths["md"].read_text()
    assert paths["png"].stat().st_size > 10_000
