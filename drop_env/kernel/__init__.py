"""Kernels: a Scene turned into something that advances a batch of networks (the front
every backend shares, the backends, and the static equilibrium a run may start from)."""
from .backends import BACKENDS
from .front import Kernel
from .relax import Equilibrium, relax


def build_kernel(scene, backend: str = "numba", **options) -> Kernel:
    """The kernel of ``scene`` on a backend (``"numba"`` default, ``"numpy"`` reference,
    ``"torch"``)."""
    from .backends import kernel_class

    return kernel_class(backend)(scene, **options)


__all__ = ["build_kernel", "Kernel", "BACKENDS", "relax", "Equilibrium"]
