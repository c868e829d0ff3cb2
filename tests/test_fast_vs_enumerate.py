"""The fast path against the literal reference enumeration on seeded random grasps."""

import math

import numpy as np
import pytest
from time_budgets import ENUMERATE_TIME_S

from cagegrasp.quality import paper_directions, random_grasp, robustness

# 3D: the 12 signed axes and 4 of the 64 corner directions keep the reference path affordable
DIRS_3D = np.vstack([paper_directions(3)[:12], paper_directions(3)[12::16]])


def _assert_same(fast, ref, where):
    assert fast.holds == ref.holds, where
    if not fast.holds:
        assert fast.values is None and ref.values is None
        assert fast.min is None and fast.sum_finite is None
        return
    vf, vr = fast.values, ref.values
    assert np.array_equal(np.isinf(vf), np.isinf(vr)), (where, vf, vr)
    finite = np.isfinite(vr)
    np.testing.assert_allclose(vf[finite], vr[finite], rtol=1e-6, atol=1e-9, err_msg=where)
    cf = np.array([d.covered_to for d in fast.profile])
    cr = np.array([d.covered_to for d in ref.profile])
    np.testing.assert_allclose(cf, cr, rtol=1e-6, atol=1e-9, err_msg=where)
    assert fast.gaps == ref.gaps, where
    m = len(fast.profile[0].mode.split())
    for d in fast.profile:  # a winning mode with one token per contact, attaining the value
        assert len(d.mode.split()) == m


def _batch(dimension, count, contacts, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        m = int(rng.choice(contacts))
        out.append(random_grasp(rng, dimension, m))
    return out


GRASPS_2D = _batch(2, 200, (1, 2, 3, 4), seed=20261213)
GRASPS_3D = _batch(3, 30, (2, 3, 3), seed=7)


def test_random_sets_cover_the_cases():
    """The seeded sets contain what the comparison needs to mean something."""
    holds = [robustness(g).holds for g in GRASPS_2D]
    assert 40 <= sum(holds) <= 160
    assert any(math.isinf(f.tau_max[0]) for g in GRASPS_2D for f in g.fingers)
    assert {g.num_contacts for g in GRASPS_2D} == {1, 2, 3, 4}
    holds3 = [robustness(g, DIRS_3D).holds for g in GRASPS_3D]
    assert 5 <= sum(holds3) <= 25


@pytest.mark.parametrize(
    "chunk", [0, *(pytest.param(c, marks=pytest.mark.slow) for c in range(1, 10))]
)
def test_random_2d(chunk):
    """The first 20 grasps in the default run, the other 180 in the slow set."""
    for i in range(chunk * 20, chunk * 20 + 20):
        g = GRASPS_2D[i]
        _assert_same(
            robustness(g),
            robustness(g, method="enumerate", time_limit_s=ENUMERATE_TIME_S),
            f"2D grasp {i}",
        )


#: The 3D grasps picked for a quick check (one holding with a position-controlled finger,
#: one holding with two force-limited fingers, one that does not hold): the first in the
#: default run, the other two and all 30 in the slow set.
QUICK_3D = (0, *(pytest.param(i, marks=pytest.mark.slow) for i in (8, 14)))


def _check_3d(i):
    g = GRASPS_3D[i]
    fast = robustness(g, DIRS_3D)
    ref = robustness(g, DIRS_3D, method="enumerate", time_limit_s=ENUMERATE_TIME_S)
    _assert_same(fast, ref, f"3D grasp {i}")


@pytest.mark.parametrize("i", QUICK_3D)
def test_random_3d_quick(i):
    _check_3d(i)


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(6))
def test_random_3d(chunk):
    for i in range(chunk * 5, chunk * 5 + 5):
        _check_3d(i)


def test_not_holding_is_not_ranked_by_eq13():
    """Eq. 13 alone gives positive values for grasps that do not hold (DESIGN.md); the result
    must not carry them."""
    seen = 0
    for g in GRASPS_2D:
        ref = robustness(g, method="enumerate", time_limit_s=ENUMERATE_TIME_S)
        if not ref.holds and np.nanmax(ref.raw_values, initial=-1.0) > 0:
            seen += 1
            fast = robustness(g)
            assert fast.min is None and fast.sum_finite is None and fast.weakest is None
            assert all(d.value is None for d in fast.profile)
            assert fast.to_dict()["status"] == "does_not_hold"
            if seen >= 3:
                break
    assert seen >= 1


def test_gap_found_by_both_paths():
    """A seeded 3D grasp with two position-controlled fingers: in some directions the fingers
    block the object (z_i = inf) but only through a mode that does not hold, and the holding
    modes reach a finite magnitude: the gap check must flag it, alike on both paths."""
    rng = np.random.default_rng(1)
    held = []
    while len(held) < 4:
        g = random_grasp(rng, 3, 3)
        if robustness(g, DIRS_3D[:1]).holds:
            held.append(g)
    g = held[3]
    dirs = paper_directions(3)[[4, 17, 20]]
    fast = robustness(g, dirs)
    ref = robustness(g, dirs, method="enumerate", time_limit_s=ENUMERATE_TIME_S)
    _assert_same(fast, ref, "gap grasp")
    assert fast.gaps == [0, 1]
    gap = fast.profile[0]
    assert gap.blocked and gap.gap and 0 < gap.covered_to < 20
    assert fast.to_dict()["profile"][0]["gap"] is True
