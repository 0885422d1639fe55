"""The torch kernel: it agrees with the numpy reference (fixed steps for every damping
law and tableau, adaptive steps with the same accept/reject decisions, blow-ups with
the same code and substep), its float32 error is measured and bounded, and bad options
are refused. Everything runs on the CPU; the CUDA-graph path's block logic is run
through a stand-in for the capture."""
from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest
import torch

from drop_env import Scene, build_kernel
from drop_env.kernel import backends
from drop_env.kernel.backends.torch_kernel import TorchKernel, error_norm, step_factor
from drop_env.physics.forces import DAMPING_LAWS
from drop_env.physics.step_control import error_norm as np_error_norm
from drop_env.physics.step_control import step_factor as np_step_factor
from drop_env.physics.tableaus import TABLEAUS
from test_hard_cases import BLOWUPS

ALL_RECORDS = ("positions", "velocities", "energy", "phase")
EXACT_FIELDS = ("step", "status", "fail_step", "rhs_evals")
CLOSE_FIELDS = ("positions", "velocities", "energy_ref", "step_size")


def _batch_params(batch, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 10.0, batch), rng.uniform(0.2, 4.0, batch)


def _angle_gap(p, q):
    """|p − q| as angles: a phase that lands within rounding of 2π may wrap to 0 in one
    kernel and not in the other (it happens when f′t is a whole number)."""
    d = np.mod(np.asarray(p) - np.asarray(q) + np.pi, 2 * np.pi) - np.pi
    return np.abs(d).max() if d.size else 0.0


def _assert_agree(ref, ours, tol, step_size_rtol=1e-12):
    for name in EXACT_FIELDS:
        assert np.array_equal(getattr(ref.state, name), getattr(ours.state, name)), name
    for name in CLOSE_FIELDS:
        a, b = getattr(ref.state, name), getattr(ours.state, name)
        scale = max(1.0, np.abs(a).max())
        rtol = step_size_rtol if name == "step_size" else tol
        assert np.abs(a - b).max() <= rtol * scale, (name, np.abs(a - b).max())
    assert _angle_gap(ref.state.phase, ours.state.phase) <= tol
    assert ref.record.keys() == ours.record.keys()
    for name in ref.record:
        a, b = ref.record[name], ours.record[name]
        assert b.dtype == np.float64 and a.shape == b.shape, name
        gap = _angle_gap(a, b) if name == "phase" else np.abs(a - b).max()
        assert gap <= tol * max(1.0, np.abs(a).max()), (name, gap)
    assert np.array_equal(ref.sample_steps, ours.sample_steps)


