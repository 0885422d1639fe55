"""Folding: a network one of whose elements turns over stops with the reason ``folded``
in every backend, at the same substep, keeping its last good state; the paper's cases
and long runs inside the v0 action box never fold; the fold test can be turned off.

The elements are the faces of the network at its lattice positions (or the sectors that
stand in for them): they tile the disk of the triangulated network exactly."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from numba import njit

from drop_env import Network, NetworkSpec, Scene, Stability, build_kernel
from drop_env.analysis.paper_cases import PAPER_CASES
from drop_env.physics.stability import (COMPRESSED, ENERGY, FOLDED, NONFINITE, OK, REASONS, failure_code,
                                        twice_signed_area)

BACKENDS = ("numpy", "numba", "torch")
# At a′ = 8, f′ = 0.25 the relaxed network folds after about 4.2 time units (measured:
# substep 4212 at dt = 0.001); a coarser step makes the same fold in fewer substeps.
A_FOLD, F_FOLD = 8.0, 0.25
FOLDING = Scene(start="relaxed", dt=0.004)


def _net(rule="triangulated", layers=(1, 8, 16, 24), edges=None) -> Network:
    return Network.from_spec(NetworkSpec(rule=rule, layers=layers, edges=edges))


def _areas(net, x):
    """Twice the signed area of every element (..., T) at positions x (..., N, 2)."""
    t = net.triangles
    return twice_signed_area(*(x[..., t[:, c], q] for c in range(3) for q in (0, 1)))


def _polygon_area(p):
    """Shoelace area of the polygon p (n, 2), corners in order."""
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


@pytest.mark.parametrize("layers", [(1, 8, 16, 24), (1, 8, 16, 24, 32, 40), (1, 3, 7, 11), (1, 5, 9), (1, 6, 18)])
def test_elements_of_the_triangulated_network_tile_its_disk(layers):
    # Each element is a triangle of springs, counter-clockwise at the lattice, and they
    # tile the outer ring's polygon without gap or overlap: their areas add up to its
    # area, and there are as many as a triangulated disk has faces (Euler: F = E − V + 1).
    net = _net(layers=layers)
    tri = net.triangles
    springs = {tuple(e) for e in net.edges.tolist()}
    for t in tri.tolist():
        assert all(tuple(sorted(p)) in springs for p in ((t[0], t[1]), (t[1], t[2]), (t[0], t[2]))), t
    area = _areas(net, net.positions)
    assert np.all(area > 0)
    assert len(tri) == net.n_springs - net.n_masses + 1
    assert abs(area.sum() / 2 - _polygon_area(net.positions[net.layer_slices[-1]])) < 1e-12
    assert len({tuple(sorted(t)) for t in tri.tolist()}) == len(tri)
    assert not tri.flags.writeable


def test_second_neighbour_springs_add_no_element():
    # Three ring masses joined by a hop-2 spring are a triangle of springs, but it
    # overlaps the faces: the elements stay those of the triangulated network.
    assert np.array_equal(_net("second-neighbours").triangles, _net("triangulated").triangles)


@pytest.mark.parametrize("rule, edges, sectors", [
    ("sparse", None, 24),
    # Spokes only: no ring springs, every ring side is a sector.
    ("custom", tuple((0, m) for m in range(1, 7)), 6),
])
def test_sectors_stand_in_where_a_ring_side_has_no_face_inside_it(rule, edges, sectors):
    # Every side (i, i + 1) of every ring lies in exactly one element whose third mass
    # is inside it: a face of springs where there is one, else the sector about the
    # centre, so that each ring keeps its angular order.
    layers = (1, 6) if rule == "custom" else (1, 8, 16, 24)
    net = _net(rule, layers, edges)
    tri, layer = net.triangles, net.layer_of
    assert np.all(_areas(net, net.positions) > 0)
    springs = {tuple(e) for e in net.edges.tolist()}
    # A face has springs on all three sides; a sector does not (centre to ring side).
    is_sector = [not all(tuple(sorted(p)) in springs for p in ((t[0], t[1]), (t[1], t[2]), (t[0], t[2])))
                 for t in tri.tolist()]
    assert all(t[0] == 0 for t, s in zip(tri.tolist(), is_sector) if s)
    assert sum(is_sector) == sectors
    for sl, n in zip(net.layer_slices[1:], net.layers[1:]):
        for m in range(n):
            side = {sl.start + m, sl.start + (m + 1) % n}
            inside = [t for t in tri.tolist() if side <= set(t)
                      and layer[next(iter(set(t) - side))] < layer[sl.start]]
            assert len(inside) == 1, (side, inside)


def test_failure_code_is_one_formula_for_numbers_arrays_tensors_and_numba():
    # The priority of the reasons: non-finite, then compressed, then folded, then
    # energy; the same codes from a Python float, a numpy array, a torch tensor and
    # the numba-compiled formula.
    inf, nan = np.inf, np.nan
    cases = [  # energy gain, smallest stretch, smallest area -> code (limits 0.05 and 10)
        (1.0, 0.5, 1.0, OK), (nan, 0.5, 1.0, NONFINITE), (1.0, inf, 1.0, NONFINITE), (inf, 0.01, -1.0, NONFINITE),
        (1.0, 0.01, -1.0, COMPRESSED), (20.0, 0.01, 1.0, COMPRESSED), (20.0, 0.5, -1.0, FOLDED),
        (1.0, 0.5, 0.0, FOLDED), (20.0, 0.5, 1.0, ENERGY), (1.0, 0.5, inf, OK), (20.0, 0.5, inf, ENERGY),
    ]
    cols = [np.array(c, dtype=float) for c in zip(*cases)]
    want = cols[3].astype(int)
    args = lambda conv: (*(conv(c) for c in cols[:3]), 0.05, 10.0)  # noqa: E731
    with np.errstate(invalid="ignore"):  # inf − inf is the NaN the test is made of
        assert np.array_equal(failure_code(*args(lambda c: c)), want)
    assert np.array_equal(failure_code(*args(torch.as_tensor)).numpy(), want)
    jitted = njit(failure_code)
    for e, lam, area, code in cases:
        assert failure_code(e, lam, area, 0.05, 10.0) == code
        assert jitted(e, lam, area, 0.05, 10.0) == code
    assert REASONS[FOLDED].startswith("folded")


def _run(scene, backend, n, a, f, batch=None, **init):
    k = build_kernel(scene, backend=backend)
    a, f = np.atleast_1d(a), np.atleast_1d(f)
    st = k.initial_state(batch or len(a), **init)
    with np.errstate(all="ignore"):
        return k, k.advance(st, n, a, f)


@pytest.mark.parametrize("scene", [
    FOLDING,
    Scene(start="relaxed", dt=0.02, integrator="dopri5", adaptive=True, rtol=1e-7, atol=1e-9),
    Scene(start="relaxed", dt=0.004, damping="none", integrator="verlet"),
], ids=["rk4", "dopri5-adaptive", "verlet"])
def test_a_folding_network_stops_with_folded_at_the_same_substep_in_every_backend(scene):
    # A batch of 8 (the numba kernel's vector lanes on two threads): members 0 and 5
    # fold, the others run on. Every backend reports the same reason at the same
    # substep and keeps the last good state: the state reached one substep (interval)
    # before, which is not folded, while the reported substep's state is.
    a = np.array([A_FOLD, 4.8, 3.6, 2.2, 4.8, A_FOLD, 2.0, 0.0])
    f = np.array([F_FOLD, 1.38, 1.38, 1.38, 1.5, 0.2, 1.8, 1.0])
    n = int(round(8.0 / scene.dt))
    runs = {be: _run(scene, be, n, a, f) for be in BACKENDS}
    k, ref = runs["numpy"]
    st = ref.state
    # (Undamped, member 5 is compressed before it folds.)
    assert list(np.flatnonzero(st.status)) == [0, 5] and st.status[0] == FOLDED
    folded = np.flatnonzero(st.status == FOLDED)
    assert all(st.reasons()[m].startswith("folded: a triangle of the network turned over at substep") for m in folded)
    for be in ("numba", "torch"):
        ours = runs[be][1].state
        assert np.array_equal(ours.status, st.status) and np.array_equal(ours.fail_step, st.fail_step), be
        assert np.array_equal(ours.step, st.step), be
        np.testing.assert_allclose(ours.positions, st.positions, rtol=0, atol=1e-9)
    assert np.array_equal(st.step[[0, 5]], st.fail_step[[0, 5]] - 1)
    off = Scene(**{**scene.__dict__, "stability": Stability(detect_folding=False)})
    for m in folded:
        kept = _run(scene, "numba", int(st.fail_step[m]) - 1, a[m], f[m])[1].state
        over = _run(off, "numba", int(st.fail_step[m]), a[m], f[m])[1].state
        assert np.array_equal(kept.positions[0], runs["numba"][1].state.positions[m])
        assert _areas(k.network, kept.positions[0]).min() > 0 >= _areas(k.network, over.positions[0]).min()


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_folded_start_stops_at_substep_zero(backend):
    # The mirror image of the lattice turns every element over: it is refused at once,
    # as a compressed start is, and keeps its state.
    k = build_kernel(Scene(), backend=backend)
    mirrored = k.network.positions * [1.0, -1.0]
    st = k.initial_state(2, positions=np.stack([mirrored, k.network.positions]))
    out = k.advance(st, 5, 1.0, 1.0).state
    assert list(out.status) == [FOLDED, OK] and list(out.fail_step) == [0, -1] and list(out.step) == [0, 5]
    assert np.array_equal(out.positions[0], mirrored)


@pytest.mark.parametrize("backend", BACKENDS)
def test_detect_folding_false_turns_the_test_off(backend):
    # The same folding run, with the test off, runs to its end, folded on the way.
    scene = Scene(start="relaxed", dt=0.004, stability=Stability(detect_folding=False), record=("positions",),
                  record_every=10)
    k, roll = _run(scene, backend, 2000, A_FOLD, F_FOLD)
    assert roll.state.status[0] == OK and roll.state.step[0] == 2000
    assert _areas(k.network, roll.record["positions"][0]).min() < 0


def test_the_paper_cases_never_fold():
    # The eight cases of the paper as the case protocol runs them (lattice start,
    # perturbation 0.01, seed 0, 300 time units at the paper's step): none folds.
    k = build_kernel(Scene())
    a = np.array([c.a for c in PAPER_CASES])
    f = np.array([c.f for c in PAPER_CASES])
    st = k.advance(k.initial_state(len(a), perturbation=0.01, rng=0), 300_000, a, f).state
    assert st.reasons() == ["ok"] * len(a)


@pytest.mark.slow
@pytest.mark.parametrize("scene", [Scene(damping="relative"), Scene(start="relaxed"),
                                   Scene(network=NetworkSpec(rule="second-neighbours"), start="relaxed")],
                         ids=["relative", "relaxed", "second-neighbours-relaxed"])
def test_the_paper_cases_never_fold_in_other_readings(scene):
    k = build_kernel(scene)
    a = np.array([c.a for c in PAPER_CASES])
    f = np.array([c.f for c in PAPER_CASES])
    st = k.advance(k.initial_state(len(a), perturbation=0.01, rng=0), 300_000, a, f).state
    assert st.reasons() == ["ok"] * len(a)


@pytest.mark.slow
def test_long_runs_inside_the_v0_action_box_never_fold():
    # The corners of the v0 environments' box a′ ∈ [0, 8], f′ ∈ [1, 2] and the paper's
    # point, from the envs' reset state, for 1000 time units each: intact throughout.
    k = build_kernel(Scene(start="relaxed"))
    a = np.array([8.0, 8.0, 0.5, 0.5, 4.8])
    f = np.array([1.0, 2.0, 1.0, 2.0, 1.38])
    st = k.advance(k.initial_state(len(a), perturbation=0.01, rng=1), 1_000_000, a, f).state
    assert st.reasons() == ["ok"] * len(a)
