"""Kernel backends, looked up by name."""
from __future__ import annotations

BACKENDS = ("numpy", "numba")


def kernel_class(name: str):
    if name == "numpy":
        from .numpy_ref import NumpyKernel
        return NumpyKernel
    if name == "numba":
        from .numba_cpu import NumbaKernel
        return NumbaKernel
    raise ValueError(f"unknown backend {name!r}; use one of {BACKENDS}")
