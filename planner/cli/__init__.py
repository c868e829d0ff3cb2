"""The ``cagegrasp`` command line.

Exit codes: 0 success; 1 a failure inside (a solver, a worker process, writing output);
2 bad input (``cagegrasp: error: ...`` on stderr, one line); 130 interrupted (Ctrl-C), 143
terminated (``SIGTERM``), 129 hung up (``SIGHUP``): each of these signals is handled like
Ctrl-C, so files being written are left as they were and workers are stopped.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Sequence

from cagegrasp.errors import CagegraspError
from cagegrasp.planner.cli.parsers import PROG, build_parser

__all__ = ["Interrupted", "main"]


class Interrupted(KeyboardInterrupt):
    """A termination signal (``SIGTERM``, ``SIGHUP``) turned into an interruption."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def _signals_as_interrupts():
    """Within the block, ``SIGTERM`` and ``SIGHUP`` raise :class:`Interrupted` (main thread
    only; the previous handlers come back after)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    old = {}
    for name in names:
        num = getattr(signal, name)
        old[num] = signal.signal(num, _raise_interrupted)
    try:
        yield
    finally:
        for num, handler in old.items():
            signal.signal(num, handler)


def _silence_stdout() -> None:
    """After a broken pipe, point stdout at /dev/null so the interpreter's final flush does
    not complain."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def isolate_children() -> None:
    """Every Python process started from here on (multiprocessing's resource tracker and
    spawned workers, Dask's nannies and workers: ``python -c ...``) starts without the working
    directory on ``sys.path`` (``PYTHONSAFEPATH``, Python 3.11's ``-P``), so that a
    ``signal.py`` lying there is not run as the standard library's."""
    os.environ["PYTHONSAFEPATH"] = "1"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    isolate_children()
    from cagegrasp.planner.cli.commands import COMMANDS

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error (already printed)
        return exc.code if isinstance(exc.code, int) else 2
    if args.command is None:
        parser.print_help()
        return 2
    with _signals_as_interrupts():
        try:
            return COMMANDS[args.command](args)
        except Interrupted as exc:
            name = signal.Signals(exc.signum).name
            sys.stderr.write(f"{PROG}: stopped by {name}\n")
            return 128 + exc.signum
        except KeyboardInterrupt:
            sys.stderr.write(f"{PROG}: interrupted\n")
            return 130
        except BrokenPipeError:  # the reader went away (e.g. piped into head)
            _silence_stdout()
            return 0
        except CagegraspError as exc:
            kind = "solver: " if type(exc).__name__ == "SolverError" else ""
            sys.stderr.write(f"{PROG}: error: {kind}{exc}\n")
            return exc.exit_code
