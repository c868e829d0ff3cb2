"""The force LP of the robustness measure (paper eq. 13), as one persistent HiGHS model.

For a direction ``l_i`` and a displacement mode ``(B, S)`` the LP is::

    maximize    zeta
    over        zeta >= 0,  k >= 0  (k in R^r, r = M E)
    subject to  zeta (R^(1/2))^-1 l_i + Q_known + W C k = 0        (nw rows: equilibrium)
                tau_min_j <= J_j^T C k <= tau_max_j    for every force-limited joint j
                t_lm . C_l k = 0               where b_l = 0          (eq. 8)
                s_lm t_lm . C_l k <= 0         where s_lm = +-1       (eq. 7)
                (t_lm . C_l k free             where b_l = 1, s_lm = 0)

with ``C`` the friction-pyramid edges, ``W`` the contact wrench map about the COM, ``J`` the
finger Jacobians (``tau = J^T C k``, paper eq. 10) and ``R = diag(I, M0 J0^-1)``.
Position-controlled joints (``tau_max = inf``) have no row; ``tau_min_j`` is 0 but for a held
joint (:class:`~cagegrasp.quality.grasp.Finger`).  The LP is unbounded when the
fingers block the direction outright (``z_i = inf``).

The model is built once per grasp; a direction changes only the ``zeta`` column, a mode only
the bounds of the tangential rows, so the solver re-solves from the previous basis (warm
start; :func:`cagegrasp.quality.lp.new_model`).
"""

from __future__ import annotations

import numpy as np

from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.cuts import WrenchCuts
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.lp import (
    HighsFallback,
    LPClock,
    LPModel,
    LPResult,
    LPStatus,
    compiled_call,
    default_backend,
    new_model,
)
from cagegrasp.quality.mechanics import disturbance_scaling, friction_edges, wrench_of_forces
from cagegrasp.quality.modes import FREE, code_bounds

__all__ = ["CompiledForceModel", "ForceModel", "force_lp_matrices", "force_model", "one_copy_lp"]


def force_lp_matrices(grasp: Grasp) -> dict[str, np.ndarray]:
    """The blocks of eq. 13 for a grasp.

    Returns
    -------
    dict with
        ``edges`` : (M, E, d) unit cone edges ``c_lm``;
        ``wrench`` : (nw, r) ``W C``;
        ``torque`` : (L_b, r) ``J_j^T C`` for the force-limited joints;
        ``tau_max`` : (L_b,) their limits, N;
        ``tau_min`` : (L_b,) their lower limits, N (0 but for held joints);
        ``tangential`` : (M (d-1), r) ``T^T C`` (row ``l (d-1) + m`` is ``t_lm . C_l``);
        ``scaling`` : (nw, nw) ``(R^(1/2))^-1``.
    """
    m, d, e = grasp.num_contacts, grasp.dimension, grasp.cone_edges
    edges = friction_edges(grasp.n, grasp.t, grasp.friction, e)  # (M, E, d)
    r = m * e
    wrench = wrench_of_forces(grasp.p, edges).reshape(r, grasp.wrench_dimension).T
    tangential = np.zeros((m * (d - 1), r))
    tproj = np.einsum("lkd,led->lke", grasp.t, edges)  # (M, d-1, E)
    for l_ in range(m):
        tangential[l_ * (d - 1) : (l_ + 1) * (d - 1), l_ * e : (l_ + 1) * e] = tproj[l_]
    bounded = np.flatnonzero(np.isfinite(grasp.tau_max))
    jproj = np.einsum("ldj,led->jle", grasp.jacobian, edges).reshape(grasp.num_joints, r)
    return {
        "edges": edges,
        "wrench": wrench,
        "torque": jproj[bounded],
        "tau_max": grasp.tau_max[bounded],
        "tau_min": grasp.tau_min[bounded],
        "tangential": tangential,
        "scaling": disturbance_scaling(grasp.mass, grasp.inertia, d),
    }


