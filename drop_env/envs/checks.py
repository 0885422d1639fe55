"""The checks of the environments' own parameters (a task's ring, a seed, a success
threshold), on the numbers of :mod:`drop_env.checks` and with its contract."""
from __future__ import annotations

from ..checks import integer, real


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
