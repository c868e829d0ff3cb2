"""The compiled measure on its own simplex against the same measure with every LP on HiGHS
(the ``highs`` backend), on Table 1, seeded random grasps and the 3D T.

The two run the same search; their node counts may differ (degenerate LPs have other
optimal vertices), their answers may not: values to 1e-6 relative, holding verdicts, gaps,
blocked directions.  The literal enumeration checks the measure itself
(tests/test_fast_vs_enumerate.py and the others); this file checks that the dense simplex
inside the search answers as HiGHS does.  (Until issue 23 it compared the compiled search
with its Python twin, which is gone.)
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from cagegrasp.errors import SolverError
from cagegrasp.planner.paper import SQUARE_CASES, square_case, t_case_3d
from cagegrasp.quality import random_grasp, robustness

# the module (the package's name `robustness` is the function)
robustness_module = importlib.import_module("cagegrasp.quality.robustness")


def _both(monkeypatch, grasp, directions="paper"):
    """The compiled measure on the dense simplex, and on HiGHS."""
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    fast = robustness(grasp, directions)
    assert fast.stats.lp_fallbacks == 0  # every LP the dense simplex's own
    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    ref = robustness(grasp, directions)
    assert ref.stats.lp_fallbacks == ref.stats.lp_force + ref.stats.lp_kinematic > 0
    return fast, ref


def _assert_same(fast, ref):
    assert fast.stats.lp_backend == "compiled" and ref.stats.lp_backend == "highs"
    assert fast.holds == ref.holds
    if not fast.holds:
        return
    np.testing.assert_allclose(fast.values, ref.values, rtol=1e-6)
    assert fast.gaps == ref.gaps
    np.testing.assert_allclose(
        [d.covered_to for d in fast.profile], [d.covered_to for d in ref.profile], rtol=1e-6
    )


def test_the_compiled_core_is_the_default_backend(monkeypatch):
    monkeypatch.delenv("CAGEGRASP_LP", raising=False)
    g = square_case("fig1a").grasp
    assert robustness(g, "paper").stats.lp_backend == "compiled"
    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    assert robustness(g, "paper").stats.lp_backend == "highs"


@pytest.mark.parametrize("key", SQUARE_CASES)
def test_table1_grasps(monkeypatch, key):
    _assert_same(*_both(monkeypatch, square_case(key).grasp))


@pytest.mark.parametrize("dimension,contacts,seed", [(2, 3, 0), (2, 4, 1), (3, 3, 2), (3, 4, 3)])
def test_seeded_random_grasps(monkeypatch, dimension, contacts, seed):
    rng = np.random.default_rng(seed)
    for _ in range(4):
        _assert_same(*_both(monkeypatch, random_grasp(rng, dimension, contacts)))


@pytest.mark.slow
def test_the_3d_t(monkeypatch):
    _assert_same(*_both(monkeypatch, t_case_3d(False).grasp))


def test_the_time_limit_ends_a_compiled_search(monkeypatch):
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    with pytest.raises(SolverError, match="time limit of 1e-06 s per grasp was reached"):
        robustness(t_case_3d(False).grasp, "paper", time_limit_s=1e-6)


def test_threads_share_the_compiled_measure(monkeypatch):
    """The compiled measure releases the GIL and keeps no state between calls: grasps
    evaluated on two threads at once give the answers of one thread, grasp for grasp."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    rng = np.random.default_rng(12)
    grasps = [random_grasp(rng, 3, 3) for _ in range(6)] + [square_case("fig1a").grasp] * 4
    alone = [robustness(g, "paper").to_dict()["profile"] for g in grasps]
    with ThreadPoolExecutor(max_workers=2) as pool:
        shared = list(pool.map(lambda g: robustness(g, "paper").to_dict()["profile"], grasps))
    assert shared == alone
