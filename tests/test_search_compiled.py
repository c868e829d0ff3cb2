"""The compiled mode search (quality/cpp/search.cpp) against the Python one on HiGHS.

The two follow the same steps; their node counts may differ (degenerate LPs have other
optimal vertices), their answers may not: values to 1e-6 relative, holding verdicts, gaps,
blocked directions.  The literal enumeration checks both elsewhere
(tests/test_fast_vs_enumerate.py runs on the default backend, the compiled one); the
compiled search with its LPs on HiGHS, tests/test_lp_fallback.py.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from cagegrasp.errors import SolverError
from cagegrasp.planner.paper import SQUARE_CASES, square_case, t_case_3d
from cagegrasp.quality import parse_directions, random_grasp, robustness
from cagegrasp.quality.limits import Deadline

# the module (the package's name `robustness` is the function)
robustness_module = importlib.import_module("cagegrasp.quality.robustness")


def _both(monkeypatch, grasp, directions="paper"):
    """The compiled measure, and the Python search on HiGHS (``robustness._fast_on``: the
    ``highs`` backend of the compiled measure only moves its LPs to HiGHS)."""
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    fast = robustness(grasp, directions)
    dirs = parse_directions(directions, grasp.dimension)
    ref = robustness_module._fast_on(grasp, dirs, Deadline(None), "highs")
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
