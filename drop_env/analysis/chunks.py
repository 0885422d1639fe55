"""Chunked sweeps: many independent batched kernel calls, cached and resumable.

A sweep (a regime map, a tongue map, a set of cases) is cut into chunks; a chunk is one
pure function call ``fn(*args) -> dict[str, np.ndarray]`` (one batched kernel run and its
reading), named by a key that hashes everything its result depends on. ``run_chunks``
runs them, reading finished ones from ``cache_dir`` and writing each new one there as it
completes (atomically: a killed sweep never leaves half a chunk), so an interrupted sweep
resumes where it stopped and a changed sweep never reads stale results. Without a cache a
chunk may return any picklable value.

``fn`` must be a module-level function and ``args`` picklable: that is what lets an
executor other than the local loop send a chunk to another process or machine.

Executors: ``"local"`` runs the chunks one after the other in this process (each chunk is
already parallel over its batch members); ``"ray"`` sends each chunk as one task to a Ray
cluster (:mod:`drop_env.analysis.ray_executor`, imported only then). Both give the same
results, and the same cache, bit for bit.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class Chunk:
    """One unit of a sweep: ``fn(*args)`` returns a dict of arrays; ``key`` names the
    result in the cache; ``cost`` is its weight on the progress bar (e.g. grid points)."""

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
    if not (isinstance(result, dict) and all(isinstance(v, np.ndarray) for v in result.values())):
        raise TypeError(f"a cached chunk must return a dict of numpy arrays, not {type(result).__name__}; "
                        "run chunks with other results without cache_dir")
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **result)
    tmp.replace(path)  # atomic on one file system


def run_chunks(chunks, *, cache_dir=None, executor: str = "local", address: str | None = None,
               task_cpus: int | None = None, progress: bool = True, desc: str = "sweep",
               unit: str = "chunk") -> list:
    """Results of every chunk, in order. Finished chunks come from ``cache_dir``; each
    new one is written there as soon as it is done, by this process.

    ``executor="ray"`` runs one Ray task per missing chunk on the cluster at ``address``
    (:func:`~drop_env.analysis.ray_executor.connect`: None starts a new local cluster of
    this process's own; ``"auto"`` joins ``RAY_ADDRESS`` or the cluster ``ray start`` started
    here; ``"host:port"``; ``"ray://host:port"``; a process already connected keeps its
    connection; an address that cannot be joined raises ``RayConnectError``), each task
    on ``task_cpus`` CPUs (default 1) with as many numba threads."""
    chunks = list(chunks)
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; use one of {EXECUTORS}")
    for name, value in (("address", address), ("task_cpus", task_cpus)):
        if executor == "local" and value is not None:
            raise ValueError(f"{name}={value!r} is for executor='ray'; the local executor takes none")
    if task_cpus is not None and not (isinstance(task_cpus, int) and task_cpus >= 1):
        raise ValueError(f"task_cpus={task_cpus!r} must be an integer >= 1")
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    from tqdm.auto import tqdm

    bar = tqdm(total=sum(c.cost for c in chunks), desc=desc, unit=unit, disable=not progress)
    results: list = [None] * len(chunks)
    todo = []
    for i, c in enumerate(chunks):
        path = _cache_path(cache, c.key)
        if path is not None and path.exists():
            results[i] = load_chunk(path)
            bar.update(c.cost)
        else:
            todo.append(i)

    def done(i, result):
        path = _cache_path(cache, chunks[i].key)
        if path is not None:
            save_chunk(path, result)
        results[i] = result
        bar.update(chunks[i].cost)

    try:
        if executor == "local":
            for i in todo:
                done(i, chunks[i].fn(*chunks[i].args))
        elif todo:
            from .ray_executor import run_on_ray

            run_on_ray({i: chunks[i] for i in todo}, done, address=address, task_cpus=task_cpus or 1)
    finally:
        bar.close()
    return results
