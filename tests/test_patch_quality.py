"""How a pad touches (issue 26, item 2): each gripper pad's patch recorded in the document
(``fingers[].patch``: grid points touching, the area they stand for, their centroid's offset
from the pad centre, whether the pad touches on its edge only), and a warning when most kept
grasps have a pad on its edge."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cagegrasp.objects.hands import load_hand
from cagegrasp.objects.loading import load_object
from cagegrasp.objects.meshes import Intake
from cagegrasp.planner.cli import main
from cagegrasp.planner.diagnosis import _edge_only_share
from cagegrasp.planner.hands.gripper_closing import PAD_GRID, close_gripper

ROT = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # from above, across y


@pytest.fixture(scope="module")
def box_and_gripper():
    return load_object("box", Intake()), load_hand("parallel")


def test_a_pad_flat_on_a_face_touches_with_all_of_it(box_and_gripper):
    box, gripper = box_and_gripper
    cand = close_gripper(box, gripper, np.zeros(3), ROT)
    for patch in cand.patches:
        assert patch.points == PAD_GRID**2 and not patch.edge_only
        assert patch.area_m2 == pytest.approx(gripper.pad_width * gripper.pad_length)
        np.testing.assert_allclose(patch.offset_m, 0.0, atol=1e-12)


def test_a_pad_over_the_end_of_the_box_touches_on_its_edge(box_and_gripper):
    """The TCP 1 mm short of the pad's half-width past the box's end (x = 5 cm): only the
    pad's outer column of points is on the face."""
    box, gripper = box_and_gripper
    x = 0.05 + 0.5 * gripper.pad_width - 0.001
    cand = close_gripper(box, gripper, np.array([x, 0.0, 0.0]), ROT)
    for patch in cand.patches:
        assert patch.edge_only and patch.points == PAD_GRID
        # the touching column is the pad's -x edge in the gripper frame (x flipped: the
        # gripper's x is the box's -x), 9 mm from the centre
        assert abs(patch.offset_m[0]) == pytest.approx(0.5 * gripper.pad_width)
        assert patch.offset_m[1] == pytest.approx(0.0, abs=1e-12)
    half = 0.05 + 0.5 * gripper.pad_width - 0.006  # a third of the pad on the face
    inner = close_gripper(box, gripper, np.array([half, 0.0, 0.0]), ROT)
    assert not any(p.edge_only for p in inner.patches)


def test_the_document_records_the_patches_and_the_plan_warns(tmp_path, box_and_gripper):
    path = tmp_path / "b.json"
    assert main(["plan", "box", "--samples", "4", "--top", "3", "--quiet", "-o", str(path)]) == 0
    doc = json.loads(path.read_text())
    for g in doc["grasps"]:
        for f in g["fingers"]:
            assert set(f["patch"]) == {"points", "area_m2", "offset_m", "edge_only"}
    box, gripper = box_and_gripper

    class _Planned:  # what the warning reads of a planned grasp
        def __init__(self, cand):
            self.candidate = cand

    class _Result:  # what the warning reads of a plan: its hand and the grasps kept
        def __init__(self, cands):
            self.hand = gripper
            self.top = [_Planned(c) for c in cands]

    x = 0.05 + 0.5 * gripper.pad_width - 0.001
    edge = close_gripper(box, gripper, np.array([x, 0.0, 0.0]), ROT)
    flat = close_gripper(box, gripper, np.zeros(3), ROT)
    assert _edge_only_share(_Result([flat, flat, edge])) is None
    line = _edge_only_share(_Result([flat, edge, edge]))
    assert line.startswith("2 of the 3 grasps kept have a pad touching on its edge")
