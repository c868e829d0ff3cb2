"""Worker processes with a lifecycle: they end with their parent and stay quiet on Ctrl-C.

Two kinds of worker exist: the processes of ``plan --jobs`` (a :mod:`multiprocessing` pool,
:func:`map_in_processes`) and the escape search's fresh interpreter
(:mod:`cagegrasp.planner.escape.worker`).  Both call :func:`die_with_parent` first:

* on Linux the kernel sends the worker ``SIGKILL`` when its parent dies, whatever killed the
  parent (``prctl(PR_SET_PDEATHSIG)``), so a parent killed with ``SIGKILL`` leaves no worker
  behind;
* everywhere, a daemon thread also checks once per :data:`PARENT_POLL_S` whether the parent is
  still there (the worker is re-parented when it dies) and ends the worker if not.

Ctrl-C reaches every process of the terminal's foreground group: workers ignore ``SIGINT`` and
leave the interruption to the parent, which then terminates them (``SIGTERM``, left at its
default action in the workers), so an interrupted run prints one line, not a traceback per
worker.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from cagegrasp import interrupts

if TYPE_CHECKING:
    import multiprocessing.pool

__all__ = [
    "MAX_DEFAULT_JOBS",
    "PARENT_POLL_S",
    "OrderedPool",
    "RoundPool",
    "default_jobs",
    "die_with_parent",
    "map_in_processes",
    "max_jobs",
    "quiet_worker_signals",
    "usable_cpus",
]

#: Most worker processes used when the user does not say (each holds its own LP models).
MAX_DEFAULT_JOBS = 8


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the platform has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def default_jobs() -> int:
    """Worker processes by default: the CPUs this process may use, at most
    :data:`MAX_DEFAULT_JOBS`."""
    return max(1, min(usable_cpus(), MAX_DEFAULT_JOBS))


def max_jobs() -> int:
    """Most worker processes one may ask for (``--jobs``, ``--workers``): the usable CPUs, at
    least 4 (a parallel run stays possible, and testable, on a small machine).  More processes
    than CPUs only add memory (each holds its own LP models) and switching, and a thousand of
    them exhaust the machine."""
    return max(4, usable_cpus())


#: How often a worker checks that its parent is alive, s (the fallback where the kernel does
#: not do it): often enough to end within a second, rare enough to cost nothing.
PARENT_POLL_S = 0.25

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int | None = None) -> None:
    """End this process when its parent ends.

    Parameters
    ----------
    parent_pid : int, optional
        The parent's pid as the parent knows it; if the process already has another parent
        (the parent died before this call), it exits at once.  Default: the current parent.
    """
    expected = os.getppid() if parent_pid is None else int(parent_pid)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the thread below
            pass
    if os.getppid() != expected:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != expected:
                os._exit(1)

    threading.Thread(target=watch, name="cagegrasp-parent-watch", daemon=True).start()


def quiet_worker_signals() -> None:
    """Ignore Ctrl-C (the parent handles it) and let ``SIGTERM``/``SIGHUP`` end the worker
    at once (a forked worker inherits the parent's handlers, which would raise instead)."""
    interrupts.forget()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "SIGHUP"):
        signal.signal(signal.SIGHUP, signal.SIG_DFL)


def _pool_init(parent_pid: int) -> None:
    quiet_worker_signals()
    die_with_parent(parent_pid)


def _run_chunk(func: Callable, chunk: list) -> list:
    return [func(x) for x in chunk]


def _run_round_chunk(func: Callable, chunk: list, context) -> list:
    return [func(x, context) for x in chunk]


def _end_pool(pool, failed: bool) -> None:
    """Let a pool's workers finish what they have (or stop them at once after a failure,
    Ctrl-C included) and wait for them to exit."""
    if failed:
        pool.terminate()
    else:
        pool.close()
    pool.join()


