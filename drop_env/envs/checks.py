"""Checks of the numbers the environments and the agents take.

Any real (integral) number type is accepted, numpy scalars included, and returned as a
plain ``float`` (``int``), so that what is stored, compared and written to a config file
does not depend on where a value came from. A value of the wrong type raises
``TypeError``, one out of range ``ValueError``; both name the value and the accepted range.
"""
from __future__ import annotations

import math
import numbers

import numpy as np


def _interval(low, high, low_open: bool) -> str:
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{'(' if low_open or low is None else '['}{lo}, {hi}{')' if high is None else ']'}"


def real(name: str, value, *, low=None, high=None, low_open: bool = False, hint: str = "") -> float:
    """``value`` as a float, finite and in [low, high] ((low, high] with ``low_open``)."""
    where = _interval(low, high, low_open)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}={value!r} must be a real number in {where}; {hint}".rstrip("; "))
    x = float(value)
    ok = math.isfinite(x) and (low is None or (x > low if low_open else x >= low)) and (high is None or x <= high)
    if not ok:
        raise ValueError(f"{name}={value!r} must be a finite number in {where}; {hint}".rstrip("; "))
    return x


def integer(name: str, value, *, low: int | None = None, hint: str = "") -> int:
    """``value`` as an int, >= low."""
    bound = "" if low is None else f" >= {low}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}={value!r} must be an integer{bound}; {hint}".rstrip("; "))
    n = int(value)
    if low is not None and n < low:
        raise ValueError(f"{name}={value!r} must be an integer{bound}; {hint}".rstrip("; "))
    return n


def flag(name: str, value) -> bool:
    """``value`` as a bool (Python's or numpy's)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}={value!r} must be True or False")
    return bool(value)


def ring_index(value) -> int:
    """A task's ``layer``: a ring counted from the centre (1 = innermost) or from the
    outside (-1 = outermost); the centre (0) is no ring."""
    n = integer("layer", value, hint="a ring index: 1 = innermost, -1 = outermost")
    if n == 0:
        raise ValueError(f"layer={value!r} must be a ring index (1 = innermost, -1 = outermost), not 0 (the centre)")
    return n


def seed(value, name: str = "seed") -> int | None:
    """A seed as Gymnasium's seeding takes it: None or an int >= 0."""
    if value is None:
        return None
    return integer(name, value, low=0, hint="give None or a non-negative integer, e.g. seed=0")


def success_threshold(value) -> float | None:
    """A task's ``success_threshold``: None (no ``is_success``) or a score in (0, 1]."""
    if value is None:
        return None
    return real("success_threshold", value, low=0.0, high=1.0, low_open=True,
                hint="a task score in (0, 1], e.g. 0.5, or None")
