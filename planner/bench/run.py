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
import ipaddress
import logging
import os
import re
import socket
import time
from collections.abc import Callable

from cagegrasp.errors import ExtraMissingError, InputError
from cagegrasp.limits import SCHEDULER_TIMEOUT_S
from cagegrasp.planner.bench.store import ResultStore, check_result
from cagegrasp.planner.bench.task import execute

__all__ = ["check_scheduler", "run_suite"]

#: Times Dask runs a task again after its worker was lost.
RETRIES = 3


#: Where the local cluster's servers listen: loopback only (issue 27).
LOOPBACK = "127.0.0.1"

#: Seconds an existing cluster's scheduler (``--scheduler``) has to accept the connection and
#: to answer Dask's handshake (:data:`cagegrasp.limits.SCHEDULER_TIMEOUT_S`).
CONNECT_TIMEOUT_S = SCHEDULER_TIMEOUT_S


#: Schemes of a scheduler's address ``--scheduler`` takes (Dask's TCP, with or without TLS).
SCHEDULER_SCHEMES = ("tcp", "tls")

_HOST_LABEL = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?$")


def check_scheduler(address) -> str:
    """A scheduler's address as ``--scheduler`` takes it, ``[tcp://|tls://]HOST:PORT`` (HOST
    a name, an IPv4 address or a bracketed IPv6 one), checked before any work.

    Raises
    ------
    InputError
        ``--scheduler '...': <what is wrong>``.
    """

    def fail(problem: str):
        raise InputError(
            f"--scheduler {address!r}: {problem} (expected tcp://HOST:PORT, e.g. "
            "tcp://10.0.0.5:8786)"
        )

    if not isinstance(address, str) or not address.strip():
        fail("empty address")
    if address != address.strip() or any(c.isspace() or not c.isprintable() for c in address):
        fail("spaces or control characters in the address")
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEDULER_SCHEMES:
        fail(f"scheme {scheme!r} is not one of {', '.join(SCHEDULER_SCHEMES)}")
    if not rest:
        fail("no host")
    if any(c in rest for c in "/?#@"):
        fail("only HOST:PORT may follow the scheme")
    if rest.startswith("["):
        inside, closed, after = rest[1:].partition("]")
        if not closed:
            fail("an IPv6 address without its closing ']'")
        try:
            ipaddress.IPv6Address(inside)
        except ValueError:
            fail(f"{inside!r} is not an IPv6 address")
        if not after.startswith(":"):
            fail("no port after the IPv6 address ([ADDRESS]:PORT)")
        port = after[1:]
    else:
        host, colon, port = rest.rpartition(":")
        if not colon:
            host, port = rest, ""
        if ":" in host or (not colon and rest.count(":") > 1):
            fail("an IPv6 address needs brackets: tcp://[::1]:8786")
        if not host:
            fail("no host")
        if re.fullmatch(r"[0-9.]+", host):
            try:
                ipaddress.IPv4Address(host)
            except ValueError:
                fail(f"{host!r} is not an IPv4 address")
        elif len(host) > 253 or not all(_HOST_LABEL.match(x) for x in host.split(".")):
            fail(f"{host!r} is not a host name")
    if not port:
        fail("no port (the scheduler's, 8786 by default)")
    if not port.isdigit() or not port.isascii():
        fail(f"port {port!r} is not a number")
    if not 1 <= int(port) <= 65535:
        fail(f"port {int(port)} is outside 1-65535")
    return address


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ExtraMissingError(
            "cagegrasp bench needs Dask: pip install 'cagegrasp[bench]'"
        ) from None
    return distributed


def _quiet_distributed() -> None:
    """Silence distributed's loggers: after an interruption the scheduler logs the work it
    cancels as errors with tracebacks, and the command has one line to say."""
    for name in [n for n in logging.root.manager.loggerDict if n.startswith("distributed")]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    logging.getLogger("distributed").setLevel(logging.CRITICAL + 1)


def _worker_plugin(distributed):
    """A worker plugin that ties each worker process to its parent (a local cluster's
    nannies live in the driver's process, so the parent is ``cagegrasp bench`` itself)."""

    class WorkerLifecycle(distributed.WorkerPlugin):
        def setup(self, worker):
            from cagegrasp.planner.workers import die_with_parent

            die_with_parent()

    return WorkerLifecycle()


def _checked(task, result) -> dict:
    """``result`` if it reads back as a result (:func:`check_result`), else a failed result
    saying why: a stored result is never one that the next run would take for damaged."""
    try:
        check_result({"task": task.key, "spec": task.spec, **result}, "the task's result")
    except InputError as exc:
        return {
            "status": "failed",
            "error_class": "BadResult",
            "error": str(exc),
            "timings": {},
        }
    return result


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
    warn: Callable[[str], None] | None = None,
) -> dict:
    """Run every task of ``suite`` that has no result in ``directory`` yet, or a damaged
    one (:meth:`ResultStore.resume`: moved aside, ``warn`` told one line per task).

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
    warn : callable(str), optional
        Told of each damaged result whose task runs again (one line each).

    Returns
    -------
    dict
        ``total, skipped, ran, ok, failed, wall_s, tasks_per_min``.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None:
        check_scheduler(scheduler)
    store = ResultStore(directory)
    store.write_suite(suite)
    pending = store.resume(suite.tasks, warn)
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
        if scheduler is not None:
            client = _connect(distributed, scheduler)
        else:
            # the worker processes log at INFO to the stderr they inherit ("Received
            # 'close-stream' ..." when the suite is stopped), and at ERROR, with a traceback,
            # a heartbeat that meets the scheduler already gone after a signal: critical only
            # (a task's failure comes back through its future; a lost worker as WorkerLost)
            os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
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
                result = _checked(task, result)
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
        except BaseException:  # an interruption: distributed logs its cancelled work
            _quiet_distributed()
            raise
        finally:
            client.close()
    except BaseException:  # an interruption: as above, also while the cluster starts
        _quiet_distributed()
        raise
    finally:
        if cluster is not None:
            cluster.close()
    summary["wall_s"] = time.perf_counter() - t0
    summary["tasks_per_min"] = 60.0 * summary["ran"] / summary["wall_s"]
    return summary
