"""Kinematic feasibility of displacement modes (paper eq. 9).

A mode is feasible when some object twist ``V`` and joint velocities ``theta_dot`` make the
relative velocity at every displaced contact (``b_l = 1``),

    u_l = G_l V - J_l theta_dot        (object point velocity minus finger point velocity),

purely tangential, with the tangential components of the mode's signs:

    n_l . u_l = 0,
    t_lm . u_l = s_lm q_lm,  q_lm >= 1    where s_lm = +-1,
    t_lm . u_l = 0                        where s_lm = 0.

Contacts with ``b_l = 0`` impose nothing.  Position-controlled joints (``tau_max = inf``) do not
move: their ``theta_dot`` is fixed at 0.  The conditions are homogeneous in ``(V, theta_dot,
q)``, so ``q >= 1`` is the same as ``q > 0``.

Feasibility only shrinks as contacts are displaced, so a search over contacts can prune every
extension of an infeasible partial mode: :func:`feasible_modes` does that with one persistent
HiGHS model; :func:`is_feasible_literal` builds eq. 9 literally for the reference path.
"""

from __future__ import annotations

import itertools

import numpy as np

from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.lp import INF, LPStatus, new_highs, read_result, solve_dense
from cagegrasp.quality.mechanics import point_velocity_matrix
from cagegrasp.quality.modes import contact_states

__all__ = ["KinematicModel", "feasible_modes", "is_feasible_literal", "relative_velocity_rows"]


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


class KinematicModel:
    """One HiGHS model of eq. 9 for a grasp, re-used for every mode by changing bounds.

    Columns: ``V`` (nw, free), ``theta_dot`` (L; free, or fixed at 0 for position-controlled
    joints), ``q`` (M (d-1), ``>= 1``).  Rows: per contact, the normal row then the tangent rows
    of :func:`relative_velocity_rows`, tangent row ``(l, m)`` also holding ``-s_lm q_lm``.  A
    contact with ``b = 0`` has all its rows free; with ``b = 1`` they are equalities ``= 0``.
    The objective is zero: only feasibility matters.

    Attributes
    ----------
    lp_count : int
        LPs solved so far.
    """

    def __init__(self, grasp: Grasp):
        self.grasp = grasp
        self.dimension = grasp.dimension
        m, d = grasp.num_contacts, grasp.dimension
        nt = d - 1
        rows = relative_velocity_rows(grasp)  # (M, d, nw+L)
        nx = rows.shape[2]
        self._q_col0 = nx
        ncol = nx + m * nt
        a = np.zeros((m * d, ncol))
        a[:, :nx] = rows.reshape(m * d, nx)
        col_lo = np.full(ncol, -np.inf)
        col_hi = np.full(ncol, np.inf)
        nw = grasp.wrench_dimension
        fixed = np.flatnonzero(~np.isfinite(grasp.tau_max))
        col_lo[nw + fixed] = col_hi[nw + fixed] = 0.0
        col_lo[nx:] = 1.0
        self._h = new_highs()
        import highspy

        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = ncol, m * d
        lp.col_cost_ = np.zeros(ncol)
        lp.col_lower_ = np.where(np.isfinite(col_lo), col_lo, -INF)
        lp.col_upper_ = np.where(np.isfinite(col_hi), col_hi, INF)
        lp.row_lower_ = np.full(m * d, -INF)
        lp.row_upper_ = np.full(m * d, INF)
        # Store the q entries explicitly (value 1) so the sparsity pattern never changes; the
        # value is set per mode.
        for l_ in range(m):
            for k in range(nt):
                a[l_ * d + 1 + k, nx + l_ * nt + k] = 1.0
        cols, rws = np.nonzero(a.T)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.concatenate(
            [[0], np.cumsum(np.bincount(cols, minlength=ncol))]
        ).astype(np.int32)
        lp.a_matrix_.index_ = rws.astype(np.int32)
        lp.a_matrix_.value_ = a.T[cols, rws]
        self._h.passModel(lp)
        self._states = contact_states(d)
        self._current = np.zeros(m, dtype=int)
        for l_ in range(m):
            self._apply(l_, 0)
        self.lp_count = 0

    def _apply(self, contact: int, state: int) -> None:
        d = self.dimension
        nt = d - 1
        displaced, signs = self._states[state]
        r0 = contact * d
        if not displaced:
            for r in range(r0, r0 + d):
                self._h.changeRowBounds(r, -INF, INF)
        else:
            for r in range(r0, r0 + d):
                self._h.changeRowBounds(r, 0.0, 0.0)
            for k, s in enumerate(signs):
                self._h.changeCoeff(r0 + 1 + k, self._q_col0 + contact * nt + k, -float(s))
        self._current[contact] = state

    def set_state(self, contact: int, state: int) -> None:
        """Set the state of one contact (index into :func:`contact_states`)."""
        if self._current[contact] != state:
            self._apply(contact, state)

    def is_feasible(self) -> bool:
        """Whether the current (possibly partial, the rest ``b = 0``) mode is feasible."""
        self.lp_count += 1
        return read_result(self._h).status == LPStatus.OPTIMAL


def feasible_modes(grasp: Grasp, model: KinematicModel | None = None) -> np.ndarray:
    """Every kinematically feasible mode, by depth-first search with pruning.

    Contacts are assigned in order; ``b = 0`` adds no condition (no LP); every other state is
    checked with one LP on the partial mode, and an infeasible partial mode prunes its whole
    subtree.

    Returns
    -------
    states : ndarray of int, shape (F, M)
        Feasible modes (state indices), in lexicographic order of the state indices.
    """
    model = model or KinematicModel(grasp)
    m = grasp.num_contacts
    num_states = len(contact_states(grasp.dimension))
    found: list[tuple[int, ...]] = []
    current = [0] * m

    def visit(depth: int) -> None:
        if depth == m:
            found.append(tuple(current))
            return
        for state in range(num_states):
            model.set_state(depth, state)
            current[depth] = state
            if state == 0 or model.is_feasible():
                visit(depth + 1)
        model.set_state(depth, 0)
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
    table = contact_states(d)
    b = np.zeros(m)
    s = np.zeros(m * nt)
    for l_, st in enumerate(np.asarray(states, dtype=int)):
        displaced, signs = table[st]
        b[l_] = float(displaced)
        s[l_ * nt : (l_ + 1) * nt] = signs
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
    fixed = nw + np.flatnonzero(~np.isfinite(grasp.tau_max))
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
