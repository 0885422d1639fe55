"""The locking task: reward a response that repeats every q forcing periods, and not sooner.

The signal is the radius of every mass of one ring, x(t) ∈ R^n. Its stroboscopic samples
x_k (one per forcing period, :mod:`drop_env.envs.strobe`) over the last K periods define

    e_j² = mean over pairs (k, k+j) in the window of mean_i (x_{k+j,i} − x_{k,i})²
    s²   = running mean over about the last K periods of the control intervals' values
           of mean_t mean_i (x_i(t) − x̄_i)², x̄ the mean of the window's strobes and t
           the recorded samples of the interval: the size of the oscillation (one
           interval may hold less than a period, so it is averaged)
    m_j  = exp(−e_j² / (tol² (s² + floor²)))        match at lag j, in (0, 1]
    g    = s² / (s² + floor²)                        response gate: no oscillation, no lock
    score_q = g · m_q · Π_{p prime, p | q} (1 − m_{q/p})

so score_q is near 1 exactly when x_{k+q} ≈ x_k while x_{k+q/p} differs for every maximal
proper divisor q/p (a response with a period d dividing q/p repeats at q/p too, so these
are all the divisors that need checking). A lag without a pair in the window has m_j = 0.
The measured ratio is the smallest lag j with m_j >= 1/2 (0: none, no locking seen).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..observables import radii
from ..network.network import Network
from ..checks import integer, real
from .checks import ring_index, success_threshold
from ..kernel.reading import RingReading
from .interval import phase_parts
from .polygon_task import observes_interval, success
from .strobe import StrobeBuffer

CANDIDATE_RATIOS = (1, 2, 4, 8)


def _prime_factors(q: int) -> list[int]:
    out, p = [], 2
    while p * p <= q:
        if q % p == 0:
            out.append(p)
            while q % p == 0:
                q //= p
        p += 1
    return out + ([q] if q > 1 else [])


@dataclass(frozen=True)
class LockingTask:
    """Make the drop respond at f_p / q.

    Args:
        target_ratio: q, the number of forcing periods after which the response repeats
            (the paper finds 1, 2, 4 and 8).
        lock_periods: K, the forcing periods the reward looks back over (> q).
        lock_tolerance: tol, how close strobes must be, as a fraction of the oscillation size.
        response_floor: floor, an oscillation (rms, rest lengths) well below it earns nothing.
        layer: the ring whose mass radii are the signal (1 = innermost, -1 = outermost).
        success_threshold: with a number, ``info["is_success"]`` says whether the lock
            score of the target reached it (None: no ``is_success``, as in v0).
    """

    target_ratio: int = 1
    lock_periods: int = 16
    lock_tolerance: float = 0.1
    response_floor: float = 0.01
    layer: int = -1
    success_threshold: float | None = None

    default_sample_every = 10  # substeps between reward samples unless sample_every is given

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("target_ratio", integer("target_ratio", self.target_ratio, low=1,
                                    hint=f"e.g. 2 (one of {CANDIDATE_RATIOS})"))
        put("lock_periods", integer("lock_periods", self.lock_periods, low=self.target_ratio + 1,
                                    hint=f"more than target_ratio={self.target_ratio}, e.g. 16, so that "
                                         "the window holds a pair of strobes q periods apart"))
        for name in ("lock_tolerance", "response_floor"):
            put(name, real(name, getattr(self, name), low=0.0, low_open=True,
                           hint=f"a positive number (default {getattr(LockingTask, name)})"))
        put("layer", ring_index(self.layer))
        put("success_threshold", success_threshold(self.success_threshold))

    def bind(self, network: Network, equilibrium: np.ndarray, config) -> "_LockingRun":
        """The task for ``network`` run under ``config`` (an EnvConfig)."""
        ring = self.layer if self.layer > 0 else len(network.layers) + self.layer
        if not 1 <= ring < len(network.layers):
            raise ValueError(f"layer={self.layer} is not a ring of layers={network.layers}")
        # the strobe buffer must hold all strobes one interval can bring
        max_strobes_per_step = math.ceil(config.n_substeps * config.dt * config.f_range[1]) + 1
        if max_strobes_per_step > self.lock_periods:
            raise ValueError(f"a control interval can hold {max_strobes_per_step} forcing periods, more than "
                             f"lock_periods={self.lock_periods}; raise lock_periods or shorten control_interval")
        reference = radii(equilibrium)[network.layer_slices[ring]]
        return _LockingRun(self, network.layer_slices[ring], network, ring, reference, observes_interval(config))


class _LockingRun:
    """The task bound to a network: the strobe buffers of B members and their scores,
    from the kernel's ring ``reading`` of each interval (:mod:`drop_env.kernel.reading`:
    the interval's strobes and the sums of the ring's radial deviations).

    With ``interval`` (``obs_mode="interval"``) it keeps what the last interval measured
    for the observation: the lock score of every ratio it knows (``ratios``), then the
    in-phase and the quadrature parts of the ring's lobe powers against the forcing
    (:mod:`.interval`), zero after a reset."""

    score_name = "lock_score"

    def __init__(self, task: LockingTask, ring: slice, network: Network, ring_number: int, reference: np.ndarray,
                 interval: bool = False):
        self.task, self.ring = task, ring
        self.reference = reference
        # the lobe powers only for the observation's phase parts
        self.reading = RingReading(network, ring_number, reference, strobes=True, modes=interval)
        self.observes_interval = interval
        self.buffer: StrobeBuffer | None = None
        self.s2 = self.n_eval = None
        self.measured = None
        self.ratios = tuple(q for q in CANDIDATE_RATIOS if q < task.lock_periods)
        if task.target_ratio not in self.ratios:
            self.ratios = tuple(sorted(self.ratios + (task.target_ratio,)))

    @property
    def info_names(self) -> tuple[str, ...]:
        """The keys of the info :meth:`evaluate` returns."""
        return ("measured_ratio", "lock_scores", "oscillation", "strobes") + (
            ("is_success",) if self.task.success_threshold is not None else ())

    @property
    def interval_size(self) -> int:
        return len(self.ratios) + 2 * ((self.ring.stop - self.ring.start) // 2)

    def interval_features(self, index) -> np.ndarray:
        return self.measured[index]

    def reset(self, batch: int, index: np.ndarray, state, rngs=None) -> None:
        width = self.ring.stop - self.ring.start
        if self.buffer is None or len(self.buffer.count) != batch:
            self.buffer = StrobeBuffer(batch, self.task.lock_periods, width)
            self.s2, self.n_eval = np.zeros(batch), np.zeros(batch, np.int64)
            if self.observes_interval:
                self.measured = np.zeros((batch, self.interval_size))
        self.s2[index], self.n_eval[index] = 0.0, 0
        if self.observes_interval:
            self.measured[index] = 0.0
        self.buffer.reset(index)

    def evaluate(self, sums: dict, n_samples: int, periods: np.ndarray,
                 alive: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
        """Score the interval from its ring reading ``sums`` over ``n_samples`` samples;
        ``periods`` (B,) is how many forcing periods the interval lasted (f′ times its
        length)."""
        t = self.task
        self.buffer.push(sums["strobes"], sums["n_strobes"])
        X, valid = self.buffer.chronological()
        n_strobes = valid.sum(axis=1)
        centre = np.sum(X * valid[..., None], axis=1) / np.maximum(n_strobes, 1)[:, None]
        # mean_t mean_i (x_i(t) − x̄_i)² from the sums of the deviations d = x − x_ref:
        # x − x̄ = d − u with u = x̄ − x_ref
        u = centre - self.reference
        T = n_samples
        spread = np.mean(sums["dev_sq"] / T - 2.0 * u * sums["dev_sum"] / T + u * u, axis=1)
        s2_now = np.where(n_strobes > 0, spread, 0.0)
        # a running mean at first, then an exponential one over ~K forcing periods of intervals
        self.n_eval += 1
        horizon = np.maximum(1.0, t.lock_periods / np.maximum(periods, 1e-12))
        self.s2 += (s2_now - self.s2) / np.minimum(self.n_eval, horizon)
        s2 = self.s2
        scale2 = t.lock_tolerance**2 * (s2 + t.response_floor**2)
        K = t.lock_periods
        match = np.zeros((len(X), K))  # match[:, j] for lag j; column 0 unused
        for j in range(1, K):
            pairs = valid[:, :-j]
            n_pairs = pairs.sum(axis=1)
            e2 = np.sum(np.mean((X[:, j:] - X[:, :-j]) ** 2, axis=-1) * pairs, axis=1) / np.maximum(n_pairs, 1)
            match[:, j] = np.where(n_pairs > 0, np.exp(-e2 / scale2), 0.0)
        gate = s2 / (s2 + t.response_floor**2)
        scores = np.stack([self._score(match, q) for q in self.ratios], axis=-1) * gate[:, None]
        locked = match[:, 1:] >= 0.5
        info = {
            "measured_ratio": np.where(locked.any(axis=1), np.argmax(locked, axis=1) + 1, 0),
            "lock_scores": scores,
            "oscillation": np.sqrt(s2),
            "strobes": n_strobes,
        }
        score = scores[:, self.ratios.index(t.target_ratio)]
        if t.success_threshold is not None:
            info["is_success"] = success(score, t.success_threshold, alive)
        if self.observes_interval:
            parts = phase_parts(sums, n_samples, t.response_floor)
            kept = np.concatenate([scores, parts.reshape(len(scores), -1)], axis=1)
            self.measured = kept if alive is None else np.where(alive[:, None], kept, 0.0)
        return score, info

    @staticmethod
    def _score(match: np.ndarray, q: int) -> np.ndarray:
        score = match[:, q].copy()
        for p in _prime_factors(q):
            score *= 1.0 - match[:, q // p]
        return score
