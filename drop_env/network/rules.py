"""Connectivity rules: layer counts in, an edge list out.

The paper's network figure is lost, so the connectivity is a reading, not a fact.
Each rule here is one reading, named so a scene can ask for it:

``triangulated`` (default)
    Spokes from the centre to the first ring, a cycle in every ring, and between two
    neighbouring rings the triangulation that walks both rings in angular order and
    always adds the shorter of the two possible diagonals. For 1-8-16-24 this gives
    8 + 48 + 24 + 40 = 120 springs, 8-fold and mirror symmetric, whose only zero mode
    is the rigid rotation.
``sparse``
    Spokes, ring cycles, and one link from every outer mass to the inner mass nearest
    in angle (ties to the lower angle): 8 + 48 + 16 + 24 = 96 springs for 1-8-16-24.
``second-neighbours``
    ``triangulated`` plus, in every ring of at least five masses, a spring from each
    mass to its second neighbour in the ring (the paper's Appendix B).
"""
from __future__ import annotations

import numpy as np

RULES = ("triangulated", "sparse", "second-neighbours")


def ring_offsets(layers: tuple[int, ...]) -> np.ndarray:
    """Index of the first mass of each layer (masses numbered from the centre out)."""
    return np.concatenate([[0], np.cumsum(layers)[:-1]]).astype(np.int64)


def lattice_positions(layers: tuple[int, ...]) -> np.ndarray:
    """Layer k on the circle of radius k, evenly spaced, angle 0 first: (N, 2)."""
    pts = []
    for k, n in enumerate(layers):
        ang = 2.0 * np.pi * np.arange(n) / n
        pts.append(np.stack([k * np.cos(ang), k * np.sin(ang)], axis=1))
    return np.concatenate(pts, axis=0)


def _spokes(n_outer: int, o_out: int) -> list[tuple[int, int]]:
    return [(0, o_out + m) for m in range(n_outer)]


def _cycle(n: int, off: int, hop: int = 1) -> list[tuple[int, int]]:
    return [(off + m, off + (m + hop) % n) for m in range(n)]


def _zipper(n_in: int, o_in: int, r_in: float, n_out: int, o_out: int, r_out: float):
    """Triangulate the strip between two rings by the shorter-diagonal rule."""

    def point(m, n, r):
        a = 2.0 * np.pi * (m % n) / n
        return np.array([r * np.cos(a), r * np.sin(a)])

    edges = [(o_in, o_out)]
    i = k = 0
    while i < n_in or k < n_out:
        if i == n_in:
            k += 1
        elif k == n_out:
            i += 1
        else:
            via_in = np.linalg.norm(point(i + 1, n_in, r_in) - point(k, n_out, r_out))
            via_out = np.linalg.norm(point(i, n_in, r_in) - point(k + 1, n_out, r_out))
            # Round so that mirror-image candidates compare equal; ties go inward,
            # which keeps the mirror symmetry of the ring pair.
            if round(via_in, 12) <= round(via_out, 12):
                i += 1
            else:
                k += 1
        if i == n_in and k == n_out:
            break
        edges.append((o_in + i % n_in, o_out + k % n_out))
    return edges


def _nearest_inner(n_in: int, o_in: int, n_out: int, o_out: int):
    edges = []
    for m in range(n_out):
        # Angle of outer mass m in units of the inner spacing; ties go to the lower angle.
        pos = m * n_in / n_out
        nearest = int(np.ceil(pos - 0.5 - 1e-12)) % n_in
        edges.append((o_in + nearest, o_out + m))
    return edges


def build_edges(rule: str, layers: tuple[int, ...]) -> np.ndarray:
    """Edge list (E, 2) of int64, i < j, sorted, for a named rule."""
    if rule not in RULES:
        raise ValueError(
            f"unknown connectivity rule {rule!r}; use one of {RULES} or pass edges=... "
            "with rule='custom'"
        )
    off = ring_offsets(layers)
    edges: list[tuple[int, int]] = _spokes(layers[1], off[1])
    for k in range(1, len(layers)):
        edges += _cycle(layers[k], off[k])
        if rule == "second-neighbours" and layers[k] >= 5:
            edges += _cycle(layers[k], off[k], hop=2)
    for k in range(1, len(layers) - 1):
        if rule == "sparse":
            edges += _nearest_inner(layers[k], off[k], layers[k + 1], off[k + 1])
        else:
            edges += _zipper(layers[k], off[k], float(k), layers[k + 1], off[k + 1], float(k + 1))
    arr = np.sort(np.asarray(edges, dtype=np.int64), axis=1)
    arr = np.unique(arr, axis=0)
    return arr
