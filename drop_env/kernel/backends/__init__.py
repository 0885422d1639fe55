"""Kernel backends, looked up by name."""
from __future__ import annotations

import importlib.util

BACKENDS = ("numpy", "numba", "torch")


def kernel_class(name: str):
    if name == "numpy":
        from .numpy_ref import NumpyKernel
        return NumpyKernel
    if name == "numba":
        from .numba_cpu import NumbaKernel
        return NumbaKernel
    if name == "torch":
        # torch is an optional dependency (the gpu and rl extras): imported only here.
        if importlib.util.find_spec("torch") is None:
            raise ImportError("backend='torch' needs PyTorch, which is not installed: "
                              "pip install torch (or pip install 'drop_env[gpu]')")
        from .torch_kernel import TorchKernel
        return TorchKernel
    raise ValueError(f"unknown backend {name!r}; use one of {BACKENDS}")
