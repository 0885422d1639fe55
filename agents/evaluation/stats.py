"""Interval estimates for comparing policies, from per-episode scores shaped (seeds, episodes).

A policy's scores are S seeds × E episodes: for a learner seed s is a training run, for a
baseline an evaluation seed; both are scored on the same test episodes (member e of seed
s seeded 1 000 000 + 1000 s + e). The seeds are the independent units (a learner's seeds
differ in training, not only in the episodes), so the bootstrap is two-stage, as in
rliable's stratified bootstrap over runs: draw S seeds with replacement, then within each
drawn seed E of its episodes with replacement (``scheme="hierarchical"``, the default);
``scheme="stratified"`` keeps every seed and resamples episodes within each (the variance
of the episodes only). Intervals are percentile intervals of ``reps`` replicates.

- :func:`iqm`, :func:`interval`: the interquartile mean (rliable's recommendation: the
  mean of the middle 50 %) or the mean, with a 95 % interval.
- :func:`probability_of_improvement`: P(X > Y) + ½ P(X = Y) of one episode of X against
  one of Y (the Mann–Whitney U over n·m), with an interval.
- :func:`mean_difference`: mean(X) − mean(Y) with an interval; paired (the same seed and
  episode indices drawn for both) when X and Y are scored on the same episodes.
- :func:`compare`: all of these and a verdict: "beats" only where the interval of the
  difference of means lies above 0, "is beaten by" where it lies below, else "does not
  differ from".
"""
from __future__ import annotations

import numbers

import numpy as np

SCHEMES = ("hierarchical", "stratified")
LEVEL = 0.95
REPS = 2000


def _scores(x, name: str = "scores") -> np.ndarray:
    a = np.asarray(x, float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"{name} must be shaped (seeds, episodes) (or (episodes,)), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds {int(np.sum(~np.isfinite(a)))} non-finite value(s); give finite returns")
    return a


def _check(reps, level, scheme) -> tuple[int, float]:
    if isinstance(reps, bool) or not isinstance(reps, numbers.Integral) or reps < 1:
        raise ValueError(f"reps={reps!r} must be an integer >= 1, e.g. 2000")
    if isinstance(level, bool) or not isinstance(level, numbers.Real) or not 0 < level < 1:
        raise ValueError(f"level={level!r} must lie in (0, 1), e.g. 0.95")
    if scheme not in SCHEMES:
        raise ValueError(f"scheme={scheme!r} is not one of {SCHEMES}")
    return int(reps), float(level)


def iqm(x, axis=None) -> float | np.ndarray:
    """The interquartile mean: the mean of the middle 50 % (scipy's ``trim_mean(x, 0.25)``),
    of all values (``axis=None``) or along ``axis``."""
    from scipy.stats import trim_mean

    a = np.asarray(x, float)
    if axis is None:
        return float(trim_mean(a.ravel(), 0.25))
    return trim_mean(a, 0.25, axis=axis)


STATISTICS = {"iqm": lambda a: iqm(a, axis=-1), "mean": lambda a: np.mean(a, axis=-1)}


def resample(x: np.ndarray, reps: int, rng: np.random.Generator, scheme: str = "hierarchical") -> np.ndarray:
    """``reps`` bootstrap replicates of the (S, E) scores, flattened: shape (reps, S·E)."""
    return x[_indices(x.shape, reps, rng, scheme)].reshape(reps, -1)


def _indices(shape, reps, rng, scheme):
    S, E = shape
    seeds = rng.integers(0, S, (reps, S, 1)) if scheme == "hierarchical" else np.arange(S)[None, :, None]
    episodes = rng.integers(0, E, (reps, S, E))
    return np.broadcast_to(seeds, (reps, S, E)), episodes


