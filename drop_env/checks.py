"""The checks of the numbers and flags every part of drop_env takes from its users: the
scene and stability limits, the environments' keywords, the agents' counts.

Any real (integral) number type is accepted, numpy scalars included, and returned as the
plain ``float`` (``int``, ``bool``) it stands for, so that what is stored, compared and
written to a config file does not depend on where a value came from. One contract:

- a value of the wrong type raises :class:`InputTypeError`, a ``TypeError`` that is also a
  ``ValueError`` (a parameter's checks may be caught as ``ValueError`` as a whole);
- a value of the right type out of its range raises ``ValueError``;
- both name the value, the accepted range and, given a ``hint``, how to fix it.
"""
from __future__ import annotations

import math
import numbers

import numpy as np


class InputTypeError(TypeError, ValueError):
    """A value of the wrong type: a bool where a number belongs, a string, a float where an
    integer belongs."""


def _message(name: str, value, want: str, hint: str) -> str:
    return f"{name}={value!r} must be {want}" + (f"; {hint}" if hint else "")


def _interval(low, high, low_open: bool) -> str:
    if low is None and high is None:
        return ""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f" in {'(' if low_open or low is None else '['}{lo}, {hi}{')' if high is None else ']'}"


def _is_number(value, kind) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, kind)


def real(name: str, value, hint: str = "", *, low=None, high=None, low_open: bool = False) -> float:
    """``value`` as a finite float in [low, high] ((low, high] with ``low_open``; no bound
    where None)."""
    where = _interval(low, high, low_open)
    if not _is_number(value, numbers.Real):
        raise InputTypeError(_message(name, value, f"a real number{where}", hint))
    x = float(value)
    ok = math.isfinite(x) and (low is None or (x > low if low_open else x >= low)) and (high is None or x <= high)
    if not ok:
        raise ValueError(_message(name, value, f"a finite number{where}", hint))
    return x


def integer(name: str, value, hint: str = "", *, low: int | None = None) -> int:
    """``value`` as an int, >= low where given; a float (2.0 included) is refused, shown as
    the float it is."""
    bound = "" if low is None else f" >= {low}"
    if not _is_number(value, numbers.Integral):
        shown = float(value) if _is_number(value, numbers.Real) else value
        raise InputTypeError(_message(name, shown, f"an integer{bound}", hint))
    n = int(value)
    if low is not None and n < low:
        raise ValueError(_message(name, value, f"an integer{bound}", hint))
    return n


def flag(name: str, value) -> bool:
    """``value`` as a bool (Python's or numpy's); anything else, 0 and 1 included, is refused."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputTypeError(_message(name, value, "True or False", ""))
    return bool(value)
