"""The compiled kinematic model (``_core.KinematicLP``, ``quality/cpp/kinematics.cpp``) against
the Python reference of :class:`~cagegrasp.quality.kinematics.KinematicModel`.

Three models answer the same queries: the compiled one, the Python reference on the same
dense simplex (``python=True``: the same LPs in the same order, so every count must match
exactly) and the Python reference on HiGHS (another solver: the same answers, counts that
may differ by the witnesses and certificates it happens to find).
"""

from __future__ import annotations

import numpy as np
import pytest

import cagegrasp.quality.kinematics as kin
from cagegrasp.errors import InputError
from cagegrasp.quality import random_grasp
from cagegrasp.quality import tolerances as tol


def _three(grasp):
    """(compiled, Python on the compiled simplex, Python on HiGHS) models of ``grasp``."""
    compiled = kin.KinematicModel(grasp, backend="compiled")
    same_lp = kin.KinematicModel(grasp, backend="compiled", python=True)
    highs = kin.KinematicModel(grasp, backend="highs")
    assert compiled.compiled and not same_lp.compiled and not highs.compiled
    return compiled, same_lp, highs


def _random_query(rng, model, sums: bool) -> np.ndarray:
    """Row codes of the kinds the search asks (normal rows mostly zero, tangent rows any code),
    with a sum-row column in 3D when ``sums``."""
    m, d = model.grasp.num_contacts, model.dimension
    width = model.code_width if sums else d
    q = np.zeros((m, width), dtype=np.int8)
    q[:, 0] = rng.choice([kin.ROW_FREE, kin.ROW_ZERO], size=m, p=[0.3, 0.7])
    q[:, 1:d] = rng.choice(6, size=(m, d - 1), p=[0.2, 0.1, 0.1, 0.1, 0.25, 0.25])
    if width > d:
        q[:, d] = rng.choice(len(kin.SUM_SIGNS) + 1, size=m, p=[0.4, 0.15, 0.15, 0.15, 0.15])
    return q


def _meets(model, codes: np.ndarray, x: np.ndarray) -> bool:
    """Whether ``x`` meets the row conditions of every LP row (sum rows included)."""
    full = model._full_codes(codes)
    v = model._full @ x
    slack = 10 * tol.LP_FEASIBILITY_TOL
    return bool(np.all(v >= kin._ROW_LO[full] - slack) and np.all(v <= kin._ROW_HI[full] + slack))


def _run_queries(models, queries):
    """Answer ``queries`` with every model; check they agree and the witnesses meet them."""
    infeasible = 0
    for q in queries:
        answers = [mdl.witness(q) for mdl in models]
        feasible = [x is not None for x in answers]
        assert len(set(feasible)) == 1, (q, feasible)
        for mdl, x in zip(models, answers, strict=True):
            if x is not None:
                assert _meets(mdl, q, x)
        infeasible += not feasible[0]
    return infeasible


@pytest.mark.parametrize(("dimension", "contacts", "seed"), [(2, 3, 0), (2, 4, 1), (3, 3, 2)])
def test_feasible_modes_agree(dimension, contacts, seed):
    """Every feasible mode of small random grasps: the same modes on all three models, and
    the compiled model solves exactly the LPs of the Python reference on the same simplex."""
    grasp = random_grasp(np.random.default_rng(seed), dimension, contacts)
    compiled, same_lp, highs = _three(grasp)
    modes = kin.feasible_modes(grasp, compiled)
    np.testing.assert_array_equal(modes, kin.feasible_modes(grasp, same_lp))
    np.testing.assert_array_equal(modes, kin.feasible_modes(grasp, highs))
    assert len(modes) > 1
    assert compiled.lp_count == same_lp.lp_count > 0
    assert compiled.refuted == same_lp.refuted
    assert compiled.fallbacks == 0
    assert compiled.clock.runs == compiled.lp_count and compiled.clock.seconds > 0.0


@pytest.mark.parametrize(("dimension", "contacts", "seed"), [(2, 3, 3), (3, 3, 4), (3, 5, 5)])
def test_random_queries_agree(dimension, contacts, seed):
    """Random row-code queries (sum rows included in 3D): the same answers, witnesses that
    meet their codes, the same counts as the reference on the same simplex, and some queries
    refuted by certificates without an LP."""
    rng = np.random.default_rng(seed)
    grasp = random_grasp(rng, dimension, contacts)
    models = _three(grasp)
    queries = [_random_query(rng, models[0], sums=k % 2 == 0) for k in range(300)]
    queries += queries[:20]  # asked again: answered from the caches
    infeasible = _run_queries(models, queries)
    compiled, same_lp, _ = models
    assert infeasible > 10
    assert compiled.lp_count == same_lp.lp_count
    assert compiled.refuted == same_lp.refuted > 0
    # every query is a cache hit, x = 0, a witness, a certificate or an LP: fewer LPs than queries
    assert compiled.lp_count + compiled.refuted < len(queries)


