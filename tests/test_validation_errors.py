"""Bad input raises ValueError naming the value (and how to fix it), never a numpy error
deep inside the kernel or a silent NaN."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import NetworkSpec, Scene, Stability, build_kernel


@pytest.fixture(scope="module")
def kernel():
    return build_kernel(Scene(record=("energy",), record_every=10), backend="numpy")


@pytest.fixture(scope="module")
def state(kernel):
    return kernel.initial_state(2)


@pytest.mark.parametrize("a, f, match", [
    (np.nan, 1.0, r"a=nan .*forcing amplitude"),
    (-1.0, 1.0, r"a=-1\.0 .*forcing amplitude"),
    (1.0, np.nan, r"f=nan .*forcing frequency"),
    (1.0, -0.5, r"f=-0\.5 .*forcing frequency"),
    ([1.0, np.inf], 1.0, r"a=inf"),
    (1.0, [1.0, np.nan], r"f=nan"),
])
def test_bad_forcing_parameters(kernel, state, a, f, match):
    with pytest.raises(ValueError, match=match):
        kernel.advance(state, 10, a, f)


@pytest.mark.parametrize("a, f, match", [
    ([1.0, 2.0, 3.0], 1.0, r"a has shape \(3,\); .*shape \(2,\)"),
    (1.0, np.ones((2, 1)), r"f has shape \(2, 1\)"),
])
def test_wrong_shapes_of_a_and_f(kernel, state, a, f, match):
    with pytest.raises(ValueError, match=match):
        kernel.advance(state, 10, a, f)


@pytest.mark.parametrize("kwargs, match", [
    (dict(b=np.nan), r"b=nan"),
    (dict(b=-1.0), r"b=-1\.0"),
    (dict(b=True), r"b=True"),  # a flag is not a damping constant
    (dict(dt=np.nan), r"dt=nan .*0\.001"),
    (dict(dt=-1e-3), r"dt=-0\.001"),
    (dict(dt=0.0), r"dt=0\.0"),
    (dict(damping="viscous"), r"'viscous'.*axial"),
    (dict(integrator="rk5"), r"'rk5'.*rk4"),
    (dict(record=("positions", "stress")), r"'stress'.*positions"),
    (dict(start="random"), r"'random'.*lattice"),
    (dict(record_every=0), r"record_every=0"),
])
def test_bad_scene(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Scene(**kwargs)


def test_bad_stability_limits():
    with pytest.raises(ValueError, match=r"min_stretch=nan"):
        Stability(min_stretch=np.nan)
    with pytest.raises(ValueError, match=r"max_energy_growth=-1"):
        Stability(max_energy_growth=-1.0)


def test_unknown_backend():
    with pytest.raises(ValueError, match=r"'cuda'.*numba"):
        build_kernel(Scene(), backend="cuda")


@pytest.mark.parametrize("kwargs, match", [
    (dict(rule="hexagonal"), r"'hexagonal'.*triangulated"),
    (dict(layers=(2, 8)), r"layers\[0\]=2.*centre"),     # two masses cannot be the one fixed centre
    (dict(layers=(1, 2)), r"layers=\(1, 2\).*at least 3"),  # a 2-mass ring is a segment, not a ring
    (dict(layers=(1,)), r"layers=\(1,\).*fewer than 2"),   # a centre alone is no network
    (dict(rule="sparse", edges=((0, 1),)), r"rule='custom'"),
    (dict(rule="custom"), r"rule='custom' needs edges"),
])
def test_layers_and_rules_that_cannot_form_a_network(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NetworkSpec(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(layers=(1, 8.5)), r"layers=\(1, 8\.5\) must hold integers"),
    (dict(layers=(1, True)), r"must hold integers"),
    (dict(layers=8), r"layers=8 must be a sequence"),
    (dict(rule="custom", layers=(1, 4), edges=((0.5, 1.7),)), r"edge \(0\.5, 1\.7\) must be a pair of integer"),
    (dict(rule="custom", layers=(1, 4), edges=((0, 1.0),)), r"edge \(0, 1\.0\)"),
    (dict(rule="custom", layers=(1, 4), edges=((0, True),)), r"edge \(0, True\)"),
])
def test_network_numbers_of_the_wrong_type(kwargs, match):
    with pytest.raises(TypeError, match=match):
        NetworkSpec(**kwargs)


def test_network_takes_numpy_integers():
    spec = NetworkSpec(rule="custom", layers=(1, np.int64(4)), edges=np.array([[0, 1], [0, 2], [1, 2]]))
    assert spec.layers == (1, 4) and spec.edges == ((0, 1), (0, 2), (1, 2))
    assert all(type(i) is int for e in spec.edges for i in e) and type(spec.layers[1]) is int


SQUARE = ((0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1))


@pytest.mark.parametrize("extra, match", [
    ((0, 5), r"edge \(0, 5\) names a mass outside 0\.\.4"),
    ((-1, 2), r"edge \(-1, 2\) names a mass outside"),
    ((2, 1), r"edge \(2, 1\) appears twice"),
    ((3, 3), r"edge \(3, 3\) joins a mass to itself"),
    ((1, 2, 3), r"is not a pair"),
    ("01", r"is not a pair"),
])
def test_bad_custom_edges(extra, match):
    with pytest.raises(ValueError, match=match):
        NetworkSpec(rule="custom", layers=(1, 4), edges=SQUARE + (extra,))


def test_wrong_shapes_of_positions_and_velocities(kernel):
    with pytest.raises(ValueError, match=r"positions have shape \(48, 2\); expected \(49, 2\) or \(2, 49, 2\)"):
        kernel.initial_state(2, positions=np.zeros((48, 2)))
    with pytest.raises(ValueError, match=r"positions have shape \(3, 49, 2\)"):
        kernel.initial_state(2, positions=np.zeros((3, 49, 2)))
    with pytest.raises(ValueError, match=r"velocities have shape \(3, 49, 2\)"):
        kernel.initial_state(2, velocities=np.zeros((3, 49, 2)))
    with pytest.raises(ValueError, match=r"finite"):
        kernel.initial_state(1, positions=np.full((49, 2), np.nan))
    with pytest.raises(ValueError, match=r"perturbation=-0\.1"):
        kernel.initial_state(1, perturbation=-0.1)
    with pytest.raises(ValueError, match=r"batch=0"):
        kernel.initial_state(0)


def test_state_of_another_scene_is_refused(kernel, state):
    small = build_kernel(Scene(network=NetworkSpec(layers=(1, 8, 16))), backend="numpy")
    with pytest.raises(ValueError, match=r"\(B, 25, 2\)"):
        small.advance(state, 10, 1.0, 1.0)
    coarse = build_kernel(Scene(dt=1e-2), backend="numpy")
    with pytest.raises(ValueError, match=r"state\.dt=0\.001 differs .*dt=0\.01"):
        coarse.advance(state, 10, 1.0, 1.0)


def test_n_steps_must_be_whole_samples(kernel, state):
    with pytest.raises(ValueError, match=r"n_steps=15 is not a multiple of record_every=10"):
        kernel.advance(state, 15, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"n_steps=-10"):
        kernel.advance(state, -10, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"n_steps=10\.0"):
        kernel.advance(state, 10.0, 1.0, 1.0)


def test_start_phase_may_be_negative_and_is_wrapped(kernel):
    # A phase is an angle: -π/2 is the same forcing as 3π/2; only non-finite phases are refused.
    st = kernel.initial_state(2, phase=[-np.pi / 2, 3 * np.pi / 2])
    assert np.allclose(st.phase, 3 * np.pi / 2, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match=r"phase=nan"):
        kernel.initial_state(1, phase=np.nan)