def _percentiles(values: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.percentile(values, [50 * (1 - level), 50 * (1 + level)])
    return float(lo), float(hi)


def interval(x, statistic: str = "iqm", reps: int = REPS, seed: int = 0, level: float = LEVEL,
             scheme: str = "hierarchical") -> dict:
    """The statistic of all S·E scores and its bootstrap interval: {"value", "lo", "hi"}."""
    if statistic not in STATISTICS:
        raise ValueError(f"statistic={statistic!r} is not one of {sorted(STATISTICS)}")
    reps, level = _check(reps, level, scheme)
    a = _scores(x)
    stat = STATISTICS[statistic]
    boot = stat(resample(a, reps, np.random.default_rng(seed), scheme))
    lo, hi = _percentiles(boot, level)
    return {"value": float(stat(a.ravel()[None])[0]), "lo": lo, "hi": hi}


def _poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + ½ P(X = Y) along the last axes: x (..., n), y (..., m)."""
    gt = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    eq = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return gt + 0.5 * eq


def probability_of_improvement(x, y, reps: int = REPS, seed: int = 0, level: float = LEVEL,
                               scheme: str = "hierarchical") -> dict:
    """P(an episode of X scores more than one of Y) + ½ P(tie), and its interval (X and Y
    resampled independently): 1 where every X beats every Y, 0.5 for identical samples."""
    reps, level = _check(reps, level, scheme)
    a, b = _scores(x, "x"), _scores(y, "y")
    rng = np.random.default_rng(seed)
    boot = np.concatenate([_poi(resample(a, k, rng, scheme), resample(b, k, rng, scheme))
                           for k in _chunks(reps, a.size * b.size)])
    lo, hi = _percentiles(boot, level)
    return {"value": float(_poi(a.ravel(), b.ravel())), "lo": lo, "hi": hi}


def _chunks(reps: int, pairs: int, budget: int = 2**24):
    """Replicate counts whose pairwise comparisons fit in ``budget`` booleans at a time."""
    step = max(1, budget // max(pairs, 1))
    return [min(step, reps - i) for i in range(0, reps, step)]


def mean_difference(x, y, reps: int = REPS, seed: int = 0, level: float = LEVEL,
                    scheme: str = "hierarchical", paired: bool | None = None) -> dict:
    """mean(X) − mean(Y) and its interval. ``paired`` (default: when the shapes agree, i.e.
    both were scored on the same test episodes) draws the same seeds and episodes for X
    and Y, so the variation the episodes share cancels."""
    reps, level = _check(reps, level, scheme)
    a, b = _scores(x, "x"), _scores(y, "y")
    paired = a.shape == b.shape if paired is None else paired
    if paired and a.shape != b.shape:
        raise ValueError(f"paired=True needs scores of one shape, got {a.shape} and {b.shape}")
    rng = np.random.default_rng(seed)
    if paired:
        boot = resample(a - b, reps, rng, scheme).mean(axis=-1)
    else:
        boot = resample(a, reps, rng, scheme).mean(axis=-1) - resample(b, reps, rng, scheme).mean(axis=-1)
    lo, hi = _percentiles(boot, level)
    return {"value": float(a.mean() - b.mean()), "lo": lo, "hi": hi, "paired": bool(paired)}


def verdict(difference: dict) -> str:
    """"beats" where the interval of the difference lies above 0, "is beaten by" where
    below, "does not differ from" where it holds 0."""
    if difference["lo"] > 0:
        return "beats"
    if difference["hi"] < 0:
        return "is beaten by"
    return "does not differ from"


def compare(x, y, reps: int = REPS, seed: int = 0, level: float = LEVEL, scheme: str = "hierarchical") -> dict:
    """X against Y: probability of improvement, difference of means (both with intervals)
    and the verdict of the difference."""
    diff = mean_difference(x, y, reps, seed, level, scheme)
    return {"probability_of_improvement": probability_of_improvement(x, y, reps, seed, level, scheme),
            "mean_difference": diff, "verdict": verdict(diff)}


def summary(x, reps: int = REPS, seed: int = 0, level: float = LEVEL, scheme: str = "hierarchical") -> dict:
    """IQM and mean, each with its interval, and the sample's size."""
    a = _scores(x)
    return {"iqm": interval(a, "iqm", reps, seed, level, scheme), "mean": interval(a, "mean", reps, seed, level, scheme),
            "seeds": int(a.shape[0]), "episodes": int(a.shape[1])}
