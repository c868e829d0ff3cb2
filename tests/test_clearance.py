"""The safety margin (``plan --clearance``, issue 26 item 4): no part of the hand within it of
the table, no part but the contact surfaces within it of the object, at the grasp, along the
approach and at the pre-grasp, for every hand kind; checked here by an independent rebuild of
the hand's parts and FCL distances (``tests/clearance_check.py``), by grasps built 1 mm above
the table, and at the command line."""

import json
import math

import numpy as np
import pytest
from clearance_check import gaps
from extras import needs_robots

from cagegrasp.errors import InputError
from cagegrasp.objects import builtin_object
from cagegrasp.objects.gripper import gripper_preset
from cagegrasp.objects.hands import hand_preset
from cagegrasp.planner.cli import main
from cagegrasp.planner.collision import MAX_SAFETY_MARGIN_M, SAFETY_MARGIN_M, check_safety_margin
from cagegrasp.planner.hands import CollisionChecker, hand_kind
from cagegrasp.planner.hands.gripper_closing import close_gripper
from cagegrasp.planner.planning import plan
from cagegrasp.planner.sampler import Candidate
from cagegrasp.planner.scene import Scene, table_for

MARGIN = 0.002


def _plan(tmp_path, *args):
    out = tmp_path / "g.json"
    assert main(["plan", *args, "--jobs", "1", "--quiet", "-o", str(out)]) == 0
    return json.loads(out.read_text())


# -- the planned grasps keep the margin (independent distances) -------------------------------
@pytest.mark.parametrize(
    ("obj", "hand", "samples"),
    [
        ("box", "parallel", "8"),  # at 0, one of these 8 is 0.02 mm above the table
        ("l", "three", "12"),  # at 0, fingertips touching the table
        pytest.param("box", "panda", "8", marks=needs_robots),
    ],
)
def test_no_hand_part_comes_within_the_clearance(tmp_path, obj, hand, samples):
    args = [obj, "--hand", hand, "--samples", samples, "--top", samples, "--seed", "0"]
    doc = _plan(tmp_path, *args, "--clearance", str(MARGIN))
    assert doc["clearance_m"] == MARGIN and doc["grasps"]
    for g in gaps(doc):
        # the table at the grasp and the pre-grasp (and the gripper open at the grasp): every
        # part; the object: the parts but the contact surfaces (FCL's distance to 1e-6)
        assert g["table_m"] >= MARGIN - 1e-6, g
        assert g["object_m"] is None or g["object_m"] >= MARGIN - 1e-6, g


def test_without_it_the_same_plan_comes_within_it(tmp_path):
    """The check above is not vacuous: the gripper's plan of the box without the margin has a
    grasp within 2 mm of the table (0.02 mm; of the first 8 placements, all kept)."""
    doc = _plan(tmp_path, "box", "--samples", "8", "--top", "8", "--seed", "0", "--clearance", "0")
    assert "clearance_m" not in doc and "clearance" not in doc["rejected"]
    assert min(g["table_m"] for g in gaps(doc)) < MARGIN


# -- a grasp 1 mm above the table -------------------------------------------------------------
def _box_on_table():
    obj = builtin_object("box")  # 10 x 6 x 4 cm, resting on its 10 x 6 face
    return obj, table_for(obj, "stable")


def test_a_gripper_grasp_1_mm_above_the_table_is_rejected_at_2_mm():
    obj, table = _box_on_table()
    g = gripper_preset("franka")
    n = np.asarray(table.normal, dtype=float)
    side = [a for a, e in zip(np.eye(3), obj.mesh.extents, strict=True) if abs(e - 0.06) < 1e-9]
    y, z = side[0], -n  # closing across the 6 cm side, from above
    rot = np.column_stack([np.cross(y, z), y, z])
    # the fingertips (and the pads' lower edges) at z = pad_length / 2: 1 mm above the table
    tcp = (table.height + 0.001 + g.tip_z) * n
    cand = close_gripper(obj, g, tcp, rot)
    assert isinstance(cand, Candidate) and cand.width == pytest.approx(0.06)
    assert CollisionChecker(obj, g, table).check(cand) is None
    assert CollisionChecker(obj, g, table, safety_margin=0.0009).check(cand) is None
    assert CollisionChecker(obj, g, table, safety_margin=MARGIN).check(cand) == "clearance"
    # and under uncertainty the re-closed placements run the same checks: the object moved
    # along the table leaves the gripper 1 mm above it, so each perturbation is rejected
    from cagegrasp.planner.uncertainty import UNCERTAINTY, evaluate_perturbed
    from cagegrasp.quality import parse_directions

    s = {**UNCERTAINTY, "samples": 3}
    dirs = parse_directions("paper", 3)
    job = (obj, g, table, cand.pose, 0.5, table.gravity(), dirs, 60.0, 0, 0, s, "facet")
    assert evaluate_perturbed((*job, MARGIN)).outcomes["rejected"] == 3
    assert evaluate_perturbed((*job, 0.0)).outcomes["rejected"] == 0


