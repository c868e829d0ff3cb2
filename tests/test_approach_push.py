"""The approach's push (``plan --uncertainty``'s re-closing of a tight grasp): a finger
coming down on a sloped flank slides on it and pushes the object aside before the pads
close; on a flat top it lands and stops; a round object rolls away instead.

The known answers, the gripper (80 mm stroke) coming down from above across ``y`` onto a
bar 100 mm long along ``x`` whose section is a circle of radius 38 mm (76 mm wide: 2 mm of
clearance per side) cut flat 20 mm below its axis (it stands on a face 65 mm wide),
offset by ``d`` along ``y``:

- the pad on the near side starts ``o = d - 2 mm`` inside it, and that pad's plane enters
  the bar at ``sqrt(R^2 - (R - o)^2)`` above the axis, where the flank's inward normal is
  13 deg from the horizontal at ``o`` = 1 mm: 77 deg from the approach, outside the friction
  cone at mu 0.5 (26.6 deg) and inside it at mu 10 (84.3 deg); the push is ``o``;
- it slides rather than tips: pushed at 29 mm above the table, it stands 32 mm beyond its
  COM, more than mu x 29 mm;
- MuJoCo agrees (the slow test): offsets of 2.5-3.5 mm are pushed 0.5-1.5 mm and picked,
  4.5-5 mm collide on the approach;
- the whole cylinder (no flat) rolls when pushed (it stands on a line): never pushed, and
  MuJoCo rolls it past the approach's tolerance;
- a finger coming from more than 30 deg off straight down, or without a table: never
  pushed;
- a box as wide: the pad lands on its flat top (the inward normal along the approach):
  never pushed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import trimesh

from cagegrasp.objects.hands import load_hand
from cagegrasp.objects.loading import load_object
from cagegrasp.objects.meshes import Intake
from cagegrasp.planner.hands.gripper_closing import (
    GripperCandidate,
    approach_push,
    close_after_push,
    close_gripper,
)
from cagegrasp.planner.sampler import Closure
from cagegrasp.planner.scene import Table
from cagegrasp.planner.uncertainty import check_uncertainty, evaluate_perturbed
from cagegrasp.quality import parse_directions

R = 0.038  # m, the section's radius
CUT = 0.020  # m, the flat below the axis
ROT = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # from above, closing along y
UP = np.array([0.0, 0.0, 1.0])


@dataclasses.dataclass
class Bar:
    """A bar along ``x`` and where its axis is in its COM frame."""

    obj: object
    axis_z: float  # m, the section's centre above the COM
    table: Table | None  # on its flat (``None``: the whole cylinder, no flat)
    path: str


def _bar(tmp_path_factory, cut: float | None) -> Bar:
    angles = np.linspace(0.0, 2 * math.pi, 513)[:-1]
    section = np.column_stack([R * np.cos(angles), R * np.sin(angles)])
    if cut is not None:
        section = section[section[:, 1] >= -cut + 1e-9]
        half = math.sqrt(R * R - cut * cut)
        section = np.vstack([section, [[half, -cut], [-half, -cut]]])
    points = np.vstack(
        [np.column_stack([np.full(len(section), x), section]) for x in (-0.05, 0.05)]
    )
    mesh = trimesh.convex.convex_hull(points)
    com_z = float(mesh.center_mass[2])
    path = tmp_path_factory.mktemp("push") / f"bar{cut}.stl"
    mesh.export(path)
    obj = load_object(str(path), Intake(units="m"))
    table = None if cut is None else Table(UP, -cut - com_z)
    return Bar(obj, -com_z, table, str(path))


@pytest.fixture(scope="module")
def bar(tmp_path_factory) -> Bar:
    return _bar(tmp_path_factory, CUT)


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory) -> Bar:
    return _bar(tmp_path_factory, None)


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    mesh = trimesh.creation.box([0.1, 2 * R, 0.04])
    path = tmp_path_factory.mktemp("push") / "box.stl"
    mesh.export(path)
    return load_object(str(path), Intake(units="m"))


def _tcp(b: Bar | None, offset_y: float) -> np.ndarray:
    """The open gripper's TCP ``offset_y`` along ``y`` (COM frame), 5 mm above the axis: the
    pads reach down past the widest line (their first touch) and the palm clears the top."""
    return np.array([0.0, offset_y, 0.005 + (0.0 if b is None else b.axis_z)])


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_finger_on_a_rounded_flank_pushes_the_object_by_the_overlap(bar, side):
    hand = load_hand("parallel")
    tcp = _tcp(bar, side * 0.003)  # 1 mm into the pad on the other side
    assert close_gripper(bar.obj, hand, tcp, ROT) == Closure("wider_than_stroke")
    shift = approach_push(bar.obj, hand, tcp, ROT, 0.5, 0.002, bar.table)
    assert shift is not None
    # the object is pushed by the overlap towards the gripper's centre (the gripper's shift
    # relative to it: back towards the object's centre)
    np.testing.assert_allclose(shift, [0.0, -side * 0.001, 0.0], atol=2e-5)
    cand, push = close_after_push(bar.obj, hand, tcp, ROT, "facet", 0.5, 0.002, bar.table)
    assert isinstance(cand, GripperCandidate) and push == pytest.approx(0.001, abs=2e-5)
    assert cand.width == pytest.approx(2 * R, abs=1e-4)  # the pads on the bar's sides
    np.testing.assert_allclose(np.abs(cand.normals[:, 1]), 1.0, atol=1e-3)


def test_no_push_beyond_the_limit_against_friction_or_wider_than_the_stroke(bar):
    hand = load_hand("parallel")
    tcp = _tcp(bar, 0.003)
    assert approach_push(bar.obj, hand, tcp, ROT, 0.5, 0.0009, bar.table) is None  # the limit
    assert approach_push(bar.obj, hand, tcp, ROT, 10.0, 0.002, bar.table) is None  # it sticks
    assert approach_push(bar.obj, hand, _tcp(bar, 0.005), ROT, 0.5, 0.002, bar.table) is None
    wide = dataclasses.replace(hand, stroke=0.075)
    assert approach_push(bar.obj, wide, _tcp(bar, 0.0), ROT, 0.5, 0.002, bar.table) is None
    cand, push = close_after_push(bar.obj, hand, tcp, ROT, "facet", 0.5, 0.0, bar.table)
    assert cand == Closure("wider_than_stroke") and push == 0.0  # no push allowed


def test_a_round_object_rolls_rather_than_slides(cylinder):
    hand = load_hand("parallel")
    tcp = _tcp(cylinder, 0.003)
    on_its_line = Table(UP, -R)  # the whole cylinder stands on a line under its axis
    assert approach_push(cylinder.obj, hand, tcp, ROT, 0.5, 0.002, on_its_line) is None
    # without a table nothing holds it against the push: no push either
    assert approach_push(cylinder.obj, hand, tcp, ROT, 0.5, 0.002, None) is None


def test_only_a_finger_coming_down_pushes(bar):
    """The gripper turned about the bar's axis by ``a``: the section is a circle there, so
    the overlap along the tilted closing axis is still 1 mm; the push goes along the table,
    further by ``1 / cos a``.  Past 30 deg from straight down the finger comes from the side."""
    hand = load_hand("parallel")
    for deg, pushed in ((20.0, True), (40.0, False), (90.0, False)):
        a = math.radians(deg)
        turn = np.array(
            [[1.0, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]]
        )
        rot = turn @ ROT
        centre = np.array([0.0, 0.0, bar.axis_z])
        tcp = centre + turn @ (_tcp(bar, 0.003) - centre)  # 3 mm off along the closing axis
        shift = approach_push(bar.obj, hand, tcp, rot, 0.5, 0.003, bar.table)
        assert (shift is not None) == pushed, deg
        if pushed:
            assert abs(shift @ UP) < 1e-12  # along the table
            assert shift @ rot[:, 1] == pytest.approx(-0.001, abs=2e-5)
            assert np.linalg.norm(shift) == pytest.approx(0.001 / math.cos(a), abs=2e-5)


def test_a_push_that_leaves_the_other_pad_inside_does_not_fit(bar):
    """A stroke 0.2 mm short of the bar's width: clearing one pad puts the other inside; the
    closing does not fit, with no push (no steps back and forth)."""
    hand = dataclasses.replace(load_hand("parallel"), stroke=2 * R - 0.0002)
    tcp = _tcp(bar, 0.0006)
    assert approach_push(bar.obj, hand, tcp, ROT, 0.5, 0.001, bar.table) is not None
    cand, push = close_after_push(bar.obj, hand, tcp, ROT, "facet", 0.5, 0.001, bar.table)
    assert cand == Closure("wider_than_stroke") and push == 0.0


def test_a_finger_landing_on_a_flat_top_does_not_push(box):
    hand = load_hand("parallel")
    tcp = _tcp(None, 0.003)
    table = Table(UP, -0.02)
    assert close_gripper(box, hand, tcp, ROT) == Closure("wider_than_stroke")
    assert approach_push(box, hand, tcp, ROT, 0.5, 0.002, table) is None
    assert approach_push(box, hand, tcp, ROT, 0.0, 0.002, table) is None  # even frictionless
    cand, push = close_after_push(box, hand, tcp, ROT, "facet", 0.5, 0.002, table)
    assert cand == Closure("wider_than_stroke") and push == 0.0


def test_the_perturbed_tight_grasp_counts_its_pushes(bar):
    """The bar planned centred (2 mm per side): under 2 mm of error some perturbations put a
    pad on its flank; with the push they close and hold, without it they do not fit."""
    hand = load_hand("parallel")
    cand = close_gripper(bar.obj, hand, _tcp(bar, 0.0), ROT)
    dirs = parse_directions("paper", 3)
    g = bar.table.gravity()
    base = (bar.obj, hand, bar.table, cand.pose, 0.5, g, dirs, 60.0, 0, 0)
    runs = {}
    for limit in (0.002, 0.0):
        s = check_uncertainty({"samples": 16, "approach_push_m": limit})
        runs[limit] = evaluate_perturbed((*base, s))
    pushed, fixed = runs[0.002], runs[0.0]
    assert fixed.pushed == 0 and pushed.pushed > 0
    assert pushed.outcomes["does_not_fit"] == fixed.outcomes["does_not_fit"] - pushed.pushed
    assert pushed.outcomes["holds"] == fixed.outcomes["holds"] + pushed.pushed
    assert pushed.p_hold > fixed.p_hold
    assert pushed.to_dict()["pushed"] == pushed.pushed


@pytest.mark.slow
def test_mujoco_pushes_the_bar_aside_and_rolls_the_cylinder(bar, cylinder, tmp_path):
    """The model against the simulated execution: the object displaced along the closing
    axis, the hand where planned; pushed (in the model) exactly where MuJoCo picks it."""
    pytest.importorskip("mujoco")
    from cagegrasp.planner.cli import main
    from cagegrasp.planner.document import load_document
    from cagegrasp.planner.physics.gripper_scene import task_from_document
    from cagegrasp.planner.physics.simulate import simulate_task

    hand = load_hand("parallel")
    for b, offsets in ((bar, (0.0025, 0.003, 0.0035, 0.0045, 0.005)), (cylinder, (0.003,))):
        out = tmp_path / "plan.json"
        argv = ["plan", b.path, "--units", "m", "--pose", "as-is", "--samples", "4"]
        assert main([*argv, "--top", "1", "--quiet", "-o", str(out)]) == 0
        cand = close_gripper(b.obj, hand, _tcp(b, 0.0), ROT)
        task = task_from_document(load_document(str(out)), 1)
        task = dataclasses.replace(task, pose=cand.pose, friction=0.5)
        assert simulate_task(task).success  # at the planned pose it is picked
        table = b.table or Table(UP, -R)
        for offset in offsets:
            moved = np.eye(4)
            moved[1, 3] = offset
            change = np.linalg.inv(moved)
            trial = dataclasses.replace(
                task, object_pose=task.object_pose @ moved, pose=change @ task.pose
            )
            pose = change @ cand.pose
            push = approach_push(b.obj, hand, pose[:3, 3], pose[:3, :3], 0.5, 0.002, table)
            outcome = simulate_task(trial)
            assert outcome.success == (push is not None), (b.path, offset, outcome.reason)
            if not outcome.success:
                assert outcome.cause == "collided_on_approach"
