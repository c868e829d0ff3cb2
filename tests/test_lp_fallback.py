"""The per-LP fallback of the compiled core: an LP the dense simplex cannot settle is solved
by HiGHS (``quality.lp.HighsFallback``), whose answer the simplex installs as its own.

The dense simplex is made to give up early (its iteration limit, through the backend table
``quality.lp.BACKENDS``), so that many LPs go to HiGHS: the measure's answers are those of
the dense simplex alone (values to 1e-6 relative, holding verdicts, blocked directions, gaps
and how far the intervals cover), and the stats count the fallbacks.  LP by LP, the answer
installed from HiGHS is checked against the dense simplex's and against its definitions
(strong duality, the infeasibility certificate).  A fallback that fails is a SolverError.
"""

from __future__ import annotations

import numpy as np
import pytest
from lp_cases import kinematic_like_lp
from test_simplex import _random_lp

import cagegrasp.quality.lp as lp_module
from cagegrasp.errors import SolverError
from cagegrasp.planner.paper import SQUARE_CASES, paper_values, square_case
from cagegrasp.quality import _core, random_grasp, robustness
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.lp import Backend, CompiledModel, HighsFallback, new_model

VALUES = paper_values()


def _forced(monkeypatch, limit: int):
    """The compiled backend with the dense simplex giving up after ``limit`` iterations."""
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    monkeypatch.setitem(lp_module.BACKENDS, "compiled", Backend(CompiledModel, limit))


def _plain_and_forced(monkeypatch, grasp, limit, directions="paper"):
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    plain = robustness(grasp, directions)
    with monkeypatch.context() as mp:
        _forced(mp, limit)
        forced = robustness(grasp, directions)
    return plain, forced


def _assert_same(plain, forced):
    assert plain.stats.lp_fallbacks == 0
    assert forced.stats.lp_backend == "compiled"
    assert forced.holds == plain.holds
    if not plain.holds:
        return
    vp, vf = plain.values, forced.values
    assert np.array_equal(np.isinf(vp), np.isinf(vf))  # the same blocked directions
    finite = np.isfinite(vp)
    np.testing.assert_allclose(vf[finite], vp[finite], rtol=1e-6, atol=1e-9)
    assert forced.gaps == plain.gaps
    np.testing.assert_allclose(
        [d.covered_to for d in forced.profile],
        [d.covered_to for d in plain.profile],
        rtol=1e-6,
        atol=1e-9,
    )


@pytest.mark.parametrize("limit", [0, 2])
@pytest.mark.parametrize("key", list(SQUARE_CASES))
def test_table1_with_lps_on_highs(monkeypatch, key, limit):
    plain, forced = _plain_and_forced(monkeypatch, square_case(key).grasp, limit)
    _assert_same(plain, forced)
    assert forced.min == pytest.approx(
        VALUES["cases"][key]["verified_min"], abs=VALUES["tolerance"]["min"]
    )
    fallbacks = forced.stats.lp_fallbacks
    assert fallbacks > 0
    lps = forced.stats.lp_force + forced.stats.lp_kinematic
    if limit == 0:
        assert fallbacks == lps  # not one LP settles without a pivot
    else:
        assert fallbacks < lps  # some do within two


@pytest.mark.parametrize("dimension,contacts,seed", [(2, 3, 0), (2, 4, 1), (3, 3, 2), (3, 4, 3)])
def test_seeded_random_grasps_with_lps_on_highs(monkeypatch, dimension, contacts, seed):
    rng = np.random.default_rng(seed)
    fallbacks = 0
    for k in range(4):
        grasp = random_grasp(rng, dimension, contacts)
        plain, forced = _plain_and_forced(monkeypatch, grasp, limit=(1, 3)[k % 2])
        _assert_same(plain, forced)
        fallbacks += forced.stats.lp_fallbacks
    assert fallbacks > 0


@pytest.fixture(scope="module")
def pad_grasp():
    """A parallel-gripper grasp of the built-in box: two pads, 8 contacts."""
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import hand_preset
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.scene import Scene, table_for

    obj = builtin_object("box")
    res = plan(obj, hand_preset("parallel"), samples=2, seed=0, scene=Scene(table_for(obj)))
    return next(pg.grasp for pg in res.grasps if pg.status == "holds")


