"""A ring buffer of stroboscopic samples, one per forcing period, for B members at once.

A stroboscopic sample is the state of a signal x (a vector per member) at the instants
the forcing phase φ passes 0 (mod 2π), where the force a′ sin φ crosses zero rising. The
kernel's ring reading makes them (:mod:`drop_env.kernel.reading`: interpolated linearly
between the two samples around the phase wrap, so the timing error is second order in
the sample spacing); the buffer keeps the last ``capacity`` of them.
"""
from __future__ import annotations

import numpy as np


class StrobeBuffer:
    """The last ``capacity`` stroboscopic samples of a width-``width`` signal per member."""

    def __init__(self, batch: int, capacity: int, width: int):
        self.capacity = capacity
        self.values = np.zeros((batch, capacity, width))
        self.count = np.zeros(batch, np.int64)  # strobes written since the member's reset

    def reset(self, index: np.ndarray) -> None:
        """Empty the buffers of members ``index``."""
        self.count[index] = 0
        self.values[index] = 0.0

    def push(self, strobes: np.ndarray, n_new: np.ndarray) -> None:
        """Add the first ``n_new[b]`` of ``strobes`` (B, S, width), oldest first, to member b's buffer."""
        b, rank = np.nonzero(np.arange(strobes.shape[1])[None, :] < n_new[:, None])  # grouped by member, in order
        if len(b):
            self.values[b, (self.count[b] + rank) % self.capacity] = strobes[b, rank]
            self.count += n_new

    def chronological(self) -> tuple[np.ndarray, np.ndarray]:
        """The buffer oldest first, (B, capacity, width), and which entries hold a strobe."""
        age = self.count[:, None] - self.capacity + np.arange(self.capacity)
        rows = np.arange(len(self.count))[:, None]
        return self.values[rows, age % self.capacity], age >= 0
