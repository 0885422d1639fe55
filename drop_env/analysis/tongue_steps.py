"""Choosing the integrator step of a tongue map by evidence: the same cells at a
candidate step and at a reference step, compared verdict by verdict."""
from __future__ import annotations

import numpy as np

from .tongues import TongueMap


def _frac(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else float("nan")


def step_agreement(test: TongueMap, reference: TongueMap) -> dict:
    """How often ``test`` (a map at a candidate step) gives the reference's verdicts on
    the same cells: the first start's dominant lobe count, ratio class, folded flag
    and settled flag (over all cells, and the dominant count also over the cells
    settled in the reference); the second start's dominant lobe count and the
    multistable flag; and the build-up times' absolute differences where both settled."""
    if not (np.array_equal(test.a, reference.a) and np.array_equal(test.f, reference.f)):
        raise ValueError("the two maps must be over the same cells")
    t, r = test.first, reference.first
    settled_r = reference.settled[0]
    both = test.settled[0] & settled_r
    db = np.abs(t["buildup"][both] - r["buildup"][both])
    return {
        "dt": test.scene.dt, "reference_dt": reference.scene.dt, "cells": int(test.a.size),
        "dominant": _frac(t["dominant"] == r["dominant"]),
        "dominant_where_reference_settled": _frac((t["dominant"] == r["dominant"])[settled_r]),
        "ratio": _frac(t["ratio"] == r["ratio"]),
        "folded": _frac(test.folded[0] == reference.folded[0]),
        "settled": _frac(test.settled[0] == settled_r),
        "second_dominant": _frac(test.second["dominant"] == reference.second["dominant"]),
        "multistable": _frac(test.multistable == reference.multistable),
        "buildup_cells": int(both.sum()),
        "buildup_abs_diff_median": float(np.median(db)) if db.size else float("nan"),
        "buildup_abs_diff_p90": float(np.percentile(db, 90)) if db.size else float("nan"),
        "buildup_abs_diff_max": float(db.max()) if db.size else float("nan"),
    }


def agreement_markdown(rows: list[dict]) -> str:
    """A table of :func:`step_agreement` rows, one per candidate step."""
    head = ("| dt | cells | dominant | dominant (ref. settled) | ratio | folded | settled | 2nd start dominant "
            "| multistable | build-up |Δ| median / p90 / max (cells) |\n"
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|\n")
    lines = [f"| {r['dt']:g} | {r['cells']} | {r['dominant']:.3f} | {r['dominant_where_reference_settled']:.3f} "
             f"| {r['ratio']:.3f} | {r['folded']:.3f} | {r['settled']:.3f} | {r['second_dominant']:.3f} "
             f"| {r['multistable']:.3f} | {r['buildup_abs_diff_median']:.1f} / {r['buildup_abs_diff_p90']:.1f} / "
             f"{r['buildup_abs_diff_max']:.1f} ({r['buildup_cells']}) |" for r in rows]
    return head + "\n".join(lines) + "\n"
