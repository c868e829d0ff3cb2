"""A kinematic witness whose slips at one contact are far below its largest velocity.

A witness LP has no objective, so HiGHS may return a vertex with some contacts moving at 1e9
while another slips at exactly the 1 its rows ask for (issue 22: planned bunny grasps).  The
sign of that slip must still be read, and the mode it gives checked by eq. 9, never dropped as
"no slip" (which is no mode: a ``KeyError`` that killed whole plans)."""

import json
import pathlib

import numpy as np
import pytest

from cagegrasp.quality import Contact, Finger, Grasp, parse_directions, robustness
from cagegrasp.quality.kinematics import ROW_FREE, ROW_GE0, ROW_GE1, ROW_ZERO, SUM_SIGNS
from cagegrasp.quality.search import ModeSearch
from cagegrasp.quality.spec import parse_spec

BUNNY = pathlib.Path(__file__).parent / "data" / "specs" / "bunny_tiny_slip.json"


def _pinch() -> Grasp:
    """Two opposed fingertips on a 2 cm cube, 3D, position-free."""
    fingers = [
        Finger.prismatic([Contact([0, -0.01, 0], [0, 1, 0])], joint=[0, 1, 0], tau_max=20),
        Finger.prismatic([Contact([0, 0.01, 0], [0, -1, 0])], joint=[0, -1, 0], tau_max=20),
    ]
    return Grasp(fingers, 0.05, np.eye(3) * 3e-6, [0, 0, -0.49, 0, 0, 0], 0.5)


def test_a_slip_far_below_the_largest_velocity_still_gives_a_mode():
    search = ModeSearch(_pinch())
    kin = search.kinematic
    # contact 0: slides in the quadrant (+t1, +t2) (closed half-lines and a sum row >= 1);
    # contact 1: slides along +t1, t2 free
    rows = np.zeros((2, search.width), dtype=np.int8)
    rows[0] = (ROW_ZERO, ROW_GE0, ROW_GE0, 1 + SUM_SIGNS.index((1, 1)))
    rows[1] = (ROW_ZERO, ROW_GE1, ROW_FREE, 0)
    # the witness as the bunny's LP gave it: contact 0 at (0, 0, 1), contact 1 at 1e9
    fake = np.array([[0.0, 3e-8, 1.0], [0.0, 1e9, 2e8]])
    kin.velocities = lambda x: fake
    states = search._mode_from_witness(np.zeros(8), rows, [0, 1])
    del kin.velocities
    assert states is not None
    index = search._state_index
    assert states[0] == index[(True, (0, 1))]  # the slip of 1 along +t2 was read
    assert states[1] == index[(True, (1, 1))]
    assert kin.mode_feasible(states)  # and the mode was checked (the cube's faces allow it)


def test_no_slip_at_all_is_no_realisation():
    search = ModeSearch(_pinch())
    kin = search.kinematic
    rows = np.zeros((2, search.width), dtype=np.int8)
    rows[0] = (ROW_ZERO, ROW_GE0, ROW_GE0, 1 + SUM_SIGNS.index((1, 1)))
    rows[1] = (ROW_ZERO, ROW_GE1, ROW_FREE, 0)
    kin.velocities = lambda x: np.array([[0.0, 0.0, 0.0], [0.0, 1e9, 0.0]])
    assert search._mode_from_witness(np.zeros(8), rows, [0, 1]) is None
    del kin.velocities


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
    ref = robustness(spec.grasp, dirs, method="enumerate")
    assert fast.holds == ref.holds
    np.testing.assert_allclose(fast.values, ref.values, rtol=1e-6)
