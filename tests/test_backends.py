"""The kernels: numba agrees with the numpy reference, batch members are independent, a
run can be cut into calls anywhere, and the forcing phase carries across calls."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Scene, build_kernel
from drop_env.physics.forces import DAMPING_LAWS
from drop_env.physics.tableaus import TABLEAUS

ALL_RECORDS = ("positions", "velocities", "energy", "phase")
STATE_FIELDS = ("positions", "velocities", "phase", "step", "status", "fail_step", "energy_ref", "rhs_evals",
                "step_size")


def _batch_params(batch, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 10.0, batch), rng.uniform(0.2, 4.0, batch)


def _assert_rollouts_close(r1, r2, tol):
    for name in STATE_FIELDS:
        a, b = getattr(r1.state, name), getattr(r2.state, name)
        assert np.abs(a - b).max() <= tol, name
    assert r1.record.keys() == r2.record.keys()
    for name in r1.record:
        assert np.abs(r1.record[name] - r2.record[name]).max() <= tol * max(1.0, np.abs(r1.record[name]).max()), name
    assert np.array_equal(r1.sample_steps, r2.sample_steps)


@pytest.mark.parametrize("forcing", [True, False])
@pytest.mark.parametrize("damping", DAMPING_LAWS)
def test_numba_agrees_with_numpy_reference(damping, forcing):
    # One algorithm, two implementations: the same scene, batch and parameters give the
    # same states and records to 1e-12 (a batch of members with different a′ and f′).
    sc = Scene(damping=damping, forcing=forcing, record=ALL_RECORDS, record_every=10)
    a, f = _batch_params(3, 20)
    runs = []
    for backend in ("numpy", "numba"):
        k = build_kernel(sc, backend=backend)
        st = k.initial_state(3, perturbation=0.05, rng=21)
        runs.append(k.advance(st, 300, a, f))
    assert np.all(runs[0].state.status == 0)
    _assert_rollouts_close(*runs, 1e-12)


@pytest.mark.parametrize("integrator", sorted(set(TABLEAUS) - {"rk4"}))
def test_numba_agrees_with_numpy_reference_for_every_tableau(integrator):
    # The tableau is data: both kernels read the same one and agree for each (velocity
    # Verlet only where it is valid, without damping).
    damping = "none" if TABLEAUS[integrator].position_forces_only else "relative"
    sc = Scene(damping=damping, integrator=integrator, record=("positions", "energy"), record_every=20)
    a, f = _batch_params(2, 22)
    runs = [build_kernel(sc, backend=be).advance(build_kernel(sc, backend=be).initial_state(2, perturbation=0.05, rng=23), 200, a, f)
            for be in ("numpy", "numba")]
    _assert_rollouts_close(*runs, 1e-12)


def test_batch_members_are_independent_runs():
    # B networks in one call equal B single runs, bit for bit: no member's arithmetic
    # depends on another's (B = 35 spans two parallel chunks of the numba kernel, and
    # member 7 blows up without disturbing the others).
    sc = Scene(damping="relative", record=("positions", "energy", "phase"), record_every=10)
    k = build_kernel(sc)
    B = 35
    a, f = _batch_params(B, 24)
    a[7] = 1e6
    st = k.initial_state(B, perturbation=0.05, rng=25)
    together = k.advance(st, 400, a, f)
    assert together.state.status[7] != 0 and np.sum(together.state.status != 0) == 1
    for m in range(B):
        alone = k.advance(st.select(m), 400, a[m], f[m])
        for name in STATE_FIELDS:
            assert np.array_equal(getattr(alone.state, name)[0], getattr(together.state, name)[m]), (m, name)
        for name in sc.record:
            assert np.array_equal(alone.record[name][0], together.record[name][m]), (m, name)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_cutting_a_run_into_calls_changes_nothing(backend):
    # Advancing n then m substeps equals n + m at once, bit for bit, records included
    # (member 1 blows up in the first part and stays frozen through the second).
    sc = Scene(dt=0.05, damping="axial", record=ALL_RECORDS, record_every=5)
    k = build_kernel(sc, backend=backend)
    st = k.initial_state(3, perturbation=0.05, rng=26)
    a, f = np.array([4.8, 100.0, 2.0]), np.array([1.38, 1.0, 3.0])
    whole = k.advance(st, 150, a, f)
    first = k.advance(st, 60, a, f)
    second = k.advance(first.state, 90, a, f)
    assert whole.state.status[1] != 0 and 0 < whole.state.fail_step[1] <= 60
    for name in STATE_FIELDS:
        assert np.array_equal(getattr(whole.state, name), getattr(second.state, name)), name
    for name in ("positions", "velocities", "phase"):
        joined = np.concatenate([first.record[name], second.record[name]], axis=1)
        assert np.array_equal(whole.record[name], joined), name
    # Energy and sample steps of the member stopped before the cut differ after it (known
    # engine bugs, asserted in test_hard_cases.py::test_frozen_member_*); the running
    # members' must match bit for bit.
    running = [0, 2]
    joined = np.concatenate([first.record["energy"], second.record["energy"]], axis=1)
    assert np.array_equal(whole.record["energy"][running], joined[running])
    joined = np.concatenate([first.sample_steps, second.sample_steps], axis=1)
    assert np.array_equal(whole.sample_steps[running], joined[running])


def test_forcing_phase_is_continuous_when_f_changes():
    # φ integrates 2π f′: with f′ changed between calls the phase goes on from where it
    # was, every substep adds 2π f′ h, and the force a′ sin φ never jumps.
    h = 1e-3
    k = build_kernel(Scene(dt=h, record=("phase",)))
    st = k.initial_state(1)
    f1, f2, a = 1.38, 3.7, 4.8
    one = k.advance(st, 1234, a, f1)
    np.testing.assert_allclose(one.state.phase, np.mod(2 * np.pi * f1 * 1234 * h, 2 * np.pi), rtol=0, atol=1e-11)
    two = k.advance(one.state, 1000, a, f2)
    phase = np.concatenate([[0.0], one.record["phase"][0], two.record["phase"][0]])
    step = np.mod(np.diff(phase), 2 * np.pi)
    expected = np.where(np.arange(len(step)) < 1234, 2 * np.pi * f1 * h, 2 * np.pi * f2 * h)
    np.testing.assert_allclose(step, expected, rtol=0, atol=1e-11)
    force = a * np.sin(phase)
    assert np.abs(np.diff(force)).max() <= a * 2 * np.pi * max(f1, f2) * h * (1 + 1e-9)
    assert np.all((phase >= 0) & (phase < 2 * np.pi))  # phase kept in [0, 2π)


def test_same_seed_same_rollout_and_input_state_untouched():
    # Reproducibility: the same seed gives the same start and the same rollout; another
    # seed a different one; advance() returns a new state and leaves its input alone.
    k = build_kernel(Scene(record=("positions",), record_every=50))
    s1, s2, s3 = (k.initial_state(2, perturbation=0.02, rng=seed) for seed in (7, 7, 8))
    assert np.array_equal(s1.positions, s2.positions) and not np.array_equal(s1.positions, s3.positions)
    before = s1.copy()
    r1, r2 = k.advance(s1, 200, 4.8, 1.38), k.advance(s2, 200, 4.8, 1.38)
    assert np.array_equal(r1.record["positions"], r2.record["positions"])
    for name in STATE_FIELDS:
        assert np.array_equal(getattr(s1, name), getattr(before, name)), name
    assert np.array_equal(r1.state.step, [200, 200]) and np.allclose(r1.state.time, 0.2)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_only_what_the_scene_asks_for_is_recorded(backend):
    # Modelling only what it needs: no record asked, none returned; one asked, one given.
    k = build_kernel(Scene(), backend=backend)
    roll = k.advance(k.initial_state(2), 7, 1.0, 1.0)
    assert roll.record == {} and roll.sample_steps is None
    k = build_kernel(Scene(record=("energy",), record_every=5), backend=backend)
    roll = k.advance(k.initial_state(2), 20, 1.0, 1.0)
    assert set(roll.record) == {"energy"} and roll.record["energy"].shape == (2, 4)
    assert np.array_equal(roll.sample_steps, [[5, 10, 15, 20]] * 2)


@pytest.mark.parametrize("backend", ["numpy", "numba", "torch"])
@pytest.mark.parametrize("adaptive", [False, True], ids=["fixed", "adaptive"])
def test_phase_stays_in_one_period_when_a_step_spans_many(backend, adaptive):
    # f′·dt ≥ 1: every step advances the phase by whole periods and a fraction. It stays
    # in [0, 2π) and equals 2π f′ t modulo 2π, as exact arithmetic on the same float
    # increments gives it (a′ = 0, so the forcing does not move the network).
    sc = (Scene(integrator="dopri5", adaptive=True, dt=0.01, record=("phase",)) if adaptive
          else Scene(dt=1e-3, record=("phase",)))
    f = 1e6 + 123.456
    k = build_kernel(sc, backend=backend)
    roll = k.advance(k.initial_state(1), 40, 0.0, f)
    phase = roll.record["phase"][0]
    assert np.all((phase >= 0) & (phase < 2 * np.pi)), phase.max()
    if not adaptive:
        from fractions import Fraction
        inc = Fraction(2 * np.pi * f) * Fraction(sc.dt)
        want = [float((s * inc) % Fraction(2 * np.pi)) for s in range(1, 41)]
        gap = np.mod(phase - want + np.pi, 2 * np.pi) - np.pi
        assert np.abs(gap).max() < 1e-9


def test_the_formulas_give_the_same_numbers_on_numbers_arrays_tensors_and_in_numba():
    # One definition each: the spring force of every damping law, the stretch energy and
    # the phase wrap, run by numpy on arrays, torch on tensors and numba on scalars.
    import torch
    from numba import njit

    import drop_env.kernel.backends.numba_cpu.jit  # noqa: F401  (registers the formulas with numba)
    from drop_env.physics.energy import spring_energy
    from drop_env.physics.forces import LAW_CODES, spring_force
    from drop_env.physics.phase import wrap_phase

    rng = np.random.default_rng(3)
    dx, dy, dvx, dvy = rng.normal(size=(4, 50))
    inv_d = 1.0 / np.sqrt(dx * dx + dy * dy)
    rest = rng.uniform(0.5, 2.0, 50)
    p = np.concatenate([rng.uniform(0, 4 * np.pi, 25), rng.uniform(0, 1e5, 25)])

    @njit(fastmath={"contract"})
    def scalar(law, i):
        fx, fy = spring_force(law, dx[i], dy[i], dvx[i], dvy[i], inv_d[i], 1.0 / rest[i], rest[i] ** 2, 0.7)
        lam, u = spring_energy(1.0 / inv_d[i] ** 2, inv_d[i], rest[i], 1.0 / rest[i])
        return fx, fy, lam, u, wrap_phase(p[i], np.floor)

    t = torch.as_tensor
    for law in LAW_CODES.values():
        ref = (*spring_force(law, dx, dy, dvx, dvy, inv_d, 1.0 / rest, rest ** 2, 0.7),
               *spring_energy(1.0 / inv_d ** 2, inv_d, rest, 1.0 / rest), wrap_phase(p, np.floor))
        tor = (*spring_force(law, t(dx), t(dy), t(dvx), t(dvy), t(inv_d), t(1.0 / rest), t(rest ** 2), 0.7),
               *spring_energy(t(1.0 / inv_d ** 2), t(inv_d), t(rest), t(1.0 / rest)), wrap_phase(t(p), torch.floor))
        jit = np.array([scalar(law, i) for i in range(50)]).T
        for r, a, b in zip(ref, tor, jit):
            assert np.array_equal(a.numpy(), r)
            # numba may fuse a multiply and an add (fastmath "contract", as the kernel is
            # compiled): a rounding apart, of a phase p before its wrap too.
            atol = 4 * np.spacing(p).max() if r is ref[-1] else 1e-14 * np.abs(r).max()
            np.testing.assert_allclose(b, r, rtol=1e-14, atol=atol)


@pytest.mark.slow
def test_a_cold_compile_says_so_and_a_warm_start_does_not(tmp_path):
    # From an empty numba cache the first call says on stderr that it compiles (and
    # what); a second process finds the kernel cached and says nothing.
    import os
    import subprocess
    import sys

    code = "from drop_env import Scene, build_kernel\nk = build_kernel(Scene())\nk.advance(k.initial_state(1), 2, 1.0, 1.0)\n"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            for _ in range(2)]
    assert "compiling the numba kernel for fixed steps, axial damping, one member at a time" in runs[0].stderr
    assert "compiling" not in runs[1].stderr


# A batch of 35 (two chunks of the numba kernel) against each member alone, printed as hex.
_COMPILED_AND_CACHED = """
import numpy as np
from drop_env import Scene, build_kernel
k = build_kernel(Scene(damping="relative", dt=0.01))
a = np.linspace(0.5, 6.0, 35); f = np.linspace(0.6, 1.9, 35)
st = k.initial_state(35, perturbation=0.05, rng=3)
together = k.advance(st, 200, a, f).state.positions
alone = np.stack([k.advance(st.select(m), 200, a[m], f[m]).state.positions[0] for m in range(35)])
print(together.tobytes().hex(), alone.tobytes().hex())
"""


@pytest.mark.slow
def test_compiled_and_cached_kernels_round_alike(tmp_path):
    """From an empty numba cache (both entries compiled in the process) and from the cache
    the first process wrote, the batched and the one-member entry give the same bits, and
    so do the two processes: a rerun of a script repeats its first run."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", _COMPILED_AND_CACHED], env=env, capture_output=True, text=True,
                           check=True).stdout.split() for _ in range(2)]
    assert runs[0][0] == runs[0][1] and runs[1][0] == runs[1][1]
    assert runs[0] == runs[1]


