"""The compiled dense simplex (quality/cpp/simplex.cpp) against HiGHS, LP by LP.

Seeded random LPs of every kind (optimal, infeasible, unbounded; free, boxed, fixed and
half-bounded columns and rows; degenerate integer matrices), cold and warm started after the
changes the measure makes (row and column bounds, costs, coefficients, a restored basis):
status and optimum equal to HiGHS's cold solve, the point feasible, the duals and the
infeasibility certificates checked against their definitions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from lp_cases import kinematic_like_lp

from cagegrasp.errors import SolverError
from cagegrasp.quality import _core, random_grasp, robustness
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.lp import LPStatus, new_model, solve_dense

_NAMES = {
    _core.OPTIMAL: LPStatus.OPTIMAL,
    _core.INFEASIBLE: LPStatus.INFEASIBLE,
    _core.UNBOUNDED: LPStatus.UNBOUNDED,
}
TOL = 1e-7


def _bounds(rng, k):
    lo = np.where(rng.random(k) < 0.6, rng.normal(size=k) - 1, -np.inf)
    hi = np.where(
        rng.random(k) < 0.6, lo + np.abs(rng.normal(size=k)) * (rng.random(k) < 0.8), np.inf
    )
    hi = np.where(np.isinf(lo), np.where(rng.random(k) < 0.5, rng.normal(size=k), np.inf), hi)
    return lo, hi


def _random_lp(rng):
    m, n = int(rng.integers(1, 12)), int(rng.integers(1, 15))
    a = rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.6)
    if rng.random() < 0.3:
        a = np.round(a)  # degenerate: many ties in the ratio tests
    c = rng.normal(size=n) * (rng.random(n) < 0.7)
    cl, cu = _bounds(rng, n)
    rl, ru = _bounds(rng, m)
    return a, c, cl, cu, rl, ru


def _check_against_highs(lp, a, c, cl, cu, rl, ru):
    ref = solve_dense(c, a, rl, ru, cl, cu, want_x=True)
    status = _NAMES[lp.solve()]
    assert status == ref.status
    if status == LPStatus.OPTIMAL:
        assert lp.objective == pytest.approx(ref.value, rel=TOL, abs=TOL)
        x = lp.col_values()
        ax = a @ x
        assert (x >= cl - TOL).all() and (x <= cu + TOL).all()
        assert (ax >= rl - TOL).all() and (ax <= ru + TOL).all()
    return status


@pytest.mark.parametrize("seed", [0, 1])
def test_cold_solves_equal_highs(seed):
    rng = np.random.default_rng(seed)
    seen = set()
    for _ in range(1500):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        seen.add(_check_against_highs(_core.DenseLP(a, c, cl, cu, rl, ru), a, c, cl, cu, rl, ru))
    assert seen == {LPStatus.OPTIMAL, LPStatus.INFEASIBLE, LPStatus.UNBOUNDED}


def test_warm_solves_after_changes_equal_highs():
    """One model, changed and re-solved from its last basis, as the measure does."""
    rng = np.random.default_rng(5)
    for _ in range(60):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        m, n = a.shape
        lp = _core.DenseLP(a, c, cl, cu, rl, ru)
        for _ in range(12):
            kind = rng.integers(4)
            if kind == 0:
                rows = rng.choice(m, size=int(rng.integers(1, m + 1)), replace=False)
                lo, hi = _bounds(rng, len(rows))
                rl[rows], ru[rows] = lo, hi
                lp.set_rows_bounds(rows.astype(np.int32), lo, hi)
            elif kind == 1:
                j = int(rng.integers(n))
                lo, hi = _bounds(rng, 1)
                cl[j], cu[j] = lo[0], hi[0]
                lp.set_col_bounds(j, lo[0], hi[0])
            elif kind == 2:
                j = int(rng.integers(n))
                c[j] = rng.normal()
                lp.set_cost(j, c[j])
            else:
                i, j = int(rng.integers(m)), int(rng.integers(n))
                a[i, j] = rng.normal()
                lp.set_coeff(i, j, a[i, j])
            _check_against_highs(lp, a, c, cl, cu, rl, ru)


def test_a_restored_basis_gives_the_same_answer():
    rng = np.random.default_rng(11)
    restored = 0
    for _ in range(200):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        lp = _core.DenseLP(a, c, cl, cu, rl, ru)
        if lp.solve() != _core.OPTIMAL:
            continue
        basis, value = lp.basis(), lp.objective
        c2 = rng.normal(size=len(c))
        for j, v in enumerate(c2):
            lp.set_cost(j, v)
        lp.solve()
        for j, v in enumerate(c):
            lp.set_cost(j, v)
        lp.set_basis(basis)
        assert lp.solve() == _core.OPTIMAL
        assert lp.iterations == 0  # the optimal basis again: no pivot needed
        assert lp.objective == pytest.approx(value, rel=1e-12, abs=1e-12)
        restored += 1
    assert restored > 20


def test_duals_are_those_of_an_optimum():
    """``col_dual = c - A^T y`` with the signs of optimality (HiGHS's convention), and
    strong duality: the objective equals the bounds weighted by the duals."""
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(600):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        lp = _core.DenseLP(a, c, cl, cu, rl, ru)
        if lp.solve() != _core.OPTIMAL:
            continue
        y, z, x = lp.row_duals(), lp.col_duals(), lp.col_values()
        assert z == pytest.approx(c - a.T @ y, abs=1e-9)
        ax = a @ x
        for value, dual, lo, hi in [
            *zip(x, z, cl, cu, strict=False),
            *zip(ax, y, rl, ru, strict=False),
        ]:
            if dual > 1e-7:
                assert value == pytest.approx(lo, abs=1e-7)  # at its lower bound
            elif dual < -1e-7:
                assert value == pytest.approx(hi, abs=1e-7)
        bound_terms = sum(
            d * (lo if d > 0 else hi)
            for d, lo, hi in [*zip(z, cl, cu, strict=False), *zip(y, rl, ru, strict=False)]
            if abs(d) > 1e-12
        )
        assert bound_terms == pytest.approx(lp.objective, rel=1e-7, abs=1e-7)
        checked += 1
    assert checked > 80


def test_infeasible_lps_come_with_a_certificate():
    """Free columns (as in the kinematic model): the ray ``y`` has ``y^T A = 0`` and ``y . s``
    of one sign over every ``s`` within the row bounds, which proves ``A x = s`` impossible."""
    rng = np.random.default_rng(8)
    proved = 0
    for _ in range(400):
        a, lo, hi, free = kinematic_like_lp(rng)
        n = a.shape[1]
        lp = _core.DenseLP(a, np.zeros(n), -free, free, lo, hi)
        status = lp.solve()
        assert _NAMES[status] == solve_dense(np.zeros(n), a, lo, hi, -free, free).status
        if status != _core.INFEASIBLE:
            continue
        y = lp.dual_ray()
        assert y is not None
        # entries at rounding level dropped, as the kinematic model does before it keeps one
        y = np.where(np.abs(y) <= tol.CERTIFICATE_ROUNDING * np.abs(y).max(), 0.0, y)
        size = np.abs(y).sum()
        assert np.abs(y @ a).max() <= 1e-9 * size
        for sy in (y, -y):  # min of sy . s over the box, -inf where a bound it needs is infinite
            terms = [
                v * (low if v > 0 else high) for v, low, high in zip(sy, lo, hi, strict=False) if v
            ]
            if all(np.isfinite(terms)) and sum(terms) > 1e-7 * size:
                proved += 1
                break
        else:
            pytest.fail("the ray proves nothing")
    assert proved > 30


def test_an_lp_it_cannot_settle_goes_to_highs_and_is_counted():
    rng = np.random.default_rng(2)
    for _ in range(50):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        model = new_model(c, a, rl, ru, cl, cu, backend="compiled")
        model._m.iteration_limit = 0  # nothing settles without a pivot
        ref = solve_dense(c, a, rl, ru, cl, cu)
        res = model.solve()
        assert res.status == ref.status
        if res.status == LPStatus.OPTIMAL:
            assert res.value == pytest.approx(ref.value, rel=TOL, abs=TOL)
    assert model.fallbacks <= 1


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="cost must have shape"):
        _core.DenseLP(
            np.zeros((2, 3)), np.zeros(2), np.zeros(3), np.ones(3), np.zeros(2), np.ones(2)
        )
    lp = _core.DenseLP(np.eye(2), np.zeros(2), np.zeros(2), np.ones(2), np.zeros(2), np.ones(2))
    with pytest.raises(IndexError, match="row index out of range"):
        lp.set_coeff(5, 0, 1.0)
    with pytest.raises(SolverError, match="LP backend must be one of"):
        new_model(np.zeros(1), np.eye(1), [0], [1], [0], [1], backend="cplex")


def test_the_backends_give_the_same_measure(monkeypatch):
    """The fast path on the compiled simplex and on HiGHS: the same values, holding verdicts
    and gaps (node counts may differ: degenerate LPs have other optimal vertices)."""
    rng = np.random.default_rng(4)
    grasps = [random_grasp(rng, 3, 3) for _ in range(6)] + [
        random_grasp(rng, 2, 3) for _ in range(6)
    ]
    for g in grasps:
        monkeypatch.setenv("CAGEGRASP_LP", "compiled")
        fast = robustness(g, "paper")
        monkeypatch.setenv("CAGEGRASP_LP", "highs")
        ref = robustness(g, "paper")
        assert fast.stats.lp_backend == "compiled" and ref.stats.lp_backend == "highs"
        assert fast.holds == ref.holds
        if fast.holds:
            np.testing.assert_allclose(fast.values, ref.values, rtol=1e-6)
            assert fast.gaps == ref.gaps
    monkeypatch.setenv("CAGEGRASP_LP", "gurobi")
    with pytest.raises(SolverError, match="CAGEGRASP_LP must be one of"):
        robustness(grasps[0], "paper")


def test_the_compiled_force_model_follows_the_python_one(monkeypatch):
    """The same sequence of directions, modes, bounds on zeta, senses and least-force solves
    on ``CompiledForceModel`` and on ``ForceModel`` over HiGHS: the same statuses, optima
    (1e-7 relative) and tangential forces of the least-force points."""
    from cagegrasp.quality.directions import parse_directions
    from cagegrasp.quality.forces import CompiledForceModel, ForceModel

    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    rng = np.random.default_rng(9)
    for dimension, contacts in [(2, 3), (3, 3), (3, 4)]:
        g = random_grasp(rng, dimension, contacts)
        dirs = parse_directions("paper", dimension)
        fast, ref = CompiledForceModel(g), ForceModel(g)
        pair_fast, pair_ref = fast.like(copies=2), ref.like(copies=2)
        assert isinstance(pair_fast, CompiledForceModel) and pair_fast.copies == 2
        nt = fast.matrices["tangential"].shape[0]
        for step in range(40):
            l_i = dirs[rng.integers(len(dirs))]
            codes = rng.integers(0, 4, size=nt).astype(np.int8)
            lower = 0.0 if rng.random() < 0.7 else float(rng.random())
            cap = 1e6 if rng.random() < 0.8 else np.inf
            for model in (fast, ref, pair_fast, pair_ref):
                model.set_direction(l_i)
                model.set_codes(codes)
                model.set_sense(maximize=step % 5 != 0)
                model.set_zeta_bounds(lower, cap)
            for c, r in ((fast, ref), (pair_fast, pair_ref)):
                if c.copies == 2:
                    for model in (c, r):
                        model.set_zeta_bounds(lower, lower, copy=0)
                a, b = c.solve(want_x=True), r.solve(want_x=True)
                assert a.status == b.status
                if a.status != LPStatus.OPTIMAL:
                    continue
                assert a.value == pytest.approx(b.value, rel=1e-7, abs=1e-7)
                assert c.zeta_bounds() == r.zeta_bounds()
                if math.isfinite(cap):
                    xa, xb = c.solve_least_force(a.value), r.solve_least_force(b.value)
                    assert (xa is None) == (xb is None)
                    if xa is not None:  # the least total force is unique in value
                        ka = xa.reshape(c.copies, -1)[:, 1:].sum()
                        kb = xb.reshape(r.copies, -1)[:, 1:].sum()
                        assert ka == pytest.approx(kb, rel=1e-6, abs=1e-7)
                        np.testing.assert_allclose(
                            c.tangential_forces(xa),
                            xa.reshape(c.copies, -1)[:, 1:] @ c.matrices["tangential"].T,
                            atol=1e-12 * max(1.0, float(np.abs(xa).max())),
                        )


def test_lps_with_values_of_1e7_equal_highs():
    """The feasibility tolerance follows the size of the values (simplex.hpp): with bounds of
    1e7, rounding of 1e-9 is no infeasibility."""
    rng = np.random.default_rng(11)
    seen = set()
    compared = 0
    for _ in range(400):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        cl, cu, rl, ru = (1e7 * v for v in (cl, cu, rl, ru))
        try:
            ref = solve_dense(c, a, rl, ru, cl, cu, want_x=True)
        except SolverError:  # HiGHS gives up on a few of these ("Not Set")
            continue
        compared += 1
        lp = _core.DenseLP(a, c, cl, cu, rl, ru)
        lp.relative_primal_tol = True  # as the force LPs have it
        status = _NAMES[lp.solve()]
        assert status == ref.status
        if status == LPStatus.OPTIMAL:
            assert lp.objective == pytest.approx(ref.value, rel=1e-7, abs=1e-7)
        seen.add(status)
    assert compared >= 350
    assert seen == {LPStatus.OPTIMAL, LPStatus.INFEASIBLE, LPStatus.UNBOUNDED}


def test_a_force_lp_at_the_cap_of_zeta_is_feasible_as_highs_says():
    """A mode of the upright 3D T in -y (a blocked direction), zeta capped at 8e7 as the search
    caps it: the compiled simplex called this LP infeasible while its tolerance was absolute
    (its values are 1e7; HiGHS: optimal at the cap), and the search then ran into its LP
    limit on the rotated T."""
    from cagegrasp.planner.paper import t_case_3d
    from cagegrasp.quality.forces import force_model
    from cagegrasp.quality.modes import mode_codes

    g = t_case_3d(upright=True).grasp
    codes = mode_codes(np.array([8, 8, 0, 8, 7, 0, 0, 8]), 3).reshape(-1)
    answers = {}
    for backend in ("highs", "compiled"):
        model = force_model(g, backend=backend)
        model.set_direction(np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0]))
        for cap in (1e3, 8e7, math.inf):
            model.set_zeta_bounds(0.0, cap)
            model.set_codes(codes)
            res = model.solve()
            answers[backend, cap] = (res.status, res.value)
        if backend == "compiled":
            assert model.fallbacks == 0  # the dense simplex's own answers, not HiGHS's
    for cap in (1e3, 8e7, math.inf):
        assert answers["compiled", cap] == answers["highs", cap]
    assert answers["compiled", 8e7] == (LPStatus.OPTIMAL, pytest.approx(8e7))
