"""How the numba kernel is compiled, and the model's formulas made callable from it.

The formulas themselves live in :mod:`drop_env.physics` as plain arithmetic; here they
are only registered with numba, with the scalar ``select`` and ``clip`` that those taking
a ``where`` or ``clip`` are given here. Each is a small function of its own that LLVM
inlines where it is called (numba links the callee into the caller's module before
optimising it), so a spring's force is vectorised over members as if it were written in
the loop.
"""
from __future__ import annotations

from numba.extending import register_jitable

from ....physics.energy import mass_kinetic_energy, neo_hookean_energy, spring_energy
from ....physics.forces import radial_forcing, spring_force
from ....physics.phase import advanced_phase, wrap_phase
from ....physics.stability import failure_code, settle, shown_energy, twice_signed_area, verdict
from ....physics.step_control import (interval_clock, next_step, rms_error, scaled_error, step_factor, trial_step,
                                      trial_verdict)

# error_model="numpy": a zero-length spring gives inf/NaN (caught by the check) instead of
# raising, and it keeps the division branch-free so the loops vectorise.
# fastmath=False: no fused multiply-adds. Where LLVM may contract a*b + c, whether it does
# depends on how the code around it was inlined, which differs between entry points and
# between a function compiled in this process and the same one loaded from numba's disk
# cache; results then differ in the last bits between the batched and the one-member path
# and between a first run and later ones. Without contraction every path rounds alike
# (its cost in speed: docs/PERFORMANCE.md).
_COMPILE = dict(nogil=True, error_model="numpy", fastmath=False)


def _noalias_option() -> dict:
    """``noalias=True`` where this numba can take it.

    Without it LLVM cannot know that the state and its derivative are different arrays,
    and guards the vector loop over members with some fifteen run-time overlap checks,
    paid once per spring: a third of the spring pass for a chunk of 32 members. numba has the
    flag (its parallel backend sets it) but does not expose it to ``@njit``; this maps it.
    A numba without it runs the same code, only slower.
    """
    try:
        from numba.core import cpu, options

        if not hasattr(cpu.CPUTargetOptions, "noalias"):
            cpu.CPUTargetOptions.noalias = options.TargetOptions.Mapping("noalias")
        return {"noalias": True}
    except (ImportError, AttributeError):
        return {}


# Everything compiled here only reads and writes arrays it is given (the buffers come
# from numpy, :mod:`.workspace`), so it runs without numba's reference counting: with
# it, every array argument and view is counted up and down, an atomic operation each,
# which numba did not prune here and which cost a quarter of a single member's time.
# ``_nrt`` is numba's own name for the flag (its njit option to keep NRT on).
ENTRY = dict(_COMPILE, cache=True, _nrt=False, no_cfunc_wrapper=True)
# The functions an entry point calls: compiled into it (and cached with it), so they
# need no cache of their own, and no wrappers for calls from Python.
INNER = dict(_COMPILE, _nrt=False, no_cpython_wrapper=True, no_cfunc_wrapper=True)
# For functions none of whose written arrays shares memory with another argument.
INNER_NOALIAS = dict(INNER, **_noalias_option())


def select(condition, a, b):
    """np.where on numbers: what the formulas of drop_env.physics take as ``where`` here
    (numba's np.where makes arrays)."""
    return a if condition else b


def clip(x, low, high):
    """np.clip on numbers, for the formulas' ``clip``."""
    return min(max(x, low), high)


# The formulas of drop_env.physics, callable from compiled code as they are (the Python
# functions themselves stay untouched): numba compiles each for the numbers it is called
# with and LLVM inlines it at the call.
FORMULAS = (neo_hookean_energy, spring_energy, spring_force, radial_forcing, mass_kinetic_energy, twice_signed_area,
            failure_code, verdict, settle, shown_energy, wrap_phase, advanced_phase, trial_step, step_factor,
            scaled_error, rms_error, next_step, trial_verdict, interval_clock, select, clip)
for _formula in FORMULAS:
    register_jitable(error_model=_COMPILE["error_model"], fastmath=_COMPILE["fastmath"])(_formula)

__all__ = ["ENTRY", "INNER", "INNER_NOALIAS", "FORMULAS", "spring_energy", "spring_force", "radial_forcing",
           "mass_kinetic_energy", "twice_signed_area", "failure_code", "verdict", "settle", "shown_energy",
           "advanced_phase", "trial_step", "scaled_error", "rms_error", "next_step", "trial_verdict",
           "interval_clock", "select", "clip"]