@pytest.mark.parametrize("backend, options", [("numpy", {}), ("numba", {"chunk": 4, "threads": 1}),
                                              ("torch", {"dtype": "float32"})])
def test_a_kernel_pickles_as_its_scene_and_options(backend, options):
    """A pickled kernel carries no compiled code or tensors (compiled code pickled by value
    would compile again, uncached, where it is loaded): it is rebuilt from its scene and
    options and advances exactly as the original."""
    import io
    import pickle

    if backend == "torch":
        pytest.importorskip("torch")
    scene = Scene(dt=0.01, record=("positions",), record_every=5)
    kernel = build_kernel(scene, backend, **options)
    kernel.advance(kernel.initial_state(2), 10, 4.8, 1.38)  # built and run: whatever it caches exists
    carried = []

    class Spy(pickle.Pickler):
        def reducer_override(self, obj):
            carried.append(type(obj).__module__.split(".")[0])
            return NotImplemented

    buffer = io.BytesIO()
    Spy(buffer).dump(kernel)
    assert "numba" not in carried and "torch" not in carried
    assert len(buffer.getvalue()) < 2048  # a scene and a few options, no arrays
    again = pickle.loads(buffer.getvalue())
    assert type(again) is type(kernel) and again.scene == scene and again.options() == kernel.options()
    st = kernel.initial_state(3, perturbation=0.01, rng=1)
    a, b = kernel.advance(st, 20, 4.8, 1.38), again.advance(st, 20, 4.8, 1.38)
    np.testing.assert_array_equal(a.state.positions, b.state.positions)
    np.testing.assert_array_equal(a.record["positions"], b.record["positions"])


