"""Limits on the measure's input and work, in one place, each with its reason.

A limit turns a computation that would run for hours or exhaust memory into a clear error
naming what to change; none of them cuts an answer short silently.  Physical ranges catch unit
mistakes and values at which the LPs' fixed tolerances would no longer mean what they say.
"""

from __future__ import annotations

import math
import time

from cagegrasp.errors import InputError, SolverError

__all__ = [
    "DEFAULT_TIME_LIMIT_S",
    "MAX_CONE_EDGES",
    "MAX_CONTACTS",
    "MAX_DIRECTIONS",
    "MAX_ENUMERATE_MODES",
    "Deadline",
    "check_range",
]

#: Wall-clock seconds one grasp's evaluation may take by default (``time_limit_s``,
#: ``--time-limit``).  Every grasp of the paper takes well under a second on the fast path;
#: the slowest seeded 3D grasps of the tests take about 5 s on the literal path.
DEFAULT_TIME_LIMIT_S = 60.0

#: Point contacts of one grasp.  The mode search and the LPs grow with the contacts; a
#: four-finger hand with pads has 16, and 64 is far beyond any hand.
MAX_CONTACTS = 64

#: Edges of a friction pyramid (3D).  A 64-edge pyramid approximates the cone to 0.12 % in
#: radius; more edges only cost time (each is an LP column per contact).
MAX_CONE_EDGES = 64

#: Disturbance directions of one evaluation.  Each direction is one search; 10,000 give a
#: dense sampling even of the 6D wrench sphere, at minutes per grasp.
MAX_DIRECTIONS = 10_000

#: Modes the literal path (``method="enumerate"``) may list: it holds every mode in memory and
#: solves LPs for each.  ``9**6`` is a 6-contact 3D grasp (hours of LPs already); the fast path
#: has no such limit.
MAX_ENUMERATE_MODES = 9**6

#: Accepted magnitudes of the physical inputs (SI).  Outside them the input is almost surely
#: in the wrong units, and the LPs' absolute tolerances (1e-9 N) would decide the answer.
RANGES = {
    "mass": (1e-6, 1e5),  # kg: a milligram to a hundred tonnes
    "gyration": (1e-6, 1e3),  # m: radius of gyration sqrt(J / M)
    "position": (0.0, 1e3),  # m: contact distance from the COM
    "friction": (0.0, 10.0),  # Coulomb mu; real pairs stay below about 2
    "force": (0.0, 1e9),  # N: known wrench components and finite joint limits
}


def check_range(name: str, value: float, what: str | None = None) -> None:
    """Refuse a physical value outside :data:`RANGES` (absolute value for positions and
    forces).

    Raises
    ------
    InputError
    """
    lo, hi = RANGES[name]
    x = abs(value) if name in ("position", "force") else value
    if not (math.isfinite(x) and lo <= x <= hi):
        label = what or name
        raise InputError(f"{label} {value!r} is outside the accepted range {lo:g}-{hi:g} (SI)")


class Deadline:
    """A wall-clock budget for one evaluation.

    Parameters
    ----------
    seconds : float or None
        ``None``: no limit.

    Raises
    ------
    InputError
        ``seconds`` is not a positive number.
    """

    __slots__ = ("end", "seconds")

    def __init__(self, seconds: float | None):
        if seconds is not None and not (
            isinstance(seconds, int | float) and not isinstance(seconds, bool) and seconds > 0
        ):
            raise InputError(
                f"time_limit_s must be a positive number of s or None, got {seconds!r}"
            )
        self.seconds = seconds
        self.end = math.inf if seconds is None else time.monotonic() + float(seconds)

    def check(self) -> None:
        """Raise when the budget is spent.

        Raises
        ------
        SolverError
        """
        if time.monotonic() > self.end:
            raise self.error()

    def error(self) -> SolverError:
        """The error of a spent budget (raised by :meth:`check`, and by the compiled search
        when it finds the budget spent)."""
        return SolverError(
            f"gave up: the time limit of {self.seconds:g} s per grasp was reached "
            "(raise it with --time-limit, or time_limit_s in Python)"
        )
