"""``drop_env/DropLocking-v0``: make the vibrated drop respond at f_p / q."""
from __future__ import annotations

from . import _docs, v1, v2
from .base import DropEnv, DropVectorEnv
from .locking_task import LockingTask

_DOC = """Steer a forced spring-mass drop into a response locked at 1/q of the forcing.

    ## Description

    The spring-mass network of Singla et al. shows responses at f_p, f_p/2, f_p/4, f_p/8
    and quasi-periodic ones depending on a′ and f′ (its Arnold tongues). The agent chooses
    a′ and f′ every control interval and is rewarded when the outer ring repeats every
    q = ``target_ratio`` forcing periods and not sooner.
""" + _docs.ACTION + _docs.OBSERVATION + """
    ## Reward

    The signal is the radius of every mass of ring ``layer`` (default the outermost),
    x(t) ∈ R^n. The core keeps a ring buffer of its stroboscopic samples x_k, one at each
    pass of the forcing phase through 0 (interpolated between recorded samples), the last
    K = ``lock_periods`` of them. With the samples x(t) of the last control interval:

        e_j² = mean over pairs (k, k+j) in the window of mean_i (x_{k+j,i} − x_{k,i})²
        s²   = mean_t mean_i (x_i(t) − x̄_i)² over the interval's samples t, x̄ the mean
               of the window's strobes, averaged over the intervals of about the last K
               periods (a running mean, then exponential with horizon K / (f′ interval))
        m_j  = exp(−e_j² / (lock_tolerance² (s² + response_floor²)))
        g    = s² / (s² + response_floor²)
        score_q = g · m_q · Π_{p prime, p | q} (1 − m_{q/p})
        reward = score_q − control_cost · (a′ / a_max)²   (− instability_penalty on a blow-up)

    score_q is near 1 exactly when x_{k+q} ≈ x_k while x_{k+d} differs for the divisors
    d < q (checking the maximal ones q/p suffices); a lag without a pair in the window
    has m_j = 0, so the reward is 0 for the first q forcing periods. ``info`` holds
    ``lock_score`` (= ``reward_task``), ``reward_control``, ``reward_instability``,
    ``measured_ratio`` (smallest lag j with m_j >= 1/2, 0 when none), ``lock_scores``
    (score_q for q = 1, 2, 4, 8 below K), ``oscillation`` (s), ``strobes`` (in the window),
    ``a``, ``f``, ``time``, ``instability``.

    Task keywords: ``target_ratio`` (default 1 in v0, the only ratio constant forcing reaches in
    its box; 2 in v1, docs/ENVIRONMENTS.md),
    ``lock_periods=16``, ``lock_tolerance=0.1``, ``response_floor=0.01``, ``layer=-1``,
    ``success_threshold=None`` (a number adds ``info["is_success"]``: lock score >= it).
""" + _docs.EPISODE_END + _docs.ARGUMENTS + """
    ## Version history

    - v0: first version.
    - v1: the same task on the v1 configuration (:mod:`drop_env.envs.v1`): a lower
      action box where more targets are reachable, RK4 at dt = 0.04, longer control
      intervals and episodes, ``info["is_success"]``; see docs/ENVIRONMENTS.md.
    - v2: the v1 configuration with radial impulses, observing the last interval's lock
      scores and mode phases (:mod:`drop_env.envs.v2`); see docs/ENVIRONMENTS.md.
"""


class DropLockingEnv(DropEnv):
    task_class = LockingTask


class DropLockingVectorEnv(DropVectorEnv):
    task_class = LockingTask




class DropLockingV1Env(DropLockingEnv):
    defaults = v1.LOCKING


class DropLockingV1VectorEnv(DropLockingVectorEnv):
    defaults = v1.LOCKING


class DropLockingV2Env(DropLockingEnv):
    defaults = v2.LOCKING


class DropLockingV2VectorEnv(DropLockingVectorEnv):
    defaults = v2.LOCKING


_V1 = _docs.v1_section(v1.MAX_EPISODE_STEPS["locking"], v1.EPISODE_TIME["locking"])
_V2 = _docs.v2_section(v2.MAX_EPISODE_STEPS["locking"], v2.EPISODE_TIME["locking"], (
    f"``impulse_rate={v2.IMPULSE_RATE:g}`` and ``impulse_size={v2.IMPULSE_SIZE}``, from the relaxed start: "
    "building a lock from rest and keeping it against impulses."))
DropLockingEnv.__doc__ = _DOC
DropLockingVectorEnv.__doc__ = _DOC + DropVectorEnv.__doc__
DropLockingV1Env.__doc__ = _DOC + _V1
DropLockingV1VectorEnv.__doc__ = _DOC + _V1 + DropVectorEnv.__doc__
DropLockingV2Env.__doc__ = _DOC + _V1 + _V2
DropLockingV2VectorEnv.__doc__ = _DOC + _V1 + _V2 + DropVectorEnv.__doc__
