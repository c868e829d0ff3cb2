"""Running a suite on Dask (``dask.distributed``): a local cluster of worker processes, or an
existing cluster by its scheduler's address.

Each pending task is one Dask task (:func:`cagegrasp.planner.bench.task.execute`, retried on
a lost worker); each result is stored by the driver as it arrives
(:class:`~cagegrasp.planner.bench.store.ResultStore`), so an interrupted suite loses nothing
that finished and a new run skips it.  On the local cluster every nanny and worker process
ends with its parent (a plugin calls :func:`cagegrasp.planner.workers.die_with_parent` in
each), so killing ``cagegrasp bench`` leaves no process behind.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import time
from collections.abc import Callable

from cagegrasp.errors import ExtraMissingError, InputError
from cagegrasp.planner.bench.store import ResultStore
from cagegrasp.planner.bench.task import execute

__all__ = ["run_suite"]

#: Times Dask runs a task again after its worker was lost.
RETRIES = 3


#: Where the local cluster's servers listen: loopback only (issue 27).
LOOPBACK = "127.0.0.1"

#: Seconds an existing cluster's scheduler (``--scheduler``) has to accept the connection and
#: to answer Dask's handshake.
CONNECT_TIMEOUT_S = 10.0


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ExtraMissingError(
            "cagegrasp bench needs Dask: pip install 'cagegrasp[bench]'"
        ) from None
    return distributed


def _worker_plugin(distributed):
    """A worker plugin that ties each worker process to its parent (a local cluster's
    nannies live in the driver's process, so the parent is ``cagegrasp bench`` itself)."""

    class WorkerLifecycle(distributed.WorkerPlugin):
        def setup(self, worker):
            from cagegrasp.planner.workers import die_with_parent

            die_with_parent()

    return WorkerLifecycle()


def _caused_by(exc: BaseException, kind: type) -> bool:
    """Whether ``kind`` is in the chain of causes of ``exc`` (Dask wraps a refused connection
    in a ``CommClosedError`` in an ``OSError`` "Timed out trying to connect")."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, kind):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _reach(where: str, host: str, port: int, timeout: float) -> None:
    """Open and close a TCP connection to ``host:port``, so that nothing listening there
    (refused at once) is told from no answer (a timeout), a name that does not resolve and a
    network that cannot be reached; Dask's own connect retries a refusal until its timeout and
    then reports a timeout."""
    at = f"{host}:{port}"
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except ConnectionRefusedError:
        raise InputError(
            f"{where}: connection refused: nothing listens at {at} (is the scheduler running, "
            "and is the port right?)"
        ) from None
    except socket.gaierror as exc:
        raise InputError(f"{where}: cannot resolve the host {host!r}: {exc.strerror}") from None
    except TimeoutError:  # socket.timeout
        raise InputError(
            f"{where}: timed out: {at} did not accept a connection within {timeout:g} s (a "
            "host that is down, or a firewall that drops it?)"
        ) from None
    except OSError as exc:  # no route to host, network unreachable, ...
        raise InputError(f"{where}: cannot connect to {at}: {exc.strerror or exc}") from None
    sock.close()


def _connect(distributed, address: str, timeout: float | None = None):
    """A client of the scheduler at ``address``, or one line (:class:`InputError`) saying why
    not: the address is malformed, nothing listens there (connection refused), no answer (a
    timeout: also a server that accepts and says nothing, which Dask alone waits on forever),
    or something else answering."""
    from distributed.comm import connect
    from distributed.comm.addressing import parse_address, parse_host_port

    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    where = f"--scheduler {address}"
    try:
        scheme, loc = parse_address(address)
        if scheme == "tcp":
            host, port = parse_host_port(loc)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: not an address ({exc}); expected tcp://HOST:PORT") from None
    if scheme == "tcp":
        _reach(where, host, port, timeout)

    async def handshake():
        comm = await connect(address, timeout=timeout)
        await comm.close()

    def refused(exc):
        if _caused_by(exc, ConnectionRefusedError):
            return InputError(f"{where}: connection refused: nothing listens at {loc}")
        return None

    try:  # Dask's handshake read has no time limit of its own
        asyncio.run(asyncio.wait_for(handshake(), timeout))
        return distributed.Client(address, timeout=f"{timeout}s")
    except TimeoutError:  # asyncio's, from wait_for
        raise InputError(
            f"{where}: timed out: {loc} accepted the connection but did not answer as a Dask "
            f"scheduler within {timeout:g} s"
        ) from None
    except ValueError as exc:  # an unknown scheme, a malformed location
        raise InputError(f"{where}: not an address Dask can reach ({exc})") from None
    except OSError as exc:  # Dask's "Timed out trying to connect", a closed comm
        err = refused(exc)
        if err is not None:
            raise err from None
        if "Timed out" in str(exc):
            raise InputError(
                f"{where}: timed out: no answer from {loc} within {timeout:g} s"
            ) from None
        raise InputError(f"{where}: cannot connect to {loc}: {exc}") from None
    except Exception as exc:  # garbage where a Dask message was expected (a web server, ...)
        raise InputError(
            f"{where}: {loc} answered, but not as a Dask scheduler ({type(exc).__name__})"
        ) from None


def run_suite(
    suite,
    directory: str,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[dict], None] | None = None,
) -> dict:
    """Run every task of ``suite`` that has no result in ``directory`` yet.

    Parameters
    ----------
    suite : Suite
    directory : str
        The results folder (created if missing).
    workers : int
        Worker processes of the local cluster (one thread each).
    scheduler : str, optional
        ``tcp://host:8786``: submit to this existing cluster instead.
    progress : callable(dict), optional
        Called after every task with ``done, total, failed, skipped, rate_per_s, eta_s``.

    Returns
    -------
    dict
        ``total, skipped, ran, ok, failed, wall_s, tasks_per_min``.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers must be an integer >= 1, got {workers!r}")
    store = ResultStore(directory)
    store.write_suite(suite)
    done = store.done()
    pending = [t for t in suite.tasks if t.key not in done]
    summary = {
        "total": len(suite.tasks),
        "skipped": len(suite.tasks) - len(pending),
        "ran": 0,
        "ok": 0,
        "failed": 0,
        "wall_s": 0.0,
        "tasks_per_min": None,
    }
    if not pending:
        return summary
    distributed = _distributed()
    t0 = time.perf_counter()
    cluster = None
    try:
        if scheduler:
            client = _connect(distributed, scheduler)
        else:
            cluster = distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                # every server of the local cluster on loopback: the scheduler, the workers,
                # their nannies (a suite runs the project's code on what it receives)
                host=LOOPBACK,
                dashboard_address=None,
                # the scheduler's HTTP server (health, metrics) starts even without the
                # dashboard, on 8787 unless told otherwise: a free port of loopback instead, so
                # that two suites at once do not clash (and warn), and nothing listens outside
                scheduler_kwargs={"dashboard": False, "dashboard_address": f"{LOOPBACK}:0"},
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(cluster)
            client.register_plugin(_worker_plugin(distributed))
        try:
            futures = {
                client.submit(
                    execute, t.spec, key=f"cagegrasp-task-{t.key}", pure=False, retries=RETRIES
                ): t
                for t in pending
            }
            for fut in distributed.as_completed(futures):
                task = futures[fut]
                try:
                    result = fut.result()
                except Exception as exc:  # the task's workers died RETRIES + 1 times
                    result = {
                        "status": "failed",
                        "error_class": "WorkerLost",
                        "error": f"{type(exc).__name__}: {exc}",
                        "timings": {},
                    }
                store.put(task.key, task.spec, result)
                summary["ran"] += 1
                summary["ok" if result.get("status") == "ok" else "failed"] += 1
                if progress:
                    elapsed = time.perf_counter() - t0
                    rate = summary["ran"] / elapsed if elapsed > 0 else 0.0
                    left = len(pending) - summary["ran"]
                    progress(
                        {
                            "done": summary["skipped"] + summary["ran"],
                            "total": summary["total"],
                            "failed": summary["failed"],
                            "skipped": summary["skipped"],
                            "rate_per_s": rate,
                            "eta_s": left / rate if rate > 0 else None,
                        }
                    )
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
    summary["wall_s"] = time.perf_counter() - t0
    summary["tasks_per_min"] = 60.0 * summary["ran"] / summary["wall_s"]
    return summary
