"""A kinematic witness whose slips at one contact are far below its largest velocity.

A witness LP has no objective, so the solver may return a vertex with some contacts moving at
1e9 while another slips at exactly the 1 its rows ask for (issue 22: planned bunny grasps).
The sign of that slip must still be read, and the mode it gives checked by eq. 9, never
dropped as "no slip" (which is no mode: a ``KeyError`` that killed whole plans).  The planned
bunny grasp that showed it is evaluated, and matches the enumeration.  (The unit tests of the
Python search's witness reading went with that search, issue 23.)"""

import json
import pathlib

import numpy as np
import pytest
from time_budgets import ENUMERATE_TIME_S

from cagegrasp.quality import parse_directions, robustness
from cagegrasp.quality.spec import parse_spec

BUNNY = pathlib.Path(__file__).parent / "data" / "specs" / "bunny_tiny_slip.json"


def test_the_planned_bunny_grasp_is_evaluated():
    spec = parse_spec(json.loads(BUNNY.read_text()))
    result = robustness(spec.grasp, spec.directions)
    assert result.holds
    assert len(result.profile) == 76


@pytest.mark.slow
def test_the_planned_bunny_grasp_matches_the_enumeration():
    spec = parse_spec(json.loads(BUNNY.read_text()))
    dirs = parse_directions("paper", 3)[:6]
    fast = robustness(spec.grasp, dirs)
    ref = robustness(spec.grasp, dirs, method="enumerate", time_limit_s=ENUMERATE_TIME_S)
    assert fast.holds == ref.holds
    np.testing.assert_allclose(fast.values, ref.values, rtol=1e-6)
