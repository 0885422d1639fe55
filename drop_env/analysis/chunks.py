"""Chunked sweeps: many independent batched kernel calls, cached and resumable.

A sweep (a regime map, a tongue map, a set of cases) is cut into chunks; a chunk is one
pure function call ``fn(*args) -> dict[str, np.ndarray]`` (one batched kernel run and its
reading), named by a key that hashes everything its result depends on. ``run_chunks``
runs them, reading finished ones from ``cache_dir`` and writing each new one there as it
completes (atomically: a killed sweep never leaves half a chunk), so an interrupted sweep
resumes where it stopped and a changed sweep never reads stale results.

``fn`` must be a module-level function and ``args`` picklable: that is what lets an
executor other than the local loop send a chunk to another process or machine.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

EXECUTORS = ("local",)


@dataclass(frozen=True)
class Chunk:
    """One unit of a sweep: ``fn(*args)`` returns a dict of arrays; ``key`` names the
    result in the cache; ``cost`` is its weight on the progress bar (e.g. time units)."""

    key: str
    fn: Callable
    args: tuple
    cost: float = 1.0


def chunk_key(*parts) -> str:
    """A short stable hash of everything a chunk's result depends on (reprs and
    dataclasses are turned into JSON text)."""
    text = json.dumps(parts, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _cache_path(cache: Path | None, key: str) -> Path | None:
    return None if cache is None else cache / f"{key}.npz"


def load_chunk(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {name: z[name] for name in z.files}


def save_chunk(path: Path, result: dict[str, np.ndarray]) -> None:
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **result)
    tmp.replace(path)  # atomic on one file system


def run_chunks(chunks, *, cache_dir=None, executor: str = "local", address: str | None = None,
               progress: bool = True, desc: str = "sweep", unit: str = "chunk") -> list[dict[str, np.ndarray]]:
    """Results of every chunk, in order. Finished chunks come from ``cache_dir``.

    ``executor="local"`` runs the chunks one after the other in this process (each chunk
    is already parallel over its batch members); ``address`` names the cluster of an
    executor that has one."""
    chunks = list(chunks)
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {EXECUTORS}")
    if executor == "local" and address is not None:
        raise ValueError(f"address={address!r} is for a cluster executor; the local executor takes none")
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    from tqdm.auto import tqdm

    bar = tqdm(total=sum(c.cost for c in chunks), desc=desc, unit=unit, disable=not progress)
    results: list = [None] * len(chunks)
    try:
        for i, c in enumerate(chunks):
            path = _cache_path(cache, c.key)
            if path is not None and path.exists():
                results[i] = load_chunk(path)
            else:
                results[i] = c.fn(*c.args)
                if path is not None:
                    save_chunk(path, results[i])
            bar.update(c.cost)
    finally:
        bar.close()
    return results