def one_copy_lp(
    grasp: Grasp, mats: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One copy of the LP of eq. 13 from its blocks (:func:`force_lp_matrices`): the matrix,
    shape (nw + L_b + M (d-1), 1 + r), with the ``zeta`` column's equilibrium entries at 1
    (set per direction), and the row bounds, shape (nw + L_b + M (d-1),) each: ``-Q_known``
    (equilibrium), ``[tau_min, tau_max]`` (joints), free (tangential, set per mode)."""
    nw = grasp.wrench_dimension
    nb, nt = mats["torque"].shape[0], mats["tangential"].shape[0]
    a1 = np.zeros((nw + nb + nt, 1 + mats["wrench"].shape[1]))
    a1[:nw, 1:] = mats["wrench"]
    a1[nw : nw + nb, 1:] = mats["torque"]
    a1[nw + nb :, 1:] = mats["tangential"]
    a1[:nw, 0] = 1.0
    q = grasp.known_wrench
    inf = np.full(nt, np.inf)
    row_lo = np.concatenate([-q, mats["tau_min"], -inf])
    row_hi = np.concatenate([-q, mats["tau_max"], inf])
    return a1, row_lo, row_hi


class ForceModel:
    """Persistent LP model of eq. 13 for one grasp (see the module docstring).

    With ``copies = 2`` the model holds two independent copies of the LP, ``(zeta_1, k_1)`` and
    ``(zeta_2, k_2)``, constrained by the *same* mode: the gap check asks for the largest
    ``zeta_2`` of a mode that also admits a given ``zeta_1``.  The objective is always
    ``zeta`` of the last copy.

    Layout of copy ``c``: column ``c (1 + r)`` is ``zeta``, the next ``r`` are ``k``; rows are
    ``nw`` equilibrium rows, the force-limited joints, then the ``M (d - 1)`` tangential rows.

    Attributes
    ----------
    lp_count : int
        LPs solved so far.
    fallbacks : int
        LPs its solver could not settle and HiGHS solved instead
        (:class:`~cagegrasp.quality.lp.LPModel`).
    """

    _backend: str | None
    matrices: dict
    #: The LP as first built: cost, A, row bounds, column bounds.
    _data: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    cuts: WrenchCuts | None
    _h: LPModel
    #: The edge columns of every copy, with costs 1 and 0 (made by the first least-force solve)
    _k_cols: tuple[np.ndarray, np.ndarray, np.ndarray] | None

    def __init__(
        self,
        grasp: Grasp,
        copies: int = 1,
        _like: ForceModel | None = None,
        _backend: str | None = None,
    ):
        self.grasp = grasp
        self._backend = _backend if _like is None else _like._backend
        self.copies = int(copies)
        mats = _like.matrices if _like is not None else force_lp_matrices(grasp)
        self.matrices = mats
        self.scaling = mats["scaling"]
        nw = grasp.wrench_dimension
        r = mats["wrench"].shape[1]
        nb = mats["torque"].shape[0]
        nt_rows = mats["tangential"].shape[0]
        self._nw, self._nb, self._nt, self._r = nw, nb, nt_rows, r
        nrow1, ncol1 = nw + nb + nt_rows, 1 + r
        self._nrow1, self._ncol1 = nrow1, ncol1
        q = grasp.known_wrench
        if _like is not None and _like.copies == self.copies:
            data = _like._data  # the same LP as first built: only the solver state is new
        else:
            a1, row_lo1, row_hi1 = one_copy_lp(grasp, mats)
            row_lo = np.tile(row_lo1, self.copies)
            row_hi = np.tile(row_hi1, self.copies)
            ncol = ncol1 * self.copies
            cost = np.zeros(ncol)
            cost[self._zeta_col(self.copies - 1)] = -1.0  # minimise -zeta of the last copy
            a = a1 if self.copies == 1 else np.kron(np.eye(self.copies), a1)
            data = (cost, a, row_lo, row_hi, np.zeros(ncol), np.full(ncol, np.inf))
        self._data = data
        self._make_solver(data)
        self._tan_rows = (nw + nb + np.arange(nt_rows)).astype(np.int32)
        self._copy_offsets = (nrow1 * np.arange(self.copies)).astype(np.int32)
        self._sense = 1.0  # +1: maximise zeta, -1: minimise zeta
        self._codes = np.full(nt_rows, FREE, dtype=np.int8)
        self._direction = np.full(nw, np.nan)
        self._direction_list = self._direction.tolist()
        self._zeta_bounds = [(0.0, np.inf)] * self.copies
        self._k_cols = None  # (count, columns, ones, zeros) of solve_least_force
        self.lp_count = 0
        # The dual bounds of the grasp's one-copy LPs (they do not depend on the direction,
        # the sense or the bounds on zeta), shared with the models made alike.  They bound a
        # two-copy model's objective too (its last copy alone is the one-copy LP), which
        # adds none of its own.
        if _like is not None and _like.cuts is not None:
            self.cuts = _like.cuts
        elif self.copies == 1:
            self.cuts = WrenchCuts(q, mats["tau_max"], nt_rows, tau_min=mats["tau_min"])
        else:
            self.cuts = None

    def _make_solver(self, data) -> None:
        cost, a, row_lo, row_hi, col_lo, col_hi = data
        self._h = new_model(cost, a, row_lo, row_hi, col_lo, col_hi, backend=self._backend)

    def like(self, copies: int = 1) -> ForceModel:
        """A new model of the same grasp, as first built (every mode free, no direction),
        sharing this one's matrices (and its LP when ``copies`` agree): cheaper than building
        it from the grasp."""
        return type(self)(self.grasp, copies, _like=self)

    def release(self) -> None:
        """Give the solver back (a HiGHS instance goes to the next model); the model cannot
        be solved after this."""
        self._h.release()

    @property
    def clock(self):
        """Time inside the solver (:class:`~cagegrasp.quality.lp.LPClock`)."""
        return self._h.clock

    @property
    def fallbacks(self) -> int:
        """LPs the solver could not settle and HiGHS solved instead."""
        return self._h.fallbacks

    @property
    def backend(self) -> str:
        """Name of the LP backend (:data:`cagegrasp.quality.lp.BACKENDS`)."""
        return self._h.name

    def _zeta_col(self, copy: int) -> int:
        return copy * self._ncol1

    def set_direction(self, l_i: np.ndarray) -> None:
        """Use direction ``l_i`` (shape (nw,), unit); the zeta columns become ``R^(-1/2) l_i``."""
        col = self.scaling @ np.asarray(l_i, dtype=float)
        values = col.tolist()
        change = self._h.set_coeff
        for i in np.flatnonzero(col != self._direction).tolist():
            for c in range(self.copies):
                change(c * self._nrow1 + i, c * self._ncol1, values[i])
        self._direction = col
        self._direction_list = values

    def set_codes(self, codes: np.ndarray) -> None:
        """Use a mode, given by its force codes (shape (M, d-1) or (M (d-1),))."""
        if codes is self._codes:
            return
        codes = np.asarray(codes, dtype=np.int8).reshape(-1)
        changed = np.flatnonzero(codes != self._codes)
        if changed.size:
            sel = codes[changed]
            lo, hi = code_bounds(sel)
            idx = self._tan_rows[changed]
            if self.copies > 1:
                lo, hi = np.tile(lo, self.copies), np.tile(hi, self.copies)
                idx = (idx[None, :] + self._copy_offsets[:, None]).reshape(-1)
            self._h.set_rows_bounds(idx, lo, hi)
            self._codes = codes

    def set_zeta_bounds(self, lower: float, upper: float, copy: int = -1) -> None:
        """Bounds on ``zeta`` of one copy (default the last; ``(0, 0)`` for the holding test)."""
        copy = copy % self.copies
        if (lower, upper) != self._zeta_bounds[copy]:
            self._h.set_col_bounds(self._zeta_col(copy), lower, upper)
            self._zeta_bounds[copy] = (lower, upper)

    def zeta_bounds(self, copy: int = -1) -> tuple[float, float]:
        """Current bounds on ``zeta`` of one copy."""
        return self._zeta_bounds[copy % self.copies]

    def set_sense(self, maximize: bool) -> None:
        """Maximise (eq. 13) or minimise ``zeta`` of the last copy."""
        sense = 1.0 if maximize else -1.0
        if sense != self._sense:
            self._h.set_cost(self._zeta_col(self.copies - 1), -sense)
            self._sense = sense

    def basis(self):
        """The simplex basis of the last solve (opaque, for :meth:`set_basis`)."""
        return self._h.basis()

    def set_basis(self, basis) -> None:
        """Start the next solve from ``basis`` (one of :meth:`basis`)."""
        self._h.set_basis(basis)

    def solve(self, want_x: bool = False, keep_cut: bool = False) -> LPResult:
        """Solve; ``value`` is ``zeta`` of the last copy (N), ``x`` all columns.  With
        ``keep_cut`` (one copy only) an optimum's duals become a cut of :attr:`cuts`."""
        self.lp_count += 1
        cuts = self.cuts
        want_duals = keep_cut and self.copies == 1 and cuts is not None and cuts.keeping
        res = self._h.solve(want_x=want_x, sense=-self._sense, want_duals=want_duals)
        if want_duals and cuts is not None and res.row_dual is not None:
            cuts.add(res.row_dual, res.col_dual[1:])
        return res

    @property
    def direction_list(self) -> list[float]:
        """The current ``zeta`` column ``R^(-1/2) l`` as a list (the same object until the
        direction changes: what :meth:`WrenchCuts.bound
        <cagegrasp.quality.cuts.WrenchCuts.bound>` takes)."""
        return self._direction_list

    def solve_least_force(self, zeta: float) -> np.ndarray | None:
        """Columns of a solution with the last copy's ``zeta`` held at ``zeta`` and the least
        total edge force ``sum k``: a well-defined representative among the many optima that
        share a bound (used where the optimum sits at the cap).  Model state is restored."""
        col = self._zeta_col(self.copies - 1)
        lower, upper = self._zeta_bounds[-1]
        if self._k_cols is None:  # the edge columns of every copy, with costs 1 and 0
            k_cols = np.arange(self.copies)[:, None] * self._ncol1 + 1 + np.arange(self._r)
            k_cols = k_cols.reshape(-1).astype(np.int32)
            self._k_cols = (k_cols, np.ones(len(k_cols)), np.zeros(len(k_cols)))
        k_cols, ones, zeros = self._k_cols
        h = self._h
        h.set_col_bounds(col, zeta, zeta)
        h.set_cost(col, 0.0)
        h.set_costs(k_cols, ones)
        self.lp_count += 1
        res = h.solve(want_x=True)
        h.set_costs(k_cols, zeros)
        h.set_cost(col, -self._sense)
        h.set_col_bounds(col, lower, upper)
        return res.x

    def tangential_forces(self, x: np.ndarray) -> np.ndarray:
        """``T^T C k`` of each copy for a solution ``x``: shape (copies, M (d-1)), N."""
        k = x.reshape(self.copies, self._ncol1)[:, 1:]
        return k @ self.matrices["tangential"].T


class CompiledForceModel(ForceModel):
    """:class:`ForceModel` on the compiled core's ``ForceLP`` (``quality/cpp/force_lp.hpp``):
    the same LP, layout and interface, with the direction, mode and bound changes and the
    least-force solve in C++.  An LP the compiled simplex cannot settle is solved by HiGHS
    (:class:`~cagegrasp.quality.lp.HighsFallback`, set on the model's simplex) and counted in
    :attr:`fallbacks`."""

    def _make_solver(self, data) -> None:
        from cagegrasp.quality import _core

        cost, a, row_lo, row_hi, col_lo, col_hi = data
        self._core = _core
        self._f = _core.ForceLP(
            self.copies,
            self._nw,
            self._nb,
            self._nt,
            self._r,
            a,
            cost,
            col_lo,
            col_hi,
            row_lo,
            row_hi,
            self.scaling,
            self.matrices["tangential"],
        )
        self._f.primal_tol = tol.LP_FEASIBILITY_TOL
        self._f.dual_tol = tol.LP_FEASIBILITY_TOL
        self._f.iteration_limit = tol.LP_ITERATION_LIMIT
        self._h = None  # type: ignore[assignment]  # no LPModel: its every user is overridden
        self._fallback = HighsFallback()
        self._f.lp.set_fallback(self._fallback)
        self.basis = self._f.basis  # type: ignore[method-assign]  # the core's own, bound
        self.set_basis = self._f.set_basis  # type: ignore[method-assign]

    def release(self) -> None:
        """Give the fallback's HiGHS instance back, if it took one."""
        self._fallback.release()

    @property
    def lp_count(self) -> int:
        """LPs solved so far, by the compiled search and through this object alike."""
        return self._f.lp_count

    @lp_count.setter
    def lp_count(self, value: int) -> None:
        self._f.lp_count = value

    @property
    def clock(self) -> LPClock:
        """Time inside the solvers: the compiled simplex's over every solve of this model
        (the compiled search's and HiGHS's fallbacks included); ``runs`` the LPs."""
        out = LPClock()
        out.seconds = self._f.solve_seconds
        out.runs = self._f.lp_count
        return out

    @property
    def fallbacks(self) -> int:
        """LPs the compiled simplex could not settle, answered by HiGHS."""
        return self._f.lp.fallbacks

    @property
    def backend(self) -> str:
        return "compiled"

    def set_direction(self, l_i: np.ndarray) -> None:
        self._f.set_direction(np.asarray(l_i, dtype=float))
        values = self._f.direction_list()
        if values != self._direction_list:  # the same object until the direction changes
            self._direction_list = values

    def set_codes(self, codes: np.ndarray) -> None:
        if codes is self._codes:
            return
        self._f.set_codes(codes)
        self._codes = codes

    def set_zeta_bounds(self, lower: float, upper: float, copy: int = -1) -> None:
        copy = copy % self.copies
        self._f.set_zeta_bounds(lower, upper, copy)
        self._zeta_bounds[copy] = (lower, upper)

    def set_sense(self, maximize: bool) -> None:
        self._f.set_sense(maximize)
        self._sense = 1.0 if maximize else -1.0

    def solve(self, want_x: bool = False, keep_cut: bool = False) -> LPResult:
        f = self._f  # (f.solve counts and times the LP, a fallback included)
        status = compiled_call(f.solve)
        cuts = self.cuts
        want_duals = keep_cut and self.copies == 1 and cuts is not None and cuts.keeping
        core = self._core
        if status == core.OPTIMAL:
            res = LPResult(LPStatus.OPTIMAL, f.value, f.col_values() if want_x else None)
            if want_duals and cuts is not None:
                lp = f.lp
                cuts.add(lp.row_duals().tolist(), lp.col_duals()[1:].tolist())
            return res
        if status == core.INFEASIBLE:
            return LPResult(LPStatus.INFEASIBLE)
        return LPResult(LPStatus.UNBOUNDED)

    def solve_least_force(self, zeta: float) -> np.ndarray | None:
        return compiled_call(self._f.least_force, zeta)  # (counted by the compiled model)

    def tangential_forces(self, x: np.ndarray) -> np.ndarray:
        return self._f.tangential_forces(x)


def force_model(grasp: Grasp, copies: int = 1, backend: str | None = None) -> ForceModel:
    """The force LP of a grasp on ``backend`` (default: the one in use,
    :func:`~cagegrasp.quality.lp.default_backend`): :class:`CompiledForceModel` for
    ``"compiled"``, else :class:`ForceModel` (on HiGHS)."""
    if (backend or default_backend()) == "compiled":
        return CompiledForceModel(grasp, copies)
    return ForceModel(grasp, copies, _backend="highs")
