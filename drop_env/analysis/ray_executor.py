"""The Ray executor of :func:`drop_env.analysis.chunks.run_chunks`: one Ray task per chunk.

A task carries the chunk's function (by reference: its module must be importable on the
cluster's nodes, i.e. drop_env installed there) and its arguments (for a regime map a
scene and a sweep description, about 1 kB pickled); it returns the chunk's result (for a regime map a few arrays of
one value per grid point). The task sets numba's thread count to the CPUs Ray gave it, so
tasks sharing a node do not oversubscribe its cores. Results come back to the driver in
the order they finish (``ray.wait``); the driver writes each to the cache at once, so a
killed driver loses only the chunks in flight. A task whose worker dies (a killed process,
a lost node) is run again by Ray, up to ``MAX_RETRIES`` times; an exception raised by the
chunk itself is a bug and stops the sweep.

Importing this module does not import ray; running a sweep on it does.
"""
from __future__ import annotations

import os

MAX_RETRIES = 3


def _task(fn, args):
    import numba
    import ray

    cpus = ray.get_runtime_context().get_assigned_resources().get("CPU", 1.0)
    numba.set_num_threads(max(1, min(int(cpus), numba.config.NUMBA_NUM_THREADS)))
    return fn(*args)


def connect(address: str | None = None):
    """Connect this process to Ray (``ray.init(address=address)``) unless it already is;
    returns the ray module. A local cluster started here gets no dashboard (it would add
    seconds to the start)."""
    try:
        import ray
    except ImportError:
        raise ImportError("Ray is not installed: pip install 'drop_env[ray]'") from None
    if not ray.is_initialized():
        starts_local = address in (None, "local") and not os.environ.get("RAY_ADDRESS")
        ray.init(address=address, **({"include_dashboard": False} if starts_local else {}))
    return ray


def run_on_ray(chunks: dict, done, *, address: str | None = None, task_cpus: int = 1) -> None:
    """Run ``chunks`` ({index: Chunk}) as Ray tasks of ``task_cpus`` CPUs each and call
    ``done(index, result)`` in this process as each one finishes."""
    ray = connect(address)
    task = ray.remote(_task).options(num_cpus=task_cpus, max_retries=MAX_RETRIES, retry_exceptions=False)
    index = {task.remote(c.fn, c.args): i for i, c in chunks.items()}
    pending = list(index)
    try:
        while pending:
            (ref,), pending = ray.wait(pending, num_returns=1)
            done(index[ref], ray.get(ref))
    finally:
        for ref in pending:  # an error or Ctrl-C here: the cluster stops working for us
            ray.cancel(ref, force=True)
