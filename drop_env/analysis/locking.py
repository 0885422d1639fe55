"""Frequency locking f_n/f_p of a response to a periodic forcing.

The decision is made on the stroboscopic samples s_k = x(t_0 + k/f_p) (the series seen
once per forcing period): a response locked to p/q with q forcing periods per motion
period repeats every q samples (taken at 8 phases of the period, so that no single
unlucky phase decides). It is period 1 when the samples barely move
(std s < tol · std x); otherwise the smallest q <= Q whose mismatch
rms(s_{k+q} − s_k) / (√2 · std s) is below the tolerance gives the period, and the
spectrum gives p from its lowest significant line, at p f_p/q. The mismatch is 0 for
an exact repeat and about 1 for samples that are unrelated, and it is measured against
the samples' own spread, so that a weak slow modulation of a strong forced oscillation
(the paper's quasi-periodic case) is judged by the modulation, not by the carrier. With no such q the response is "irrational" in the only sense a finite run
allows (no p/q with q <= Q within tolerance), and is called quasi-periodic when its
spectrum is made of discrete lines, its dominant frequency is the same in both halves of
the run, and the return map of its maxima is a closed loop; aperiodic otherwise.

Labels of the paper's regime map (its last figure): 0 aperiodic (or no measurable
oscillation), 1 f_n = f_p, 2 f_n = f_p/2, 3 f_n = f_p/4, 4 quasi-periodic. The paper has
no label for 1/8 and other p/q; they get label 5 here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .return_map import ReturnMap, return_map
from .spectra import line_fraction, peaks, spectrum

KINDS = ("1", "1/2", "1/4", "1/8", "p/q", "quasi-periodic", "aperiodic", "none")
PAPER_LABELS = {"none": 0, "aperiodic": 0, "1": 1, "1/2": 2, "1/4": 3, "quasi-periodic": 4, "1/8": 5, "p/q": 5}
STROBE_PHASES = 8  # stroboscopic samples per forcing period (see strobe_errors)
LABEL_NAMES = {0: "0 aperiodic", 1: "1  f_n = f_p", 2: "2  f_n = f_p/2", 3: "3  f_n = f_p/4",
               4: "4  quasi-periodic", 5: "5  other p/q (incl. 1/8)"}


@dataclass(frozen=True)
class LockingParams:
    """Tolerances of the locking classifier (fixed a priori, never fitted to a case).

    Args:
        max_q: the largest period, in forcing periods, that counts as locked (Q).
        strobe_tol: largest normalised stroboscopic mismatch of a locked response.
        min_periods: a period q is tested only if the window holds this many repeats of it.
        line_rel_height: a spectral line counts for p if it reaches this fraction of the
            highest line.
        min_line_fraction: quasi-periodic needs at least this share of the spectral power
            in discrete lines.
        max_ratio_drift: quasi-periodic needs the dominant frequencies of the two halves
            of the window to agree within this many bins (of a half's resolution).
        min_amplitude: below this standard deviation there is no oscillation to classify.
    """

    max_q: int = 16
    strobe_tol: float = 0.05
    min_periods: int = 3
    line_rel_height: float = 0.1
    min_line_fraction: float = 0.9
    max_ratio_drift: float = 1.0
    min_amplitude: float = 1e-6

    def __post_init__(self):
        if not (isinstance(self.max_q, int) and 1 <= self.max_q <= 64):
            raise ValueError(f"max_q={self.max_q!r} must be an integer in 1..64 (the paper's finest is 8; default 16)")
        if not (0 < self.strobe_tol < 1):
            raise ValueError(f"strobe_tol={self.strobe_tol!r} must lie in (0, 1), e.g. 0.05")
        if not (isinstance(self.min_periods, int) and self.min_periods >= 2):
            raise ValueError(f"min_periods={self.min_periods!r} must be an integer >= 2")
        if not (0 < self.line_rel_height < 1):
            raise ValueError(f"line_rel_height={self.line_rel_height!r} must lie in (0, 1), e.g. 0.1")
        if not (0 < self.min_line_fraction < 1):
            raise ValueError(f"min_line_fraction={self.min_line_fraction!r} must lie in (0, 1), e.g. 0.9")
        if not (self.max_ratio_drift > 0):
            raise ValueError(f"max_ratio_drift={self.max_ratio_drift!r} must be > 0 (bins), e.g. 1")
        if not (self.min_amplitude >= 0):
            raise ValueError(f"min_amplitude={self.min_amplitude!r} must be >= 0")


@dataclass(frozen=True, eq=False)
class Locking:
    """What the classifier found.

    Attributes:
        kind: one of ``KINDS``.
        p, q: the locking ratio f_n/f_p = p/q of a locked response (else None).
        f_n: the response frequency: p f_p/q when locked, else the dominant spectral peak.
        f_p: the forcing frequency.
        confidence: in [0, 1]; how far the deciding measures are from their thresholds.
        strobe_error: normalised stroboscopic mismatch for q = 1..len (NaN where untested).
        line_fraction: share of spectral power in discrete lines.
        ratio_drift: |f_peak(first half) − f_peak(second half)| in half-window bins.
        loop: the return map of successive maxima (computed when not locked).
        reason: one sentence on the decision.
    """

    kind: str
    p: int | None
    q: int | None
    f_n: float
    f_p: float
    confidence: float
    strobe_error: np.ndarray
    line_fraction: float
    ratio_drift: float
    loop: ReturnMap | None = field(default=None, repr=False)
    reason: str = ""

    @property
    def ratio(self) -> float:
        """f_n / f_p."""
        return self.f_n / self.f_p

    @property
    def label(self) -> int:
        """The paper's regime-map label (0–4; 5 for the p/q it has no label for)."""
        return PAPER_LABELS[self.kind]

    @property
    def name(self) -> str:
        """``"p/q"`` spelled out for a locked response, else the kind."""
        if self.p is None:
            return self.kind
        return "1" if self.q == 1 else f"{self.p}/{self.q}"


def stroboscopic(x, dt: float, f_p: float, t0: float = 0.0, phases: int = 1) -> np.ndarray:
    """Samples of ``x`` (sampled every ``dt`` from time ``t0``) once per forcing period
    1/f_p, by linear interpolation: (K,) for one phase, else (K, phases) at ``phases``
    evenly spaced offsets within the period."""
    x = np.asarray(x, dtype=float)
    t = t0 + dt * np.arange(x.size)
    period = 1.0 / f_p
    ts = np.arange(t[0], t[-1] - period * (phases - 1) / phases, period)
    s = np.interp(ts[:, None] + period * np.arange(phases) / phases, t, x)
    return s[:, 0] if phases == 1 else s


def strobe_errors(s, scale: float, max_q: int, min_periods: int, tol: float) -> np.ndarray:
    """Normalised mismatch for q = 1..max_q of stroboscopic samples ``s`` (K, phases)
    (NaN where they hold fewer than ``min_periods`` repeats of q): for q = 1 the samples'
    spread about their per-phase means over ``scale`` (the signal's std) when that is
    below ``tol``, else rms(s_{k+q} − s_k)/(√2 · spread). Several phases are used because
    at a single phase a sub-harmonic can cross the same value every period (sin(π f_p t)
    sampled at t = k/f_p is always 0) and pass for period 1."""
    s = np.asarray(s, dtype=float).reshape(len(s), -1)
    err = np.full(max_q, np.nan)
    spread = float(np.sqrt(np.mean(s.var(axis=0))))
    if spread < tol * scale:
        err[0] = spread / scale
        return err
    for q in range(1, max_q + 1):
        if len(s) < (min_periods + 1) * q:
            break
        d = s[q:] - s[:-q]
        err[q - 1] = np.sqrt(np.mean(d * d)) / (math.sqrt(2.0) * spread)
    return err


def _kind_of(p: int, q: int) -> str:
    if q == 1:
        return "1"
    if p == 1 and q in (2, 4, 8):
        return f"1/{q}"
    return "p/q"


def classify_locking(x, dt: float, f_p: float, *, t0: float = 0.0, transient: float = 0.0,
                     params: LockingParams = LockingParams()) -> Locking:
    """Classify the response ``x`` (a 1-D series sampled every ``dt`` from time ``t0``,
    e.g. the radius of an outer mass) to forcing of frequency ``f_p``. The first
    ``transient`` time units are discarded."""
    if not (np.isfinite(f_p) and f_p > 0):
        raise ValueError(f"f_p={f_p!r} must be the positive forcing frequency (cycles per unit time)")
    if not (np.isfinite(transient) and transient >= 0):
        raise ValueError(f"transient={transient!r} must be a time >= 0 to discard")
    if not isinstance(params, LockingParams):
        raise ValueError(f"params={params!r} must be a LockingParams(...)")
    x = np.asarray(x, dtype=float)
    skip = int(math.ceil(transient / dt))
    if x.ndim != 1 or x.size - skip < 16:
        raise ValueError(f"{x.size} samples with {skip} discarded as transient leave too few; "
                         "give a longer series or a shorter transient")
    x = x[skip:]
    t0 = t0 + skip * dt
    spec = spectrum(x, dt)
    lf = line_fraction(spec)
    nan_q = np.full(params.max_q, np.nan)
    scale = float(x.std())
    if scale <= params.min_amplitude:
        return Locking("none", None, None, float("nan"), f_p, 1.0, nan_q, lf, float("nan"),
                       reason=f"std {scale:.2e} <= min_amplitude: no oscillation")
    if 1.0 / f_p < 2 * dt:
        raise ValueError(f"dt={dt} does not resolve the forcing period 1/f_p={1 / f_p}; sample at least twice per period")

    err = strobe_errors(stroboscopic(x, dt, f_p, t0, phases=STROBE_PHASES), scale, params.max_q, params.min_periods, params.strobe_tol)
    below = np.flatnonzero(err < params.strobe_tol)
    if below.size:
        q = int(below[0]) + 1
        # p from the lowest significant line; the lines of a period-q motion sit at
        # multiples of f_p/q, so anything below half a step is slow drift, not the motion
        lines = peaks(spec, fmin=0.5 * f_p / q, count=64, rel_height=params.line_rel_height)
        f_low = min(f for f, _ in lines) if lines else f_p / q
        # p/q is kept unreduced: p sharing a factor with q (say 2/4) says that the lines
        # at f_p/q itself are weak although the motion repeats only every q periods
        p = max(1, int(round(f_low * q / f_p)))
        conf = float(np.clip(1.0 - err[q - 1] / params.strobe_tol, 0.0, 1.0))
        return Locking(_kind_of(p, q), p, q, p * f_p / q, f_p, conf, err, lf, float("nan"),
                       reason=f"stroboscopic samples repeat every {q} forcing period(s) "
                              f"(mismatch {err[q - 1]:.3f} < {params.strobe_tol})")

    # not locked: a line spectrum with a stable ratio and a closed return map is a torus
    top = peaks(spec, fmin=spec.resolution, count=1)
    f_peak = top[0][0] if top else float("nan")
    half = x.size // 2
    f1 = peaks(spectrum(x[:half], dt), fmin=2.0 / (half * dt), count=1)
    f2 = peaks(spectrum(x[half:], dt), fmin=2.0 / (half * dt), count=1)
    drift = abs(f1[0][0] - f2[0][0]) * half * dt if (f1 and f2) else float("inf")
    loop = return_map(x)
    lines_ok = lf >= params.min_line_fraction
    stable = drift <= params.max_ratio_drift
    best = float(np.nanmin(err)) if np.any(np.isfinite(err)) else float("nan")
    tested = int(np.sum(np.isfinite(err)))
    if lines_ok and stable and loop.closed:
        conf = float(min((lf - params.min_line_fraction) / (1 - params.min_line_fraction),
                         1.0 - loop.roughness / 0.2, 1.0 - drift / params.max_ratio_drift))
        return Locking("quasi-periodic", None, None, f_peak, f_p, max(0.0, conf), err, lf, drift, loop,
                       reason=f"no p/q with q <= {tested} within tolerance (best mismatch {best:.3f}); "
                              f"line spectrum ({lf:.2f}), stable peak (drift {drift:.2f} bins), closed return map")
    failed = [w for w, ok in (("line spectrum", lines_ok), ("stable peak", stable), ("closed return map", loop.closed)) if not ok]
    conf = float(np.clip(1.0 - lf, 0.0, 1.0)) if not lines_ok else 0.5 * (len(failed) / 3)
    return Locking("aperiodic", None, None, f_peak, f_p, conf, err, lf, drift, loop,
                   reason=f"no p/q with q <= {tested} within tolerance (best mismatch {best:.3f}); "
                          f"lacks {', '.join(failed)}")
