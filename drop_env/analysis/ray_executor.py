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

import contextlib
import os
import socket

MAX_RETRIES = 3
CONNECT_TIMEOUT_S = 10.0  # for the head's port to accept a TCP connection
_HANDSHAKE_TRIES = "RAY_gcs_server_port_wait_time_s"  # how often ray.init tries the GCS it joins


def _task(fn, args):
    import numba
    import ray

    cpus = ray.get_runtime_context().get_assigned_resources().get("CPU", 1.0)
    numba.set_num_threads(max(1, min(int(cpus), numba.config.NUMBA_NUM_THREADS)))
    return fn(*args)


class RayConnectError(ValueError):
    """Ray could not be used as asked: nothing answers at the address, Ray Client is not
    installed, a local cluster failed to start. The message is one line naming what failed
    (a ValueError: a command line prints it as bad input, without a traceback)."""


def connect(address: str | None = None):
    """Connect this process to Ray unless it already is; returns the ray module.

    ``address`` None or ``"local"``: start a new local cluster of this process's own
    (``ray.init(address="local")``: neither ``RAY_ADDRESS`` nor a cluster already running
    on this machine is joined), without a dashboard (it would add seconds to the start).
    ``"auto"``: join ``RAY_ADDRESS``, else the cluster ``ray start`` started on this machine.
    ``"HOST:PORT"``: join the cluster whose GCS listens there; ``"ray://HOST:PORT"``: join
    one through Ray Client. An address to join must accept a TCP connection within
    ``CONNECT_TIMEOUT_S``, and Ray then gets one try at its handshake instead of its twenty
    (unless ``RAY_gcs_server_port_wait_time_s`` says otherwise), so a wrong address fails in
    bounded time. Any failure raises :class:`RayConnectError` once what the attempt started
    is shut down: no Ray process of a failed start outlives it."""
    try:
        import ray
    except ImportError:
        raise ImportError("Ray is not installed: pip install 'drop_env[ray]'") from None
    if ray.is_initialized():
        return ray
    if address is not None and not isinstance(address, str):
        raise TypeError(f"address={address!r} must be a string (auto, HOST:PORT, ray://HOST:PORT) or None")
    if address in (None, "local"):
        _start(ray, "a local Ray cluster failed to start", address="local", include_dashboard=False)
        return ray
    # "auto" means RAY_ADDRESS first, as in ray.init
    target = (os.environ.get("RAY_ADDRESS") or address) if address == "auto" else address
    where = repr(address) if target == address else f"{address!r} (RAY_ADDRESS={target!r})"
    if "://" in target:
        if not target.startswith("ray://"):
            raise RayConnectError(f"Ray address {where}: the only scheme is ray:// (Ray Client); "
                                  "give ray://HOST:PORT, HOST:PORT or auto")
        host, port = _host_port(where, target[len("ray://"):])
        try:
            import grpc  # noqa: F401  (Ray Client's transport, not part of a minimal Ray)
        except ImportError:
            raise RayConnectError(f"Ray address {where} goes through Ray Client, which is not installed: "
                                  "pip install 'ray[client]'") from None
    else:
        from ray._private import services

        try:  # as ray.init resolves it: "auto" from the cluster file, localhost to this node's IP
            host_port = services.canonicalize_bootstrap_address(target)
        except ConnectionError as e:  # "auto" and no cluster
            raise RayConnectError(f"Ray address {where}: {_one_line(e)}") from None
        except ValueError:
            raise RayConnectError(f"Ray address {where} is not auto, HOST:PORT or ray://HOST:PORT") from None
        if host_port is None:  # RAY_ADDRESS=local
            _start(ray, "a local Ray cluster failed to start", address="local", include_dashboard=False)
            return ray
        host, port = _host_port(where, host_port)
    _probe(where, host, port)
    with _one_handshake():
        _start(ray, f"Ray address {where}: could not join the cluster there", address=address)
    return ray


def _one_line(err: BaseException) -> str:
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return lines[0] if lines else type(err).__name__


def _host_port(where: str, text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    host = host.strip("[]")  # an IPv6 address
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise RayConnectError(f"Ray address {where}: {text!r} is not HOST:PORT with a port in 1..65535")
    return host, int(port)


def _probe(where: str, host: str, port: int) -> None:
    """Fail at once, with the reason, where nothing accepts a connection at host:port:
    ray.init would retry there for many minutes."""
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as e:
        reason = (f"no answer within {CONNECT_TIMEOUT_S:g} s" if isinstance(e, TimeoutError)
                  else e.strerror or _one_line(e))
        raise RayConnectError(f"Ray address {where}: nothing accepts a connection at {host}:{port} ({reason}); "
                              "start the cluster (ray start --head) and give the address it prints, "
                              "or give none for a local cluster") from None


@contextlib.contextmanager
def _one_handshake():
    if _HANDSHAKE_TRIES in os.environ:
        yield
        return
    os.environ[_HANDSHAKE_TRIES] = "1"
    try:
        yield
    finally:
        os.environ.pop(_HANDSHAKE_TRIES, None)


def _start(ray, failure: str, **init) -> None:
    """``ray.init(**init)``; where it fails, shut down what it started and raise
    RayConnectError(failure: the reason)."""
    before = _descendants()
    try:
        ray.init(**init)
    except BaseException as e:
        _shut_down(ray, before)
        if not isinstance(e, Exception):  # Ctrl-C: stopped, not failed
            raise
        raise RayConnectError(f"{failure}: {_one_line(e)}") from e


def _descendants() -> set:
    """(pid, start time) of this process's descendants, where psutil (shipped with Ray)
    is there to list them."""
    try:
        import psutil
    except ImportError:
        return set()
    out = set()
    for p in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            out.add((p.pid, p.create_time()))
    return out


def _shut_down(ray, before: set) -> None:
    """ray.shutdown(), then stop the processes started since ``before`` that outlive it:
    a start that fails half-way (GCS up, raylet not) leaves ray nothing to shut down."""
    with contextlib.suppress(Exception):  # the failure being reported matters more than this one
        ray.shutdown()
    try:
        import psutil
    except ImportError:
        return
    left = []
    for p in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            if (p.pid, p.create_time()) not in before:
                p.terminate()
                left.append(p)
    _, alive = psutil.wait_procs(left, timeout=5)
    for p in alive:
        with contextlib.suppress(psutil.Error):
            p.kill()
    psutil.wait_procs(alive, timeout=5)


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
