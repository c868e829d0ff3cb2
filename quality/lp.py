"""The LP solvers of the measure: a table of backends, persistent models, and HiGHS.

Every LP of the measure goes through here, so that options (tolerances, no presolve, one
thread) and the reading of a solver's status are decided once.

* :data:`BACKENDS` names the LP backends (qpsolvers' table of solvers is the model), picked by
  the environment variable ``CAGEGRASP_LP`` (:func:`default_backend`; tests use it to hold
  the two equal):

  - ``"compiled"`` (the default): the compiled measure (``quality/cpp/``) on its dense
    bounded-variable simplex (``quality/cpp/simplex.cpp``), warm started from the last basis
    or a given one.  An LP it cannot settle (its iteration limit, a basis it cannot repair,
    an answer that fails its check on a fresh factorisation) is solved cold by HiGHS
    (:class:`HighsFallback`), whose answer (status, values, duals, dual ray) the simplex
    takes as its own: the fallback, per LP, counted in the result's ``stats.lp_fallbacks``;
  - ``"highs"``: the same compiled measure with every LP solved by HiGHS (the simplex's
    iteration limit 0).

* :func:`new_model` builds a persistent LP (``min c^T x``, ``row_lo <= A x <= row_hi``,
  column bounds) for the Python models of the measure, on a backend's :class:`LPModel`
  (:class:`CompiledModel`, with the same fallback, or :class:`HighsModel`).
* :func:`solve_dense` solves one LP cold with HiGHS: the reference path's solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from cagegrasp.errors import SolverError
from cagegrasp.quality import tolerances as tol

try:  # the plain C++ class: highspy.Highs() prints a banner on construction
    from highspy._core import _Highs as _HighsClass
except ImportError:  # pragma: no cover - other highspy layouts
    from highspy import Highs as _HighsClass
import highspy

__all__ = [
    "BACKENDS",
    "INF",
    "Backend",
    "HighsFallback",
    "LPClock",
    "LPModel",
    "LPResult",
    "LPStatus",
    "compiled_call",
    "default_backend",
    "dense_lp",
    "new_highs",
    "new_model",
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
    try:  # (not "if _FREE: pop": the workers of robustness_batch call this from threads)
        return _FREE.pop()
    except IndexError:
        pass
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
_FALLBACKS: tuple[dict[str, object], ...] = ({}, {"simplex_strategy": 4}, {"presolve": "on"})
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
    status, retried = _settle(h, clock or _NO_CLOCK)
    res = _read(h, status, want_x, sense, want_duals)
    if retried:
        h.clearSolver()  # the next solve starts clean too (after the answer is read: it goes)
    return res


def _settle(h, clock: LPClock):
    """Run ``h`` until HiGHS decides the LP, with the retries of :data:`_FALLBACKS`: the model
    status and whether a retry was needed (then the caller clears the solver once it has read
    the answer).

    Raises
    ------
    SolverError
        If no retry decides it.
    """
    clock.run(h)
    status = h.getModelStatus()
    if status in _DECIDED:
        return status, False
    for options in _FALLBACKS:
        h.clearSolver()
        for key, value in options.items():
            h.setOptionValue(key, value)
        clock.run(h)
        status = h.getModelStatus()
        for key in options:
            h.setOptionValue(key, _DEFAULTS[key])
        if status in _DECIDED:
            return status, True
    raise SolverError(f"HiGHS ended with status {h.modelStatusToString(status)}")


def _read(h, status, want_x: bool, sense: float, want_duals: bool) -> LPResult:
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


_SHARED: list[Any] = []  # a HiGHS instance (highspy has no types)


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


# -- persistent models ------------------------------------------------------------------------


class LPModel:
    """A persistent LP, ``min c^T x`` s.t. ``row_lo <= A x <= row_hi``, ``col_lo <= x <=
    col_hi``, that keeps its basis between solves; made by :func:`new_model`.

    Infinite bounds are ``numpy.inf``.  Changes keep the basis (a warm start); ``basis()``
    returns an opaque snapshot that ``set_basis`` restores on the same model.

    Attributes
    ----------
    clock : LPClock
        Time inside the solver and the runs.
    fallbacks : int
        LPs the backend could not settle and HiGHS solved instead (compiled backend only).
    """

    name = ""
    clock: LPClock  # each backend makes its own

    @property
    def fallbacks(self) -> int:
        """LPs the backend could not settle and HiGHS solved instead: none here (the compiled
        backend counts its own)."""
        return 0

    def set_coeff(self, row: int, col: int, value: float) -> None:
        raise NotImplementedError

    def set_rows_bounds(self, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        raise NotImplementedError

    def set_col_bounds(self, col: int, lo: float, hi: float) -> None:
        raise NotImplementedError

    def set_cost(self, col: int, value: float) -> None:
        raise NotImplementedError

    def set_costs(self, cols: np.ndarray, values: np.ndarray) -> None:
        raise NotImplementedError

    def basis(self):
        raise NotImplementedError

    def set_basis(self, basis) -> None:
        raise NotImplementedError

    def solve(self, want_x: bool = False, sense: float = 1.0, want_duals: bool = False):
        """Solve from the current basis: an :class:`LPResult` (``value`` times ``sense``)."""
        raise NotImplementedError

    def dual_ray(self) -> np.ndarray | None:
        """After an infeasible solve: a vector ``y`` over the rows with ``y^T A = 0`` on the
        free columns and ``y . s`` of one sign over the row bounds (either sign), or
        ``None``."""
        raise NotImplementedError

    def release(self) -> None:
        """The model will not be solved again (a HiGHS instance goes back for reuse)."""


class HighsModel(LPModel):
    """:class:`LPModel` on a HiGHS instance (:func:`new_highs`)."""

    name = "highs"

    def __init__(self, cost, a, row_lo, row_hi, col_lo, col_hi, lp=None):
        self._lp = lp if lp is not None else dense_lp(cost, a, row_lo, row_hi, col_lo, col_hi)
        self._h = new_highs()
        self._h.passModel(self._lp)
        self.clock = LPClock()

    def set_coeff(self, row, col, value):
        self._h.changeCoeff(row, col, value)

    def set_rows_bounds(self, rows, lo, hi):
        lo = np.where(lo == -np.inf, -INF, lo)
        hi = np.where(hi == np.inf, INF, hi)
        self._h.changeRowsBounds(len(rows), np.asarray(rows, dtype=np.int32), lo, hi)

    def set_col_bounds(self, col, lo, hi):
        self._h.changeColBounds(col, -INF if lo == -np.inf else lo, INF if hi == np.inf else hi)

    def set_cost(self, col, value):
        self._h.changeColCost(col, value)

    def set_costs(self, cols, values):
        self._h.changeColsCost(len(cols), np.asarray(cols, dtype=np.int32), values)

    def basis(self):
        return self._h.getBasis()

    def set_basis(self, basis):
        self._h.setBasis(basis)

    def solve(self, want_x=False, sense=1.0, want_duals=False):
        return read_result(
            self._h, want_x=want_x, sense=sense, clock=self.clock, want_duals=want_duals
        )

    def dual_ray(self):
        _, has_ray, ray = self._h.getDualRay()
        return np.asarray(ray, dtype=float) if has_ray else None

    def release(self):
        release_highs(self._h)
        self._h = None


class CompiledModel(LPModel):
    """:class:`LPModel` on the compiled core's dense simplex (``quality/cpp/simplex.hpp``),
    with a :class:`HighsFallback` for an LP it cannot settle."""

    name = "compiled"

    def __init__(self, cost, a, row_lo, row_hi, col_lo, col_hi, lp=None):
        from cagegrasp.quality import _core

        self._core = _core
        self._m = _core.DenseLP(
            np.asarray(a, dtype=float),
            np.asarray(cost, dtype=float),
            np.asarray(col_lo, dtype=float),
            np.asarray(col_hi, dtype=float),
            np.asarray(row_lo, dtype=float),
            np.asarray(row_hi, dtype=float),
        )
        self._m.primal_tol = tol.LP_FEASIBILITY_TOL
        self._m.dual_tol = tol.LP_FEASIBILITY_TOL
        self._m.iteration_limit = tol.LP_ITERATION_LIMIT
        self._fallback = HighsFallback()
        self._m.set_fallback(self._fallback)
        self.clock = LPClock()
        self._ray = None
        m = self._m
        self.set_coeff = m.set_coeff
        self.set_rows_bounds = m.set_rows_bounds
        self.set_col_bounds = m.set_col_bounds
        self.set_cost = m.set_cost
        self.set_costs = m.set_costs
        self.basis = m.basis
        self.set_basis = m.set_basis

    @property
    def fallbacks(self) -> int:
        """LPs the dense simplex could not settle, answered by HiGHS."""
        return self._m.fallbacks

    def solve(self, want_x=False, sense=1.0, want_duals=False):
        m, clock = self._m, self.clock
        t0 = time.perf_counter()
        status = compiled_call(m.solve)
        clock.seconds += time.perf_counter() - t0  # (the fallback's time included)
        clock.runs += 1
        core = self._core
        self._ray = None
        if status == core.OPTIMAL:
            x = m.col_values() if want_x else None
            value = sense * m.objective
            if want_duals:
                return LPResult(
                    LPStatus.OPTIMAL, value, x, m.row_duals().tolist(), m.col_duals().tolist()
                )
            return LPResult(LPStatus.OPTIMAL, value, x)
        if status == core.INFEASIBLE:
            self._ray = m.dual_ray()
            return LPResult(LPStatus.INFEASIBLE)
        return LPResult(LPStatus.UNBOUNDED)

    def dual_ray(self):
        return self._ray

    def release(self):
        self._fallback.release()


def compiled_call(fn, *args):
    """``fn(*args)``, a solve of the compiled core whose LPs have a fallback solver (e.g.
    ``DenseLP.solve``), with :class:`~cagegrasp.errors.SolverError` for its
    ``_core.NeedsFallback``: an LP neither the simplex nor the fallback settled (the message
    says why)."""
    from cagegrasp.quality import _core

    try:
        return fn(*args)
    except _core.NeedsFallback as exc:
        raise SolverError(str(exc)) from None


class HighsFallback:
    """The fallback solver of the compiled core's dense simplex: an LP the simplex could not
    settle (its iteration limit, a basis it could not repair, an answer failing its check),
    as it stands, solved cold by HiGHS (:func:`new_highs`, the retries of :func:`read_result`).

    The core calls it (``DenseLP.set_fallback``, ``_core.measure_grasp(..., fallback)``; see
    ``quality/cpp/py_fallback.hpp``) with the GIL taken, and installs the answer as the
    simplex's own: status, values, duals, ray; the simplex counts it and starts its next solve
    from the slack basis.  One instance serves one evaluation or one model at a time: it keeps
    one HiGHS instance, taken on first use and given back by :meth:`release`.

    Attributes
    ----------
    clock : LPClock
        Time inside HiGHS and its runs.
    """

    def __init__(self):
        self._h = None
        self.clock = LPClock()

    def __call__(self, a, cost, col_lo, col_hi, row_lo, row_hi):
        """Solve ``min cost^T x`` s.t. ``row_lo <= a x <= row_hi``, ``col_lo <= x <= col_hi``.

        Parameters
        ----------
        a : ndarray, shape (m, n)
        cost, col_lo, col_hi : ndarray, shape (n,)
        row_lo, row_hi : ndarray, shape (m,)
            Infinite bounds as ``numpy.inf``.

        Returns
        -------
        status : int
            ``_core.OPTIMAL``, ``_core.INFEASIBLE`` or ``_core.UNBOUNDED``.
        x : ndarray, shape (n + m,), or None
            An optimum: the columns, then the rows' values ``a x``.
        row_dual : ndarray, shape (m,), or None
            An optimum's row duals ``y``, HiGHS's signs: ``c - a^T y`` are the column duals.
        ray : ndarray, shape (m,), or None
            An infeasible LP's dual ray from HiGHS (when it has one): ``y`` with
            ``min y . s`` over the row bounds greater than ``max (a^T y) . x`` over the column
            bounds, which proves the LP infeasible (for free or fixed columns: ``a^T y = 0``
            on the free ones and ``y . s > 0`` over the row bounds, the certificate the
            kinematic model keeps).

        Raises
        ------
        SolverError
            If HiGHS does not decide the LP either (the core then raises its
            ``NeedsFallback`` with this message).
        """
        from cagegrasp.quality import _core as core

        if self._h is None:
            self._h = new_highs()
        h = self._h
        h.passModel(dense_lp(cost, a, row_lo, row_hi, col_lo, col_hi))  # a cold solve
        status, _ = _settle(h, self.clock)
        if status == _MS.kOptimal:
            sol = h.getSolution()
            x = np.concatenate([np.asarray(sol.col_value), np.asarray(sol.row_value)])
            return core.OPTIMAL, x, np.asarray(sol.row_dual, dtype=float), None
        if status == _MS.kUnboundedOrInfeasible:
            res = _split_unbounded_or_infeasible(h, False, 1.0)
            if res.status == LPStatus.UNBOUNDED:
                return core.UNBOUNDED, None, None, None
        elif status == _MS.kUnbounded:
            return core.UNBOUNDED, None, None, None
        _, has_ray, ray = h.getDualRay()
        return core.INFEASIBLE, None, None, np.asarray(ray, dtype=float) if has_ray else None

    def release(self) -> None:
        """Give the HiGHS instance back for reuse (:func:`release_highs`); the next call takes
        another."""
        release_highs(self._h)
        self._h = None


def _compiled_available() -> bool:
    global _COMPILED_FOUND
    if _COMPILED_FOUND:  # once imported, it stays (only a failed import is tried again)
        return True
    try:
        from cagegrasp.quality import _core  # noqa: F401
    except ImportError:
        return False
    _COMPILED_FOUND = True
    return True


_COMPILED_FOUND = False


@dataclass(frozen=True)
class Backend:
    """An LP backend of the measure (an entry of :data:`BACKENDS`).

    Attributes
    ----------
    model : type
        The :class:`LPModel` of :func:`new_model` (the Python models of the measure).
    simplex_iteration_limit : int
        The compiled measure's dense simplex gives up on an LP after this many iterations;
        HiGHS solves it then (:class:`HighsFallback`).  0: every LP goes to HiGHS.
    """

    model: type
    simplex_iteration_limit: int


#: The LP backends, by name (``CAGEGRASP_LP``):
#:
#: - ``"compiled"`` (the default): the compiled measure on its dense simplex, HiGHS for an LP
#:   it cannot settle; :class:`CompiledModel` for the Python models;
#: - ``"highs"``: the same compiled measure with every LP on HiGHS (an iteration limit of 0:
#:   each LP the search solves is solved cold by HiGHS; the search, its caches and its
#:   shortcuts are the same); :class:`HighsModel` for the Python models.
BACKENDS = {
    "compiled": Backend(CompiledModel, tol.LP_ITERATION_LIMIT),
    "highs": Backend(HighsModel, 0),
}


def default_backend() -> str:
    """The backend :func:`new_model` uses: ``CAGEGRASP_LP`` if set, else ``"compiled"``."""
    import os

    name = os.environ.get("CAGEGRASP_LP", "compiled")
    if name not in BACKENDS:
        raise SolverError(f"CAGEGRASP_LP must be one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "compiled" and not _compiled_available():
        raise SolverError(
            "the compiled core (cagegrasp.quality._core) is not built: reinstall the package "
            "with `pip install .` (it needs a C++17 compiler), or set CAGEGRASP_LP=highs"
        )
    return name


def new_model(
    cost: np.ndarray,
    a: np.ndarray,
    row_lo: np.ndarray,
    row_hi: np.ndarray,
    col_lo: np.ndarray,
    col_hi: np.ndarray,
    backend: str | None = None,
) -> LPModel:
    """A persistent LP ``min cost^T x`` s.t. ``row_lo <= a x <= row_hi`` and the column
    bounds (``numpy.inf`` for none), on ``backend`` (default :func:`default_backend`).

    Parameters
    ----------
    cost : ndarray, shape (n,)
    a : ndarray, shape (m, n)
    row_lo, row_hi : ndarray, shape (m,)
    col_lo, col_hi : ndarray, shape (n,)
    backend : {"compiled", "highs"}, optional
    """
    name = backend or default_backend()
    if name not in BACKENDS:
        raise SolverError(f"LP backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    return BACKENDS[name].model(cost, a, row_lo, row_hi, col_lo, col_hi)
