"""The escape check of grasps as the documents hold it: one search of a grasp with its
:func:`~cagegrasp.planner.escape.agreement.agreement`, in JSON form, and the check of a plan's
kept grasps (``plan --escape``)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from contextlib import AbstractContextManager

from cagegrasp.planner.escape.agreement import agreement
from cagegrasp.planner.escape.search import EscapeProblem, escape_search

__all__ = ["escape_plan", "escape_report"]


def escape_report(
    problem: EscapeProblem,
    grasp,
    directions,
    runs: int,
    time_limit: float,
    seed: int,
    planner: str = "rrtconnect",
    energy: bool = False,
    timings: bool = True,
) -> dict:
    """An escape search of one grasp (:func:`~cagegrasp.planner.escape.escape_search`) with
    its agreement with the measure, JSON form: the search's fields (its timings only with
    ``timings``: a grasps document holds none) and ``agreement``.

    Parameters
    ----------
    problem : EscapeProblem
    grasp : Grasp
        What the measure evaluated (COM frame, SI).
    directions : str or array_like
        The measure's disturbance directions (``paper``, ``uniform:N``, ..., or an array of
        them, shape (K, 3) or (K, 6)).
    runs, time_limit, seed, planner, energy
        Of :func:`~cagegrasp.planner.escape.escape_search` (``time_limit`` in s per run).
    """
    res = escape_search(problem, runs, time_limit, seed, planner, energy)
    out = res.to_dict(timings=timings)
    out["agreement"] = agreement(grasp, res.escaped, directions).to_dict()
    return out


def escape_plan(
    result,
    runs: int,
    time_limit: float,
    seed: int,
    step: Callable[[str], AbstractContextManager] | None = None,
) -> None:
    """The escape check of every kept grasp of a plan (``plan --escape``): each
    :class:`~cagegrasp.planner.planning.PlannedGrasp` of ``result.top`` gets its
    :func:`escape_report` (RRT-Connect, no energy search, no timings) as ``escape``.
    ``step(label)``: a context around each search (e.g. a progress line)."""
    for pg in result.top:
        with (step or _no_step)(f"escape search of rank {pg.rank}"):
            pg.escape = escape_report(
                EscapeProblem.of(result, pg),
                pg.grasp,
                result.settings.directions,
                runs,
                time_limit,
                seed,
                timings=False,
            )


def _no_step(label: str) -> AbstractContextManager:
    return contextlib.nullcontext()