def test_a_pad_grasp_with_lps_on_highs(monkeypatch, pad_grasp):
    assert pad_grasp.num_contacts == 8
    plain, forced = _plain_and_forced(monkeypatch, pad_grasp, limit=3)
    assert plain.holds
    _assert_same(plain, forced)
    assert forced.stats.lp_fallbacks > 0


def test_the_highs_backend_puts_every_lp_on_highs(monkeypatch):
    """``CAGEGRASP_LP=highs``: the compiled measure with an iteration limit of 0."""
    grasp = random_grasp(np.random.default_rng(5), 3, 3)
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    plain = robustness(grasp, "paper")
    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    on_highs = robustness(grasp, "paper")
    assert on_highs.stats.lp_backend == "highs"
    assert on_highs.stats.lp_fallbacks == on_highs.stats.lp_force + on_highs.stats.lp_kinematic
    assert on_highs.stats.lp_fallbacks > 0
    assert on_highs.holds == plain.holds
    if plain.holds:
        np.testing.assert_allclose(on_highs.values, plain.values, rtol=1e-6)


def test_a_fallback_that_fails_is_a_solver_error(monkeypatch):
    """HiGHS failing too (here: raising), or an answer of the wrong shape, ends the
    evaluation with a SolverError of one line that says so."""
    grasp = square_case("fig1a").grasp
    _forced(monkeypatch, 0)

    def failing(self, *args):
        raise SolverError("HiGHS ended with status Unknown")

    monkeypatch.setattr(HighsFallback, "__call__", failing)
    with pytest.raises(SolverError) as info:
        robustness(grasp, "paper")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("the fallback solver failed on an LP of ")
    assert message.endswith("SolverError: HiGHS ended with status Unknown")

    def short(self, a, cost, col_lo, col_hi, row_lo, row_hi):
        return _core.OPTIMAL, np.zeros(a.shape[1]), np.zeros(a.shape[0]), None

    monkeypatch.setattr(HighsFallback, "__call__", short)
    with pytest.raises(SolverError, match=r"optimum of an LP of \d+ rows .* has \d+ values"):
        robustness(grasp, "paper")

    monkeypatch.setattr(HighsFallback, "__call__", lambda self, *args: "optimal")
    with pytest.raises(SolverError, match=r"did not return \(status, x, row_dual, ray\)$"):
        robustness(grasp, "paper")


def test_an_interrupt_in_the_fallback_is_no_solver_error(monkeypatch):
    """Ctrl-C (KeyboardInterrupt) while HiGHS solves an LP for the core reaches the caller as
    it is, not as a failure of the solver (which plan would record against the candidate)."""
    _forced(monkeypatch, 0)

    def interrupted(self, *args):
        raise KeyboardInterrupt

    monkeypatch.setattr(HighsFallback, "__call__", interrupted)
    with pytest.raises(KeyboardInterrupt):
        robustness(square_case("fig1a").grasp, "paper")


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
        a, lo, hi, free = kinematic_like_lp(rng)
        n = a.shape[1]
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


def test_threads_share_the_fallback(monkeypatch):
    """Two threads evaluating grasps at once with every LP on HiGHS (the hook takes the GIL;
    each evaluation has its own HiGHS instance): the answers of one thread, grasp for grasp."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    rng = np.random.default_rng(12)
    grasps = [random_grasp(rng, 3, 3) for _ in range(4)] + [square_case("fig1b").grasp] * 3
    alone = [robustness(g, "paper") for g in grasps]
    with ThreadPoolExecutor(max_workers=2) as pool:
        shared = list(pool.map(lambda g: robustness(g, "paper"), grasps))
    assert [r.to_dict()["profile"] for r in shared] == [r.to_dict()["profile"] for r in alone]
    assert [r.stats.lp_fallbacks for r in shared] == [r.stats.lp_fallbacks for r in alone]
    assert sum(r.stats.lp_fallbacks for r in shared) > 0
