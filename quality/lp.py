"""Thin layer over highspy: silent HiGHS instances, dense one-shot LPs and status mapping.

Every LP of the measure goes through here, so that options (tolerances, no presolve, one
thread) and the reading of HiGHS's model status are decided once.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cagegrasp.errors import SolverError
from cagegrasp.quality import tolerances as tol

try:  # the plain C++ class: highspy.Highs() prints a banner on construction
    from highspy._core import _Highs as _HighsClass
except ImportError:  # pragma: no cover - other highspy layouts
    from highspy import Highs as _HighsClass
import highspy

__all__ = [
    "INF",
    "LPClock",
    "LPResult",
    "LPStatus",
    "dense_lp",
    "new_highs",
    "read_result",
    "release_highs",
    "solve_dense",
]

INF = float(highspy.kHighsInf)
_MS = highspy.HighsModelStatus


class LPStatus:
    """Outcomes of an LP, as plain strings (also used in output)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"


@dataclass(frozen=True)
class LPResult:
    """Outcome of one LP: ``status`` (:class:`LPStatus`), objective ``value`` and solution ``x``.

    ``value`` and ``x`` are ``None`` unless the status is optimal; ``row_dual`` and
    ``col_dual`` (lists, as HiGHS gives them, with its signs: ``col_dual = c - A^T row_dual``
    of the minimisation posed) only when asked for.
    """

    status: str
    value: float | None = None
    x: np.ndarray | None = None
    row_dual: list | None = None
    col_dual: list | None = None


class LPClock:
    """Seconds spent inside HiGHS (``run``, fallbacks included) and the runs, accumulated
    over the LPs of one model: the measure's profile splits its time into this and the Python
    around it."""

    __slots__ = ("runs", "seconds")

    def __init__(self):
        self.seconds = 0.0
        self.runs = 0

    def run(self, h) -> None:
        t0 = time.perf_counter()
        h.run()
        self.seconds += time.perf_counter() - t0
        self.runs += 1


_NO_CLOCK = LPClock()  # for callers that do not keep one


def new_highs():
    """A silent HiGHS instance with the project's options: simplex, no presolve, one thread;
    one given back by :func:`release_highs` when there is one (constructing an instance costs
    more than a warm re-solve; the caller passes it a model, which clears any earlier state).

    Presolve is off because the LPs are tiny and are re-solved many times after small
    changes (presolve would discard the warm basis), and because without it HiGHS tells an
    unbounded LP from an infeasible one directly.
    """
    if _FREE:
        return _FREE.pop()
    h = _HighsClass()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("presolve", "off")
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("threads", 1)
    # A warm start can, rarely, send the simplex into a very long walk (seen after switching
    # the objective sense); the limit turns that into a status the fallbacks of read_result
    # handle by solving from scratch.
    h.setOptionValue("simplex_iteration_limit", tol.LP_ITERATION_LIMIT)
    h.setOptionValue("primal_feasibility_tolerance", tol.LP_FEASIBILITY_TOL)
    h.setOptionValue("dual_feasibility_tolerance", tol.LP_FEASIBILITY_TOL)
    return h


#: Instances given back by :func:`release_highs`, at most :data:`_FREE_MAX` (per process).
_FREE: list = []
_FREE_MAX = 16


def release_highs(h) -> None:
    """Give back an instance from :func:`new_highs` that its owner no longer uses (its model
    and basis are replaced by the next owner's ``passModel``; the options are the project's,
    as every change of them is undone where it is made)."""
    if h is not None and len(_FREE) < _FREE_MAX:
        _FREE.append(h)


#: What to try, in order, when HiGHS ends in a state other than optimal / infeasible /
#: unbounded (seen: "Unknown" from the dual simplex on small unbounded LPs): solve again from
#: scratch, then with the primal simplex, then with presolve.  Options are restored after.
_FALLBACKS = ({}, {"simplex_strategy": 4}, {"presolve": "on"})
_DEFAULTS = {"simplex_strategy": 1, "presolve": "off"}


