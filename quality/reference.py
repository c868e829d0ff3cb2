"""The literal reference path: every mode, every direction, the paper's matrices, fresh LPs.

Slow on purpose (``S^M`` modes with ``S = 3`` in 2D and 9 in 3D); the tests hold the fast path
(:mod:`cagegrasp.quality.robustness`) equal to it.  It shares with the fast path only the
input classes, the pure numpy blocks of :mod:`cagegrasp.quality.mechanics` and the LP reader.

For each mode ``(B, S)`` from ``itertools.product``: eq. 9 decides kinematic feasibility; the
holding test solves eq. 13 with ``zeta = 0``; for each direction eq. 13 is solved twice (max and
min of ``zeta``) to get the mode's interval.  ``z_i`` is the largest maximum over feasible modes;
the gap check sweeps the union of the intervals from 0.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.quality.directions import parse_directions
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.intervals import covered_up_to
from cagegrasp.quality.kinematics import all_modes, is_feasible_literal
from cagegrasp.quality.limits import MAX_ENUMERATE_MODES, Deadline
from cagegrasp.quality.lp import LPStatus, solve_dense
from cagegrasp.quality.mechanics import disturbance_scaling, friction_edges, wrench_of_forces
from cagegrasp.quality.modes import contact_states, mode_string, mode_vectors
from cagegrasp.quality.results import DirectionResult, RobustnessResult, SolveStats
from cagegrasp.quality.tolerances import UPPER_BOUND_RTOL

__all__ = ["paper_matrices", "robustness_enumerate", "solve_eq13_literal"]


def paper_matrices(grasp: Grasp) -> dict[str, np.ndarray]:
    """The stacked matrices of paper section 2.2 for a grasp.

    Returns
    -------
    dict with ``W`` (nw, d M), ``C`` (d M, r), ``T`` (d M, (d-1) M), ``J`` (d M, L),
    ``R_inv_sqrt`` (nw, nw).
    """
    d, m, e = grasp.dimension, grasp.num_contacts, grasp.cone_edges
    nt = d - 1
    eye = np.eye(d)
    w = np.hstack([wrench_of_forces(grasp.p[l_ : l_ + 1], eye[None])[0].T for l_ in range(m)])
    edges = friction_edges(grasp.n, grasp.t, grasp.friction, e)
    c = np.zeros((d * m, e * m))
    t = np.zeros((d * m, nt * m))
    for l_ in range(m):
        c[l_ * d : (l_ + 1) * d, l_ * e : (l_ + 1) * e] = edges[l_].T
        t[l_ * d : (l_ + 1) * d, l_ * nt : (l_ + 1) * nt] = grasp.t[l_].T
    j = grasp.jacobian.reshape(d * m, grasp.num_joints)
    return {
        "W": w,
        "C": c,
        "T": t,
        "J": j,
        "R_inv_sqrt": disturbance_scaling(grasp.mass, grasp.inertia, d),
    }


def solve_eq13_literal(
    grasp: Grasp,
    mats: dict[str, np.ndarray],
    states,
    l_i: np.ndarray | None,
    maximize: bool = True,
) -> float:
    """Eq. 13 for one mode and direction, built literally.

    Unknowns ``(zeta, k, tau_b)`` with ``tau_b`` the force-limited joints::

        zeta R^(-1/2) l_i + W C k = -Q_known
        J_b^T C k - tau_b = 0,          tau_min <= tau_b <= tau_max
        T^T (I - B) C k = 0
        S T^T C k <= 0
        k >= 0, zeta >= 0

    Parameters
    ----------
    l_i : ndarray, shape (nw,), or None
        ``None`` fixes ``zeta = 0`` (the holding test).

    Returns
    -------
    float
        The optimum; ``inf`` if unbounded, ``-inf`` if infeasible.
    """
    d, m = grasp.dimension, grasp.num_contacts
    nt = d - 1
    b, s = mode_vectors(states, d)
    w, c, t, j = mats["W"], mats["C"], mats["T"], mats["J"]
    bounded = np.flatnonzero(np.isfinite(grasp.tau_max))
    jb = j[:, bounded]
    nw, r, nb = w.shape[0], c.shape[1], len(bounded)
    i_minus_b = np.diag(np.repeat(1.0 - b, d))  # I_3M - B
    dist = mats["R_inv_sqrt"] @ l_i if l_i is not None else np.zeros(nw)
    # columns: zeta | k (r) | tau_b (nb)
    a = np.zeros((nw + nb + 2 * m * nt, 1 + r + nb))
    a[:nw, 0] = dist
    a[:nw, 1 : 1 + r] = w @ c  # zeta R^(-1/2) l_i + W C k = -Q_known
    a[nw : nw + nb, 1 : 1 + r] = jb.T @ c  # J^T C k - tau = 0
    a[nw : nw + nb, 1 + r :] = -np.eye(nb)
    a[nw + nb : nw + nb + m * nt, 1 : 1 + r] = t.T @ i_minus_b @ c  # T^T (I - B) C k = 0
    a[nw + nb + m * nt :, 1 : 1 + r] = np.diag(s) @ t.T @ c  # S T^T C k <= 0
    q = grasp.known_wrench
    row_lo = np.concatenate([-q, np.zeros(nb), np.zeros(m * nt), np.full(m * nt, -np.inf)])
    row_hi = np.concatenate([-q, np.zeros(nb), np.zeros(m * nt), np.zeros(m * nt)])
    col_lo = np.concatenate([np.zeros(1 + r), grasp.tau_min[bounded]])
    col_hi = np.concatenate([[np.inf if l_i is not None else 0.0], np.full(r, np.inf)])
    col_hi = np.concatenate([col_hi, grasp.tau_max[bounded]])
    cost = np.zeros(1 + r + nb)
    cost[0] = 1.0
    res = solve_dense(cost, a, row_lo, row_hi, col_lo, col_hi, maximize=maximize)
    if res.status == LPStatus.OPTIMAL:
        assert res.value is not None  # an optimal LP has its value
        return res.value
    if res.status == LPStatus.UNBOUNDED:
        return math.inf
    return -math.inf


def robustness_enumerate(
    grasp: Grasp, directions="paper", deadline: Deadline | None = None
) -> RobustnessResult:
    """Literal evaluation of the measure; same result type and meaning as the fast path.

    Parameters
    ----------
    grasp : Grasp
    directions : str or array_like, shape (K, nw)
    deadline : Deadline, optional
        Checked at every mode.

    Returns
    -------
    RobustnessResult
        With ``raw_values``: eq. 13 per direction without the holding test.

    Raises
    ------
    InputError
        More than :data:`~cagegrasp.quality.limits.MAX_ENUMERATE_MODES` modes.
    SolverError
        The deadline passed.
    """
    t_start = time.perf_counter()
    d = grasp.dimension
    deadline = deadline or Deadline(None)
    total = len(contact_states(d)) ** grasp.num_contacts
    if total > MAX_ENUMERATE_MODES:
        raise InputError(
            f"the literal path would list {total} modes (more than {MAX_ENUMERATE_MODES}); "
            "use method 'fast'"
        )
    dirs = parse_directions(directions, d)
    mats = paper_matrices(grasp)
    modes = all_modes(grasp)
    stats = SolveStats(modes_total=len(modes))

    def checked(values):
        for v in values:
            deadline.check()
            yield v

    feasible = np.array([is_feasible_literal(grasp, mode) for mode in checked(modes)], dtype=bool)
    stats.lp_kinematic = len(modes)
    modes = modes[feasible]
    stats.modes_feasible = len(modes)
    t_modes = time.perf_counter()

    holding = np.array(
        [solve_eq13_literal(grasp, mats, mode, None) > -math.inf for mode in checked(modes)],
        dtype=bool,
    )
    stats.modes_holding = int(holding.sum())
    holds = bool(holding.any())
    lp_count = len(modes)
    t_holds = time.perf_counter()

    raw = np.full(len(dirs), np.nan)
    profile = []
    for i, l_i in enumerate(dirs):
        hi = np.array([solve_eq13_literal(grasp, mats, mode, l_i) for mode in checked(modes)])
        lp_count += len(modes)
        ok = hi > -math.inf
        if ok.any():
            raw[i] = hi[ok].max()
        if not holds:  # no values, hence no gap check either
            profile.append(DirectionResult(direction=l_i, value=None))
            continue
        best = hi.max()
        close = hi == math.inf if best == math.inf else hi >= best - UPPER_BOUND_RTOL * max(1, best)
        pick = np.flatnonzero(close & holding)
        winner = int(pick[0]) if pick.size else int(np.flatnonzero(close)[0])
        intervals = []
        for j in checked(np.flatnonzero(ok)):
            lo = solve_eq13_literal(grasp, mats, modes[j], l_i, maximize=False)
            lp_count += 1
            intervals.append((lo, hi[j]))
        profile.append(
            DirectionResult(
                direction=l_i,
                value=float(best),
                blocked=best == math.inf,
                mode=mode_string(modes[winner], d),
                covered_to=covered_up_to(intervals),
            )
        )
    stats.lp_force = lp_count
    stats.set_times(t_start, t_modes, t_holds, time.perf_counter())
    return RobustnessResult(
        holds=holds,
        dimension=d,
        directions=dirs,
        profile=tuple(profile),
        method="enumerate",
        stats=stats,
        raw_values=raw,
    )
