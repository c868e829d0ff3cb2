"""The per-LP fallback of the compiled core: an LP the dense simplex cannot settle is solved
by HiGHS (``quality.lp.HighsFallback``), whose answer the simplex installs as its own.

LP by LP (the dense simplex made to give up at once, its iteration limit 0), the answer
installed from HiGHS is checked against the dense simplex's and against its definitions
(strong duality, the infeasibility certificate).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_simplex import _random_lp

from cagegrasp.errors import SolverError
from cagegrasp.quality import _core
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.lp import HighsFallback, new_model


def test_the_fallback_is_set_and_counted_per_lp():
    lp = _core.DenseLP(np.eye(2), -np.ones(2), np.zeros(2), np.ones(2), np.zeros(2), np.ones(2))
    lp.iteration_limit = 0
    assert lp.solve() == _core.NOT_SOLVED and lp.fallbacks == 0
    lp.set_fallback(HighsFallback())
    assert lp.solve() == _core.OPTIMAL and lp.fallbacks == 1
    lp.set_fallback(None)
    assert lp.solve() == _core.NOT_SOLVED and lp.fallbacks == 1


def test_a_failing_fallback_of_one_lp_is_named(monkeypatch):
    """A fallback that raises: the core's NeedsFallback with one line naming the LP and the
    error, nothing installed or counted; through a Python model, a SolverError."""

    def failing(*args):
        raise SolverError("HiGHS ended with status Unknown")

    lp = _core.DenseLP(np.eye(2), -np.ones(2), np.zeros(2), np.ones(2), np.zeros(2), np.ones(2))
    lp.iteration_limit = 0
    lp.set_fallback(failing)
    with pytest.raises(_core.NeedsFallback) as info:
        lp.solve()
    assert str(info.value) == (
        "the fallback solver failed on an LP of 2 rows and 2 columns: "
        "SolverError: HiGHS ended with status Unknown"
    )
    assert lp.fallbacks == 0
    model = new_model(np.zeros(2), np.eye(2), [0, 0], [1, 1], [0, 0], [1, 1], backend="compiled")
    model._m.iteration_limit = 0
    monkeypatch.setattr(HighsFallback, "__call__", lambda self, *args: failing())
    with pytest.raises(SolverError, match=r"^the fallback solver failed on an LP of 2 rows"):
        model.solve()


def _pair(a, c, cl, cu, rl, ru):
    """The LP on the dense simplex alone, and on one that hands every LP to HiGHS."""
    dense = _core.DenseLP(a, c, cl, cu, rl, ru)
    forced = _core.DenseLP(a, c, cl, cu, rl, ru)
    for lp in (dense, forced):
        lp.primal_tol = lp.dual_tol = tol.LP_FEASIBILITY_TOL
    forced.iteration_limit = 0
    fallback = HighsFallback()
    forced.set_fallback(fallback)
    return dense, forced, fallback


def _least(y, lo, hi, drop=0.0):
    """min y . s over lo <= s <= hi (-inf where an entry of y meets an infinite bound),
    entries of y within ``drop`` of zero left out."""
    return sum(
        v * (low if v > 0 else high)
        for v, low, high in zip(y, lo, hi, strict=True)
        if abs(v) > drop
    )


def test_one_lp_on_highs_answers_as_the_dense_simplex():
    """Random LPs of every kind: the installed answer has the dense simplex's status and
    optimum; its point is feasible, its duals are dual feasible with the objective as their
    bound (strong duality), its ray proves infeasibility; the simplex counts the fallback and
    starts again from the slack basis, from which it settles the LP alone."""
    rng = np.random.default_rng(13)
    seen = {}
    for _ in range(300):
        a, c, cl, cu, rl, ru = _random_lp(rng)
        m, n = a.shape
        dense, forced, fallback = _pair(a, c, cl, cu, rl, ru)
        status = dense.solve()
        assert forced.solve() == status
        assert forced.fallbacks == 1
        assert forced.basis_status()[n:] == bytes(m)  # the slack basis: every row basic
        seen[status] = seen.get(status, 0) + 1
        if status == _core.OPTIMAL:
            assert forced.objective == pytest.approx(dense.objective, rel=1e-7, abs=1e-7)
            x, y, z = forced.col_values(), forced.row_duals(), forced.col_duals()
            ax = a @ x
            assert (x >= cl - 1e-7).all() and (x <= cu + 1e-7).all()
            assert (ax >= rl - 1e-7).all() and (ax <= ru + 1e-7).all()
            assert z == pytest.approx(c - a.T @ y, abs=1e-9)
            for value, dual, lo, hi in [
                *zip(x, z, cl, cu, strict=True),
                *zip(ax, y, rl, ru, strict=True),
            ]:
                if dual > 1e-7:
                    assert value == pytest.approx(lo, abs=1e-7)  # at its lower bound
                elif dual < -1e-7:
                    assert value == pytest.approx(hi, abs=1e-7)
            # (duals within the LP's tolerance of zero may sit on an infinite bound)
            drop = tol.LP_FEASIBILITY_TOL
            bound = _least(z, cl, cu, drop) + _least(y, rl, ru, drop)
            assert bound == pytest.approx(forced.objective, rel=1e-7, abs=1e-7)
        elif status == _core.INFEASIBLE:
            y = forced.dual_ray()
            if y is not None:  # (none when HiGHS needs no simplex: an empty row outside its bounds)
                assert y.shape == (m,)
                # entries at rounding level dropped, as the kinematic model does
                y = np.where(np.abs(y) <= tol.CERTIFICATE_ROUNDING * np.abs(y).max(), 0.0, y)
                size = np.abs(y).sum()
                g = a.T @ y
                g = np.where(np.abs(g) <= 1e-9 * size, 0.0, g)
                # min over the rows' box above max over the columns' box: no x
                assert _least(y, rl, ru) + _least(-g, cl, cu) > 1e-9 * size
        # the next solve, on the simplex alone, starts from the slack basis and agrees
        forced.iteration_limit = tol.LP_ITERATION_LIMIT
        assert forced.solve() == status
        assert forced.fallbacks == 1
        if status == _core.OPTIMAL:
            assert forced.objective == pytest.approx(dense.objective, rel=1e-7, abs=1e-7)
        fallback.release()
    assert min(seen.get(s, 0) for s in (_core.OPTIMAL, _core.INFEASIBLE, _core.UNBOUNDED)) > 10


def test_rays_from_highs_are_the_kinematic_certificates():
    """Free columns, as in the kinematic model: HiGHS's ray ``y`` has ``y^T A = 0`` and
    ``y . s > 0`` for every ``s`` within the row bounds (the sign the kinematic model tries
    first), whatever the sign of the dense simplex's ray for the same LP."""
    rng = np.random.default_rng(8)
    proved = 0
    for _ in range(300):
        m, n = int(rng.integers(2, 14)), int(rng.integers(1, 6))
        a = np.round(rng.normal(size=(m, n)) * 2) / 2
        lo = np.where(rng.random(m) < 0.5, rng.choice([0.0, 1.0], size=m), -np.inf)
        hi = np.where(rng.random(m) < 0.5, np.maximum(lo, 0.0), np.inf)
        free = np.full(n, np.inf)
        dense, forced, _ = _pair(a, np.zeros(n), -free, free, lo, hi)
        status = dense.solve()
        assert forced.solve() == status
        if status != _core.INFEASIBLE:
            continue
        y = forced.dual_ray()
        y = np.where(np.abs(y) <= tol.CERTIFICATE_ROUNDING * np.abs(y).max(), 0.0, y)
        size = np.abs(y).sum()
        assert np.abs(y @ a).max() <= tol.CERTIFICATE_RESIDUAL * size
        assert _least(y, lo, hi) > tol.CERTIFICATE_MARGIN * size
        proved += 1
    assert proved > 30
