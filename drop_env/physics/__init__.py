"""Physics: the model's formulas (forces, energy, blow-up limits), the integrators as
tableaus with their step control, and the State they advance. Nothing here knows of a
Scene or a kernel; the kernels (:mod:`drop_env.kernel`) are built on it."""
from .stability import Stability
from .state import Rollout, State
from .tableaus import TABLEAUS, ButcherTableau, get_tableau

__all__ = ["State", "Rollout", "Stability", "TABLEAUS", "ButcherTableau", "get_tableau"]
