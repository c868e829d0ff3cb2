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

for *every* direction, and for every node of the mode search whose tangential rows allow the
signs of ``y`` (their bounds are 0 where finite, so they add nothing to ``B``; only the
equilibrium rows, ``= -Q_known``, and the joint rows, ``[0, tau_max]``, do).  At the LP's own
direction the cut is tight (``y_eq . s = -1``, ``B = -zeta*``).

A node's LP is solved only to bound it; the cuts of earlier LPs bound it for free, so a node
whose cut bound cannot beat the best mode found is dropped without its LP, and the others are
explored in the order of the tighter bound.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.modes import FREE, MINUS, PLUS, ZERO

__all__ = ["WrenchCuts"]

#: what a tangential row's dual needs of the row's bounds (bits), and what a code offers
_NEED_LOWER, _NEED_UPPER = 1, 2
_ALLOWS = {
    ZERO: _NEED_LOWER | _NEED_UPPER,  # = 0: both bounds finite
    PLUS: _NEED_UPPER,  # <= 0
    MINUS: _NEED_LOWER,  # >= 0
    FREE: 0,
}
_FORBIDS = {code: ~allows & (_NEED_LOWER | _NEED_UPPER) for code, allows in _ALLOWS.items()}


class WrenchCuts:
    """The cuts of one grasp's force LPs (see the module docstring), at most ``capacity``
    (when full, the older half is dropped).

    A cut is kept as ``(y_eq, B, signs needed)``; per direction the ratios
    ``B / (y_eq . s)`` are kept, so a node's bound is a mask and a minimum.  Cuts are taken
    in when a bound is asked for: one or two in plain Python over the LP's few duals (numpy
    calls on rows this short cost more), more at once with numpy.

    Parameters
    ----------
    known_wrench : ndarray, shape (nw,)
        ``Q_known`` (the equilibrium rows are ``= -Q_known``), N and N m.
    tau_max : ndarray, shape (L_b,)
        Limits of the force-limited joints (rows ``[0, tau_max]``), N m or N.
    num_tangential : int
        Tangential rows, ``M (d - 1)``.
    capacity : int
    """

    def __init__(
        self,
        known_wrench: np.ndarray,
        tau_max: np.ndarray,
        num_tangential: int,
        capacity: int = 512,
    ):
        self._q = [float(v) for v in known_wrench]
        self._tau = [float(v) for v in tau_max]
        self._nw, self._nb, self._nt = len(self._q), len(self._tau), int(num_tangential)
        self._q_arr = np.asarray(known_wrench, dtype=float)
        self._tau_arr = np.asarray(tau_max, dtype=float)
        self._shifts = (2 * np.arange(self._nt)).astype(np.int64)
        self._pending: list = []  # duals not yet taken in
        self._size = 0
        self._y = np.zeros((capacity, self._nw))  # y_eq per cut
        self._b = np.zeros(capacity)
        # signs needed: 2 bits per tangential row, one Python integer per cut; held as an
        # int64 array too where they fit (31 rows or fewer), else as object integers
        self._need = np.zeros(capacity, dtype=np.int64 if self._nt <= 31 else object)
        self._col = None  # the direction column of the ratios, as given
        self._col_list: list[float] | None = None  # and as a list
        self._y_list: list[list[float]] = []  # y_eq per cut, as lists
        self._ratio = np.full(capacity, np.inf)  # B / (y_eq . s) where y_eq . s < 0, else inf
        self._rated = 0  # cuts with a ratio for self._col
        self.capacity = capacity

    def __len__(self) -> int:
        self._absorb()
        return self._size

    def add(self, row_dual, col_dual_k) -> None:
        """Keep the cut of an optimal LP's duals: ``row_dual`` (sequence, nw + L_b + M (d-1)
        values), ``col_dual_k`` the reduced costs of the edge columns (sequence of r).  Not
        kept when a reduced cost is negative beyond the LP tolerance (not dual feasible).
        The cut is taken in when bounds are next asked for (many LPs, most often, end a
        search before any is: then they are taken in together)."""
        self._pending.append((row_dual, col_dual_k))

    def _absorb(self) -> None:
        pending = self._pending
        if len(pending) <= 2 or self._nt > 31:
            for row_dual, col_dual_k in pending:
                self._absorb_one(row_dual, col_dual_k)
            pending.clear()
            return
        rows = np.array([p[0] for p in pending])
        zmin = np.array([min(p[1], default=0.0) for p in pending])
        pending.clear()
        nw, nb = self._nw, self._nb
        scale = np.maximum(1.0, np.abs(rows).max(axis=1))
        rows = rows[zmin >= -tol.LP_FEASIBILITY_TOL * scale]
        scale = np.maximum(1.0, np.abs(rows).max(axis=1))
        if len(rows) > self.capacity // 2:
            rows, scale = rows[-(self.capacity // 2) :], scale[-(self.capacity // 2) :]
        if self._size + len(rows) > self.capacity:
            self._drop_half()
        y_eq = rows[:, :nw]
        y_tan = rows[:, nw + nb :]
        tiny = (tol.CERTIFICATE_ROUNDING * scale)[:, None]
        need = np.where(y_tan > tiny, _NEED_LOWER, 0) | np.where(y_tan < -tiny, _NEED_UPPER, 0)
        lo, hi = self._size, self._size + len(rows)
        self._y[lo:hi] = y_eq
        self._b[lo:hi] = -(y_eq @ self._q_arr) + np.minimum(rows[:, nw : nw + nb], 0.0) @ (
            self._tau_arr
        )
        self._need[lo:hi] = (need.astype(np.int64) << self._shifts).sum(axis=1)
        self._y_list[lo:] = y_eq.tolist()
        self._size = hi

    def _absorb_one(self, row_dual, col_dual_k) -> None:
        scale = max(1.0, max(row_dual), -min(row_dual))
        if col_dual_k and min(col_dual_k) < -tol.LP_FEASIBILITY_TOL * scale:
            return
        if self._size == self.capacity:
            self._drop_half()
        nw, nb = self._nw, self._nb
        y_eq = row_dual[:nw]
        b = -sum(a * q for a, q in zip(y_eq, self._q, strict=True))
        for a, t in zip(row_dual[nw : nw + nb], self._tau, strict=True):
            if a < 0.0:
                b += a * t
        tiny = tol.CERTIFICATE_ROUNDING * scale
        need, bit = 0, 0
        for a in row_dual[nw + nb :]:
            if a > tiny:
                need |= _NEED_LOWER << bit
            elif a < -tiny:
                need |= _NEED_UPPER << bit
            bit += 2
        i = self._size
        self._need[i] = need
        self._y[i] = y_eq
        self._y_list[i:] = [y_eq]
        self._b[i] = b
        self._size = i + 1

    def _drop_half(self) -> None:
        keep = self.capacity // 2
        n = self._size
        for arr in (self._need, self._y, self._b):
            arr[:keep] = arr[n - keep : n].copy()
        del self._y_list[: n - keep]
        self._size = keep
        self._rated = 0

    def forbidden(self, codes: np.ndarray) -> int:
        """The signs a node of tangential codes ``codes`` (shape (M (d-1),)) forbids, as the
        integer :meth:`bound` takes."""
        out = 0
        for bit, code in enumerate(np.asarray(codes).tolist()):
            out |= _FORBIDS[code] << (2 * bit)
        return out

    def bound(self, column, forbidden: int) -> float:
        """The least upper bound on ``zeta`` the cuts give for the ``zeta`` column
        ``column`` (a list or array of nw floats, ``R^(-1/2) l``) and a node's
        :meth:`forbidden` signs; ``inf`` when none applies.  Valid up to the LPs' tolerance:
        the caller keeps a margin."""
        if column is not self._col:
            col = column if isinstance(column, list) else column.tolist()
            if col != self._col_list:
                self._rated = 0
            self._col = column
            self._col_list = col
        if self._pending:
            self._absorb()
        n = self._size
        if n == 0:
            return np.inf
        lo = self._rated
        if lo < n:
            if n - lo <= 2:  # the common case: the cut of the LP just solved
                col = self._col_list
                for i in range(lo, n):
                    ys = sum(a * c for a, c in zip(self._y_list[i], col, strict=True))
                    self._ratio[i] = self._b[i] / ys if ys < 0.0 else np.inf
            else:
                ys = self._y[lo:n] @ np.asarray(self._col_list)
                neg = ys < 0.0
                self._ratio[lo:n] = np.inf
                self._ratio[lo:n][neg] = self._b[lo:n][neg] / ys[neg]
            self._rated = n
        ok = (self._need[:n] & forbidden) == 0
        return float(np.min(self._ratio[:n], where=ok, initial=np.inf))
