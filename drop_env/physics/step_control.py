"""Step-size control of the adaptive integrators: the error norm and the new step.

A step of size h with embedded error estimate e is accepted when

    err = sqrt(mean_i (e_i / (atol + rtol·max(|y_i|, |y_new_i|)))²) <= 1,

the mean over all 4N coordinates of positions and velocities (Hairer, Nørsett and Wanner,
Solving ODEs I, II.4). Either way the next step is h·clip(SAFETY·err^(−1/(q+1)),
FAC_MIN, FAC_MAX), q the lower order of the pair, and never larger after a rejection.
A non-finite estimate counts as err = inf: the step is rejected and shrunk fivefold.
These few lines are written so that numpy runs them on arrays and numba on numbers;
every backend uses them.
"""
from __future__ import annotations

import numpy as np

SAFETY = 0.9
FAC_MIN = 0.2
FAC_MAX = 10.0


def step_factor(err, exponent):
    """Factor on h for error norm ``err`` (a finite number or inf); exponent 1/(q+1)."""
    return np.minimum(FAC_MAX, np.maximum(FAC_MIN, SAFETY * err ** -exponent))


def error_norm(ex, ev, x, v, xn, vn, rtol, atol):
    """err of every member (B,) from the estimates ex, ev (B, N, 2) and the states
    before (x, v) and after (xn, vn) the step; inf where it is not finite."""
    sx = atol + rtol * np.maximum(np.abs(x), np.abs(xn))
    sv = atol + rtol * np.maximum(np.abs(v), np.abs(vn))
    ms = (np.einsum("bnk,bnk->b", ex / sx, ex / sx) + np.einsum("bnk,bnk->b", ev / sv, ev / sv)) / (4 * x.shape[1])
    err = np.sqrt(ms)
    return np.where(np.isfinite(err), err, np.inf)
