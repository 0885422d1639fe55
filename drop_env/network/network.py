"""The Network: start positions, edges, rest lengths and layers, built from a NetworkSpec."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rules import build_edges, lattice_positions, ring_offsets
from .spec import NetworkSpec


@dataclass(frozen=True, eq=False)
class Network:
    """A spring-mass network (arrays are read-only).

    Attributes:
        spec: the spec it was built from.
        positions: (N, 2) start positions, layer k on the circle of radius k.
        edges: (E, 2) int64 mass index pairs, i < j.
        rest_lengths: (E,) rest length of each spring (1 throughout).
    """

    spec: NetworkSpec
    positions: np.ndarray
    edges: np.ndarray
    rest_lengths: np.ndarray

    @classmethod
    def from_spec(cls, spec: NetworkSpec) -> "Network":
        if spec.rule == "custom":
            edges = np.sort(np.asarray(spec.edges, dtype=np.int64), axis=1)
            edges = edges[np.lexsort((edges[:, 1], edges[:, 0]))]
        else:
            edges = build_edges(spec.rule, spec.layers)
        pos = lattice_positions(spec.layers)
        rest = np.ones(len(edges))
        for a in (pos, edges, rest):
            a.setflags(write=False)
        return cls(spec, pos, edges, rest)

    @property
    def layers(self) -> tuple[int, ...]:
        return self.spec.layers

    @property
    def n_masses(self) -> int:
        return self.spec.n_masses

    @property
    def n_springs(self) -> int:
        return len(self.edges)

    @property
    def layer_of(self) -> np.ndarray:
        """(N,) layer index of every mass (0 = centre)."""
        return np.repeat(np.arange(len(self.layers)), self.layers)

    @property
    def layer_slices(self) -> list[slice]:
        off = ring_offsets(self.layers)
        return [slice(int(o), int(o) + n) for o, n in zip(off, self.layers)]

    @property
    def fixed(self) -> np.ndarray:
        """(N,) bool: the centre mass is held at the origin."""
        m = np.zeros(self.n_masses, dtype=bool)
        m[0] = True
        return m

    def layer_radii(self, positions: np.ndarray) -> np.ndarray:
        """Mean distance from the origin of each layer: (..., n_layers)."""
        r = np.linalg.norm(np.asarray(positions), axis=-1)
        return np.stack([r[..., s].mean(axis=-1) for s in self.layer_slices], axis=-1)
