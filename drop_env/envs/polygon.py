"""``drop_env/DropPolygon-v0``: hold the vibrated drop in a polygon of n lobes."""
from __future__ import annotations

from . import _docs, v1, v2
from .base import DropEnv, DropVectorEnv
from .polygon_task import PolygonTask

_DOC = """Steer a forced spring-mass drop into a polygon with ``target_lobes`` lobes.

    ## Description

    The spring-mass network of Singla et al. (a centre mass and rings of 8, 16 and 24
    masses, neo-Hookean springs, cubic damping) is forced radially with a′ sin φ. The
    agent chooses a′ and f′ every control interval and is rewarded for the share of the
    outer ring's deformation that lies in lobe count n = ``target_lobes``.
""" + _docs.ACTION + _docs.OBSERVATION + """
    ## Reward

    Over the T samples of the last control interval (every ``sample_every`` substeps),
    with A_k(t) the lobe-k amplitude of the ring's radial deviation from the equilibrium
    radii (ring ``layer``, default the outermost):

        share = Σ_t A_n(t)² / (Σ_t Σ_k A_k(t)² + T · deform_floor²)
        reward = share − control_cost · (a′ / a_max)²    (− instability_penalty on a blow-up)

    so reward ∈ [−cost, 1]; ``deform_floor`` (0.01 rest lengths) keeps a round drop
    from earning the share of its noise. ``info`` holds ``polygon_share`` (= ``reward_task``),
    ``reward_control``, ``reward_instability``, ``dominant_lobes`` (argmax_k Σ_t A_k²),
    ``lobe_shares`` (all k), ``deformation`` (rms Σ_k A_k, rest lengths), ``a``, ``f``,
    ``time``, ``instability``.

    Task keywords: ``target_lobes`` (default 8 in v0, the only lobe count constant forcing reaches
    in its box; 4 in v1, docs/ENVIRONMENTS.md),
    ``layer=-1``, ``deform_floor=0.01``, ``success_threshold=None`` (a number adds
    ``info["is_success"]``: share >= it).
""" + _docs.EPISODE_END + _docs.ARGUMENTS + """
    ## Version history

    - v0: first version.
    - v1: the same task on the v1 configuration (:mod:`drop_env.envs.v1`): a lower
      action box where more targets are reachable, RK4 at dt = 0.04, longer control
      intervals and episodes, ``info["is_success"]``; see docs/ENVIRONMENTS.md.
    - v2: the v1 configuration starting from a random held shape, with per-episode damping
      and stiffness, observing the last interval's shares and mode phases
      (:mod:`drop_env.envs.v2`); see docs/ENVIRONMENTS.md.
"""


class DropPolygonEnv(DropEnv):
    task_class = PolygonTask


class DropPolygonVectorEnv(DropVectorEnv):
    task_class = PolygonTask




class DropPolygonV1Env(DropPolygonEnv):
    defaults = v1.POLYGON


class DropPolygonV1VectorEnv(DropPolygonVectorEnv):
    defaults = v1.POLYGON


class DropPolygonV2Env(DropPolygonEnv):
    defaults = v2.POLYGON


class DropPolygonV2VectorEnv(DropPolygonVectorEnv):
    defaults = v2.POLYGON


_V1 = _docs.v1_section(v1.MAX_EPISODE_STEPS["polygon"], v1.EPISODE_TIME["polygon"])
_V2 = _docs.v2_section(v2.MAX_EPISODE_STEPS["polygon"], v2.EPISODE_TIME["polygon"], (
    f"``start=\"random\"`` (a held shape, any of {v2.HELD_LOBES}), ``b_range={v2.B_RANGE}`` and "
    f"``stiffness_range={v2.STIFFNESS_RANGE}``: building the target from another shape without knowing "
    "the damping or the stiffness."))
DropPolygonEnv.__doc__ = _DOC
DropPolygonVectorEnv.__doc__ = _DOC + DropVectorEnv.__doc__
DropPolygonV1Env.__doc__ = _DOC + _V1
DropPolygonV1VectorEnv.__doc__ = _DOC + _V1 + DropVectorEnv.__doc__
DropPolygonV2Env.__doc__ = _DOC + _V1 + _V2
DropPolygonV2VectorEnv.__doc__ = _DOC + _V1 + _V2 + DropVectorEnv.__doc__
