"""The ``cagegrasp`` command line.

Exit codes: 0 success; 1 a failure inside (a solver, a worker process, writing output);
2 bad input (``cagegrasp: error: ...`` on stderr, one line); 130 interrupted (Ctrl-C), 143
terminated (``SIGTERM``), 129 hung up (``SIGHUP``): each of these signals is handled like
Ctrl-C, so files being written are left as they were and workers are stopped.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence

from cagegrasp.errors import CagegraspError
from cagegrasp.interrupts import Interrupted, handled, received
from cagegrasp.planner.cli.parsers import PROG, build_parser

__all__ = ["Interrupted", "main"]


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


def stopped(signum: int) -> int:
    """Say how the command was stopped, one line on stderr; the exit code, ``128 + signum``."""
    if signum == signal.SIGINT:
        sys.stderr.write(f"{PROG}: interrupted\n")
    else:
        sys.stderr.write(f"{PROG}: stopped by {signal.Signals(signum).name}\n")
    return 128 + signum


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
    with handled():
        try:
            status = COMMANDS[args.command](args)
            signum = received()  # swallowed on the way by a library: the command ends so
            if signum is not None:
                raise Interrupted(signum)
            return status
        except KeyboardInterrupt as exc:
            return stopped(getattr(exc, "signum", signal.SIGINT))
        except BrokenPipeError:  # the reader went away (e.g. piped into head)
            _silence_stdout()
            return 0
        except CagegraspError as exc:
            signum = received()
            if signum is not None:  # an error the interruption caused (an import cut short
                return stopped(signum)  # reads as a missing extra): stopped
            kind = "solver: " if type(exc).__name__ == "SolverError" else ""
            sys.stderr.write(f"{PROG}: error: {kind}{exc}\n")
            return exc.exit_code
        except Exception:
            signum = received()
            if signum is not None:  # as above: what breaks after a signal is its doing
                return stopped(signum)
            raise
