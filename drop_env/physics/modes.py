"""The polygon modes of a ring: the Fourier coefficients of its masses' radial deviation
over their actual angles. The observables' polygon modes and the kernel's ring reading
(its numpy reference; the numba kernel computes the same products) are made here."""
from __future__ import annotations

import numpy as np


def ring_coefficients(p: np.ndarray, reference) -> tuple[np.ndarray, np.ndarray]:
    """c_k = (1/n) Σ_i (r_i − ref_i) e^{−ikθ_i}, k = 1 .. n // 2, of a ring's masses ``p``
    (..., n, 2) about ``reference`` radii (broadcast against (..., n)); returns c (..., K)
    and the radii r (..., n)."""
    r = np.hypot(p[..., 0], p[..., 1])
    dev = r - reference
    n = p.shape[-2]
    # e^{-ikθ} as powers of the unit phasor (x - iy)/r: products instead of complex
    # exponentials, which made this the costliest part of an env step, and all of them
    # in one cumulative product (one call, not one per lobe count).
    phasor = (p[..., 0] - 1j * p[..., 1]) / np.where(r > 0, r, 1.0)
    powers = np.cumprod(np.broadcast_to(phasor[..., None], phasor.shape + (n // 2,)), axis=-1)
    return (dev[..., None, :] @ powers)[..., 0, :] / n, r


def lobe_amplitudes(c: np.ndarray, n: int) -> np.ndarray:
    """A_k = 2 |c_k| of a ring of n masses, |c_k| at the Nyquist count n/2 (it has no
    conjugate partner)."""
    amp = 2.0 * np.abs(c)
    if n % 2 == 0:
        amp[..., -1] *= 0.5
    return amp
