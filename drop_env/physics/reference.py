"""A tight reference solution of a scene's ODE by scipy's DOP853, independent of the
kernels: the yardstick of the convergence tests and of the work-precision study."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .forces import accelerations


def dop853_solution(kernel, x0, v0, a: float, f: float, times, rtol: float = 1e-12, atol: float = 1e-12):
    """Positions and velocities (len(times), N, 2) at ``times`` of the ODE of
    ``kernel.scene`` from (x0, v0) (N, 2) at t = 0, solved by DOP853 (adaptive, 8th order)
    and restarted at every time asked (no dense-output interpolation). The forcing phase
    is 2π f t; the right-hand side is :func:`drop_env.physics.forces.accelerations`, the
    reference force law, for the free masses only."""
    net, sc = kernel.network, kernel.scene
    free = ~net.fixed
    n_free = int(free.sum())

    def rhs(t, y):
        x = np.zeros((1, net.n_masses, 2))
        v = np.zeros_like(x)
        x[0, free] = y[: 2 * n_free].reshape(-1, 2)
        v[0, free] = y[2 * n_free:].reshape(-1, 2)
        acc = accelerations(x, v, np.array([2 * np.pi * f * t]), np.array([a]), net.edges,
                            net.rest_lengths, net.fixed, sc.damping, sc.b, sc.forcing)
        return np.concatenate([y[2 * n_free:], acc[0, free].ravel()])

    x0 = np.asarray(x0, dtype=float)
    y = np.concatenate([x0[free].ravel(), np.asarray(v0, dtype=float)[free].ravel()])
    xs = np.broadcast_to(x0, (len(times),) + x0.shape).copy()
    vs = np.zeros_like(xs)
    t = 0.0
    for k, t_next in enumerate(times):
        sol = solve_ivp(rhs, (t, t_next), y, method="DOP853", rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"DOP853 reference failed between t = {t} and {t_next}: {sol.message}")
        y, t = sol.y[:, -1], t_next
        xs[k, free] = y[: 2 * n_free].reshape(-1, 2)
        vs[k, free] = y[2 * n_free:].reshape(-1, 2)
    return xs, vs
