"""Ranking planned grasps (paper section 4.1.1).

The order, best first:

1. grasps that hold, then grasps that hold whose evaluation was pruned below the top (their
   ``z`` only bounded; :func:`cagegrasp.planner.planning.plan`), then grasps that do not
   hold, then candidates whose evaluation failed;
2. among grasps that hold, larger ``z = min_i z_i`` first (every direction blocked, ``z = inf``,
   first of all);
3. near-ties: a run of grasps whose ``z`` lies within a relative :data:`TIE_RTOL` of the run's
   first (largest) ``z`` is ordered by the larger sum of the finite ``z_i`` (the paper's
   "amount"), as section 4.1.1 argues;
4. then by candidate index, so the order is total and deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, TypeVar

__all__ = ["TIE_RTOL", "Rankable", "rank_order"]

#: Relative difference of ``z`` under which two grasps count as tied (then the sum decides).
#: Far above the LPs' accuracy (about 1e-8 relative), far below any difference that matters.
TIE_RTOL = 1e-6


class Rankable(Protocol):
    """What ranking reads of a grasp."""

    @property
    def rank_status(self) -> int:
        """0 holds, 1 pruned, 2 does not hold, 3 evaluation failed (only 0 reads ``z``)."""

    @property
    def z(self) -> float | None:
        """``min_i z_i``, N (``inf``: every direction blocked); read only for status 0."""

    @property
    def sum_finite(self) -> float | None:
        """Sum of the finite ``z_i``, N."""

    @property
    def candidate_index(self) -> int:
        """The last tie-break."""


T = TypeVar("T", bound=Rankable)


def rank_order(items: Sequence[T]) -> list[T]:
    """``items`` in rank order (see the module docstring)."""

    def first_key(item: T):
        holds = item.rank_status == 0
        return (item.rank_status, -_held_z(item) if holds else 0.0, item.candidate_index)

    ordered = sorted(items, key=first_key)
    out: list[T] = []
    k = 0
    while k < len(ordered):
        end = k + 1
        if ordered[k].rank_status == 0:
            lead = _held_z(ordered[k])
            while (
                end < len(ordered)
                and ordered[end].rank_status == 0
                and _tied(lead, _held_z(ordered[end]))
            ):
                end += 1
        run = ordered[k:end]
        if len(run) > 1:
            run = sorted(run, key=lambda it: (-(it.sum_finite or 0.0), it.candidate_index))
        out.extend(run)
        k = end
    return out


def _held_z(item: Rankable) -> float:
    """The ``z`` of a grasp that holds (``rank_status`` 0), which has one."""
    z = item.z
    assert z is not None, "a grasp that holds has its z"
    return z


def _tied(lead: float, other: float) -> bool:
    if lead == other:
        return True
    if not (math.isfinite(lead) and math.isfinite(other)):
        return False
    return abs(lead - other) <= TIE_RTOL * max(abs(lead), abs(other), 1e-12)