def read_result(
    h,
    want_x: bool = False,
    sense: float = 1.0,
    clock: LPClock | None = None,
    want_duals: bool = False,
) -> LPResult:
    """Run ``h`` and read its outcome.

    Parameters
    ----------
    h : highspy Highs
        A model ready to run.
    want_x : bool
        Also return the column values.
    sense : float
        Multiplier applied to the objective value (``-1`` when a maximisation was posed as
        minimising the negated objective).
    clock : LPClock, optional
        Accumulates the time inside HiGHS.
    want_duals : bool
        Also return the row and column duals of an optimum.

    Raises
    ------
    SolverError
        If HiGHS ends in any state other than optimal, infeasible or unbounded, even after the
        fallbacks of ``_FALLBACKS``.
    """
    clock = clock or _NO_CLOCK
    clock.run(h)
    status = h.getModelStatus()
    if status not in _DECIDED:
        for options in _FALLBACKS:
            h.clearSolver()
            for key, value in options.items():
                h.setOptionValue(key, value)
            clock.run(h)
            status = h.getModelStatus()
            for key in options:
                h.setOptionValue(key, _DEFAULTS[key])
            if status in _DECIDED:
                break
        else:
            raise SolverError(f"HiGHS ended with status {h.modelStatusToString(status)}")
        h.clearSolver()  # the next solve starts clean too
    if status == _MS.kOptimal:
        value = sense * float(h.getObjectiveValue())
        if want_duals:
            sol = h.getSolution()
            x = np.array(sol.col_value) if want_x else None
            return LPResult(LPStatus.OPTIMAL, value, x, sol.row_dual, sol.col_dual)
        x = np.array(h.getSolution().col_value) if want_x else None
        return LPResult(LPStatus.OPTIMAL, value, x)
    if status == _MS.kInfeasible:
        return LPResult(LPStatus.INFEASIBLE)
    if status == _MS.kUnbounded:
        return LPResult(LPStatus.UNBOUNDED)
    return _split_unbounded_or_infeasible(h, want_x, sense)


_DECIDED = (_MS.kOptimal, _MS.kInfeasible, _MS.kUnbounded, _MS.kUnboundedOrInfeasible)


def _split_unbounded_or_infeasible(h, want_x: bool, sense: float) -> LPResult:
    """Decide between infeasible and unbounded by solving the feasibility problem."""
    lp = h.getLp()
    costs = np.array(lp.col_cost_, dtype=float)
    h.changeColsCost(len(costs), np.arange(len(costs), dtype=np.int32), np.zeros(len(costs)))
    h.clearSolver()
    h.run()
    feasible = h.getModelStatus() == _MS.kOptimal
    h.changeColsCost(len(costs), np.arange(len(costs), dtype=np.int32), costs)
    h.clearSolver()
    if not feasible:
        return LPResult(LPStatus.INFEASIBLE)
    return LPResult(LPStatus.UNBOUNDED)


def solve_dense(
    c: np.ndarray,
    a: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    col_lower: np.ndarray,
    col_upper: np.ndarray,
    maximize: bool = False,
    want_x: bool = False,
) -> LPResult:
    """Solve ``min (or max) c^T x`` s.t. ``row_lower <= A x <= row_upper`` and the column bounds.

    A fresh model each call, solved cold (the reference path uses this; the fast path keeps
    persistent models and warm starts).  Infinite bounds are given as ``numpy.inf``.

    Parameters
    ----------
    c : ndarray, shape (n,)
    a : ndarray, shape (m, n)
    row_lower, row_upper : ndarray, shape (m,)
    col_lower, col_upper : ndarray, shape (n,)
    maximize : bool
    want_x : bool
    """
    sense = -1.0 if maximize else 1.0
    lp = dense_lp(sense * np.asarray(c, dtype=float), a, row_lower, row_upper, col_lower, col_upper)
    h = _shared_highs()
    h.passModel(lp)  # replaces the model and discards any basis: a cold solve
    return read_result(h, want_x=want_x, sense=sense)


_SHARED = []


def _shared_highs():
    """One HiGHS instance per process for :func:`solve_dense` (its options never change)."""
    if not _SHARED:
        _SHARED.append(new_highs())
    return _SHARED[0]


def dense_lp(
    c: np.ndarray,
    a: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    col_lower: np.ndarray,
    col_upper: np.ndarray,
):
    """A ``highspy.HighsLp`` (minimise ``c^T x``) from a dense matrix, shape (m, n), stored
    column-wise with its nonzeros only; infinite bounds may be given as ``numpy.inf``."""
    a = np.asarray(a, dtype=float)
    m, n = a.shape
    lp = highspy.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = m
    lp.col_cost_ = np.asarray(c, dtype=float)
    lp.col_lower_ = _finite_or_inf(col_lower)
    lp.col_upper_ = _finite_or_inf(col_upper)
    lp.row_lower_ = _finite_or_inf(row_lower)
    lp.row_upper_ = _finite_or_inf(row_upper)
    cols, rows = np.nonzero(a.T)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=n))]).astype(
        np.int32
    )
    lp.a_matrix_.index_ = rows.astype(np.int32)
    lp.a_matrix_.value_ = a.T[cols, rows]
    return lp


def _finite_or_inf(v) -> np.ndarray:
    v = np.asarray(v, dtype=float).copy()
    v[v == np.inf] = INF
    v[v == -np.inf] = -INF
    return v