# Per member b′ and spring stiffness k, as a′ and f′: four members, each its own.
B_PER_MEMBER = np.array([0.3, 1.0, 2.5, 0.0])
K_PER_MEMBER = np.array([0.9, 1.0, 1.15, 1.05])


@pytest.mark.parametrize("integrator, adaptive", [("rk4", False), ("dopri5", True)], ids=["fixed", "adaptive"])
@pytest.mark.parametrize("damping", ["axial", "relative"])
def test_per_member_damping_and_stiffness_agree_with_numpy_reference(damping, integrator, adaptive):
    """numba agrees with the numpy reference member by member when every member has its
    own b′ and stiffness, states and records (energies at each member's stiffness), to
    1e-12 (adaptive: the states to 1e-11, the proposed step size, a difference of nearly
    equal error sums magnified by 1/rtol, to 1e-7 relative)."""
    sc = Scene(damping=damping, integrator=integrator, adaptive=adaptive, dt=0.01 if adaptive else 1e-3,
               record=ALL_RECORDS, record_every=5)
    a, f = _batch_params(4, 30)
    runs = []
    for backend in ("numpy", "numba"):
        k = build_kernel(sc, backend=backend)
        st = k.initial_state(4, perturbation=0.05, rng=31, stiffness=K_PER_MEMBER)
        runs.append(k.advance(st, 200, a, f, b=B_PER_MEMBER, stiffness=K_PER_MEMBER))
    assert np.all(runs[0].state.status == 0)
    if adaptive:
        h0, h1 = (r.state.step_size for r in runs)
        assert np.abs(h0 - h1).max() <= 1e-7 * np.abs(h0).max()
        for r in runs:
            r.state.step_size = h0
    _assert_rollouts_close(*runs, 1e-11 if adaptive else 1e-12)