def test_limits_count_as_in_the_reference():
    """With no witnesses every answer is an LP or a certificate; with neither, an LP each;
    the compiled model counts like the reference in both (random 3D grasp, 5 contacts)."""
    rng = np.random.default_rng(11)
    grasp = random_grasp(rng, 3, 5)
    compiled = kin.KinematicModel(grasp, backend="compiled")
    reference = kin.KinematicModel(grasp, backend="compiled", python=True)
    bare = kin.KinematicModel(grasp, backend="compiled")
    for mdl in (compiled, reference):
        mdl.max_witnesses = 0
    bare.max_witnesses = bare.max_certificates = 0
    assert compiled.max_witnesses == 0 and bare.max_certificates == 0
    queries = [_random_query(rng, compiled, sums=True) for _ in range(200)]
    _run_queries((compiled, reference, bare), queries)
    assert compiled.lp_count == reference.lp_count
    assert compiled.refuted == reference.refuted > 0
    assert bare.refuted == 0
    assert compiled.lp_count + compiled.refuted == bare.lp_count


def test_pad_grasp_queries_agree():
    """A parallel-gripper grasp of the built-in box (two pads, 8 contacts): random queries
    agree between the compiled model and both references."""
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import hand_preset
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.scene import Scene, table_for

    obj = builtin_object("box")
    res = plan(obj, hand_preset("parallel"), samples=2, seed=0, scene=Scene(table_for(obj)))
    grasp = next(pg.grasp for pg in res.grasps if pg.status == "holds")
    rng = np.random.default_rng(0)
    models = _three(grasp)
    queries = [_random_query(rng, models[0], sums=k % 2 == 0) for k in range(200)]
    _run_queries(models, queries)
    assert models[0].lp_count == models[1].lp_count
    assert models[0].refuted == models[1].refuted


def test_fallback_to_highs():
    """An LP the compiled simplex cannot settle (here: an iteration limit of 1) is solved by
    HiGHS, counted, and its answer kept by the core: the answers stay the reference's."""
    rng = np.random.default_rng(6)
    grasp = random_grasp(rng, 3, 4)
    compiled = kin.KinematicModel(grasp, backend="compiled")
    compiled._core.iteration_limit = 1  # HiGHS keeps the project's limit
    highs = kin.KinematicModel(grasp, backend="highs")
    queries = [_random_query(rng, compiled, sums=True) for _ in range(150)]
    _run_queries((compiled, highs), queries)
    assert 0 < compiled.fallbacks <= compiled.lp_count
    assert compiled.clock.runs >= compiled.fallbacks
    # the fallbacks' witnesses and certificates serve later queries too
    assert compiled.refuted > 0


@pytest.mark.parametrize("python", [False, True])
def test_bad_queries_raise(python):
    """A query of the wrong shape or with a code out of range raises InputError (a ValueError)
    on both paths, and is not cached."""
    grasp = random_grasp(np.random.default_rng(0), 3, 3)
    model = kin.KinematicModel(grasp, backend="compiled", python=python)
    bad = [
        np.zeros((2, 3), dtype=np.int8),  # wrong number of contacts
        np.zeros((3, 5), dtype=np.int8),  # wrong width
        np.zeros(9, dtype=np.int8),  # flat
        np.full((3, 3), 6, dtype=np.int8),  # no such row code
        np.full((3, 3), -1, dtype=np.int8),
        np.array([[1, 2, 2, 5]] * 3, dtype=np.int8),  # no such sum row
    ]
    for q in bad:
        with pytest.raises(InputError, match="kinematic query"):
            model.witness(q)
        with pytest.raises(ValueError):
            model.witness(q)
    with pytest.raises(InputError, match="max_witnesses"):
        model.max_witnesses = -1
    assert model.lp_count == 0
    assert model.witness(np.zeros((3, 4), dtype=np.int8)) is not None  # still usable
    model2d = kin.KinematicModel(
        random_grasp(np.random.default_rng(1), 2, 3), backend="compiled", python=python
    )
    with pytest.raises(InputError, match="kinematic query"):
        model2d.witness(np.zeros((3, 3), dtype=np.int8))  # no sum column in 2D


def test_core_rejects_bad_construction():
    """The compiled class checks its layout (rows = contacts * (d + sums))."""
    from cagegrasp.quality import _core

    full = np.zeros((6, 4))
    lo, hi = np.full(4, -np.inf), np.full(4, np.inf)
    args = dict(
        feasibility=1e-9,
        certificate_margin=1e-6,
        certificate_rounding=1e-12,
        certificate_residual=1e-9,
        iteration_limit=100,
    )
    _core.KinematicLP(full, lo, hi, num_contacts=3, dimension=2, num_sums=0, **args)
    with pytest.raises(ValueError, match="rows"):
        _core.KinematicLP(full, lo, hi, num_contacts=2, dimension=2, num_sums=0, **args)
    with pytest.raises(ValueError, match="num_sums"):
        _core.KinematicLP(full, lo, hi, num_contacts=3, dimension=2, num_sums=4, **args)
    with pytest.raises(ValueError, match="col_lo"):
        _core.KinematicLP(full, lo[:3], hi, num_contacts=3, dimension=2, num_sums=0, **args)
