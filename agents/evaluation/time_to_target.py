"""Time to target: how long a policy takes to bring the drop into the asked-for state.

A *segment* runs from an episode's reset, or from a step at whose start the target
switched (``info["target_switched"]``), to the step before the next switch or the
episode's end. Its time to target is the simulated time from the segment's start (the
start of its first step) to the end of the first step j of the segment at which the task
score (the target's share, the lock score or the polygon share: ``SCORE_KEYS`` of
:mod:`agents.evaluation.task_info`) *holds*: it is ``>= threshold`` (0.5) at step j and at each of
the ``hold - 1`` steps after it (``hold = 2`` by default), all inside the segment. A
segment in which the score never holds is *not reached*: its time is +inf (censored at
the segment's length, which differs from segment to segment, so the fraction not reached
is reported beside the quantiles).

Quantiles are of all segments with +inf for the ones not reached (``inverted_cdf``: an
observed value, never an interpolation towards +inf), so the median is finite only where
more than half of the segments reach the target and the 90th percentile only where more
than 90 % do. Intervals come from the hierarchical bootstrap of :mod:`agents.evaluation.stats`
(seeds, then episodes within a seed, each episode with all its segments).
"""
from __future__ import annotations

import math

import numpy as np

THRESHOLD = 0.5
HOLD = 2
QUANTILES = (0.5, 0.9)


def segments(trace: dict, threshold: float = THRESHOLD, hold: int = HOLD) -> list[dict]:
    """The segments of one batch's ``trace`` (:class:`agents.evaluation.rollouts.Episodes`): per
    segment its member (episode), first step, target, time to target (inf: not reached)
    and the time the segment lasted."""
    if hold < 1:
        raise ValueError(f"hold={hold} must be >= 1 (consecutive steps at or above the threshold)")
    score, time, switched, goal = (np.asarray(trace[k]) for k in ("score", "time", "switched", "goal"))
    out = []
    for m in range(score.shape[0]):
        steps = int(np.sum(np.isfinite(score[m])))
        if steps == 0:
            continue
        t = time[m, :steps] if np.all(np.isfinite(time[m, :steps])) else np.arange(1, steps + 1, dtype=float)
        interval = t[0]  # the first step starts at reset, time 0
        starts = [0] + [k for k in range(1, steps) if switched[m, k]]
        ends = starts[1:] + [steps]
        above = score[m, :steps] >= threshold
        for k, end in zip(starts, ends):
            t0 = t[k - 1] if k > 0 else t[0] - interval
            hit = next((j for j in range(k, end - hold + 1) if above[j:j + hold].all()), None)
            out.append({"episode": m, "step": k, "goal": int(goal[m, k]),
                        "time": math.inf if hit is None else float(t[hit] - t0),
                        "available": float(t[end - 1] - t0)})
    return out


def json_segments(trace: dict) -> list[dict]:
    """:func:`segments` as JSON holds them: a time not reached is None."""
    return [{**seg, "time": _finite(seg["time"])} for seg in segments(trace)]


def quantile(times, q: float) -> float:
    """The q-quantile of times with +inf for the segments not reached (an observed value)."""
    x = np.asarray(times, float)
    if x.size == 0:
        return math.nan
    return float(np.quantile(x, q, method="inverted_cdf"))


def _stats(times: np.ndarray) -> np.ndarray:
    return np.array([quantile(times, q) for q in QUANTILES] + [float(np.mean(np.isinf(times)))])


def summarize(per_seed: list[list[dict]], reps: int = 1000, seed: int = 0, level: float = 0.95,
              reference_median: float | None = None) -> dict:
    """Median and 90th percentile of the time to target and the fraction never reached,
    with bootstrap intervals, from the segments of each seed's episodes; with
    ``reference_median`` (the oracle constant's median) the ratio of the medians."""
    per_seed = [[{**s, "time": math.inf if s["time"] is None else s["time"]} for s in segs] for segs in per_seed]
    times = np.array([s["time"] for segs in per_seed for s in segs], float)
    out = {"segments": int(times.size), "threshold": THRESHOLD, "hold": HOLD}
    if times.size == 0:
        return {**out, "median": None, "p90": None, "never": None, "median_of_reached": None, "ratio_to_oracle": None}
    point = _stats(times)
    # each seed's episodes, each episode's segment times: the units the bootstrap draws
    by_episode = [[np.array([s["time"] for s in segs if s["episode"] == e], float)
                   for e in sorted({s["episode"] for s in segs})] for segs in per_seed if segs]
    rng = np.random.default_rng(seed)
    boot = np.empty((reps, len(point)))
    for r in range(reps):
        drawn = [by_episode[i] for i in rng.integers(0, len(by_episode), len(by_episode))]
        boot[r] = _stats(np.concatenate([eps[j] for eps in drawn for j in rng.integers(0, len(eps), len(eps))]))
    lo, hi = np.percentile(boot, [50 * (1 - level), 50 * (1 + level)], axis=0, method="inverted_cdf")
    for i, name in enumerate(("median", "p90", "never")):
        out[name] = {"value": _finite(point[i]), "lo": _finite(lo[i]), "hi": _finite(hi[i])}
    reached = times[np.isfinite(times)]
    out["median_of_reached"] = float(np.median(reached)) if reached.size else None
    out["ratio_to_oracle"] = ratio(point[0], reference_median)
    return out


def reached_share(never: dict | None) -> dict | None:
    """The share of segments reached, with its interval, from :func:`summarize`'s share
    never reached (None where there were no segments)."""
    if never is None:
        return None
    return {"value": 1.0 - never["value"], "lo": 1.0 - never["hi"], "hi": 1.0 - never["lo"]}


def ratio(median: float, reference: float | None) -> float | None:
    """median / reference; None where either is missing or not reached, or the reference is 0."""
    if reference is None or median is None or not math.isfinite(median) or not math.isfinite(reference) \
            or reference <= 0:
        return None
    return float(median / reference)


def _finite(v: float) -> float | None:
    """JSON has no inf: a time not reached is written as None."""
    return float(v) if math.isfinite(v) else None
