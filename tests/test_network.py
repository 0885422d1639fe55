"""The network: spring counts of every rule, custom edge lists, the lattice start, and the
static equilibrium (force-free, a minimum with the rigid rotation as its only zero mode,
8-fold and mirror symmetric)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import mirror_permutation, rotation, sector_permutation
from drop_env import Network, NetworkSpec, Scene, build_kernel, relax
from drop_env.physics.forces import accelerations


def _net(rule="triangulated", layers=(1, 8, 16, 24), edges=None) -> Network:
    return Network.from_spec(NetworkSpec(rule=rule, layers=layers, edges=edges))


def _expected_triangulated(layers) -> int:
    # Euler's formula for a triangulated disk: E = 3V - 3 - (boundary vertices).
    return 3 * sum(layers) - 3 - layers[-1]


@pytest.mark.parametrize("rule, layers, expected", [
    ("triangulated", (1, 8, 16, 24), 120),   # 8 spokes + 48 ring + 24 + 40 strip springs
    ("sparse", (1, 8, 16, 24), 96),          # 8 + 48 + one inner link per outer mass (16 + 24)
    ("second-neighbours", (1, 8, 16, 24), 168),  # 120 + a hop-2 spring per ring mass (8 + 16 + 24)
    ("triangulated", (1, 8, 16, 24, 32, 40), 320),  # Euler: 3·121 - 3 - 40
])
def test_spring_count_of_each_rule(rule, layers, expected):
    net = _net(rule, layers)
    assert net.n_springs == expected
    # Edges are data: int pairs i < j, each spring once, every index a mass.
    e = net.edges
    assert e.dtype == np.int64 and e.shape == (expected, 2)
    assert np.all(e[:, 0] < e[:, 1]) and e.min() >= 0 and e.max() < net.n_masses
    assert len(np.unique(e, axis=0)) == expected
    assert np.array_equal(net.rest_lengths, np.ones(expected))  # rest length δ = 1 throughout


@pytest.mark.parametrize("layers", [(1, 8, 16, 24), (1, 8, 16, 24, 32, 40), (1, 3, 7, 11), (1, 5, 9), (1, 6, 18)])
def test_triangulated_rule_is_a_triangulation_for_any_layer_counts(layers):
    # A triangulated disk obeys Euler's formula, and the strip between two rings has one
    # spring per mass of the pair (the zipper advances one ring per triangle).
    net = _net("triangulated", layers)
    assert net.n_springs == _expected_triangulated(layers)
    ring = net.layer_of
    for k in range(1, len(layers) - 1):
        between = np.sum((ring[net.edges[:, 0]] == k) & (ring[net.edges[:, 1]] == k + 1))
        assert between == layers[k] + layers[k + 1]


def test_every_mass_starts_on_its_layer_circle(network):
    # Layer k starts on the circle of radius k, evenly spaced, angle 0 first.
    for k, (sl, n) in enumerate(zip(network.layer_slices, network.layers)):
        p = network.positions[sl]
        ang = 2 * np.pi * np.arange(n) / n
        np.testing.assert_allclose(p, k * np.stack([np.cos(ang), np.sin(ang)], 1), atol=1e-15)
    assert network.fixed.sum() == 1 and network.fixed[0]  # only the centre is held


def test_custom_edge_list_equals_the_rule_it_copies():
    # A custom list with the triangulated springs, given reversed and shuffled, is the
    # same network: the same sorted edges and, bit for bit, the same dynamics.
    tri = _net()
    rng = np.random.default_rng(0)
    shuffled = tri.edges[rng.permutation(tri.n_springs)][:, ::-1]
    spec = NetworkSpec(rule="custom", layers=(1, 8, 16, 24), edges=tuple(map(tuple, shuffled.tolist())))
    custom = Network.from_spec(spec)
    assert np.array_equal(custom.edges, tri.edges)
    runs = []
    for s in (NetworkSpec(), spec):
        k = build_kernel(Scene(network=s, damping="relative"), backend="numba")
        st = k.initial_state(2, perturbation=0.05, rng=1)
        runs.append(k.advance(st, 300, [1.0, 4.8], [0.5, 1.38]).state)
    assert np.array_equal(runs[0].positions, runs[1].positions)
    assert np.array_equal(runs[0].velocities, runs[1].velocities)


def test_small_custom_network_works():
    # A square with spokes (layers 1-4): 8 springs; its equilibrium is force-free and
    # square (all four masses at one radius), and a conservative run keeps its energy.
    edges = ((0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1))
    spec = NetworkSpec(rule="custom", layers=(1, 4), edges=edges)
    net = Network.from_spec(spec)
    assert net.n_springs == 8 and net.n_masses == 5
    eq = relax(net)
    assert eq.max_residual_force < 1e-10
    r = np.linalg.norm(eq.positions[1:], axis=1)
    assert np.ptp(r) < 1e-12
    k = build_kernel(Scene(network=spec, damping="none", forcing=False, record=("energy",), record_every=10))
    st = k.initial_state(1, perturbation=0.05, rng=2)
    roll = k.advance(st, 2000, 0.0, 0.0)
    assert roll.state.status[0] == 0
    assert np.abs(roll.record["energy"][0] - st.energy_ref[0]).max() < 1e-9 * st.energy_ref[0]


def _free_accelerations(net, positions):
    x = positions[None].copy()
    return accelerations(x, np.zeros_like(x), np.zeros(1), np.zeros(1), net.edges,
                         net.rest_lengths, net.fixed, "none", 0.0, False)[0]


def test_relaxed_equilibrium_is_force_free(network, equilibrium):
    # Static equilibrium: no net spring force on any free mass (to round-off).
    assert equilibrium.max_residual_force < 1e-10
    assert np.abs(_free_accelerations(network, equilibrium.positions)).max() < 1e-10
    assert np.array_equal(equilibrium.positions[0], [0.0, 0.0])  # centre held at the origin
    np.testing.assert_allclose(equilibrium.layer_radii, network.layer_radii(equilibrium.positions), rtol=0, atol=0)
    # The lattice start is pre-stressed (ring sides shorter than 1), so the rings expand.
    assert np.all(np.diff(equilibrium.layer_radii) > 0) and equilibrium.layer_radii[1] > 1.0


@pytest.mark.parametrize("layers", [(1, 8, 16, 24), (1, 8, 16, 24, 32, 40)])
def test_equilibrium_hessian_has_only_the_rotation_as_zero_mode(layers):
    # The pinned, pre-stressed triangulated network is rigid except for rotation about
    # the pinned centre: the Hessian of the potential (central differences of the
    # exact forces) has exactly one zero eigenvalue, whose mode is the rigid rotation,
    # and all others positive (a minimum, not a saddle).
    net = _net("triangulated", layers)
    eq = relax(net)
    free = ~net.fixed
    q0 = eq.positions[free].ravel()
    eps = 1e-5

    def force(q):
        x = eq.positions.copy()
        x[free] = q.reshape(-1, 2)
        return _free_accelerations(net, x)[free].ravel()

    hess = np.empty((q0.size, q0.size))
    for i in range(q0.size):
        e = np.zeros(q0.size)
        e[i] = eps
        hess[:, i] = -(force(q0 + e) - force(q0 - e)) / (2 * eps)
    assert np.abs(hess - hess.T).max() < 1e-7  # a Hessian is symmetric (to FD error)
    w, modes = np.linalg.eigh(0.5 * (hess + hess.T))
    zero = np.abs(w) < 1e-7
    assert zero.sum() == 1, f"eigenvalues nearest zero: {w[:4]}"
    assert w[1] > 1e-2, f"second eigenvalue {w[1]:.3e} should be clearly positive"
    rot = np.stack([-eq.positions[free, 1], eq.positions[free, 0]], -1).ravel()
    rot /= np.linalg.norm(rot)
    assert abs(modes[:, 0] @ rot) > 1 - 1e-9


def test_triangulated_edges_are_8_fold_and_mirror_symmetric(network):
    # The rule respects the lattice's dihedral symmetry D8: rotating by 45° or mirroring
    # y -> -y maps the set of springs onto itself.
    edges = {tuple(e) for e in network.edges.tolist()}
    for perm in (sector_permutation(network), mirror_permutation(network)):
        mapped = {tuple(sorted((int(perm[i]), int(perm[j])))) for i, j in network.edges}
        assert mapped == edges


def test_relaxed_state_keeps_8_fold_and_mirror_symmetry(network, equilibrium):
    # The equilibrium of a D8-symmetric network reached from a D8-symmetric start is
    # D8-symmetric: mass m sits where the 45° rotation (or the mirror) of its image is.
    x = equilibrium.positions
    perm = sector_permutation(network)
    assert np.abs(x @ rotation(np.pi / 4).T - x[perm]).max() < 1e-12
    assert np.abs(x * [1.0, -1.0] - x[mirror_permutation(network)]).max() < 1e-12
    r = np.linalg.norm(x, axis=1)
    # Masses of one symmetry orbit share their radius; the 8 masses of layer 1 form one
    # orbit. (The larger rings hold 2 and 3 orbits of different radii: their masses
    # are not all equivalent, the strip triangulation treats them differently.)
    for sl, n in zip(network.layer_slices[1:], network.layers[1:]):
        ring = r[sl].reshape(8, n // 8)  # row q: sector q
        assert np.ptp(ring, axis=0).max() < 1e-12
    assert np.ptp(r[network.layer_slices[1]]) < 1e-12
