"""Termination signals as interruptions that no library can swallow.

``SIGINT`` (Ctrl-C), ``SIGTERM`` and ``SIGHUP`` raise :class:`Interrupted` in the main thread
while :func:`handled` is active, and are remembered: some libraries import their optional
parts under ``except BaseException`` (trimesh does), which swallows the interruption raised
inside, and the command would then run on and end with exit 0.  :func:`check` raises the
remembered signal again at the next checkpoint (the progress reporter's calls, every file
write), and the command line ends with ``128 + signum`` whatever happened in between.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = [
    "Interrupted",
    "check",
    "forget",
    "handled",
    "quiet_shutdown",
    "received",
    "until_exit",
]

#: The signals handled, where the platform has them.
SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))

_received: list[int] = []


class Interrupted(KeyboardInterrupt):
    """A termination signal turned into an interruption (``SIGINT`` included)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _handler(signum, frame):
    _received.append(signum)
    raise Interrupted(signum)


def received() -> int | None:
    """The first signal received while :func:`handled` was active, or ``None``."""
    return _received[0] if _received else None


def check() -> None:
    """Raise :class:`Interrupted` if a signal was received (a checkpoint: an interruption a
    library swallowed is raised again here)."""
    if _received:
        raise Interrupted(_received[0])


def forget() -> None:
    """Forget the signals received (a forked worker: the parent's memory is not its own)."""
    _received.clear()


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """Within the block the signals raise :class:`Interrupted` and are remembered (main thread
    only).  After it the previous handlers and the previous memory come back: a signal the
    block received is the block's (its caller has read it with :func:`received` or had it
    raised), and a later checkpoint outside any block does not raise it again."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    outer = list(_received)
    _received.clear()
    old = {num: signal.signal(num, _handler) for num in SIGNALS}
    old_hook = sys.unraisablehook

    def unraisable(info):
        # raised where Python cannot raise (a gc callback, a __del__): printed as "Exception
        # ignored in ..." with a traceback, and swallowed; remembered here, raised at the next
        # checkpoint, and not printed
        if not isinstance(info.exc_value, Interrupted):
            old_hook(info)

    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        sys.unraisablehook = old_hook
        for num, handler in old.items():
            signal.signal(num, handler)
        _received[:] = outer


def quiet_shutdown() -> None:
    """After a command was stopped and said so in its one line: the interpreter's shutdown
    says nothing more (a library's ``atexit`` callback failing on the work it was stopped in,
    its loggers)."""
    import logging

    logging.disable(logging.CRITICAL)
    sys.stderr = open(os.devnull, "w")


def until_exit(prog: str) -> None:
    """From here to the end of the process a signal ends it at once with ``128 + signum`` and
    one line on stderr.

    For the interpreter's shutdown after a command (``atexit`` callbacks: a Dask cluster's,
    the multiprocessing resource tracker's), where raising would print a traceback and the
    default handler would end the process with ``-signum``.  The command's result is already
    written; nothing is left half done.
    """
    if threading.current_thread() is not threading.main_thread():
        return

    def late(signum, frame):
        name = (
            "interrupted"
            if signum == signal.SIGINT
            else f"stopped by {signal.Signals(signum).name}"
        )
        try:
            sys.stderr.write(f"{prog}: {name}\n")
            sys.stderr.flush()
        finally:
            os._exit(128 + signum)

    for num in SIGNALS:
        signal.signal(num, late)
