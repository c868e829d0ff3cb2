"""The escape search (OMPL 2.x + FCL): the geometric cross-check of a grasp.

:func:`escape_search` runs one search of an :class:`EscapeProblem` in a worker process and
returns an :class:`EscapeResult`; :func:`agreement` compares it with the measure.  OMPL is
imported in the worker only.
"""

from cagegrasp.planner.escape.agreement import OUTCOMES, Agreement, agreement, rigid_frictionless
from cagegrasp.planner.escape.report import escape_plan, escape_report
from cagegrasp.planner.escape.search import (
    MAX_TIME_S,
    PLANNERS,
    RUN_GRACE_S,
    EscapeProblem,
    EscapeResult,
    escape_search,
    hard_limit_s,
)

__all__ = [
    "MAX_TIME_S",
    "OUTCOMES",
    "PLANNERS",
    "RUN_GRACE_S",
    "Agreement",
    "EscapeProblem",
    "EscapeResult",
    "agreement",
    "escape_plan",
    "escape_report",
    "escape_search",
    "hard_limit_s",
    "rigid_frictionless",
]
