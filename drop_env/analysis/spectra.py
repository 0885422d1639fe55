"""Windowed amplitude spectra of uniformly sampled signals and sub-bin peak refinement.

A Hann window keeps the leakage of a strong line away from its weaker neighbours; the
peak frequency is refined between bins by fitting a parabola to the log-magnitude of the
three bins around the maximum (Gaussian interpolation), which for a Hann window is exact
to a few hundredths of a bin, far below the bin width 1/T of a run of length T.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Spectrum:
    """One-sided amplitude spectrum: ``amplitude[k]`` at ``frequency[k]`` (cycles per
    unit time), scaled so that a pure sine of amplitude A shows a peak of height ≈ A."""

    frequency: np.ndarray
    amplitude: np.ndarray

    @property
    def resolution(self) -> float:
        """Bin width 1/T."""
        return float(self.frequency[1] - self.frequency[0])


def _check_signal(x, dt) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 8:
        raise ValueError(f"signal has shape {x.shape}; give a 1-D series of at least 8 samples")
    if not np.all(np.isfinite(x)):
        raise ValueError("signal holds NaN or inf; analyse only the finite part of a run")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt={dt!r} must be the positive sampling interval")
    return x


def spectrum(x, dt: float) -> Spectrum:
    """Hann-windowed amplitude spectrum of ``x`` sampled every ``dt`` (mean removed)."""
    x = _check_signal(x, dt)
    w = np.hanning(x.size)
    mag = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    return Spectrum(np.fft.rfftfreq(x.size, dt), mag)


def refine_peak(spec: Spectrum, index: int) -> tuple[float, float]:
    """Frequency and height of the peak at bin ``index``, refined between bins by a
    parabola through the log-magnitudes of bins index-1, index, index+1."""
    a = spec.amplitude
    if not (0 < index < a.size - 1):
        return float(spec.frequency[index]), float(a[index])
    tiny = np.finfo(float).tiny
    lm, l0, lp = np.log(np.maximum(a[index - 1:index + 2], tiny))
    denom = lm - 2.0 * l0 + lp
    if denom >= 0:  # not a local maximum of the log: nothing to refine
        return float(spec.frequency[index]), float(a[index])
    delta = 0.5 * (lm - lp) / denom
    height = np.exp(l0 - 0.25 * (lm - lp) * delta)
    return float(spec.frequency[index] + delta * spec.resolution), float(height)


def peaks(spec: Spectrum, *, fmin: float = 0.0, fmax: float = np.inf, count: int = 10,
          rel_height: float = 0.0) -> list[tuple[float, float]]:
    """The ``count`` highest local maxima in [fmin, fmax] that reach ``rel_height`` of the
    highest, as refined (frequency, height) pairs, highest first."""
    a = spec.amplitude
    f = spec.frequency
    inner = (a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])
    idx = np.flatnonzero(inner) + 1
    idx = idx[(f[idx] >= fmin) & (f[idx] <= fmax)]
    if idx.size == 0:
        return []
    idx = idx[np.argsort(a[idx])[::-1]]
    top = a[idx[0]]
    out = [refine_peak(spec, int(i)) for i in idx[:count] if a[i] >= rel_height * top]
    return out


def dominant_frequency(x, dt: float, *, fmin: float = 0.0) -> float:
    """Refined frequency of the highest spectral peak of ``x`` above ``fmin``."""
    found = peaks(spectrum(x, dt), fmin=fmin, count=1)
    return found[0][0] if found else float("nan")


def line_fraction(spec: Spectrum, *, lines: int = 24, half_width: int = 3) -> float:
    """Fraction of the spectral power within ``half_width`` bins of the ``lines``
    highest local maxima: near 1 for a sum of discrete lines (periodic or
    quasi-periodic motion), small for a broadband (chaotic or noisy) signal."""
    p = spec.amplitude**2
    total = p[1:].sum()
    if total <= 0:
        return 0.0
    a = spec.amplitude
    inner = (a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])
    idx = np.flatnonzero(inner) + 1
    idx = idx[np.argsort(a[idx])[::-1]][:lines]
    mask = np.zeros(a.size, dtype=bool)
    for i in idx:
        mask[max(1, i - half_width):i + half_width + 1] = True
    return float(p[mask].sum() / total)
