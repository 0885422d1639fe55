"""Observables of network states: radii, angles, layer radii, polygon modes, tangential
displacement. Positions are (..., N, 2) arrays (any leading axes: batch, time)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network.network import Network
from .physics.modes import lobe_amplitudes, ring_coefficients


def radii(positions) -> np.ndarray:
    """Distance of each mass from the origin: (..., N)."""
    p = np.asarray(positions)
    return np.hypot(p[..., 0], p[..., 1])


def angles(positions) -> np.ndarray:
    """Polar angle of each mass in (-π, π]: (..., N)."""
    p = np.asarray(positions)
    return np.arctan2(p[..., 1], p[..., 0])


def layer_mean_radius(positions, network: Network) -> np.ndarray:
    """Mean radius of each layer: (..., n_layers)."""
    return network.layer_radii(positions)


@dataclass(frozen=True, eq=False)
class PolygonModes:
    """Fourier modes of one layer's radial deviation, lobe counts 1..K (K = n_layer // 2).

    ``amplitude[..., k-1]`` and ``phase[..., k-1]`` belong to lobe count k: the deviation
    is Σ_k amplitude_k cos(k θ − phase_k)."""

    lobes: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray

    @property
    def dominant(self) -> np.ndarray:
        """Lobe count with the largest amplitude: (...)."""
        return self.lobes[np.argmax(self.amplitude, axis=-1)]

    def share(self, n: int) -> np.ndarray:
        """Fraction of the deformation (sum of squared amplitudes) in lobe count n."""
        power = self.amplitude**2
        total = power.sum(axis=-1)
        return np.divide(power[..., n - 1], total, out=np.zeros_like(total), where=total > 0)


def polygon_modes(positions, network: Network, layer: int, reference=None) -> PolygonModes:
    """Polygon modes of ``layer`` (1 = first ring). The radial deviation is taken from
    ``reference`` radii of the layer's masses ((n_layer,), e.g. of the equilibrium) or,
    by default, from the layer's instantaneous mean radius. Modes use each mass's actual
    angle, so they follow a rotating or sheared ring."""
    if not (1 <= layer < len(network.layers)):
        raise ValueError(f"layer={layer} must be a ring, 1..{len(network.layers) - 1}")
    sl = network.layer_slices[layer]
    p = np.asarray(positions)[..., sl, :]
    n = network.layers[layer]
    if reference is None:  # the layer's instantaneous mean radius
        reference = radii(p).mean(axis=-1, keepdims=True)
    c, _ = ring_coefficients(p, np.asarray(reference))
    lobes = np.arange(1, n // 2 + 1)
    amp = lobe_amplitudes(c, n)
    return PolygonModes(lobes, amp, -np.angle(c))


def tangential_displacement(positions, reference) -> np.ndarray:
    """Signed arc displacement of each mass from its reference angle, r_ref Δθ: (..., N)."""
    dtheta = np.angle(np.exp(1j * (angles(positions) - angles(reference))))
    return radii(reference) * dtheta