def test_a_gripper_palm_1_mm_from_the_object_is_rejected_at_2_mm():
    """The palm is no contact: a side grasp of the box's end (approach along its length,
    closing across its 6 cm) with the palm's face 1 mm from the box's end face, 5 mm above the
    table, passes at 0 and 0.9 mm and is rejected at 2 mm."""
    from clearance_check import _distance, _mesh_bvh, gripper_parts

    obj, table = _box_on_table()  # COM frame: x +-0.05, y +-0.03, z +-0.02, the table z = -0.02
    g = gripper_preset("franka")
    y, z = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    rot = np.column_stack([np.cross(y, z), y, z])
    front = g.tip_z - g.finger_length  # the palm's face, z in the gripper frame
    cand = close_gripper(obj, g, np.array([-0.05 - 0.001 - front, 0.0, 0.015]), rot)
    assert isinstance(cand, Candidate) and cand.width == pytest.approx(0.06)
    palm = gripper_parts(g.to_dict(), cand.pose, cand.width)["palm"]
    target = _mesh_bvh(obj.mesh.vertices, obj.mesh.faces)
    assert _distance(palm, target) == pytest.approx(0.001, abs=1e-6)  # independently
    assert CollisionChecker(obj, g, table).check(cand) is None
    assert CollisionChecker(obj, g, table, safety_margin=0.0009).check(cand) is None
    assert CollisionChecker(obj, g, table, safety_margin=MARGIN).check(cand) == "clearance"


def test_a_fingertip_1_mm_above_the_table_is_rejected_at_2_mm():
    obj, table = _box_on_table()  # COM frame: x +-0.05, y +-0.03, z +-0.02, the table z = -0.02
    hand = hand_preset("three")
    low = -0.02 + hand.tip_radius + 0.001  # the tip sphere's lowest point 1 mm above the table
    pos = np.array([[0.05, 0.0, low], [-0.05, 0.01, 0.0], [0.0, 0.03, 0.005]])
    nor = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    cand = Candidate(pos, nor, nor)
    assert CollisionChecker(obj, hand, table).check(cand) is None
    assert CollisionChecker(obj, hand, table, safety_margin=0.0009).check(cand) is None
    assert CollisionChecker(obj, hand, table, safety_margin=MARGIN).check(cand) == "clearance"


def test_a_fingertip_body_near_the_object_is_rejected_but_not_its_tip():
    """The tip is the contact; the body behind it keeps the margin from the object: a finger
    on the box's top face lying along it (its body 1 mm above the face) passes at 0 and at
    0.5 mm and is rejected at 2 mm; the same finger upright passes at 2 mm."""
    obj = builtin_object("box")  # COM frame: x +-0.05, y +-0.03, z +-0.02
    hand = hand_preset("three")
    assert hand.tip_radius - hand.body_radius == pytest.approx(0.001)  # 6 mm tip, 5 mm body
    pos = np.array([[0.0, 0.0, 0.02], [-0.05, 0.0, 0.0], [0.0, 0.03, 0.0]])
    nor = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    along = nor.copy()
    along[0] = [-1.0, 0.0, 0.0]  # the body from the tip towards +x, level with the face
    lying = Candidate(pos, nor, along)
    assert CollisionChecker(obj, hand).check(lying) is None
    assert CollisionChecker(obj, hand, safety_margin=0.0005).check(lying) is None
    assert CollisionChecker(obj, hand, safety_margin=MARGIN).check(lying) == "clearance"
    upright = Candidate(pos, nor, nor)
    assert CollisionChecker(obj, hand, safety_margin=MARGIN).check(upright) is None


@needs_robots
def test_a_panda_grasp_1_mm_above_the_table_is_rejected_at_2_mm():
    from cagegrasp.objects.hands import load_hand
    from cagegrasp.planner.hands.urdf_closing import HandCandidate, HandPlacer, palm_pose

    obj, table = _box_on_table()
    hand = load_hand("panda")
    # from above, the fingers across the 6 cm side, each 0.2 mm from its face (within the
    # 1 mm compliance: both touch)
    pose = palm_pose(hand, np.array([0.0, 0.0, 0.02]), np.array([0.0, 0.0, -1.0]), 0.0, 0.02)
    q = np.array([0.0302, 0.0302])
    placer = HandPlacer(obj, hand, table)
    low = placer._lowest(placer._place(pose, q), range(len(placer.kin.geometries)))
    pose[:3, 3] -= (low - 0.001) * np.asarray(table.normal)  # the fingertips 1 mm above
    assert isinstance(placer.at(pose, q), HandCandidate)
    assert isinstance(HandPlacer(obj, hand, table, 0.0009).at(pose, q), HandCandidate)
    assert HandPlacer(obj, hand, table, MARGIN).at(pose, q).reason == "clearance"