def test_a_member_with_its_own_damping_and_stiffness_is_that_run_alone():
    """In a batch of members with different b′ and k, member m equals a batch of one with
    its b′ and k, bit for bit (numba, chunks of several members and one at a time); with
    b′ = the scene's and k = 1 it equals the run that names neither."""
    sc = Scene(damping="axial", record=("positions", "energy"), record_every=10)
    k = build_kernel(sc)
    B = 12
    rng = np.random.default_rng(32)
    a, f = _batch_params(B, 33)
    b, stiff = rng.uniform(0.0, 3.0, B), rng.uniform(0.8, 1.2, B)
    st = k.initial_state(B, perturbation=0.05, rng=34, stiffness=stiff)
    together = k.advance(st, 300, a, f, b=b, stiffness=stiff)
    for m in range(B):
        alone = k.advance(st.select(m), 300, a[m], f[m], b=b[m], stiffness=stiff[m])
        assert np.array_equal(alone.state.positions[0], together.state.positions[m]), m
        assert np.array_equal(alone.record["energy"][0], together.record["energy"][m]), m
    plain_state = k.initial_state(B, perturbation=0.05, rng=34)
    plain = k.advance(plain_state, 300, a, f)
    named = k.advance(plain_state, 300, a, f, b=sc.b, stiffness=np.ones(B))
    for name in ("positions", "energy"):
        assert np.array_equal(plain.record[name], named.record[name]), name


