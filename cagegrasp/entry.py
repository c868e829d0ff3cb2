"""The ``cagegrasp`` console script: signals handled before the heavy imports.

Importing the command line imports numpy, trimesh and more (a second or two on a cold
start); a Ctrl-C then would end in a traceback, or be swallowed by a library's optional
import.  Here the signals are handled first (:mod:`cagegrasp.interrupts`), then the command
line is imported and run.
"""

from __future__ import annotations

import signal
import sys

__all__ = ["main"]


def main() -> int:
    """Run the command line (``cagegrasp``, ``python -m cagegrasp``); the exit code."""
    from cagegrasp import interrupts

    with interrupts.handled():
        try:
            from cagegrasp.planner.cli import main as cli_main
            from cagegrasp.planner.cli import stopped
        except (KeyboardInterrupt, Exception) as exc:
            # an import cut short by a signal, or broken by it (a module left half made)
            signum = getattr(exc, "signum", None) or interrupts.received()
            if signum is None and isinstance(exc, KeyboardInterrupt):
                signum = 2
            if signum is None:
                raise
            name = "interrupted" if signum == 2 else f"stopped by {signal.Signals(signum).name}"
            sys.stderr.write(f"cagegrasp: {name}\n")
            return 128 + signum
        try:
            interrupts.check()  # swallowed by an import
            status = cli_main(sys.argv[1:])
        except KeyboardInterrupt as exc:  # between the imports and the command's own handling
            status = stopped(getattr(exc, "signum", 2))
    interrupts.until_exit("cagegrasp")  # the shutdown that follows (atexit callbacks)
    if status >= 128:  # stopped, and said so: what libraries say while shutting down is noise
        interrupts.quiet_shutdown()
    return status
