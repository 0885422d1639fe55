"""The polygon task: reward the share of a ring's deformation in a target lobe count."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..observables import polygon_modes, radii
from ..network.network import Network
from ..checks import integer, real
from .checks import ring_index, success_threshold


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
        return _PolygonRun(self, network, ring, radii(equilibrium)[network.layer_slices[ring]])


def ring_lobes(network: Network, layer: int) -> tuple[int, int]:
    """The ring ``layer`` names (an index into ``network.layers``) and the most lobes it
    can show (half its masses)."""
    ring = layer if layer > 0 else len(network.layers) + layer
    if not 1 <= ring < len(network.layers):
        raise ValueError(f"layer={layer} is not a ring of layers={network.layers}")
    return ring, network.layers[ring] // 2


def success(score: np.ndarray, threshold: float, alive: np.ndarray | None) -> np.ndarray:
    """Members whose task score reached ``threshold`` (a blown-up member never has)."""
    ok = score >= threshold
    return ok if alive is None else ok & alive


class _PolygonRun:
    """The task bound to a network: evaluates a control interval for all B members."""

    score_name = "polygon_share"

    def __init__(self, task: PolygonTask, network: Network, ring: int, reference: np.ndarray):
        self.task, self.network, self.ring, self.reference = task, network, ring, reference

    def reset(self, batch: int, index: np.ndarray, state, rngs=None) -> None:
        """Nothing is carried over between intervals."""

    def evaluate(self, samples: np.ndarray, phases: np.ndarray, periods: np.ndarray,
                 alive: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
        """Share of lobe n in the deformation power of the T samples (B, T, N, 2) of the
        last interval: Σ_t A_n² / (Σ_t Σ_k A_k² + T·deform_floor²)."""
        amp = polygon_modes(samples, self.network, self.ring, reference=self.reference).amplitude
        power = np.sum(amp**2, axis=1)  # (B, K): over the interval's samples
        T = samples.shape[1]
        shares = power / (power.sum(axis=-1, keepdims=True) + T * self.task.deform_floor**2)
        info = {
            "dominant_lobes": np.argmax(power, axis=-1) + 1,
            "lobe_shares": shares,
            "deformation": np.sqrt(power.sum(axis=-1) / T),
        }
        score = shares[:, self.task.target_lobes - 1]
        if self.task.success_threshold is not None:
            info["is_success"] = success(score, self.task.success_threshold, alive)
        return score, info
