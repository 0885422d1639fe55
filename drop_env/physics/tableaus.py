"""Explicit Runge-Kutta methods as data: a Butcher tableau, looked up by name."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ButcherTableau:
    """c (s,), a (s, s) strictly lower triangular, b (s,); ``order`` is the classical order."""

    name: str
    order: int
    c: np.ndarray
    a: np.ndarray
    b: np.ndarray

    def __post_init__(self):
        c, a, b = (np.asarray(v, dtype=float) for v in (self.c, self.a, self.b))
        s = len(b)
        if a.shape != (s, s) or c.shape != (s,):
            raise ValueError(f"tableau {self.name!r}: a must be ({s}, {s}) and c ({s},)")
        if np.any(np.triu(a) != 0):
            raise ValueError(f"tableau {self.name!r}: a must be strictly lower triangular (explicit method)")
        if not np.allclose(a.sum(axis=1), c):
            raise ValueError(f"tableau {self.name!r}: rows of a must sum to c")
        if not np.isclose(b.sum(), 1.0):
            raise ValueError(f"tableau {self.name!r}: b must sum to 1 (consistency)")
        for name, v in (("c", c), ("a", a), ("b", b)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @property
    def stages(self) -> int:
        return len(self.b)


def _t(name, order, c, a, b):
    return ButcherTableau(name, order, np.array(c, float), np.array(a, float), np.array(b, float))


TABLEAUS = {
    t.name: t
    for t in (
        _t("euler", 1, [0], [[0]], [1]),
        _t("midpoint", 2, [0, 0.5], [[0, 0], [0.5, 0]], [0, 1]),
        _t("heun", 2, [0, 1], [[0, 0], [1, 0]], [0.5, 0.5]),
        _t("rk3", 3, [0, 0.5, 1], [[0, 0, 0], [0.5, 0, 0], [-1, 2, 0]], [1 / 6, 2 / 3, 1 / 6]),
        _t("rk4", 4, [0, 0.5, 0.5, 1],
           [[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
           [1 / 6, 1 / 3, 1 / 3, 1 / 6]),
        _t("rk38", 4, [0, 1 / 3, 2 / 3, 1],
           [[0, 0, 0, 0], [1 / 3, 0, 0, 0], [-1 / 3, 1, 0, 0], [1, -1, 1, 0]],
           [1 / 8, 3 / 8, 3 / 8, 1 / 8]),
    )
}


def get_tableau(name: str) -> ButcherTableau:
    try:
        return TABLEAUS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; use one of {tuple(TABLEAUS)}") from None


def rk_step(rhs, y, h: float, tab: ButcherTableau):
    """One explicit RK step of dy/dt = rhs(c, y) for a tuple y of arrays (c the stage's
    time offset as a fraction of h). Returns the new tuple."""
    ks = []
    for s in range(tab.stages):
        ys = tuple(
            yi + h * sum(tab.a[s, j] * ks[j][m] for j in range(s) if tab.a[s, j] != 0.0)
            for m, yi in enumerate(y)
        )
        ks.append(rhs(tab.c[s], ys))
    return tuple(yi + h * sum(tab.b[j] * ks[j][m] for j in range(tab.stages) if tab.b[j] != 0.0)
                 for m, yi in enumerate(y))
