"""The paper's numerical examples (section 4) recomputed: Table 1 and the T-shapes."""

import math

import numpy as np
import pytest

from cagegrasp.planner.paper import (
    SQUARE_CASES,
    paper_values,
    square_case,
    t_case_2d,
    t_case_3d,
)
from cagegrasp.quality import robustness

VALUES = paper_values()  # printed and verified values side by side, with their source


@pytest.mark.parametrize("method", ["fast", "enumerate"])
@pytest.mark.parametrize("key", list(SQUARE_CASES))
def test_table1_min(key, method):
    result = robustness(square_case(key).grasp, "paper", method=method)
    assert result.holds
    expected = VALUES["cases"][key]["verified_min"]
    assert result.min == pytest.approx(expected, abs=VALUES["tolerance"]["min"])
    assert not result.gaps


@pytest.mark.parametrize("key", ["fig1b", "fig2a"])
def test_table1_sums(key):
    result = robustness(square_case(key).grasp)
    expected = VALUES["cases"][key]["verified_sum_finite"]
    assert result.sum_finite == pytest.approx(expected, abs=VALUES["tolerance"]["sum_finite"])
    # the paper prints the sum to one decimal
    assert result.sum_finite == pytest.approx(VALUES["cases"][key]["printed_sum_finite"], abs=0.05)


def test_printed_values_differ_from_verified_only_where_noted():
    for key, v in VALUES["cases"].items():
        if v.get("verified_min") is not None and abs(v["verified_min"] - v["printed_min"]) > 0.005:
            assert "note" in v, key


def test_table1_ranking_argument():
    """Section 4.1.1: Fig. 1(b) and 2(a) tie on min z; the sum separates them."""
    b = robustness(square_case("fig1b").grasp)
    a = robustness(square_case("fig2a").grasp)
    assert b.min == pytest.approx(a.min, rel=1e-9)
    assert b.sum_finite > a.sum_finite + 100


def test_square_inertia_from_shape():
    assert float(square_case("fig1a").grasp.inertia) == pytest.approx(2.0 / 3.0)


def test_t_shape_2d_qualitative():
    """Section 4.1.2: (a) blocked in +y, (b) blocked in -y, min (b) > 2 min (a)."""
    a = robustness(t_case_2d(upright=False).grasp)
    b = robustness(t_case_2d(upright=True).grasp)
    assert a.holds and b.holds
    assert [d.label for d in a.profile if d.blocked] == ["+y"]
    assert [d.label for d in b.profile if d.blocked] == ["-y"]
    assert b.min > 2 * a.min
    assert math.isfinite(a.sum_finite) and math.isfinite(b.sum_finite)


def test_t_shape_2d_fast_equals_enumerate():
    for upright in (False, True):
        g = t_case_2d(upright).grasp
        fast = robustness(g).values
        ref = robustness(g, method="enumerate").values
        np.testing.assert_allclose(fast, ref, rtol=1e-6)


def test_t_shape_3d_blocked_like_2d():
    """Section 4.2: the 3D T with four contacts per finger behaves like the planar one."""
    a = robustness(t_case_3d(upright=False).grasp)
    b = robustness(t_case_3d(upright=True).grasp)
    assert a.holds and b.holds
    assert [d.label for d in a.profile if d.blocked] == ["+y"]
    assert [d.label for d in b.profile if d.blocked] == ["-y"]
    assert b.min > a.min
    assert len(a.profile) == 76
    assert sum(len(f.contacts) for f in t_case_3d(True).grasp.fingers) == 8
