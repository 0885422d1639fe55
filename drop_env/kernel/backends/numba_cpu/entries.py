"""The compiled entry points: one per combination of what a scene fixes at compile time.

An entry point runs its share of a batch's chunks with a driver (fixed steps, or
adaptive), a damping law, whether the tableau is partitioned and whether the chunks are
single members. Those four are constants captured by a closure: numba prunes the
branches they decide before it types anything, so it compiles only the code a scene
uses, and it caches one kernel per combination a scene actually runs. Everything else
(the tableau's weights, FSAL, the step, the limits) is data.
"""
from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from .adaptive import adaptive_entry
from .fixed import fixed_entry


def _source_key() -> int:
    """A digest of the source the entry points are compiled from: this package and the
    formulas of drop_env.physics it compiles in. numba checks a cached kernel only
    against the file of the function it caches, not the files of what it calls; the
    digest, captured by every entry point, makes an edit anywhere below recompile."""
    here = Path(__file__).parent
    files = sorted(here.glob("*.py")) + sorted((here.parents[2] / "physics").glob("*.py"))
    return int(hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()[:15], 16)


SOURCE_KEY = _source_key()


@lru_cache(maxsize=None)
def entry_point(adaptive: bool, law: int, partitioned: bool, single: bool):
    """The compiled runner for one combination of compile-time constants. Only plain
    numbers are captured: numba's cache keys a closure on their values (a captured
    function would be keyed on an identity that changes from process to process)."""
    make = adaptive_entry if adaptive else fixed_entry
    return make(law, partitioned, single, SOURCE_KEY)
