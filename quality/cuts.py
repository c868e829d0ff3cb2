"""Dual bounds of the force LP carried from one LP to others: cuts in scaled wrench space.

Every optimal force LP (eq. 13, one copy) ends with row duals ``y`` (HiGHS: reduced costs
``z = c - A^T y``).  The edge columns ``k`` have no cost, so ``z_k = -(A_k)^T y``, and ``z_k >= 0``
at an optimum.  For any ``(zeta, k)`` feasible for a set of row bounds ``[L, U]`` that the
signs of ``y`` allow (``y_i > 0`` needs a finite ``L_i``, ``y_i < 0`` a finite ``U_i``)::

    y^T A x >= B(y) = sum_i y_i (L_i if y_i > 0 else U_i)
    y^T A x = zeta (y_eq . s) - z_k . k <= zeta (y_eq . s)

with ``s = R^(-1/2) l`` the ``zeta`` column of a direction ``l`` and ``y_eq`` the duals of the
equilibrium rows.  Hence ``zeta (y_eq . s) >= B(y)``: where ``y_eq . s < 0``,

    zeta <= B(y) / (y_eq . s)

for *every* direction (used where ``-y_eq . s`` is at least
:data:`~cagegrasp.quality.tolerances.CUT_MIN_COSINE` times ``|y_eq| |s|``), and for every
node of the mode search whose tangential rows allow the signs of ``y`` (their bounds are 0
where finite, so they add nothing to ``B``; only the equilibrium rows, ``= -Q_known``, and
the joint rows, ``[tau_min, tau_max]``, do).  At the LP's own
direction the cut is tight (``y_eq . s = -1``, ``B = -zeta*``).

A node's LP is solved only to bound it; the cuts of earlier LPs bound it for free, so a node
whose cut bound cannot beat the best mode found is dropped without its LP, and the others are
explored in the order of the tighter bound.

Two implementations hold the cuts, with the same semantics step for step: the compiled one
(``cagegrasp.quality._core.WrenchCuts``, ``quality/cpp/cuts.hpp``), used with the compiled LP
backend and callable from C++ directly, and :class:`PythonWrenchCuts`, the reference, used
with the HiGHS backend (``CAGEGRASP_LP=highs``).  :class:`WrenchCuts` picks one.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.errors import InputError, SolverError
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.lp import BACKENDS, default_backend
from cagegrasp.quality.modes import FREE, MINUS, PLUS, ZERO

__all__ = ["PythonWrenchCuts", "WrenchCuts"]

#: what a tangential row's dual needs of the row's bounds (bits), and what a code offers
_NEED_LOWER, _NEED_UPPER = 1, 2
_ALLOWS = {
    ZERO: _NEED_LOWER | _NEED_UPPER,  # = 0: both bounds finite
    PLUS: _NEED_UPPER,  # <= 0
    MINUS: _NEED_LOWER,  # >= 0
    FREE: 0,
}
_MIN = np.minimum.reduce  # (np.min's Python wrapper costs as much again)

_FORBIDS = {code: ~allows & (_NEED_LOWER | _NEED_UPPER) for code, allows in _ALLOWS.items()}


#: Cuts kept per grasp (when full, the older half is dropped): the searches of the benchmark's
#: grasps keep a few hundred at most.
CUT_CAPACITY = 512


class PythonWrenchCuts:
    """The cuts of one grasp's force LPs (see the module docstring), at most ``capacity``
    (when full, the older half is dropped): the Python reference of the compiled store
    (:class:`WrenchCuts` says which is used).

    A cut is kept as ``(y_eq, B, signs needed)``, the signs as 2 bits per tangential row of
    one integer.  The LPs' duals are taken in, all at once with numpy, when a bound is next
    asked for, and the ratios ``B / (y_eq . s)`` are then computed for the direction: a
    node's bound is a mask and a minimum.  Many LPs (most directions end at the root) pass
    before one is.

    Parameters
    ----------
    known_wrench : ndarray, shape (nw,)
        ``Q_known`` (the equilibrium rows are ``= -Q_known``), N and N m.
    tau_max : ndarray, shape (L_b,)
        Limits of the force-limited joints (rows ``[tau_min, tau_max]``), N m or N.
    num_tangential : int
        Tangential rows, ``M (d - 1)``.
    capacity : int
        At least 2 (a drop keeps half of it).
    tau_min : ndarray, shape (L_b,), optional
        Their lower limits (default 0; negative for held joints).
    """

    def __init__(
        self,
        known_wrench: np.ndarray,
        tau_max: np.ndarray,
        num_tangential: int,
        capacity: int = CUT_CAPACITY,
        tau_min: np.ndarray | None = None,
    ):
        if int(capacity) < 2:
            raise InputError(f"WrenchCuts: capacity must be >= 2, got {capacity}")
        if int(num_tangential) < 0:
            raise InputError(f"WrenchCuts: num_tangential must be >= 0, got {num_tangential}")
        self._q = np.asarray(known_wrench, dtype=float)
        self._tau = np.asarray(tau_max, dtype=float)
        self._tau_lo = (
            np.zeros_like(self._tau) if tau_min is None else np.asarray(tau_min, dtype=float)
        )
        self._nw, self._nb, self._nt = len(self._q), len(self._tau), int(num_tangential)
        self._shifts = (2 * np.arange(self._nt)).astype(np.int64)
        self._pending: list = []  # row duals not yet taken in
        self._size = 0
        self._y = np.zeros((capacity, self._nw))  # y_eq per cut
        self._y_norm = np.zeros(capacity)  # its norm
        self._b = np.zeros(capacity)
        # signs needed: int64 bits where they fit (31 tangential rows or fewer), else
        # Python integers
        self._need = np.zeros(capacity, dtype=np.int64 if self._nt <= 31 else object)
        self._ratio = np.full(capacity, np.inf)  # B / (y_eq . s) where y_eq . s < 0, else inf
        self._col = None  # the direction column of the ratios, as given
        self._col_list: list[float] | None = None  # and as a list
        self._row_length = self._nw + self._nb + self._nt
        if len(self._tau_lo) != self._nb:
            raise InputError("WrenchCuts: tau_min must have the length of tau_max")
        self._need_now = self._need[:0]  # views of the cuts taken in
        self._ratio_now = self._ratio[:0]
        self.capacity = capacity
        #: Whether LPs' duals are being kept: set by the search when it first bounds a node,
        #: so that a grasp whose searches never branch (Table 1's) pays nothing for the cuts.
        self.keeping = False

    def __len__(self) -> int:
        """Cuts taken in so far (an LP's duals are taken in at the next bound)."""
        return self._size

    def add(self, row_dual, col_dual_k) -> bool:
        """Keep the cut of an optimal LP's duals: ``row_dual`` (sequence, nw + L_b + M (d-1)
        values), ``col_dual_k`` the reduced costs of the edge columns (sequence of r).  Not
        kept when a reduced cost is negative beyond the LP tolerance (not dual feasible).
        Returns whether it was kept."""
        if len(row_dual) != self._row_length:
            raise InputError(
                f"WrenchCuts.add: row_dual must have {self._row_length} values, got {len(row_dual)}"
            )
        if len(col_dual_k):
            scale = max(1.0, max(row_dual), -min(row_dual))
            if min(col_dual_k) < -tol.LP_FEASIBILITY_TOL * scale:
                return False
        self._pending.append(row_dual)
        return True

    def _take_in(self) -> None:
        """Turn the pending duals into cuts, all at once."""
        rows = np.array(self._pending, dtype=float)
        self._pending.clear()
        scale = np.maximum(1.0, np.abs(rows).max(axis=1))
        half = self.capacity // 2
        if len(rows) > half:
            rows, scale = rows[-half:], scale[-half:]
        if self._size + len(rows) > self.capacity:
            keep = half
            n = self._size
            for arr in (self._need, self._y, self._y_norm, self._b):
                arr[:keep] = arr[n - keep : n].copy()
            self._size = keep
        nw, nb = self._nw, self._nb
        y_eq = rows[:, :nw]
        y_tan = rows[:, nw + nb :]
        tiny = (tol.CERTIFICATE_ROUNDING * scale)[:, None]
        need = np.where(y_tan > tiny, _NEED_LOWER, 0) | np.where(y_tan < -tiny, _NEED_UPPER, 0)
        lo, hi = self._size, self._size + len(rows)
        self._y[lo:hi] = y_eq
        self._y_norm[lo:hi] = np.sqrt((y_eq * y_eq).sum(axis=1))
        y_tau = rows[:, nw : nw + nb]
        self._b[lo:hi] = (
            -(y_eq @ self._q)
            + np.minimum(y_tau, 0.0) @ self._tau
            + np.maximum(y_tau, 0.0) @ self._tau_lo
        )
        if self._need.dtype == object:
            self._need[lo:hi] = [sum(int(v) << (2 * j) for j, v in enumerate(r)) for r in need]
        else:
            self._need[lo:hi] = (need.astype(np.int64) << self._shifts).sum(axis=1)
        self._size = hi

    @staticmethod
    def forbidden(codes) -> int:
        """The signs that tangential codes ``codes`` (sequence of M (d-1), or of any length
        for the rows from 0 on) forbid, as the integer :meth:`bound` takes (shift it left by
        2 bits per row to place it further on)."""
        out = 0
        for bit, code in enumerate(codes.tolist() if isinstance(codes, np.ndarray) else codes):
            out |= _FORBIDS[code] << (2 * bit)
        return out

    def _rate(self, col: list[float]) -> None:
        """Take in the pending cuts and compute every cut's ratio for the column ``col``."""
        if self._pending:
            self._take_in()
        n = self._size
        column = np.asarray(col, dtype=float)
        ys = self._y[:n] @ column
        # only cuts the direction meets at an angle: near a right angle the ratio divides the
        # LPs' rounding by a vanishing y_eq . s (see tol.CUT_MIN_COSINE)
        neg = ys < -tol.CUT_MIN_COSINE * self._y_norm[:n] * float(np.sqrt(column @ column))
        ratio = self._ratio[:n]
        ratio[:] = np.inf
        ratio[neg] = self._b[:n][neg] / ys[neg]
        self._need_now = self._need[:n]
        self._ratio_now = ratio

    def bound(self, column, forbidden: int) -> float:
        """The least upper bound on ``zeta`` the cuts give for the ``zeta`` column
        ``column`` (a list or array of nw floats, ``R^(-1/2) l``) and a node's
        :meth:`forbidden` signs; ``inf`` when none applies.  Valid up to the LPs' tolerance:
        the caller keeps a margin."""
        stale = False
        if column is not self._col:
            col = column if isinstance(column, list) else column.tolist()
            if col != self._col_list:
                self._col_list = col
                stale = True
            self._col = column
        if stale or self._pending:  # a new direction, or this one's LPs since its last bound
            assert self._col_list is not None  # set with the first column
            self._rate(self._col_list)
        if not self._ratio_now.size:
            return np.inf
        ok = (self._need_now & forbidden) == 0
        if ok.dtype != bool:  # Python integers (more than 31 tangential rows)
            ok = ok.astype(bool)
        return float(_MIN(self._ratio_now, where=ok, initial=np.inf))


class WrenchCuts:
    """The cuts of one grasp's force LPs (see the module docstring), at most ``capacity``
    (when full, the older half is dropped).

    A cut is kept as ``(y_eq, B, signs needed)``, the signs as 2 bits per tangential row.
    The LPs' duals are taken in when a bound is next asked for, and the ratios
    ``B / (y_eq . s)`` are then computed for the direction: a node's bound is a mask and a
    minimum.  Many LPs (most directions end at the root) pass before one is.

    The store is the compiled one (``cagegrasp.quality._core.WrenchCuts``) with the
    compiled LP backend, :class:`PythonWrenchCuts` with HiGHS; both give the same bounds.

    Parameters
    ----------
    known_wrench : ndarray, shape (nw,)
        ``Q_known`` (the equilibrium rows are ``= -Q_known``), N and N m.
    tau_max : ndarray, shape (L_b,)
        Limits of the force-limited joints (rows ``[tau_min, tau_max]``), N m or N.
    num_tangential : int
        Tangential rows, ``M (d - 1)``.
    capacity : int
        At least 2 (a drop keeps half of it).
    tau_min : ndarray, shape (L_b,), optional
        Their lower limits (default 0; negative for held joints).
    backend : str, optional
        ``"compiled"`` or ``"highs"`` (the LP backend the cuts go with); default
        :func:`~cagegrasp.quality.lp.default_backend`.
    """

    def __init__(
        self,
        known_wrench: np.ndarray,
        tau_max: np.ndarray,
        num_tangential: int,
        capacity: int = CUT_CAPACITY,
        tau_min: np.ndarray | None = None,
        backend: str | None = None,
    ):
        backend = default_backend() if backend is None else backend
        if backend not in BACKENDS:
            raise SolverError(f"LP backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        self.backend = backend
        if backend == "compiled":
            from cagegrasp.quality import _core

            self._impl = _core.WrenchCuts(
                np.asarray(known_wrench, dtype=float),
                np.asarray(tau_max, dtype=float),
                int(num_tangential),
                int(capacity),
                None if tau_min is None else np.asarray(tau_min, dtype=float),
                tol.LP_FEASIBILITY_TOL,
                tol.CERTIFICATE_ROUNDING,
                tol.CUT_MIN_COSINE,
            )
        else:
            self._impl = PythonWrenchCuts(known_wrench, tau_max, num_tangential, capacity, tau_min)
        # The search calls these once per LP and once per node: the store's own bound
        # methods, set on the instance, so that no Python frame sits between (they shadow
        # the methods below, which document them).
        self.add = self._impl.add  # type: ignore[method-assign]  # (see above)
        self.bound = self._impl.bound  # type: ignore[method-assign]

    def __len__(self) -> int:
        """Cuts taken in so far (an LP's duals are taken in at the next bound)."""
        return len(self._impl)

    @property
    def capacity(self) -> int:
        """The most cuts kept."""
        return self._impl.capacity

    @property
    def keeping(self) -> bool:
        """Whether LPs' duals are being kept: set by the search when it first bounds a node,
        so that a grasp whose searches never branch (Table 1's) pays nothing for the cuts."""
        return self._impl.keeping

    @keeping.setter
    def keeping(self, value: bool) -> None:
        self._impl.keeping = bool(value)

    def add(self, row_dual, col_dual_k) -> bool:  # shadowed per instance (see __init__)
        """Keep the cut of an optimal LP's duals: ``row_dual`` (sequence, nw + L_b + M (d-1)
        values), ``col_dual_k`` the reduced costs of the edge columns (sequence of r).  Not
        kept when a reduced cost is negative beyond the LP tolerance (not dual feasible).
        Returns whether it was kept; wrong lengths raise
        :class:`~cagegrasp.errors.InputError`."""
        return self._impl.add(row_dual, col_dual_k)

    #: The signs that tangential codes forbid, as the integer :meth:`bound` takes (the same
    #: for both stores: the search caches and shifts these masks, see
    #: :meth:`PythonWrenchCuts.forbidden`).
    forbidden = staticmethod(PythonWrenchCuts.forbidden)

    def bound(self, column, forbidden: int) -> float:  # shadowed per instance (see __init__)
        """The least upper bound on ``zeta`` the cuts give for the ``zeta`` column
        ``column`` (a list or array of nw floats, ``R^(-1/2) l``) and a node's
        :meth:`forbidden` signs; ``inf`` when none applies.  Valid up to the LPs' tolerance:
        the caller keeps a margin."""
        return self._impl.bound(column, forbidden)
