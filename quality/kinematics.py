"""Kinematic feasibility of displacement modes (paper eq. 9).

A mode is feasible when some object twist ``V`` and joint velocities ``theta_dot`` make the
relative velocity at every displaced contact (``b_l = 1``),

    u_l = G_l V - J_l theta_dot        (object point velocity minus finger point velocity),

purely tangential, with the tangential components of the mode's signs:

    n_l . u_l = 0,
    t_lm . u_l = s_lm q_lm,  q_lm >= 1    where s_lm = +-1,
    t_lm . u_l = 0                        where s_lm = 0.

Contacts with ``b_l = 0`` impose nothing.  Position-controlled joints (rigid, ``tau_max = inf``,
or held, ``tau_min < 0``: :attr:`~cagegrasp.quality.grasp.Grasp.held`) do not move: their
``theta_dot`` is fixed at 0.  The conditions are homogeneous in ``(V, theta_dot)``,
so ``t . u = s q, q >= 1`` is the same as ``s (t . u) >= 1``: the persistent model
(:class:`KinematicModel`) states every condition as bounds on the rows ``n . u`` and
``t . u``, and :func:`is_feasible_literal` builds eq. 9 literally for the reference path.
"""

from __future__ import annotations

import itertools
from typing import cast

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.lp import (
    INF,
    HighsFallback,
    LPClock,
    LPStatus,
    compiled_call,
    default_backend,
    new_model,
    solve_dense,
)
from cagegrasp.quality.mechanics import point_velocity_matrix
from cagegrasp.quality.modes import contact_states, mode_vectors

__all__ = [
    "ROW_FREE",
    "ROW_GE0",
    "ROW_GE1",
    "ROW_LE0",
    "ROW_LE1",
    "ROW_ZERO",
    "KinematicModel",
    "all_modes",
    "feasible_modes",
    "is_feasible_literal",
    "kinematic_rows",
    "mode_row_codes",
    "relative_velocity_rows",
]

#: Conditions on one row (``n . u`` or ``t . u``), as small integers.
ROW_FREE, ROW_ZERO, ROW_GE0, ROW_LE0, ROW_GE1, ROW_LE1 = range(6)
_ROW_LO = np.array([-INF, 0.0, 0.0, -INF, 1.0, -INF])
_ROW_HI = np.array([INF, 0.0, INF, 0.0, INF, -1.0])
# the same with the infinite bounds as 0, and where they are infinite
_LO_FINITE = np.where(np.isfinite(_ROW_LO), _ROW_LO, 0.0)
_HI_FINITE = np.where(np.isfinite(_ROW_HI), _ROW_HI, 0.0)
_LO_INF = (~np.isfinite(_ROW_LO)).astype(float)
_HI_INF = (~np.isfinite(_ROW_HI)).astype(float)

#: Sign pairs of a 3D contact's sum rows ``s1 (t1 . u) + s2 (t2 . u)``.  A query may ask one of
#: them to be ``>= 1`` (code ``k + 1`` for ``SUM_SIGNS[k]`` in an extra last column; 0: none):
#: with both tangent rows held to closed half-lines (``s_m t_m . u >= 0``) this is "the
#: contact slides, in that quadrant", a convex condition (the conditions are homogeneous, so
#: "not both zero" is "their signed sum >= 1"), which would otherwise take two queries.
SUM_SIGNS = ((1, 1), (1, -1), (-1, 1), (-1, -1))

#: The sum rows' codes of a contact from its query's last column (0: none, k: SUM_SIGNS[k-1]).
_SUM_ROWS = np.zeros((len(SUM_SIGNS) + 1, len(SUM_SIGNS)), dtype=np.int8)
_SUM_ROWS[np.arange(1, len(SUM_SIGNS) + 1), np.arange(len(SUM_SIGNS))] = ROW_GE1


