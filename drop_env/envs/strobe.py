"""A ring buffer of stroboscopic samples, one per forcing period, for B members at once.

A stroboscopic sample is the state of a signal x (a vector per member) at the instants
the forcing phase φ passes 0 (mod 2π), where the force a′ sin φ crosses zero rising. It
is interpolated linearly between the two recorded samples around the phase wrap, so its
timing error is second order in the sample spacing.
"""
from __future__ import annotations

import numpy as np


class StrobeBuffer:
    """The last ``capacity`` stroboscopic samples of a width-``width`` signal per member."""

    def __init__(self, batch: int, capacity: int, width: int):
        self.capacity = capacity
        self.values = np.zeros((batch, capacity, width))
        self.count = np.zeros(batch, np.int64)  # strobes written since the member's reset
        self.last_phase = np.zeros(batch)
        self.last_x = np.zeros((batch, width))

    def reset(self, index: np.ndarray, phase: np.ndarray, x: np.ndarray) -> None:
        """Empty the buffers of members ``index``, whose run starts at ``phase``, ``x``."""
        self.count[index] = 0
        self.values[index] = 0.0
        self.last_phase[index] = phase
        self.last_x[index] = x

    def push(self, phases: np.ndarray, xs: np.ndarray) -> None:
        """Add the strobes found in T new samples: phases (B, T), xs (B, T, width)."""
        ph = np.concatenate([self.last_phase[:, None], phases], axis=1)
        x = np.concatenate([self.last_x[:, None], xs], axis=1)
        wrap = ph[:, 1:] < ph[:, :-1]  # φ kept in [0, 2π): it drops where it passes 2π
        b, t = np.nonzero(wrap)  # row-major: grouped by member, in time order
        if len(b):
            p0, p1 = ph[b, t], ph[b, t + 1]
            w = (2 * np.pi - p0) / (p1 + 2 * np.pi - p0)
            strobes = x[b, t] + w[:, None] * (x[b, t + 1] - x[b, t])
            new = np.bincount(b, minlength=len(self.count))
            rank = np.arange(len(b)) - (np.cumsum(new) - new)[b]
            self.values[b, (self.count[b] + rank) % self.capacity] = strobes
            self.count += new
        self.last_phase = phases[:, -1].copy()
        self.last_x = xs[:, -1].copy()

    def chronological(self) -> tuple[np.ndarray, np.ndarray]:
        """The buffer oldest first, (B, capacity, width), and which entries hold a strobe."""
        age = self.count[:, None] - self.capacity + np.arange(self.capacity)
        rows = np.arange(len(self.count))[:, None]
        return self.values[rows, age % self.capacity], age >= 0
