"""Physics: forces, energy, integrators, blow-up detection and the kernels."""
from .backends import BACKENDS
from .kernel import Kernel
from .stability import Stability
from .state import Rollout, State
from .tableaus import TABLEAUS, ButcherTableau, get_tableau


def build_kernel(scene, backend: str = "numba", **options) -> Kernel:
    """The kernel of ``scene`` on a backend (``"numba"`` default, ``"numpy"`` reference)."""
    from .backends import kernel_class

    return kernel_class(backend)(scene, **options)


__all__ = ["build_kernel", "Kernel", "State", "Rollout", "Stability", "TABLEAUS",
           "ButcherTableau", "get_tableau", "BACKENDS"]
