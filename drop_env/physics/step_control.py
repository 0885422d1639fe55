"""Step-size control of the adaptive integrators: the step a member tries, the error norm
of its estimate, whether the step is accepted, the step it proposes next, and what the
trial decides for the member.

A member tries its proposal h, or the rest of the interval dt when that is within
rounding of h: it never steps across the end of an interval, and leaves no sliver
behind. A step of size h with embedded error estimate e is accepted when

    err = sqrt(mean_i (e_i / (atol + rtol·max(|y_i|, |y_new_i|)))²) <= 1,

the mean over all 4N coordinates of positions and velocities (Hairer, Nørsett and Wanner,
Solving ODEs I, II.4). Either way the next step is h·clip(SAFETY·err^(−1/(q+1)),
FAC_MIN, FAC_MAX), q the lower order of the pair, and never larger after a rejection.
A non-finite estimate counts as err = inf: the step is rejected and shrunk fivefold; a
rejected step that falls below MIN_STEP_FRACTION·dt stops the member.

Every backend runs these functions: numpy on arrays, torch on tensors and numba, compiled,
on the numbers of one member. They are branch-free; the few operations that differ by
kind are the caller's, passed in as ``where`` (np.where, torch.where, a scalar select),
``clip`` (np.clip, torch.clamp, a scalar clip) and ``sqrt``, as
:func:`drop_env.physics.phase.wrap_phase` takes ``floor``.
"""
from __future__ import annotations

import math

import numpy as np

from .stability import MIN_STEP_FRACTION, STEP_SIZE, verdict

SAFETY = 0.9
FAC_MIN = 0.2
FAC_MAX = 10.0
# A remainder of the interval at most this much (relative) longer than the proposal is
# taken whole: rounding must not leave a sliver step at the interval's end.
LANDING_TOLERANCE = 1e-12


def trial_step(h, rem, where):
    """Whether a member with proposal h lands on the end of its interval, rem away, and
    the step it tries: the remainder exactly when it lands, else h."""
    lands = h >= rem * (1.0 - LANDING_TOLERANCE)
    return lands, where(lands, rem, h)


def step_factor(err, exponent, clip=np.clip):
    """Factor on h for error norm ``err`` (a finite number or inf); exponent 1/(q+1)."""
    return clip(SAFETY * err ** -exponent, FAC_MIN, FAC_MAX)


def scaled_error(e, y, y_new, rtol, atol, maximum):
    """One coordinate's error estimate over its tolerance, atol + rtol·max(|y|, |y_new|)."""
    return e / (atol + rtol * maximum(abs(y), abs(y_new)))


def rms_error(sum_sq, count, sqrt, where):
    """err from the sum of the ``count`` squared scaled errors: their root mean square,
    inf where it is not finite (t − t is 0 only for a finite t)."""
    err = sqrt(sum_sq / count)
    return where(err - err == 0.0, err, math.inf)


def error_norm(ex, ev, x, v, xn, vn, rtol, atol):
    """err of every member (B,) from the estimates ex, ev (B, N, 2) and the states
    before (x, v) and after (xn, vn) the step, in numpy; inf where it is not finite."""
    qx = scaled_error(ex, x, xn, rtol, atol, np.maximum)
    qv = scaled_error(ev, v, vn, rtol, atol, np.maximum)
    sum_sq = np.einsum("bnk,bnk->b", qx, qx) + np.einsum("bnk,bnk->b", qv, qv)
    return rms_error(sum_sq, 4 * x.shape[1], np.sqrt, np.where)


def next_step(h, hi, lands, err, exponent, dt, where, clip):
    """The control's answer to a trial of size hi (proposal h; ``lands``, hi from
    :func:`trial_step`) with error norm err: whether it is accepted, the next proposal,
    and whether the member stops because a rejection left it below MIN_STEP_FRACTION·dt."""
    accepted = err <= 1.0
    factor = step_factor(err, exponent, clip)
    # After a rejection never grow (factor >= FAC_MIN, so the clip is min(factor, 1)).
    h_new = hi * where(accepted, factor, clip(factor, FAC_MIN, 1.0))
    # After a comfortable landing keep the step the control had before the interval's
    # end clipped it.
    keep = accepted & lands & (factor >= 1.0) & (h > h_new)
    h_next = where(keep, h, h_new)
    too_small = (err > 1.0) & (h_next < MIN_STEP_FRACTION * dt)
    return accepted, h_next, too_small


def trial_verdict(active, accepted, too_small, code, at, status, fail_step, where):
    """:func:`drop_env.physics.stability.verdict` on a trial step of the members
    ``active``: one stopped by too small a step stops with STEP_SIZE, an accepted one
    goes on or stops by the check ``code`` of its trial state; a rejected one is judged
    on nothing and tries again. ``at`` is the interval the trial lies in."""
    judged = active & (accepted | too_small)
    return verdict(judged, where(too_small, STEP_SIZE, code), at, status, fail_step, where)


def interval_clock(go, lands, tau, hi, where):
    """The time into the interval after a trial of size hi: it advances for a member
    that goes on, and a member that landed has completed the interval and starts the
    next at 0. Returns whether it landed, and the time."""
    landed = go & lands
    return landed, where(landed, 0.0, where(go, tau + hi, tau))
