"""The polygon task: reward the share of a ring's deformation in a target lobe count."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..observables import radii
from ..network.network import Network
from ..checks import integer, real
from .checks import ring_index, success_threshold
from ..kernel.reading import RingReading
from .interval import polygon_reading


@dataclass(frozen=True)
class PolygonTask:
    """Hold the drop in an n-lobed polygon.

    Args:
        target_lobes: the lobe count n to reward, 1 .. (masses in the ring) // 2.
        layer: the ring whose shape counts (1 = innermost ring, -1 = outermost).
        deform_floor: a deformation (rms radial deviation from equilibrium, in rest
            lengths) well below this earns nothing, so a round drop is not rewarded for
            the share of its numerical noise.
        success_threshold: with a number, ``info["is_success"]`` says whether the share of
            the target reached it (None: no ``is_success``, as in v0).
    """

    target_lobes: int = 8
    layer: int = -1
    deform_floor: float = 0.01
    success_threshold: float | None = None

    default_sample_every = 50  # substeps between reward samples unless sample_every is given

    def __post_init__(self):
        object.__setattr__(self, "target_lobes", integer("target_lobes", self.target_lobes, low=1, hint="e.g. 4"))
        object.__setattr__(self, "layer", ring_index(self.layer))
        object.__setattr__(self, "deform_floor", real("deform_floor", self.deform_floor, low=0.0, low_open=True,
                                                      hint="a deformation in rest lengths, e.g. 0.01"))
        object.__setattr__(self, "success_threshold", success_threshold(self.success_threshold))

    def bind(self, network: Network, equilibrium: np.ndarray, config=None) -> "_PolygonRun":
        """The task for ``network``; deviations are measured from ``equilibrium``."""
        ring, n_lobes = ring_lobes(network, self.layer)
        if self.target_lobes > n_lobes:
            raise ValueError(f"target_lobes={self.target_lobes} exceeds {n_lobes}, the most lobes ring {ring} "
                             f"({network.layers[ring]} masses) can show")
        return _PolygonRun(self, network, ring, radii(equilibrium)[network.layer_slices[ring]],
                           observes_interval(config))


def ring_lobes(network: Network, layer: int) -> tuple[int, int]:
    """The ring ``layer`` names (an index into ``network.layers``) and the most lobes it
    can show (half its masses)."""
    ring = layer if layer > 0 else len(network.layers) + layer
    if not 1 <= ring < len(network.layers):
        raise ValueError(f"layer={layer} is not a ring of layers={network.layers}")
    return ring, network.layers[ring] // 2


def observes_interval(config) -> bool:
    """Whether the observation carries the last interval's measures (``obs_mode="interval"``)."""
    return config is not None and config.obs_mode == "interval"


def success(score: np.ndarray, threshold: float, alive: np.ndarray | None) -> np.ndarray:
    """Members whose task score reached ``threshold`` (a blown-up member never has)."""
    ok = score >= threshold
    return ok if alive is None else ok & alive


class _PolygonRun:
    """The task bound to a network: evaluates a control interval for all B members from
    the kernel's ring ``reading`` of it (:mod:`drop_env.kernel.reading`).

    With ``interval`` (``obs_mode="interval"``) it keeps what the last interval measured
    for the observation: every lobe count's share, then the in-phase and the quadrature
    parts of every lobe count's power against the forcing (:mod:`.interval`), 3K
    entries, zero after a reset."""

    score_name = "polygon_share"

    def __init__(self, task: PolygonTask, network: Network, ring: int, reference: np.ndarray,
                 interval: bool = False):
        self.task, self.network, self.ring, self.reference = task, network, ring, reference
        self.reading = RingReading(network, ring, reference)
        self.observes_interval = interval
        self.n_lobes = network.layers[ring] // 2
        self.measured = None

    @property
    def info_names(self) -> tuple[str, ...]:
        """The keys of the info :meth:`evaluate` returns."""
        return ("dominant_lobes", "lobe_shares", "deformation") + (
            ("is_success",) if self.task.success_threshold is not None else ())

    @property
    def interval_size(self) -> int:
        return 3 * self.n_lobes

    def interval_features(self, index) -> np.ndarray:
        return self.measured[index]

    def reset(self, batch: int, index: np.ndarray, state, rngs=None) -> None:
        """Nothing is carried over between intervals but the measures the observation shows."""
        if self.observes_interval:
            if self.measured is None or len(self.measured) != batch:
                self.measured = np.zeros((batch, self.interval_size))
            self.measured[index] = 0.0

    def measure(self, sums: dict, n_samples: int) -> dict:
        """The interval's polygon reading (:func:`.interval.polygon_reading`), with the
        phase parts when the observation shows them."""
        return polygon_reading(sums, n_samples, self.task.deform_floor, self.observes_interval)

    def keep(self, reading: dict, alive: np.ndarray | None) -> None:
        """Keep the reading the observation shows (a stopped member's is zero)."""
        if self.observes_interval:
            B = len(reading["shares"])
            kept = np.concatenate([reading["shares"], reading["phase_parts"].reshape(B, -1)], axis=1)
            self.measured = kept if alive is None else np.where(alive[:, None], kept, 0.0)

    def evaluate(self, sums: dict, n_samples: int, periods: np.ndarray,
                 alive: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
        """Share of lobe n in the deformation power of the interval's T = ``n_samples``
        samples, from the kernel's ring reading ``sums`` of them:
        Σ_t A_n² / (Σ_t Σ_k A_k² + T·deform_floor²)."""
        reading = self.measure(sums, n_samples)
        self.keep(reading, alive)
        power, shares = reading["power"], reading["shares"]
        info = {
            "dominant_lobes": np.argmax(power, axis=-1) + 1,
            "lobe_shares": shares,
            "deformation": np.sqrt(power.sum(axis=-1) / n_samples),
        }
        score = shares[:, self.task.target_lobes - 1]
        if self.task.success_threshold is not None:
            info["is_success"] = success(score, self.task.success_threshold, alive)
        return score, info