def kinematic_rows(grasp: Grasp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows and column bounds of a grasp's kinematic LP (:class:`KinematicModel`).

    Returns
    -------
    full : ndarray, shape (M d + M 4 (3D only), nw + L)
        Per contact ``n . u`` then ``t_m . u`` (:func:`relative_velocity_rows`), then in 3D
        per contact the sum rows of :data:`SUM_SIGNS`.
    col_lo, col_hi : ndarray, shape (nw + L,)
        Free columns, but ``theta_dot = 0`` for position-controlled (held) joints.
    """
    m, d = grasp.num_contacts, grasp.dimension
    per_contact = relative_velocity_rows(grasp)  # (M, d, ncol)
    full = per_contact.reshape(m * d, -1)
    if d == 3:
        sums = np.stack(
            [s1 * per_contact[:, 1] + s2 * per_contact[:, 2] for s1, s2 in SUM_SIGNS], axis=1
        )  # (M, 4, ncol)
        full = np.vstack([full, sums.reshape(m * len(SUM_SIGNS), -1)])
    ncol = full.shape[1]
    col_lo = np.full(ncol, -np.inf)
    col_hi = np.full(ncol, np.inf)
    fixed = grasp.wrench_dimension + np.flatnonzero(grasp.held)
    col_lo[fixed] = col_hi[fixed] = 0.0
    return np.ascontiguousarray(full), col_lo, col_hi


def relative_velocity_rows(grasp: Grasp) -> np.ndarray:
    """Rows mapping ``x = (V, theta_dot)`` to the contact-frame relative velocities.

    Returns
    -------
    a : ndarray, shape (M, d, nw + L)
        ``a[l, 0] @ x = n_l . u_l`` and ``a[l, m] @ x = t_lm . u_l`` (m = 1 .. d-1).
    """
    g = point_velocity_matrix(grasp.p)  # (M, d, nw)
    frame = np.concatenate([grasp.n[:, None, :], grasp.t], axis=1)  # (M, d, d): rows n, t1, t2
    return np.concatenate(
        [np.einsum("lij,ljk->lik", frame, g), -np.einsum("lij,ljk->lik", frame, grasp.jacobian)],
        axis=2,
    )


_MISS = object()


def mode_row_codes(states, dimension: int) -> np.ndarray:
    """Row conditions of an exact mode, shape (M, d): ``b = 0`` free; ``b = 1``: ``n . u = 0``
    and ``s (t . u) >= 1`` (``= 0`` where ``s = 0``)."""
    table = contact_states(dimension)
    out = np.zeros((len(states), dimension), dtype=np.int8)
    for l_, st in enumerate(np.asarray(states, dtype=int).tolist()):
        displaced, signs = table[st]
        if displaced:
            out[l_, 0] = ROW_ZERO
            out[l_, 1:] = [ROW_GE1 if s > 0 else ROW_LE1 if s < 0 else ROW_ZERO for s in signs]
    return out


#: Earlier witnesses a kinematic model tries before it solves a new query (the newest kept).
_WITNESSES = 32

#: Earlier infeasibility certificates (dual rays) a kinematic model tries, likewise.
_CERTIFICATES = 32


class KinematicModel:
    """One persistent LP model of eq. 9 for a grasp; every query only changes row bounds.

    Columns: ``V`` (nw, free) and ``theta_dot`` (L; free, or fixed at 0 for position-controlled
    joints).  Rows: per contact ``n . u`` then ``t_m . u`` (:func:`relative_velocity_rows`).
    Queries give a condition code per row (``ROW_*``) and are cached, so a condition set is
    decided once per grasp whatever the direction.

    On the ``"compiled"`` LP backend (:func:`~cagegrasp.quality.lp.default_backend`) the
    queries are answered by the compiled core's ``KinematicLP`` (``quality/cpp/kinematics.hpp``),
    the same steps in C++ on its own dense simplex; an LP that simplex cannot settle is solved
    by HiGHS (:class:`~cagegrasp.quality.lp.HighsFallback`, set on the core's simplex, which
    keeps its witness or dual ray as its own), counted in :attr:`fallbacks`.  On the
    ``"highs"`` backend the Python code of this class answers them: the reference.

    Parameters
    ----------
    grasp : Grasp
    backend : {"compiled", "highs"}, optional
        The LP backend (default :func:`~cagegrasp.quality.lp.default_backend`).
    python : bool
        Answer the queries with the Python reference even on the ``"compiled"`` backend (then
        on a persistent :class:`~cagegrasp.quality.lp.CompiledModel`): for tests.

    Attributes
    ----------
    lp_count : int
        LPs solved so far (cache hits excluded).
    max_witnesses : int
        Earlier witnesses kept and tried before a new query is solved (0: none).
    max_certificates : int
        Earlier infeasibility certificates (the solver's dual rays) kept and tried likewise (0:
        none); on the pad grasps of the benchmark they refute 6 in 10 of the queries that
        would otherwise be solved.
    refuted : int
        Queries refuted by a certificate, without an LP.
    """

    def __init__(self, grasp: Grasp, backend: str | None = None, python: bool = False):
        self.grasp = grasp
        self.dimension = grasp.dimension
        m, d = grasp.num_contacts, grasp.dimension
        self.num_sums = len(SUM_SIGNS) if d == 3 else 0
        full, col_lo, col_hi = kinematic_rows(grasp)
        rows = full[: m * d]
        ncol = rows.shape[1]
        self._rows = rows
        self._full = full
        self._col_bounds = (col_lo, col_hi)
        self._num_contacts = m
        self._query_cache: dict[tuple, np.ndarray | None] = {}  # by the query as given
        backend = backend or default_backend()
        self._core = None
        if backend == "compiled" and not python:
            from cagegrasp.quality import _core

            self._core = _core.KinematicLP(
                np.ascontiguousarray(full, dtype=float),
                col_lo,
                col_hi,
                num_contacts=m,
                dimension=d,
                num_sums=self.num_sums,
                feasibility=tol.LP_FEASIBILITY_TOL,
                certificate_margin=tol.CERTIFICATE_MARGIN,
                certificate_rounding=tol.CERTIFICATE_ROUNDING,
                certificate_residual=tol.CERTIFICATE_RESIDUAL,
                iteration_limit=tol.LP_ITERATION_LIMIT,
            )
            self._core.max_witnesses = _WITNESSES
            self._core.max_certificates = _CERTIFICATES
            self._fallback = HighsFallback()
            self._core.set_fallback(self._fallback)
            return
        free = np.full(len(full), np.inf)
        self._h = new_model(np.zeros(ncol), full, -free, free, col_lo, col_hi, backend=backend)
        self._witnesses = np.zeros((ncol, 0))  # earlier witnesses, one per column
        # meets[c, r, j]: witness j meets row code c on row r (to the LP's tolerance)
        self._meets = np.zeros((len(_ROW_LO), len(full), 0), dtype=bool)
        self._row_index = np.arange(len(full))
        self._max_witnesses = _WITNESSES
        self._full_free = full[:, col_lo < col_hi]
        self._certificates = np.zeros((0, len(full)))  # earlier dual rays, one per row
        # their positive and negative parts, and where each is nonzero
        self._cert_parts: tuple[np.ndarray, ...] = (np.zeros((0, len(full))),) * 4
        self._cert_margins = np.zeros(0)
        self._max_certificates = _CERTIFICATES
        self._refuted_count = 0  # queries refuted by an earlier certificate
        self._codes = np.zeros(len(full), dtype=np.int8)
        self._cache: dict[bytes, np.ndarray | None] = {}
        self._lp_count = 0

    @property
    def compiled(self) -> bool:
        """Whether the compiled core answers the queries (else the Python reference)."""
        return self._core is not None

    @property
    def lp_count(self) -> int:
        """LPs solved so far (cache hits excluded; a fallback's LP counts once)."""
        return self._core.lp_count if self._core is not None else self._lp_count

    @property
    def refuted(self) -> int:
        """Queries refuted by a certificate, without an LP."""
        return self._core.refuted if self._core is not None else self._refuted_count

    @property
    def max_witnesses(self) -> int:
        """Earlier witnesses kept and tried before a new query is solved (0: none)."""
        return self._core.max_witnesses if self._core is not None else self._max_witnesses

    @max_witnesses.setter
    def max_witnesses(self, value: int) -> None:
        if int(value) < 0:
            raise InputError(f"max_witnesses must be >= 0, got {value}")
        if self._core is not None:
            self._core.max_witnesses = int(value)
        else:
            self._max_witnesses = int(value)

    @property
    def max_certificates(self) -> int:
        """Earlier infeasibility certificates kept and tried likewise (0: none)."""
        return self._core.max_certificates if self._core is not None else self._max_certificates

    @max_certificates.setter
    def max_certificates(self, value: int) -> None:
        if int(value) < 0:
            raise InputError(f"max_certificates must be >= 0, got {value}")
        if self._core is not None:
            self._core.max_certificates = int(value)
        else:
            self._max_certificates = int(value)

    def release(self) -> None:
        """Give the solver back (a HiGHS instance goes to the next model);
        the model cannot be queried after this (cached answers excepted)."""
        if self._core is None:
            self._h.release()
        else:
            self._fallback.release()

    @property
    def clock(self) -> LPClock:
        """Time inside the solver (:class:`~cagegrasp.quality.lp.LPClock`)."""
        if self._core is None:
            return self._h.clock
        clock = LPClock()  # the core's own clock (HiGHS's in the fallbacks included)
        clock.seconds = self._core.solve_seconds
        clock.runs = self._core.solve_runs
        return clock

    @property
    def fallbacks(self) -> int:
        """LPs the solver could not settle and HiGHS solved instead."""
        return self._core.fallbacks if self._core is not None else self._h.fallbacks

    @property
    def code_width(self) -> int:
        """Columns of a query's codes: ``d``, plus the sum-row column in 3D."""
        return self.code_width_of(self.dimension)

    @staticmethod
    def code_width_of(dimension: int) -> int:
        """:attr:`code_width` of a model of the given dimension (2 or 3)."""
        return dimension + (1 if dimension == 3 else 0)

    def _full_codes(self, codes: np.ndarray) -> np.ndarray:
        """Row codes of every LP row from a query of shape (M, d) or (M, d + 1).

        Raises
        ------
        InputError
            If the query has another shape or a code out of range.
        """
        m, d = self._num_contacts, self.dimension
        codes = np.asarray(codes, dtype=np.int8)
        if codes.shape not in ((m, d), (m, self.code_width)):
            raise InputError(
                f"kinematic query: codes must have shape ({m}, {d})"
                + (f" or ({m}, {d + 1})" if self.num_sums else "")
                + f", got {codes.shape}"
            )
        base = codes[:, :d].reshape(-1)
        if base.size and (base.min() < 0 or base.max() >= len(_ROW_LO)):
            raise InputError(f"kinematic query: a row code must be in 0..{len(_ROW_LO) - 1}")
        if not self.num_sums:
            return base
        if codes.shape[1] == d:
            return np.concatenate([base, np.zeros(m * self.num_sums, dtype=np.int8)])
        sums = codes[:, d]
        if sums.size and (sums.min() < 0 or sums.max() > len(SUM_SIGNS)):
            raise InputError(f"kinematic query: a sum-row code must be in 0..{len(SUM_SIGNS)}")
        return np.concatenate([base, _SUM_ROWS[sums].reshape(-1)])

    def witness(self, codes: np.ndarray) -> np.ndarray | None:
        """A solution ``x = (V, theta_dot)`` of the row conditions, or ``None`` if infeasible.

        Parameters
        ----------
        codes : ndarray of int, shape (M, d) or (M, d + 1)
            ``ROW_*`` per row; in 3D an optional last column asks one sum row of the contact
            to be ``>= 1`` (see :data:`SUM_SIGNS`).

        Returns
        -------
        x : ndarray, shape (nw + L,), or None

        Raises
        ------
        InputError
            If ``codes`` has another shape or a code out of range.
        """
        raw = np.asarray(codes, dtype=np.int8)
        query = (raw.shape, raw.tobytes())
        hit = self._query_cache.get(query, _MISS)
        if hit is not _MISS:  # the same query as before: no expansion needed
            return cast("np.ndarray | None", hit)  # a value of the cache
        if self._core is None:
            x = self._reference_witness(raw)
        else:
            if raw.ndim != 2:  # the core would also take the codes of every row
                self._full_codes(raw)  # raises the shape's error
            try:
                _, x = compiled_call(self._core.witness, raw)
            except ValueError as exc:
                raise InputError(f"kinematic query: {exc}") from None
        self._query_cache[query] = x
        return x

    def _reference_witness(self, raw: np.ndarray) -> np.ndarray | None:
        """:meth:`witness` in Python (the reference path), after the query cache."""
        codes = self._full_codes(raw)
        key = codes.tobytes()
        if key in self._cache:
            return self._cache[key]
        x: np.ndarray | None
        if not codes.any():
            x = np.zeros(self._rows.shape[1])
        elif (x := self._earlier_witness(codes)) is not None:
            pass
        elif self._refuted(codes):
            self._refuted_count += 1
            x = None
        else:
            changed = np.flatnonzero(codes != self._codes)
            if changed.size:
                idx = changed.astype(np.int32)
                sel = codes[changed]
                self._h.set_rows_bounds(idx, _ROW_LO[sel], _ROW_HI[sel])
                self._codes = codes.copy()
            self._lp_count += 1
            res = self._h.solve(want_x=True)
            x = res.x if res.status == LPStatus.OPTIMAL else None
            if x is not None and self._max_witnesses > 0:
                self._keep_witness(x)
            elif res.status == LPStatus.INFEASIBLE and self._max_certificates > 0:
                self._keep_certificate(codes)
        self._cache[key] = x
        return x

    def _keep_witness(self, x: np.ndarray) -> None:
        """Keep a new witness (the newest first, at most :attr:`max_witnesses`), with the
        row codes it meets."""
        v = self._full @ x
        slack = tol.LP_FEASIBILITY_TOL
        meets = (v[None, :] >= _ROW_LO[:, None] - slack) & (v[None, :] <= _ROW_HI[:, None] + slack)
        keep = self._max_witnesses - 1
        self._witnesses = np.hstack([x[:, None], self._witnesses[:, :keep]])
        self._meets = np.concatenate([meets[:, :, None], self._meets[:, :, :keep]], axis=2)

    def _earlier_witness(self, codes: np.ndarray) -> np.ndarray | None:
        """An earlier witness (the newest first) that meets the row conditions ``codes`` to
        the LP's own feasibility tolerance, or ``None``: it proves the query feasible as well
        as a new LP would, for the price of a table lookup (which codes each witness meets
        on each row is kept with it).  Neighbouring queries of one search share witnesses
        often (about half of them on the benchmark grasps)."""
        if not self._witnesses.shape[1]:
            return None
        ok = self._meets[codes, self._row_index].all(axis=0)  # (k,)
        hit = np.flatnonzero(ok)
        return self._witnesses[:, hit[0]].copy() if hit.size else None

    def _bound_of(self, y: np.ndarray, codes: np.ndarray) -> np.ndarray:
        """``L(y) = min y . s`` over ``s`` within the row bounds of ``codes``, per row of ``y``
        (shape (k, rows)): ``-inf`` where a row of ``y`` meets an infinite bound."""
        return self._bounds_of(_parts(y), codes)

    @staticmethod
    def _bounds_of(parts, codes: np.ndarray) -> np.ndarray:
        """:meth:`_bound_of` from the parts of ``y`` (see :func:`_parts`)."""
        pos, neg, pos_on, neg_on = parts
        bound = pos @ _LO_FINITE[codes] + neg @ _HI_FINITE[codes]
        unbounded = pos_on @ _LO_INF[codes] + neg_on @ _HI_INF[codes]
        return np.where(unbounded > 0.0, -np.inf, bound)

    def _refuted(self, codes: np.ndarray) -> bool:
        """Whether an earlier certificate proves the row conditions ``codes`` infeasible.

        A certificate ``y`` has ``A^T y = 0`` on the free columns, so every ``x`` gives
        ``y . (A x) = 0``; if every ``s`` within the bounds has ``y . s >= L(y) > 0`` no ``x``
        meets them.  That is the proof a simplex gives for an infeasible LP (its dual ray), applied
        to the new bounds, with the margin :data:`~cagegrasp.quality.tolerances.CERTIFICATE_MARGIN`.
        """
        if not self._certificates.shape[0]:
            return False
        bound = self._bounds_of(self._cert_parts, codes)
        return bool((bound > self._cert_margins).any())

    def _keep_certificate(self, codes: np.ndarray) -> None:
        """Keep the solver's dual ray of the query just found infeasible, signed so that it refutes
        it, if it is one to the tolerances (entries at rounding level dropped first, then the
        ray checked again: :data:`~cagegrasp.quality.tolerances.CERTIFICATE_ROUNDING`)."""
        ray = self._h.dual_ray()
        if ray is None:
            return
        y = np.array(ray, dtype=float)[None, :]
        # entries at rounding level (on rows whose bound is infinite they would void it)
        y[np.abs(y) <= tol.CERTIFICATE_ROUNDING * np.abs(y).max(initial=0.0)] = 0.0
        size = float(np.abs(y).sum())
        if not size or not np.isfinite(size):
            return
        if float(np.abs(y @ self._full_free).max(initial=0.0)) > tol.CERTIFICATE_RESIDUAL * size:
            return
        for signed in (y, -y):
            if self._bound_of(signed, codes)[0] > tol.CERTIFICATE_MARGIN * size:
                keep = self._max_certificates - 1
                self._certificates = np.vstack([signed, self._certificates[:keep]])
                self._cert_parts = _parts(self._certificates)
                self._cert_margins = tol.CERTIFICATE_MARGIN * np.abs(self._certificates).sum(axis=1)
                return

    def is_feasible(self, codes: np.ndarray) -> bool:
        """Whether the row conditions ``codes`` (``ROW_*``, shape (M, d)) can be met."""
        return self.witness(codes) is not None

    def velocities(self, x: np.ndarray) -> np.ndarray:
        """Contact-frame relative velocities ``(n . u, t_m . u)`` for ``x``: shape (M, d)."""
        return (self._rows @ x).reshape(-1, self.dimension)

    def mode_feasible(self, states) -> bool:
        """Eq. 9 for one mode (state indices, shape (M,))."""
        return self.is_feasible(mode_row_codes(states, self.dimension))


def _parts(y: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(max(y, 0), min(y, 0), y > 0, y < 0)`` of certificates ``y`` (shape (k, rows)), the
    last two as floats: what :meth:`KinematicModel._bounds_of` multiplies."""
    return (
        np.maximum(y, 0.0),
        np.minimum(y, 0.0),
        (y > 0.0).astype(float),
        (y < 0.0).astype(float),
    )


def feasible_modes(grasp: Grasp, model: KinematicModel | None = None) -> np.ndarray:
    """Every kinematically feasible mode, by depth-first search with pruning.

    Contacts are assigned in order; ``b = 0`` adds no condition; every other state is checked
    on the partial mode, and an infeasible partial mode prunes its whole subtree.

    Returns
    -------
    states : ndarray of int, shape (F, M)
        Feasible modes (state indices), in lexicographic order of the state indices.
    """
    model = model or KinematicModel(grasp)
    m, d = grasp.num_contacts, grasp.dimension
    num_states = len(contact_states(d))
    found: list[tuple[int, ...]] = []
    current = [0] * m

    def visit(depth: int) -> None:
        if depth == m:
            found.append(tuple(current))
            return
        for state in range(num_states):
            current[depth] = state
            if state == 0 or model.mode_feasible(current):
                visit(depth + 1)
        current[depth] = 0

    visit(0)
    return np.array(found, dtype=int).reshape(-1, m)


def is_feasible_literal(grasp: Grasp, states) -> bool:
    """Eq. 9 built literally for one mode (reference path).

    ``maximize 1^T q  s.t.  B [W^T J] [V; -theta_dot] = T S q,  q >= 1``; the mode is feasible
    when this LP is feasible (its objective then diverges).  ``W^T`` and ``J`` are the paper's
    stacked matrices; position-controlled joints have ``theta_dot = 0``.
    """
    d, m, nw, nj = grasp.dimension, grasp.num_contacts, grasp.wrench_dimension, grasp.num_joints
    nt = d - 1
    b, s = mode_vectors(states, d)
    w_t = point_velocity_matrix(grasp.p).reshape(m * d, nw)  # W^T
    j = grasp.jacobian.reshape(m * d, nj)  # J (block diagonal)
    t_big = np.zeros((m * d, m * nt))  # T = diag(T_1..T_M), T_l = [t_l1 t_l2]
    for l_ in range(m):
        t_big[l_ * d : (l_ + 1) * d, l_ * nt : (l_ + 1) * nt] = grasp.t[l_].T
    b_big = np.kron(np.diag(b), np.eye(d))
    # unknowns x = (V, -theta_dot, q):  B W^T V + B J (-theta_dot) - T S q = 0
    a = np.hstack([b_big @ w_t, b_big @ j, -t_big @ np.diag(s)])
    ncol = nw + nj + m * nt
    col_lo = np.concatenate([np.full(nw + nj, -np.inf), np.ones(m * nt)])
    col_hi = np.full(ncol, np.inf)
    fixed = nw + np.flatnonzero(grasp.held)
    col_lo[fixed] = col_hi[fixed] = 0.0
    c = np.concatenate([np.zeros(nw + nj), np.ones(m * nt)])
    res = solve_dense(c, a, np.zeros(m * d), np.zeros(m * d), col_lo, col_hi, maximize=True)
    return res.status in (LPStatus.OPTIMAL, LPStatus.UNBOUNDED)


def all_modes(grasp: Grasp) -> np.ndarray:
    """Every mode, feasible or not: ``product(range(S), repeat=M)``, shape (S^M, M)."""
    num_states = len(contact_states(grasp.dimension))
    return np.array(
        list(itertools.product(range(num_states), repeat=grasp.num_contacts)), dtype=int
    ).reshape(-1, grasp.num_contacts)
