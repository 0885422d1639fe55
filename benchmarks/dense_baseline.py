"""The baseline the kernel is measured against: eq. 7 in the paper's own notation.

A straightforward numpy transcription with the dense N×N adjacency matrix A, every
pair (i, j) computed and masked, RK4 with the phase 2π f′ t. It is correct (the
benchmark checks it against the reference kernel) and deliberately unclever: it is
what the paper's notation gives when typed in directly.
"""
from __future__ import annotations

import numpy as np


class DenseEq7:
    def __init__(self, network, damping: str = "axial", b: float = 1.0):
        n = network.n_masses
        self.A = np.zeros((n, n))
        self.A[network.edges[:, 0], network.edges[:, 1]] = 1.0
        self.A += self.A.T
        self.free = (~network.fixed).astype(float)[:, None]
        self.damping, self.b = damping, b

    def accel(self, x, v, t, a, f):
        dx = x[:, None, :] - x[None, :, :]  # x_i - x_j
        dist = np.sqrt((dx**2).sum(-1)) + np.eye(len(x))  # the diagonal is masked by A
        c_phi = dx / dist[..., None]  # unit vector from j to i
        force = -dist + 1.0 / dist**2  # eq. 7: -Δ + 1/Δ² (δ = 1)
        dv = v[:, None, :] - v[None, :, :]
        if self.damping == "axial":
            rate = (dv * c_phi).sum(-1)
            force = force - self.b * rate**3
        elif self.damping == "paper-eq7":
            force = force - self.b * np.sqrt((dv**2).sum(-1)) ** 3
        acc = (self.A[..., None] * force[..., None] * c_phi).sum(axis=1)
        r = np.sqrt((x**2).sum(-1, keepdims=True))
        c_theta = np.divide(x, r, out=np.zeros_like(x), where=r > 0)
        acc = acc + a * np.sin(2 * np.pi * f * t) * c_theta
        return acc * self.free

    def run(self, x, v, n_steps, h, a, f, t0=0.0):
        x, v = x.copy(), v.copy()
        t = t0
        for _ in range(n_steps):
            k1v, k1a = v, self.accel(x, v, t, a, f)
            k2v, k2a = v + 0.5 * h * k1a, self.accel(x + 0.5 * h * k1v, v + 0.5 * h * k1a, t + 0.5 * h, a, f)
            k3v, k3a = v + 0.5 * h * k2a, self.accel(x + 0.5 * h * k2v, v + 0.5 * h * k2a, t + 0.5 * h, a, f)
            k4v, k4a = v + h * k3a, self.accel(x + h * k3v, v + h * k3a, t + h, a, f)
            x = x + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            v = v + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
            t += h
        return x, v