def _start_pool(jobs: int):
    """A pool of ``jobs`` worker processes (forked where the platform can) that end with this
    process and leave Ctrl-C to it."""
    import multiprocessing as mp

    interrupts.check()  # a signal swallowed on the way: no workers are started
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("fork" if "fork" in methods else methods[0])
    return ctx.Pool(processes=jobs, initializer=_pool_init, initargs=(os.getpid(),))


def _check_jobs(jobs: int) -> int:
    jobs = int(jobs)
    if jobs > max_jobs():
        from cagegrasp.errors import InputError

        raise InputError(
            f"jobs={jobs} is more than the {max_jobs()} processes this machine runs "
            "at once (its CPUs, at least 4)"
        )
    return jobs


class _PoolOwner:
    """A context manager owning a worker pool in ``self._pool`` (started on first use, or
    never): on leaving, its workers finish their work, or stop at once after an exception
    (Ctrl-C included), and are waited for."""

    _pool: multiprocessing.pool.Pool | None = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            _end_pool(self._pool, failed=exc[0] is not None)
            self._pool = None


class OrderedPool(_PoolOwner):
    """Items given one at a time, ``func`` of each in ``jobs`` worker processes (or here, when
    ``jobs <= 1``), the results in the order given.

    Work starts as items arrive (in chunks of ``chunksize``), so a producer that is still
    making items overlaps the evaluation of the first ones.  Use it as a context manager: on
    leaving (an exception or an interruption included) the workers are terminated.

    Parameters
    ----------
    func : callable
        A module-level function (sent to the workers by reference); exceptions it raises
        reach :meth:`results`.
    jobs : int
    chunksize : int
        Items sent to a worker at a time.
    """

    def __init__(self, func: Callable, jobs: int, chunksize: int = 4):
        self.func = func
        self.jobs = _check_jobs(jobs)
        self.chunksize = max(1, int(chunksize))
        self._items: list = []  # the serial path, or the chunk not yet sent
        self._futures: list = []  # (AsyncResult, chunk length)
        self._pool = None
        self.count = 0

    def submit(self, item) -> None:
        """Queue ``item``; with workers, a full chunk goes out at once."""
        self._items.append(item)
        self.count += 1
        if self.jobs > 1 and len(self._items) >= self.chunksize:
            self._send()

    def _send(self) -> None:
        if self._pool is None:
            self._pool = _start_pool(self.jobs)
        chunk, self._items = self._items, []
        self._futures.append((self._pool.apply_async(_run_chunk, (self.func, chunk)), len(chunk)))

    def results(self, progress: Callable[[int, int], None] | None = None) -> list:
        """Every result, in the order the items were given (waits for the workers)."""
        total = self.count
        if progress:
            progress(0, total)
        out: list = []
        if self._pool is None and (self.jobs <= 1 or total < 2):
            for k, item in enumerate(self._items, start=1):
                out.append(self.func(item))
                if progress:
                    progress(k, total)
            self._items = []
            return out
        if self._items:
            self._send()
        for future, _ in self._futures:
            out.extend(future.get())
            if progress:
                progress(len(out), total)
        self._futures = []
        return out