def test_stiffness_is_a_time_rescaling():
    """k multiplies every spring force: x(t) at stiffness k, damping b′, forcing (a′, f′)
    is x(τ) at stiffness 1 with τ = √k t, damping b′√k (axial: cubic in the rate),
    forcing (a′/k, f′/√k); velocities scale by √k, energies by k. RK4 with dt√k is the
    same computation in τ, so the runs agree to rounding."""
    k_, b, a, f, dt = 1.21, 0.8, 3.0, 0.9, 0.01
    s = np.sqrt(k_)
    stiff = build_kernel(Scene(damping="axial", b=b, dt=dt, record=("positions", "velocities", "energy"),
                               record_every=10), backend="numpy")
    unit = build_kernel(Scene(damping="axial", b=b * s, dt=dt * s, record=("positions", "velocities", "energy"),
                              record_every=10), backend="numpy")
    x0 = stiff.initial_state(1, perturbation=0.05, rng=35).positions
    r_k = stiff.advance(stiff.initial_state(1, positions=x0, stiffness=k_), 400, a, f, stiffness=k_)
    r_1 = unit.advance(unit.initial_state(1, positions=x0), 400, a / k_, f / s)
    assert np.abs(r_k.record["positions"] - r_1.record["positions"]).max() < 1e-11
    assert np.abs(r_k.record["velocities"] - s * r_1.record["velocities"]).max() < 1e-11
    assert np.abs(r_k.record["energy"] - k_ * r_1.record["energy"]).max() < 1e-10
    assert np.abs(r_k.record["positions"][0, -1] - x0[0]).max() > 0.1  # it moved


@pytest.mark.parametrize("kwargs, match", [
    (dict(b=-0.5), r"^b=-0.5 is not a finite number >= 0; b′ is the damping coefficient"),
    (dict(b=np.array([1.0, np.nan])), r"^b=nan is not a finite number >= 0"),
    (dict(stiffness=0.0), r"^stiffness=0.0 is not a positive number; the spring stiffness is a positive factor"),
    (dict(stiffness=np.array([1.0, np.inf])), r"^stiffness=inf is not a finite number >= 0"),
    (dict(stiffness=np.ones(3)), r"^stiffness has shape \(3,\); give a number or an array of shape \(2,\)"),
])
def test_bad_per_member_damping_and_stiffness_are_refused(kwargs, match):
    k = build_kernel(Scene(), backend="numpy")
    with pytest.raises(ValueError, match=match):
        k.advance(k.initial_state(2), 1, 1.0, 1.0, **kwargs)
