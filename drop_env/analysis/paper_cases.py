"""The paper's cases: each (a′, f′) it shows, the figure, and what it reports there.

Every case is at b′ = 1 with RK4 and step 0.001 (paper, section III). ``ratio`` is the
reported f_n/f_p as the kind of :mod:`drop_env.analysis.locking`; ``symmetric`` is the
reported quadrant symmetry (None where the paper says nothing).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperCase:
    """One forcing point of the paper and its report."""

    name: str
    a: float
    f: float
    figure: str
    ratio: str
    symmetric: bool | None
    reports: str

    def __post_init__(self):
        if not (self.a >= 0 and self.f > 0):
            raise ValueError(f"case {self.name!r}: a′={self.a} must be >= 0 and f′={self.f} > 0")


PAPER_CASES = (
    PaperCase("fig2-a4.8", 4.8, 1.38, "Fig. 2(a–c)", "1/2", True,
              "radii of layers 2–4, f_n = f_p/2, two inverted polygons, symmetric"),
    PaperCase("fig2-a3.6", 3.6, 1.38, "Fig. 2(d)", "1/2", True,
              "inverted polygons of another shape, f_n = f_p/2"),
    PaperCase("fig3-a2.2", 2.2, 1.38, "Fig. 3, Fig. 7 (orange)", "1/4", True,
              "f_n = f_p/4, four inverted polygons per motion period, symmetric, tangential motion"),
    PaperCase("fig4-a7.12", 7.12, 1.22, "Fig. 4", "1/8", None, "f_n = f_p/8"),
    PaperCase("fig5-a0.5", 0.5, 1.33, "Fig. 5", "quasi-periodic", None,
              "quasi-periodic, f_n ≈ f_p/11.6, closed loop in the return map of maxima"),
    PaperCase("fig6a-a2", 2.0, 1.8, "Fig. 6(a)", "1/2", False, "asymmetric inverted polygons, f_n = f_p/2"),
    PaperCase("fig6b-a2.92", 2.92, 1.22, "Fig. 6(b)", "1/2", False, "asymmetric inverted polygons, f_n = f_p/2"),
    PaperCase("fig7-a3.2", 3.2, 1.22, "Fig. 7 (blue)", "1/2", None,
              "f_n = f_p/2, tangential as well as radial motion of an outer mass"),
)


def case(name: str) -> PaperCase:
    """The paper case called ``name``."""
    for c in PAPER_CASES:
        if c.name == name:
            return c
    raise ValueError(f"unknown paper case {name!r}; use one of {[c.name for c in PAPER_CASES]}")