def _both(scene, batch, n_steps, a, f, *, seed=21, torch_options=None, calls=1, **init):
    """The numpy and torch rollouts of the same start, cut into ``calls`` equal calls:
    two lists of rollouts, one per call."""
    out = []
    for backend, opts in (("numpy", {}), ("torch", torch_options or {})):
        k = build_kernel(scene, backend=backend, **opts)
        st = k.initial_state(batch, rng=seed, **init)
        rolls = []
        with np.errstate(all="ignore"):  # the reference computes a failing step in the open
            for _ in range(calls):
                rolls.append(k.advance(st, n_steps // calls, a, f))
                st = rolls[-1].state
        out.append(rolls)
    return out


def _assert_all_agree(refs, ours, tol, step_size_rtol=1e-12):
    for ref, our in zip(refs, ours, strict=True):
        _assert_agree(ref, our, tol, step_size_rtol)


@pytest.mark.parametrize("forcing", [True, False])
@pytest.mark.parametrize("damping", DAMPING_LAWS)
def test_torch_agrees_with_numpy_reference(damping, forcing):
    # One algorithm, two implementations: the same scene, batch and parameters give the
    # same states, records, step counts and force evaluations (B = 3, different a′, f′).
    sc = Scene(damping=damping, forcing=forcing, record=ALL_RECORDS, record_every=10)
    a, f = _batch_params(3, 20)
    (ref,), (ours,) = _both(sc, 3, 300, a, f, perturbation=0.05)
    assert np.all(ref.state.status == 0)
    _assert_agree(ref, ours, 1e-12)


@pytest.mark.parametrize("integrator", sorted(TABLEAUS))
def test_torch_agrees_with_numpy_reference_for_every_tableau(integrator):
    # The tableau is data (partitioned verlet and the FSAL pairs included): both kernels
    # read the same one. Two calls, so the FSAL restart of a call is covered.
    damping = "none" if TABLEAUS[integrator].position_forces_only else "relative"
    sc = Scene(damping=damping, integrator=integrator, record=("positions", "energy"), record_every=20)
    a, f = _batch_params(2, 22)
    _assert_all_agree(*_both(sc, 2, 200, a, f, seed=23, calls=2, perturbation=0.05), 1e-12)


@pytest.mark.parametrize("scatter", ["index_add", "matmul", "segment"])
def test_every_scatter_method_agrees(scatter):
    sc = Scene(damping="axial", record=("positions",), record_every=25)
    a, f = _batch_params(3, 24)
    _assert_all_agree(*_both(sc, 3, 100, a, f, torch_options={"scatter": scatter}, perturbation=0.05), 1e-12)


# bs32 is of order 3: at rtol 1e-8 it would need ~100 trial steps per interval.
@pytest.mark.parametrize("integrator, rtol, atol, n_steps", [
    ("dopri5", 1e-8, 1e-10, 40),
    ("bs32", 1e-6, 1e-9, 24),
])
def test_adaptive_agrees_with_numpy_reference(integrator, rtol, atol, n_steps):
    # Per-member step sizes, every interval landed on exactly: the accept/reject decisions
    # must be the same, so step counts and force evaluations are equal, and the states
    # agree to rounding. The run is cut in two calls, so the step size proposed at the
    # end of the first is the one the second starts from. The step size itself agrees
    # only to ~1e-8 relative: the error estimate is a difference of nearly equal stage
    # sums (~rtol of them), so it carries the sums' rounding magnified by ~1/rtol.
    sc = Scene(integrator=integrator, adaptive=True, dt=0.05, rtol=rtol, atol=atol,
               record=ALL_RECORDS, record_every=4)
    a, f = np.array([4.8, 8.0, 2.0]), np.array([1.38, 0.7, 2.9])
    refs, ours = _both(sc, 3, n_steps, a, f, seed=3, calls=2, perturbation=0.05)
    end = refs[-1].state
    assert np.all(end.status == 0) and np.all(end.step == n_steps)
    assert np.all(end.rhs_evals > 3 * n_steps * TABLEAUS[integrator].evals_per_step)  # it did adapt
    _assert_all_agree(refs, ours, 1e-10, step_size_rtol=1e-6)


def test_adaptive_blow_up_agrees_with_numpy_reference():
    # One member of an adaptive batch is driven to an energy blow-up: both kernels stop it
    # in the same interval, return it to the end of its last whole interval, and repeat
    # that state (and its energy) in its later samples; the others run on.
    sc = Scene(integrator="dopri5", adaptive=True, dt=0.05, record=("positions", "energy"), record_every=2)
    a, f = np.array([4.8, 1e5, 300.0]), np.array([1.38, 1.0, 1.1])
    refs, ours = _both(sc, 3, 40, a, f, seed=1, calls=2, perturbation=0.05)
    assert list(refs[0].state.status) == [0, 3, 0]
    _assert_all_agree(refs, ours, 1e-10, step_size_rtol=1e-6)


@pytest.mark.parametrize("case", list(BLOWUPS))
def test_blow_up_reported_like_the_numpy_reference(case):
    sc, a, f, phase, code = BLOWUPS[case]
    sc = replace(sc, record=("positions", "energy"), record_every=1)
    (ref,), (ours,) = _both(sc, 1, 500, a, f, phase=phase)
    assert ours.state.status[0] == code and ours.state.fail_step[0] == ref.state.fail_step[0] >= 2
    assert np.all(np.isfinite(ours.state.positions)) and np.all(np.isfinite(ours.record["energy"]))
    _assert_agree(ref, ours, 1e-12)


def test_member_stopped_in_an_earlier_call_stays_frozen_like_the_reference():
    # h = 0.1 and a′ = 20 stop member 1 in the first call; in the second it is not
    # advanced, and its samples repeat its frozen state and that state's energy.
    sc = Scene(dt=0.1, record=("positions", "energy"), record_every=1)
    a, f = np.array([0.0, 20.0, 5.0]), np.array([1.0, 1.0, 0.7])
    refs, ours = _both(sc, 3, 80, a, f, seed=30, calls=2, perturbation=0.01)
    assert list(refs[0].state.status != 0) == [False, True, False]
    _assert_all_agree(refs, ours, 1e-12)


def test_cutting_a_run_into_calls_changes_nothing():
    # The state carried across calls is the whole state: n + m substeps in two calls equal
    # n + m at once, bit for bit (member 1 blows up in the first call).
    k = build_kernel(Scene(dt=0.05, damping="axial", record=ALL_RECORDS, record_every=5), backend="torch")
    st = k.initial_state(3, perturbation=0.05, rng=26)
    a, f = np.array([4.8, 100.0, 2.0]), np.array([1.38, 1.0, 3.0])
    whole = k.advance(st, 150, a, f)
    second = k.advance(k.advance(st, 60, a, f).state, 90, a, f)
    assert whole.state.status[1] != 0
    for name in ("positions", "velocities", "phase", "step", "status", "fail_step", "rhs_evals"):
        assert np.array_equal(getattr(whole.state, name), getattr(second.state, name)), name


def _stand_in_capture(fn):
    """What _capture does on CUDA, minus CUDA: warm-up runs that scribble on the static
    state, then the block itself as its 'replay'."""
    for _ in range(3):
        fn()
    return fn


@pytest.mark.parametrize("case", ["fixed", "fixed-records", "adaptive"])
def test_graph_block_logic_agrees_with_numpy_reference(case):
    # The graph modes run blocks of substeps built once per batch size and capture them
    # before the state is uploaded. A stand-in capture (the warm-up without CUDA) runs
    # that logic on the CPU: whole blocks and single steps, records after blocks, a batch
    # size change and later calls that reuse the blocks.
    if case == "adaptive":
        sc = Scene(integrator="dopri5", adaptive=True, dt=0.05, rtol=1e-8, atol=1e-10,
                   record=ALL_RECORDS, record_every=3)
    else:
        sc = Scene(damping="relative", record=ALL_RECORDS if case == "fixed-records" else (), record_every=6)
    a, f = _batch_params(3, 27)
    k = build_kernel(sc, backend="torch")
    k.compile_mode = "graph"
    k._capture = _stand_in_capture
    numpy_k = build_kernel(sc, backend="numpy")
    lengths = (12, 36, 18) if sc.record else (12, 37, 5)  # 37 = two blocks of 16 and 5 single steps
    for batch, n_steps in zip((1, 3, 3), lengths):
        st = numpy_k.initial_state(batch, perturbation=0.05, rng=batch)
        ref = numpy_k.advance(st, n_steps, a[:batch], f[:batch])
        ours = k.advance(st, n_steps, a[:batch], f[:batch])
        _assert_agree(ref, ours, 1e-10, step_size_rtol=1e-6)
    assert k._blocks  # the blocks were built and kept


def test_float32_error_against_float64_is_measured_and_bounded(measured):
    # In float32 every substep rounds the state onto the float32 grid: the increment
    # h·v (~1e-5 here) lands within half an ulp of |x|, so after n substeps the drift
    # from this alone is at most n·ulp(max|x|)/2 (all roundings the same way), ~√n·ulp/2
    # when they are random; the force work, also in float32, adds relative 1e-7 errors to
    # the increments, far less. Velocities round the same way on their own grid, and
    # also feel the position error through the springs (stiffness ~3 near rest) for a
    # time t: n·ulp(max|v|)/2 + 3·t·(position bound).
    n = 1000
    sc = Scene(damping="axial")
    a, f = np.array([4.8, 8.0, 2.0, 0.0]), np.array([1.38, 0.7, 3.0, 1.0])
    k64, k32 = (build_kernel(sc, backend="torch", dtype=dt) for dt in ("float64", "float32"))
    st = k64.initial_state(4, perturbation=0.05, rng=5)
    r64, r32 = k64.advance(st, n, a, f), k32.advance(st, n, a, f)
    assert r32.state.positions.dtype == np.float64 and np.all(r32.state.status == 0)
    ex = np.abs(r32.state.positions - r64.state.positions).max()
    ev = np.abs(r32.state.velocities - r64.state.velocities).max()
    half_ulp = lambda arr: np.spacing(np.float32(np.abs(arr).max())) / 2  # noqa: E731
    bound_x = n * half_ulp(r64.state.positions)
    bound_v = n * half_ulp(r64.state.velocities) + 3.0 * n * sc.dt * bound_x
    measured["torch float32 vs float64, RK4 dt 1e-3, 1000 substeps"] = (
        f"max position error {ex:.2e} (bound n·ulp/2 = {bound_x:.2e}; √n·ulp/2 = "
        f"{np.sqrt(n) * half_ulp(r64.state.positions):.2e}), max velocity error {ev:.2e} (bound {bound_v:.2e})")
    assert 1e-9 < ex <= bound_x  # above float64 rounding: it really ran in float32
    assert ev <= bound_v
    assert np.array_equal(r32.state.step, r64.state.step)


def test_step_control_twins_equal_the_numpy_originals():
    # The torch step factor and error norm run the formulas of physics.step_control with
    # torch's clamp, maximum, sqrt and where (numpy's cannot take CUDA tensors), on
    # batch-last tensors: the same numbers as numpy's.
    err = np.array([0.0, 1e-12, 0.3, 1.0, 2.0, 1e6, np.inf])
    for exponent in (0.2, 1 / 3):
        with np.errstate(divide="ignore"):  # err = 0: numpy says so; the factor is FAC_MAX
            expected = np_step_factor(err, exponent)
        np.testing.assert_array_equal(step_factor(torch.tensor(err), exponent).numpy(), expected)
    rng = np.random.default_rng(0)
    arrays = [rng.normal(size=(5, 49, 2)) for _ in range(6)]
    arrays[0][2, 3, 1] = np.nan  # member 2's estimate is not finite: inf
    ours = error_norm(*(torch.tensor(x).permute(1, 2, 0) for x in arrays), 1e-6, 1e-9).numpy()
    np.testing.assert_allclose(ours, np_error_norm(*arrays, 1e-6, 1e-9), rtol=1e-14)
    assert ours[2] == np.inf


@pytest.mark.parametrize("options, words", [
    ({"device": "tpu"}, "device='tpu'"),
    ({"device": "cuda:99"}, "cuda"),
    ({"dtype": "float16"}, "dtype='float16'"),
    ({"dtype": torch.bfloat16}, "bfloat16"),
    ({"compile": "fast"}, "compile='fast'"),
    ({"compile": "graph"}, "device='cuda'"),
    ({"scatter": "sparse"}, "scatter='sparse'"),
])
def test_bad_options_are_refused(options, words):
    with pytest.raises(ValueError, match="use") as info:
        build_kernel(Scene(), backend="torch", **options)
    assert words in str(info.value)


def test_cuda_without_a_gpu_is_refused():
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU; the refusal is for machines without one")
    with pytest.raises(ValueError, match="device='cpu'"):
        build_kernel(Scene(), backend="torch", device="cuda")


def test_missing_torch_names_the_install(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "torch" else real(name, *a))
    with pytest.raises(ImportError, match="pip install torch"):
        backends.kernel_class("torch")


def test_build_kernel_reaches_the_torch_kernel():
    k = build_kernel(Scene(), backend="torch", dtype="float32")
    assert isinstance(k, TorchKernel) and k.backend == "torch" and k.dtype == torch.float32
    assert k.compile_mode == "eager" and k.device.type == "cpu"
    assert "torch" in backends.BACKENDS


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:`torch.jit.script_method` is deprecated:DeprecationWarning")
def test_compiled_substep_agrees_with_numpy_reference():
    # torch.compile of the substep (opt-in on the CPU: it compiles for ~10-30 s).
    sc = Scene(damping="axial", record=("positions",), record_every=10)
    a, f = _batch_params(2, 28)
    _assert_all_agree(*_both(sc, 2, 60, a, f, torch_options={"compile": "compile"}, calls=2, perturbation=0.05), 1e-12)


@pytest.mark.parametrize("adaptive", [False, True], ids=["fixed", "adaptive"])
def test_per_member_damping_and_stiffness_agree_with_numpy_reference(adaptive):
    """Every member its own b′ and stiffness: torch agrees with the numpy reference member
    by member (states, records, step counts, force evaluations)."""
    sc = Scene(damping="axial", integrator="dopri5" if adaptive else "rk4", adaptive=adaptive,
               dt=0.01 if adaptive else 1e-3, record=ALL_RECORDS, record_every=5)
    a, f = _batch_params(4, 36)
    b, k = np.array([0.3, 1.0, 2.5, 0.0]), np.array([0.9, 1.0, 1.15, 1.05])
    out = []
    for backend in ("numpy", "torch"):
        kern = build_kernel(sc, backend=backend)
        st = kern.initial_state(4, rng=37, perturbation=0.05, stiffness=k)
        out.append(kern.advance(st, 200, a, f, b=b, stiffness=k))
    assert np.all(out[0].state.status == 0)
    _assert_agree(out[0], out[1], 1e-11 if adaptive else 1e-12, step_size_rtol=1e-6 if adaptive else 1e-12)
