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

A cached chunk is an ``.npz`` of its arrays plus two of its own: ``__key__`` (the key it
was computed for) and ``__sha256__`` (a SHA-256 over the key and every array's name,
dtype, shape and bytes). It is written through :mod:`drop_env.atomic` (a temporary file of
the writer's own, synced, renamed into place), so concurrent writers of one chunk never
mix and a reader never sees a partial one. On reading, a chunk that cannot be read, holds
another key, lacks an array or whose arrays do not match its checksum is named in a
warning, set aside as ``KEY.npz.bad-<n>`` (kept for inspection, never read again) and
computed again; past the first three of one ``run_chunks`` call the rest are counted in
one warning. Chunks written before the checksum existed have none: they count as bad and
are recomputed the same way, once. A chunk that cannot be written (a full disk, no
permission) stops the sweep with :class:`CacheWriteError`, one line naming the folder;
the chunks written before it stay, and a rerun reads them back.

Executors: ``"local"`` runs the chunks one after the other in this process (each chunk is
already parallel over its batch members); ``"ray"`` sends each chunk as one task to a Ray
cluster (:mod:`drop_env.analysis.ray_executor`, imported only then). Both give the same
results, and the same cache, bit for bit.
"""
from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..atomic import write_npz

EXECUTORS = ("local", "ray")
KEY_NAME, CHECKSUM_NAME = "__key__", "__sha256__"  # a cached chunk's own arrays
NAMED_BAD_CHUNKS = 3  # bad chunks of one sweep named in a warning each; the rest are counted in one


class BadChunk(ValueError):
    """A cached chunk that cannot be used; the message says why."""


class CacheWriteError(OSError, ValueError):
    """A chunk could not be written to the cache folder. An OSError (its ``errno`` is the
    write's), and a ValueError so that the command line reports it in one line."""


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


def chunk_checksum(key: str, result: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) over ``key`` and every array's name, dtype, shape and bytes, in
    name order: any changed, added or missing value, name, type or shape changes it."""
    h = hashlib.sha256(json.dumps(key).encode())
    for name in sorted(result):
        a = result[name]
        h.update(json.dumps([name, a.dtype.str, list(a.shape)]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def load_chunk(path, key: str | None = None) -> dict[str, np.ndarray]:
    """The arrays of the cached chunk at ``path``, checked against its checksum and
    against ``key`` (default: the file's name less ``.npz``). Raises :class:`BadChunk`
    (why, in one line) for a chunk that is unreadable, holds another key, has no checksum
    (written by an older drop_env) or does not match it, and FileNotFoundError if there is
    no file."""
    path = Path(path)
    key = path.name.removesuffix(".npz") if key is None else key
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # closed also when np.load fails
            arrays = {name: z[name] for name in z.files}
    except FileNotFoundError:
        raise
    except Exception as err:  # a damaged file fails in zipfile, numpy's header parser or the read
        why = " ".join(f"{type(err).__name__}: {err}".split())
        raise BadChunk(f"unreadable ({why[:200]})") from err
    stored_key, stored_sum = arrays.pop(KEY_NAME, None), arrays.pop(CHECKSUM_NAME, None)
    if stored_key is None or stored_sum is None:
        raise BadChunk(f"no {KEY_NAME} or {CHECKSUM_NAME} array (written by an older drop_env, or damaged)")
    if stored_key.shape != () or str(stored_key) != key:
        raise BadChunk(f"holds chunk {str(stored_key)[:60]!r}, not {key!r}")
    if stored_sum.shape != () or str(stored_sum) != chunk_checksum(key, arrays):
        raise BadChunk("its arrays do not match its checksum (changed or missing since it was written)")
    return arrays


def save_chunk(path, result: dict[str, np.ndarray], key: str | None = None) -> None:
    """Write ``result`` with ``key`` (default: the file's name less ``.npz``) and its
    checksum to ``path``, atomically."""
    path = Path(path)
    key = path.name.removesuffix(".npz") if key is None else key
    if not (isinstance(result, dict) and all(isinstance(v, np.ndarray) for v in result.values())):
        raise TypeError(f"a cached chunk must return a dict of numpy arrays, not {type(result).__name__}; "
                        "run chunks with other results without cache_dir")
    if KEY_NAME in result or CHECKSUM_NAME in result:
        raise TypeError(f"a cached chunk's arrays may not be named {KEY_NAME} or {CHECKSUM_NAME}: the cache's own")
    if any(v.dtype.hasobject for v in result.values()):
        raise TypeError("a cached chunk's arrays must hold numbers or strings, not Python objects; "
                        "run chunks with other results without cache_dir")
    write_npz(path, {**result, KEY_NAME: np.array(key), CHECKSUM_NAME: np.array(chunk_checksum(key, result))})


def _set_aside(path: Path) -> Path:
    """Rename the bad chunk at ``path`` to the first free ``NAME.bad-<n>``."""
    n = 1
    while (bad := path.with_name(f"{path.name}.bad-{n}")).exists():
        n += 1
    try:
        path.replace(bad)
    except FileNotFoundError:  # a concurrent sweep set it aside first
        pass
    return bad


def _cache_error(cache: Path, what: str, err: OSError, kept: int | None = None) -> CacheWriteError:
    done = "" if kept is None else f" ({kept} finished chunk(s) are kept there and a rerun reads them back)"
    out = CacheWriteError(f"cannot {what} the chunk cache {cache}: {err.strerror or err}{done}; "
                          "free space there or use another cache folder (--cache or --out of the command, "
                          "cache_dir= in Python)")
    out.errno = err.errno
    return out


def run_chunks(chunks, *, cache_dir=None, executor: str = "local", address: str | None = None,
               task_cpus: int | None = None, progress: bool = True, desc: str = "sweep",
               unit: str = "chunk") -> list:
    """Results of every chunk, in order. Finished chunks come from ``cache_dir`` (a bad
    one is set aside with a warning and computed again); each new one is written there
    as soon as it is done, by this process (:class:`CacheWriteError` if it cannot be).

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
        try:
            cache.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise _cache_error(cache, "create", err) from err
    from tqdm.auto import tqdm

    bar = tqdm(total=sum(c.cost for c in chunks), desc=desc, unit=unit, disable=not progress)
    results: list = [None] * len(chunks)
    todo = []
    kept = 0  # chunks in the cache folder, read or written
    bad_chunks = 0
    for i, c in enumerate(chunks):
        path = _cache_path(cache, c.key)
        if path is not None:
            try:
                results[i] = load_chunk(path, c.key)
                bar.update(c.cost)
                kept += 1
                continue
            except FileNotFoundError:
                pass
            except BadChunk as why:
                try:
                    bad = _set_aside(path)
                except OSError as err:
                    raise _cache_error(cache, f"set aside the bad chunk {path.name} in", err, kept) from err
                bad_chunks += 1
                if bad_chunks <= NAMED_BAD_CHUNKS:
                    warnings.warn(f"cached chunk {path} is bad: {why}; set aside as {bad.name} and computed again",
                                  RuntimeWarning, stacklevel=2)
        todo.append(i)
    if bad_chunks > NAMED_BAD_CHUNKS:  # e.g. a whole cache from before checksums: one line, not hundreds
        warnings.warn(f"{bad_chunks - NAMED_BAD_CHUNKS} more bad chunk(s) in {cache} set aside as "
                      "KEY.npz.bad-<n> and computed again", RuntimeWarning, stacklevel=2)

    def done(i, result):
        nonlocal kept
        path = _cache_path(cache, chunks[i].key)
        if path is not None:
            try:
                save_chunk(path, result, chunks[i].key)
            except OSError as err:
                raise _cache_error(cache, f"write chunk {path.name} to", err, kept) from err
            kept += 1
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
