"""The checks every parameter dataclass runs on a number or a flag it is given: any
numeric type is taken (numpy scalars too) and stored as the plain Python value it stands
for; anything else is refused with a ValueError that names the value and what to give."""
from __future__ import annotations

import math
import numbers

import numpy as np


def real(name: str, value, hint: str) -> float:
    """``value`` as a finite float; a bool or a non-number is refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={value!r} must be a number; {hint}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}={value!r} must be a finite number; {hint}")
    return value


def integer(name: str, value, hint: str) -> int:
    """``value`` as an int; a bool or a non-integer (2.0 included) is refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        shown = float(value) if isinstance(value, numbers.Real) and not isinstance(value, bool) else value
        raise ValueError(f"{name}={shown!r} must be an integer; {hint}")
    return int(value)


def flag(name: str, value) -> bool:
    """``value`` as a bool (a numpy bool too); anything else, 0 and 1 included, is refused."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}={value!r} must be True or False")
    return bool(value)
