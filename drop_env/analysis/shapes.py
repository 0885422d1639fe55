"""Shape classes of the paper (section III): symmetric versus asymmetric oscillation by
the quadrant count of the masses, and inverted polygons over a forcing cycle.

Quadrant rule. The paper calls a state symmetric when its masses are "equally distributed
among four quadrants". A mass can sit on an axis (the lattice puts masses at angles 0,
π/2, ... exactly), and there it belongs to neither side; the rule here is that a mass
within ``axis_tolerance`` (radians) of an axis counts one half in each of the two
quadrants it separates, and a mass within ``origin_tolerance`` of the origin (the fixed
centre) counts one quarter in each. Counts are then compared exactly: a state is
symmetric when all four counts are equal. The default tolerance, 1e-9 rad, splits only
masses on an axis up to rounding, which is the paper's definition taken literally; a run
with a symmetry-breaking perturbation moves axis masses off their axis at once, so a
larger tolerance (of the order of the perturbation over the radius) asks the coarser
question of whether the network is symmetric up to that perturbation.

Inverted polygons. Two shapes of a layer are inverted when the masses that stick out in
one are pulled in in the other (the paper: the radius of one mass is larger than that of
another in one shape, smaller in the other). A single pair of masses swapping order is
too weak a test (noise does it), so the whole pattern is compared: the deviation of each
mass's radius from its own time mean, minus the layer's mean deviation (which removes
breathing), gives a pattern per instant; two instants are inverted when their patterns
correlate below −``min_anticorrelation``, and the pattern is of measurable size.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..network.network import Network
from ..observables import angles, radii


def quadrant_counts(positions, *, axis_tolerance: float = 1e-9, origin_tolerance: float = 1e-9) -> np.ndarray:
    """Masses per quadrant (..., 4) in the order I (x>0, y>0), II, III, IV, with the
    split rule of the module docstring (counts are multiples of 1/4)."""
    if not (axis_tolerance >= 0 and origin_tolerance >= 0):
        raise ValueError(f"axis_tolerance={axis_tolerance!r} and origin_tolerance={origin_tolerance!r} must be >= 0")
    p = np.asarray(positions, dtype=float)
    r = radii(p)
    th = np.mod(angles(p), 2 * np.pi)  # [0, 2π)
    k = np.floor(th / (np.pi / 2)).astype(int) % 4  # quadrant index of the open sector
    off = th - (np.pi / 2) * np.floor(th / (np.pi / 2))  # angle past the last axis, [0, π/2)
    near_lo = off <= axis_tolerance  # just past the axis at the sector's start
    near_hi = (np.pi / 2 - off) <= axis_tolerance  # just before the next axis
    at_origin = r <= origin_tolerance
    w = np.zeros(p.shape[:-2] + (4,))
    whole = ~(near_lo | near_hi) & ~at_origin
    half_lo = near_lo & ~at_origin
    half_hi = near_hi & ~near_lo & ~at_origin
    for q in range(4):
        w[..., q] += np.sum(whole & (k == q), axis=-1)
        # an axis at the start of sector q separates q and q−1
        w[..., q] += 0.5 * np.sum(half_lo & ((k == q) | ((k - 1) % 4 == q)), axis=-1)
        # an axis at the end of sector q separates q and q+1
        w[..., q] += 0.5 * np.sum(half_hi & ((k == q) | ((k + 1) % 4 == q)), axis=-1)
        w[..., q] += 0.25 * np.sum(at_origin, axis=-1)
    return w


def quadrant_imbalance(positions, **tolerances) -> np.ndarray:
    """Largest |count − N/4| over the four quadrants (...): 0 for a symmetric state."""
    c = quadrant_counts(positions, **tolerances)
    return np.abs(c - c.sum(axis=-1, keepdims=True) / 4).max(axis=-1)


def is_symmetric(positions, **tolerances) -> np.ndarray:
    """Whether each state (..., N, 2) has equal quadrant counts (bool (...))."""
    return quadrant_imbalance(positions, **tolerances) == 0


@dataclass(frozen=True, eq=False)
class Symmetry:
    """Symmetry of a run: ``symmetric`` when every sampled state has equal quadrant
    counts; ``fraction_symmetric`` the share of such states; ``max_imbalance`` the
    largest |count − N/4| seen."""

    symmetric: bool
    fraction_symmetric: float
    max_imbalance: float


def symmetry_of_run(positions, **tolerances) -> Symmetry:
    """Symmetric/asymmetric oscillation over a series of states (T, N, 2)."""
    p = np.asarray(positions)
    if p.ndim != 3:
        raise ValueError(f"positions have shape {p.shape}; give a series (T, N, 2)")
    imb = quadrant_imbalance(p, **tolerances)
    return Symmetry(bool(np.all(imb == 0)), float(np.mean(imb == 0)), float(imb.max()))


@dataclass(frozen=True, eq=False)
class InvertedPolygons:
    """The most inverted pair of instants of one layer.

    Attributes:
        found: whether they are inverted (correlation and size pass).
        first, second: sample indices of the two shapes.
        correlation: correlation of their patterns (−1 is a perfect inversion).
        size: rms of the pattern at ``first`` (radius units).
        lobes: dominant lobe count of the pattern at ``first`` (its largest Fourier
            component over the masses' angles).
    """

    found: bool
    first: int
    second: int
    correlation: float
    size: float
    lobes: int


def inverted_polygons(positions, network: Network, layer: int, *, min_anticorrelation: float = 0.8,
                      min_size: float = 1e-3) -> InvertedPolygons:
    """Look for inverted polygons of ``layer`` in a series of states (T, N, 2) covering
    at least one motion period (one forcing cycle for f_n = f_p, q for f_p/q)."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[1:] != (network.n_masses, 2) or p.shape[0] < 2:
        raise ValueError(f"positions have shape {p.shape}; give a series (T >= 2, {network.n_masses}, 2)")
    if not (1 <= layer < len(network.layers)):
        raise ValueError(f"layer={layer} must be a ring, 1..{len(network.layers) - 1}")
    if not (0 < min_anticorrelation <= 1):
        raise ValueError(f"min_anticorrelation={min_anticorrelation!r} must lie in (0, 1]")
    sl = network.layer_slices[layer]
    r = radii(p[:, sl])
    dev = r - r.mean(axis=0)
    pat = dev - dev.mean(axis=1, keepdims=True)
    norm = np.linalg.norm(pat, axis=1)
    unit = pat / np.where(norm > 0, norm, 1.0)[:, None]
    corr = unit @ unit.T
    # the pair is the most negative covariance, so that of many equally anticorrelated
    # pairs the two largest shapes (the extremes of the cycle) are reported
    i, j = np.unravel_index(np.argmin(pat @ pat.T), corr.shape)
    if norm[j] > norm[i]:
        i, j = j, i
    size = float(norm[i] / np.sqrt(pat.shape[1]))
    n = network.layers[layer]
    ks = np.arange(1, n // 2 + 1)
    theta = angles(p[i, sl])
    amp = np.abs(np.exp(-1j * theta[:, None] * ks) .T @ pat[i])
    lobes = int(ks[np.argmax(amp)])
    c = float(corr[i, j]) if norm[i] > 0 and norm[j] > 0 else 0.0
    return InvertedPolygons(bool(c <= -min_anticorrelation and size >= min_size), int(i), int(j), c, size, lobes)
