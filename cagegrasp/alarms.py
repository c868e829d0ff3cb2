"""A wall-clock limit on a block of library code that has no checkpoints of its own.

Mesh intake spends its time inside trimesh and numpy (loading, merging, repair, remesh), with
nowhere to ask "is time up?".  :func:`time_limit` arms ``SIGALRM`` for the block: past the
limit, :class:`TimeLimitError` is raised in the main thread wherever it is, and raised again
when the block ends if a library swallowed it (as :mod:`cagegrasp.interrupts` does for
Ctrl-C).  Outside the main thread, or where the platform has no ``setitimer``, the block runs
without the limit.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

from cagegrasp.errors import InputError

__all__ = ["TimeLimitError", "time_limit"]


#: Seconds between the alarm's rings once the limit is past (until the block has ended).
REPEAT_S = 0.05


class TimeLimitError(InputError):
    """A stage ran past its time limit (exit code 2: the user can raise the limit, or give a
    smaller input)."""


@contextlib.contextmanager
def time_limit(seconds: float | None, message: str) -> Iterator[None]:
    """Raise :class:`TimeLimitError` with ``message`` if the block runs past ``seconds``.

    Parameters
    ----------
    seconds : float or None
        ``None``: no limit.
    message : str
        The error's one line.

    Notes
    -----
    An alarm armed before (the caller's own) is put back afterwards, with the time it has left;
    a block nested in another limited block keeps the shorter of the two limits.
    """
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if seconds is None or not usable:
        yield
        return
    fired: list[bool] = []

    def on_alarm(signum, frame):
        fired.append(True)
        raise TimeLimitError(message)

    left, _ = signal.getitimer(signal.ITIMER_REAL)
    if left and left < seconds:  # an outer limit comes first: it stays in charge
        yield
        return
    old = signal.signal(signal.SIGALRM, on_alarm)
    old_hook = sys.unraisablehook

    def unraisable(info):  # raised where Python cannot raise (a weakref or gc callback)
        if not isinstance(info.exc_value, TimeLimitError):
            old_hook(info)

    sys.unraisablehook = unraisable
    # past the limit the alarm rings again every REPEAT_S: a raise that landed where it is
    # swallowed (a library's except, a weakref callback) is raised again soon after
    signal.setitimer(signal.ITIMER_REAL, float(seconds), REPEAT_S)
    try:
        yield
    except TimeLimitError:
        raise
    except BaseException:
        if fired:  # the block failed on the way out of an interruption: the limit's doing
            raise TimeLimitError(message) from None
        raise
    finally:
        remaining, _ = signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
        sys.unraisablehook = old_hook
        if left:  # the outer alarm, with what it has left
            spent = seconds - remaining if not fired else seconds
            signal.setitimer(signal.ITIMER_REAL, max(left - spent, 1e-3))
    if fired:  # swallowed on the way by a library
        raise TimeLimitError(message)
