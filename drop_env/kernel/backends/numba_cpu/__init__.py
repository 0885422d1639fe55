"""The numba CPU kernel, split by concern: the layout of what it passes (:mod:`.layout`)
and the buffers of a chunk (:mod:`.workspace`), how it is compiled and the model's
formulas made callable from it (:mod:`.jit`), the accelerations and checks
(:mod:`.forces`), the Runge-Kutta combinations (:mod:`.combinations`), copies and
records (:mod:`.records`), the fixed-step and adaptive drivers (:mod:`.fixed`,
:mod:`.adaptive`), the compiled entry points (:mod:`.entries`) and the kernel class
with its chunks and threads (:mod:`.kernel`)."""
from .kernel import NumbaKernel, default_chunk, matching_order

__all__ = ["NumbaKernel", "default_chunk", "matching_order"]
