"""Convergence of the integrators against an independent tight solution of the same ODE
(scipy's adaptive DOP853, rtol = atol = 1e-12): each tableau shows its classical order,
and the paper's RK4 at h = 1e-3 follows the true trajectory to 1e-8 up to t = 10."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import loglog_slope, reference_solution
from drop_env import Scene, build_kernel

A, F = 4.8, 1.38  # the paper's forcing (a′, f′)
T_ORDER = 1.0


def _scene(integrator="rk4", dt=1e-3):
    # Forced and damped: every term of eq. 7 enters the error.
    return Scene(damping="axial", forcing=True, integrator=integrator, dt=dt)


@pytest.fixture(scope="module")
def start():
    k = build_kernel(_scene())
    return k.initial_state(1, perturbation=0.05, rng=0).positions[0]


@pytest.fixture(scope="module")
def reference(start):
    k = build_kernel(_scene(), backend="numpy")
    return reference_solution(k, start, np.zeros_like(start), A, F, T_ORDER)


def _error(integrator, dt, start, reference):
    k = build_kernel(_scene(integrator, dt))
    roll = k.advance(k.initial_state(1, positions=start), int(round(T_ORDER / dt)), A, F)
    assert roll.state.status[0] == 0
    x_ref, v_ref = reference
    return max(np.abs(roll.state.positions[0] - x_ref).max(), np.abs(roll.state.velocities[0] - v_ref).max())


# dt ranges chosen inside each method's asymptotic range and with the smallest error
# well above the reference's own error (~1e-12).
@pytest.mark.parametrize("integrator, order, dts", [
    ("euler", 1, (0.01, 0.005, 0.0025, 0.00125)),
    ("midpoint", 2, (0.01, 0.005, 0.0025, 0.00125)),
    ("heun", 2, (0.01, 0.005, 0.0025, 0.00125)),
    ("rk3", 3, (0.005, 0.0025, 0.00125, 0.000625)),
    ("rk4", 4, (0.02, 0.01, 0.005, 0.0025)),
    ("rk38", 4, (0.02, 0.01, 0.005, 0.0025)),
    ("rk6", 6, (0.05, 0.04, 0.025, 0.02)),
    ("bs32", 3, (0.01, 0.005, 0.0025, 0.00125)),
    # Dormand and Prince tuned the 5th-order solution's error constants small: over the
    # steps that can be measured here it converges at ~5.8 (see the upper bound below).
    ("dopri5", 5, (0.05, 0.04, 0.025, 0.02)),
    ("dop853", 8, (0.1, 0.0625, 0.05)),
])
def test_global_error_falls_with_the_classical_order(integrator, order, dts, start, reference, measured):
    # A method of order p has global error C h^p at a fixed time.
    err = np.array([_error(integrator, dt, start, reference) for dt in dts])
    slope = loglog_slope(dts, err)
    text = f"slope {slope:.3f} (errors {', '.join(f'{e:.2e}' for e in err)} at dt = {', '.join(map(str, dts))})"
    measured[f"{integrator} convergence order vs DOP853"] = text
    print(f"\n{integrator}: {text}")
    assert err[-1] > 1e-11, "smallest error is at the reference's accuracy; shrink the dt range"
    assert order - 0.5 <= slope <= order + (1.0 if integrator == "dopri5" else 0.5), f"{integrator}: {text}"


def test_rk4_follows_the_reference_trajectory_to_1e8_at_t10():
    # The paper's integrator and step on a forced, damped run: after 10^4 substeps the
    # state is within 1e-8 of the tight DOP853 solution.
    k = build_kernel(_scene("rk4", 1e-3))
    st = k.initial_state(1, perturbation=0.05, rng=0)
    x_ref, v_ref = reference_solution(build_kernel(_scene(), backend="numpy"), st.positions[0],
                                      st.velocities[0], A, F, 10.0)
    roll = k.advance(st, 10000, A, F)
    assert roll.state.status[0] == 0
    assert np.abs(roll.state.positions[0] - x_ref).max() <= 1e-8
    assert np.abs(roll.state.velocities[0] - v_ref).max() <= 1e-8
    # The run moved far from its start: agreement is not trivial.
    assert np.abs(roll.state.positions[0] - st.positions[0]).max() > 0.1