class RoundPool(_PoolOwner):
    """Items given one at a time and evaluated in rounds, each round told what the rounds
    before it found: ``func(item, context)`` in ``jobs`` worker processes (or here, when
    ``jobs <= 1``), the results in the order given.

    Round ``k`` is items ``k R .. (k + 1) R - 1`` in the order given (``R = round_size``; the
    last round may be shorter).  Its ``context`` is ``advance(results)``, called once per
    round in order, with the results of the round before it (an empty list for round 0): it
    goes out only after every result of the rounds before it is in.  So what each item is
    evaluated with depends on the items and ``round_size`` alone, never on ``jobs`` or on
    timing.  While one round is out, the next ones fill (:meth:`submit` never waits); a full
    round goes out as soon as the one before it is in (checked at each :meth:`submit` and
    :meth:`poll`), the rest in :meth:`results`.  Use it as a context manager: on leaving (an
    exception or an interruption included) the workers are terminated.

    Parameters
    ----------
    func : callable(item, context)
        A module-level function (sent to the workers by reference); exceptions it raises
        reach :meth:`results`.
    jobs : int
    round_size : int
    advance : callable(list) -> object
        Called in the parent, in round order; returns the next round's context (picklable).
    chunksize : int
        Items sent to a worker at a time (a round is split into chunks).
    """

    def __init__(
        self,
        func: Callable,
        jobs: int,
        round_size: int,
        advance: Callable[[list], object],
        chunksize: int = 2,
    ):
        self.func = func
        self.jobs = _check_jobs(jobs)
        self.round_size = max(1, int(round_size))
        self.advance = advance
        self.chunksize = max(1, int(chunksize))
        self.count = 0
        self._waiting: list = []  # items of rounds not yet sent
        self._out: list = []  # (AsyncResult, chunk length) of the round out, in order
        self._done: list = []  # every result in, in order
        self._last: list = []  # the results of the round before the next one to send
        self._pool = None

    def submit(self, item) -> None:
        """Queue ``item``; a round that is full goes out if the one before it is in."""
        self._waiting.append(item)
        self.count += 1
        if self.jobs > 1:
            self.poll()

    def poll(self) -> None:
        """Collect the round out if it is in, and send the next full round (never waits)."""
        if self.jobs <= 1:
            return
        while True:
            if self._out:
                if not all(f.ready() for f, _ in self._out):
                    return
                self._collect()
            if len(self._waiting) < self.round_size:
                return
            self._send()

    def _collect(self, progress: Callable[[int, int], None] | None = None) -> None:
        """Wait for the round out, keep its results."""
        got: list = []
        for future, _ in self._out:
            got.extend(future.get())
            if progress:
                progress(len(self._done) + len(got), self.count)
        self._out = []
        self._done.extend(got)
        self._last = got

    def _send(self) -> None:
        items = self._waiting[: self.round_size]
        del self._waiting[: self.round_size]
        context = self.advance(self._last)
        if self._pool is None:
            self._pool = _start_pool(self.jobs)
        for i in range(0, len(items), self.chunksize):
            chunk = items[i : i + self.chunksize]
            future = self._pool.apply_async(_run_round_chunk, (self.func, chunk, context))
            self._out.append((future, len(chunk)))

    def results(self, progress: Callable[[int, int], None] | None = None) -> list:
        """Every result, in the order the items were given (waits for the workers)."""
        total = self.count
        if progress:
            progress(len(self._done), total)
        if self.jobs <= 1:
            while self._waiting:
                items = self._waiting[: self.round_size]
                del self._waiting[: self.round_size]
                context = self.advance(self._last)
                self._last = []
                for item in items:
                    self._last.append(self.func(item, context))
                    self._done.append(self._last[-1])
                    if progress:
                        progress(len(self._done), total)
        else:
            while self._out or self._waiting:
                if self._out:
                    self._collect(progress)
                if self._waiting:
                    self._send()
        out, self._done = self._done, []
        return out


def map_in_processes(
    func: Callable,
    items: Sequence,
    jobs: int,
    progress: Callable[[int, int], None] | None = None,
    chunksize: int = 4,
) -> list:
    """``[func(x) for x in items]``, in ``jobs`` worker processes when ``jobs > 1``.

    The order of the results is the order of ``items`` whatever ``jobs`` is.  ``func`` must be
    a module-level function (it is sent to the workers by reference); exceptions it raises
    reach the caller.  On an exception or an interruption the workers are terminated before
    this returns.

    Parameters
    ----------
    func : callable
    items : sequence
    jobs : int
    progress : callable(done, total), optional
    chunksize : int
        Items sent to a worker at a time.
    """
    with OrderedPool(func, min(jobs, max(len(items), 1)), chunksize) as pool:
        for item in items:
            pool.submit(item)
        return pool.results(progress)