@needs_robots
def test_the_urdf_closing_stops_the_fingers_at_the_margin_above_the_table():
    """With a margin the table counts as raised by it: a finger closing towards the table
    stops above the margin instead of on the table (then rejected later for touching it)."""
    from cagegrasp.objects.hands import load_hand
    from cagegrasp.planner.hands.urdf_closing import HandPlacer

    obj, table = _box_on_table()
    hand = load_hand("allegro")
    placer = HandPlacer(obj, hand, table, MARGIN)
    kin = placer.kin
    every = range(len(kin.geometries))
    rng = np.random.default_rng(0)
    from cagegrasp.planner.hands.urdf_closing import palm_poses

    poses = palm_poses(obj, hand, rng, 2)
    closed = 0
    for _ in range(200):  # (most poses do not reach the box: 3 of the first 35 do)
        reached = placer.approach(next(poses))
        if not isinstance(reached, np.ndarray):
            continue
        q = placer.close(reached)
        closed += 1
        assert placer._lowest(placer._place(reached, q), every) > MARGIN
        if closed == 3:
            break
    assert closed == 3  # the premise: poses that reach the box and close


# -- settings, documents, rejections ----------------------------------------------------------
def test_the_document_records_the_margin_and_counts_its_rejections():
    obj, table = _box_on_table()
    g = gripper_preset("franka")
    res = plan(obj, g, samples=10, top=3, scene=Scene(table), safety_margin_m=0.003)
    doc = res.document()
    assert doc["clearance_m"] == 0.003 and res.settings.safety_margin_m == 0.003
    assert list(doc["rejected"]) == [*hand_kind(g).reject_reasons(), "clearance"]
    off = plan(obj, g, samples=10, top=3, scene=Scene(table), safety_margin_m=0.0).document()
    assert "clearance_m" not in off and list(off["rejected"]) == list(hand_kind(g).reject_reasons())


def test_the_default_is_the_constant_and_the_help_says_it(capsys):
    assert 0.002 <= SAFETY_MARGIN_M <= 0.003
    obj, table = _box_on_table()
    res = plan(obj, gripper_preset("franka"), samples=2, top=1, scene=Scene(table))
    assert res.settings.safety_margin_m == SAFETY_MARGIN_M
    assert main(["plan", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"--clearance M safety margin, m (default {SAFETY_MARGIN_M:g})" in help_text


def test_the_advice_names_the_clearance():
    from cagegrasp.planner.diagnosis import REJECTION_ADVICE

    assert "--clearance" in REJECTION_ADVICE["clearance"]


@pytest.mark.parametrize("value", ["-1", "-0.001", "nan", "inf", "abc", "", "0.5"])
def test_bad_clearance_at_the_command_line_is_one_line_and_exit_2(value, capsys):
    assert main(["plan", "box", f"--clearance={value}", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("cagegrasp: error: --clearance: expected a distance in m (0-0.05)")


@pytest.mark.parametrize("value", [-0.001, math.nan, math.inf, "x", True, None, 0.051])
def test_bad_safety_margins_are_input_errors(value):
    with pytest.raises(InputError, match="expected a distance in m"):
        check_safety_margin(value)
    obj, table = _box_on_table()
    with pytest.raises(InputError, match=r"^--clearance: expected a distance in m"):
        plan(obj, gripper_preset("franka"), samples=1, scene=Scene(table), safety_margin_m=value)


def test_good_safety_margins():
    assert check_safety_margin("0.003") == 0.003
    assert check_safety_margin(0) == 0.0 and isinstance(check_safety_margin(0), float)
    assert check_safety_margin(MAX_SAFETY_MARGIN_M) == MAX_SAFETY_MARGIN_M


# -- bench suites -----------------------------------------------------------------------------
_SUITE = 'name = "k"\nsamples = 2\n[[objects]]\nnames = ["box"]\n[[hands]]\nnames = ["three"]\n'


def _task(tmp_path, settings: str = ""):
    from cagegrasp.planner.bench.suite import load_suite

    text = _SUITE.replace("samples = 2\n", f"samples = 2\n[settings]\n{settings}\n")
    path = tmp_path / "s.toml"
    path.write_text(text)
    return load_suite(str(path)).tasks[0]


def test_a_suite_passes_its_clearance_to_its_plans(tmp_path):
    assert _task(tmp_path).spec["settings"]["clearance"] == SAFETY_MARGIN_M
    assert _task(tmp_path, "clearance = 0.003").spec["settings"]["clearance"] == 0.003
    # 0: planned as before the margin, with the hashes of before
    zero = _task(tmp_path, "clearance = 0")
    assert "clearance" not in zero.spec["settings"]
    with pytest.raises(InputError, match="clearance: expected a distance in m"):
        _task(tmp_path, "clearance = -0.001")
    with pytest.raises(InputError, match="clearance: expected a distance in m"):
        _task(tmp_path, 'clearance = "2mm"')


def test_a_suite_task_plans_with_its_clearance(tmp_path, monkeypatch):
    import cagegrasp.planner.planning as planning
    from cagegrasp.planner.bench.task import run_task

    seen = []
    real = planning.plan

    def spy(*args, **kwargs):
        seen.append(kwargs.get("safety_margin_m"))
        return real(*args, **kwargs)

    monkeypatch.setattr(planning, "plan", spy)
    spec = _task(tmp_path, "clearance = 0.003").spec
    assert run_task(spec)["status"] == "ok"
    spec = _task(tmp_path, "clearance = 0").spec
    assert run_task(spec)["status"] == "ok"
    assert seen == [0.003, 0.0]
