"""The Network: start positions, edges, rest lengths and layers, built from a NetworkSpec."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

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
        triangles: (T, 3) the elements whose turning over means the network folded
            (see the property).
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

    @cached_property
    def layer_slices(self) -> tuple[slice, ...]:
        """The masses of each layer, a slice of the mass index (made once: every env step reads them)."""
        off = ring_offsets(self.layers)
        return tuple(slice(int(o), int(o) + n) for o, n in zip(off, self.layers))

    @property
    def fixed(self) -> np.ndarray:
        """(N,) bool: the centre mass is held at the origin."""
        m = np.zeros(self.n_masses, dtype=bool)
        m[0] = True
        return m

    @cached_property
    def triangles(self) -> np.ndarray:
        """The elements of the network, (T, 3) int64 mass indices, each ordered
        counter-clockwise at the lattice positions.

        A network folds when one of them turns over (its signed area changes sign).
        They are, first, the triangular faces of the network: every triangle of springs
        made of two neighbours in a ring (i, i + 1) and a mass of the next ring in or
        out that is linked to both. Triangles inside one ring (three ring masses joined
        by second-neighbour springs) overlap these faces and are not elements.
        Second, where a rule leaves a ring side (i, i + 1) with no face inside it (the
        ``sparse`` rule, custom edge lists), the sector (centre, i, i + 1) stands in:
        it turns over when the two masses pass each other as seen from the centre, so
        every ring keeps its angular order. For the triangulated 1-8-16-24 network
        these are its 72 faces and no sector.
        """
        layer = self.layer_of
        linked = {(int(i), int(j)) for i, j in self.edges} | {(int(j), int(i)) for i, j in self.edges}
        neighbours: dict[int, set[int]] = {}
        for i, j in linked:
            neighbours.setdefault(i, set()).add(j)
        x = self.positions
        elements = []
        for sl, n in zip(self.layer_slices[1:], self.layers[1:]):
            for m in range(n):
                i, j = sl.start + m, sl.start + (m + 1) % n
                if (i, j) not in linked:
                    thirds = []
                else:
                    common = neighbours[i] & neighbours[j]
                    thirds = sorted(c for c in common if abs(int(layer[c]) - int(layer[i])) == 1)
                for c in thirds:
                    elements.append((i, j, c))
                if not any(layer[c] < layer[i] for c in thirds):
                    elements.append((0, i, j))
        tri = np.array(elements, dtype=np.int64).reshape(-1, 3)
        a, b, c = (x[tri[:, k]] for k in range(3))
        area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        # Clockwise at the start: swap two corners, so that every element starts positive.
        tri[area2 < 0] = tri[area2 < 0][:, [0, 2, 1]]
        tri = tri[np.abs(area2) > 1e-12]
        tri.setflags(write=False)
        return tri

    def layer_radii(self, positions: np.ndarray) -> np.ndarray:
        """Mean distance from the origin of each layer: (..., n_layers)."""
        r = np.linalg.norm(np.asarray(positions), axis=-1)
        return np.stack([r[..., s].mean(axis=-1) for s in self.layer_slices], axis=-1)
