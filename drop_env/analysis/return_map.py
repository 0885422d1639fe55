"""The return map of successive maxima, and whether its points trace a closed loop.

The paper confirms quasi-periodicity by plotting the i-th maximum of a radius against the
(i−1)-th: points of a motion on a torus fill a closed curve, a periodic motion gives a
finite set of points, a chaotic one a cloud or an open curve (a chaotic map such as the
logistic map draws an arch, not a loop).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def successive_maxima(x) -> np.ndarray:
    """Values of the strict local maxima of a 1-D series, refined by a parabola through
    each maximum and its two neighbours (so that the sampling grid adds no jitter)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"signal has shape {x.shape}; give a 1-D series")
    if x.size < 3:
        return np.empty(0)
    i = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    lm, l0, lp = x[i - 1], x[i], x[i + 1]
    denom = lm - 2 * l0 + lp
    delta = np.divide(0.5 * (lm - lp), denom, out=np.zeros_like(l0), where=denom < 0)
    return l0 - 0.25 * (lm - lp) * delta


@dataclass(frozen=True, eq=False)
class ReturnMap:
    """Points (m_{i−1}, m_i) of successive maxima and the measures of their loop.

    ``angular_gap`` is the largest empty sector (radians) seen from the points' centroid
    (after whitening: unit covariance); ``roughness`` the rms jump of the distance
    from the centroid between angular neighbours, relative to the mean distance (0 on a
    smooth loop, ~0.5 or more for a cloud)."""

    previous: np.ndarray
    current: np.ndarray
    angular_gap: float
    roughness: float
    closed: bool

    @property
    def n_points(self) -> int:
        return int(self.previous.size)


def return_map(x, *, min_points: int = 12, max_gap: float = np.pi / 3,
               max_roughness: float = 0.2) -> ReturnMap:
    """Return map of the maxima of ``x`` and whether it is a closed loop: at least
    ``min_points`` points, no empty sector wider than ``max_gap`` around their centroid,
    and a distance from the centroid that varies smoothly with angle (``max_roughness``)."""
    if not (isinstance(min_points, int) and min_points >= 4):
        raise ValueError(f"min_points={min_points!r} must be an integer >= 4")
    m = successive_maxima(x)
    prev, cur = m[:-1], m[1:]
    if prev.size < min_points:
        return ReturnMap(prev, cur, 2 * np.pi, np.inf, False)
    pts = np.stack([prev, cur], axis=1)
    centred = pts - pts.mean(axis=0)
    # Whitening, not per-axis scaling: a slowly modulated series draws a thin ellipse
    # along the diagonal (m_i ≈ m_{i−1}), which whitening opens into a circle.
    evals, evecs = np.linalg.eigh(centred.T @ centred / len(pts))
    if evals[0] <= 1e-12 * max(evals[1], 1e-300):
        # all points on a line or one point (a periodic orbit): not a loop
        return ReturnMap(prev, cur, 2 * np.pi, np.inf, False)
    z = centred @ evecs / np.sqrt(evals)
    theta = np.arctan2(z[:, 1], z[:, 0])
    rho = np.hypot(z[:, 0], z[:, 1])
    order = np.argsort(theta)
    th = theta[order]
    gaps = np.diff(np.concatenate([th, th[:1] + 2 * np.pi]))
    gap = float(gaps.max())
    r = rho[order]
    rough = float(np.sqrt(np.mean(np.diff(np.concatenate([r, r[:1]])) ** 2)) / r.mean())
    return ReturnMap(prev, cur, gap, rough, bool(gap <= max_gap and rough <= max_roughness))
