"""What a scene says about its network: a rule name and layer counts, or an edge list."""
from __future__ import annotations

import numbers
from dataclasses import dataclass

from .rules import RULES


def _index(value) -> bool:
    """An integer mass index (numpy integers too), not a bool or a float."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


@dataclass(frozen=True)
class NetworkSpec:
    """The network of a scene.

    Args:
        rule: a connectivity rule of :mod:`drop_env.network.rules` (``"triangulated"``,
            ``"sparse"``, ``"second-neighbours"``) or ``"custom"`` with ``edges``.
        layers: masses per layer from the centre out; the first layer is the single
            fixed centre mass, every other layer a ring of at least 3 masses.
        edges: for ``rule="custom"``: pairs of mass indices (numbered from the centre out,
            angle 0 first in each ring). Every spring has rest length 1.
    """

    rule: str = "triangulated"
    layers: tuple[int, ...] = (1, 8, 16, 24)
    edges: tuple[tuple[int, int], ...] | None = None

    def __post_init__(self):
        try:
            layers = tuple(self.layers)
        except TypeError:
            raise TypeError(f"layers={self.layers!r} must be a sequence of mass counts, e.g. (1, 8, 16, 24)") from None
        if not all(_index(n) for n in layers):
            raise TypeError(f"layers={layers} must hold integers, e.g. (1, 8, 16, 24)")
        layers = tuple(int(n) for n in layers)
        object.__setattr__(self, "layers", layers)
        if len(layers) < 2:
            raise ValueError(f"layers={layers} has fewer than 2 layers; give the centre and at least one ring, e.g. (1, 8)")
        if layers[0] != 1:
            raise ValueError(f"layers[0]={layers[0]}: the first layer is the fixed centre mass and must be 1")
        bad = [n for n in layers[1:] if n < 3]
        if bad:
            raise ValueError(f"layers={layers}: a ring needs at least 3 masses (got {bad[0]}); use e.g. (1, 8, 16, 24)")
        if self.rule == "custom":
            if self.edges is None or len(self.edges) == 0:
                raise ValueError("rule='custom' needs edges=((i, j), ...), a non-empty list of mass index pairs")
            n_mass = sum(layers)
            seen = set()
            for e in self.edges:
                if isinstance(e, (str, bytes)) or not hasattr(e, "__len__") or len(e) != 2:
                    raise ValueError(f"edge {e!r} is not a pair (i, j)")
                if not (_index(e[0]) and _index(e[1])):
                    raise TypeError(f"edge {e!r} must be a pair of integer mass indices, e.g. (0, 1)")
                i, j = int(e[0]), int(e[1])
                if not (0 <= i < n_mass and 0 <= j < n_mass):
                    raise ValueError(f"edge {e!r} names a mass outside 0..{n_mass - 1} (layers={layers})")
                if i == j:
                    raise ValueError(f"edge {e!r} joins a mass to itself; remove it")
                key = (min(i, j), max(i, j))
                if key in seen:
                    raise ValueError(f"edge {e!r} appears twice; give each spring once")
                seen.add(key)
            object.__setattr__(self, "edges", tuple((int(i), int(j)) for i, j in self.edges))
        elif self.rule in RULES:
            if self.edges is not None:
                raise ValueError(f"edges were given with rule={self.rule!r}; use rule='custom' for an edge list")
        else:
            raise ValueError(f"unknown connectivity rule {self.rule!r}; use one of {RULES + ('custom',)}")

    @property
    def n_masses(self) -> int:
        return sum(self.layers)
