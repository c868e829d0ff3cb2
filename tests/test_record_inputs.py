"""Hand-edited grasp records through the command line (the review of issue 24's move 2):
each bad entry is one line naming its field, exit code 2, on every reader (``export``,
``escape``, ``show``, ``simulate``), never a raw ``IndexError``, ``TypeError`` or a
``ValueError`` of numpy; and a record's values are its own (no list shared between records).
"""

import copy
import importlib.util
import json

import numpy as np
import pytest

from cagegrasp.errors import InputError
from cagegrasp.planner.cli import main


def _plan(tmp_path_factory, name, *args):
    out = tmp_path_factory.mktemp(name) / "d.json"
    assert main(["plan", *args, "-o", str(out), "--quiet"]) == 0
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def t3d_three(tmp_path_factory):
    """Free fingertips (t3d_three's plan, smaller)."""
    return _plan(
        tmp_path_factory, "t3d", "t3d", "--hand", "three", "--samples", "6", "--top", "2",
        "--seed", "3", "--no-table",
    )  # fmt: skip


@pytest.fixture(scope="module")
def box_parallel(tmp_path_factory):
    """The parallel gripper (box_parallel's plan)."""
    return _plan(
        tmp_path_factory, "box", "box", "--hand", "parallel", "--samples", "6", "--top", "2",
        "--seed", "1",
    )  # fmt: skip


@pytest.fixture(scope="module")
def square_three(tmp_path_factory):
    """A planar object, free fingertips."""
    return _plan(
        tmp_path_factory, "square", "square", "--hand", "three", "--samples", "4", "--top",
        "1", "--seed", "1",
    )  # fmt: skip


@pytest.fixture(scope="module")
def box_urdf(tmp_path_factory):
    """A URDF hand file (box_three_finger_urdf's plan)."""
    if importlib.util.find_spec("pinocchio") is None:
        pytest.skip("needs pinocchio (the robots extra)")
    from golden import HANDS

    return _plan(
        tmp_path_factory, "urdf", "box", "--hand", f"{HANDS}/three_finger.hand.json",
        "--samples", "6", "--top", "2", "--seed", "2",
    )  # fmt: skip


def _refused(tmp_path, capsys, doc, argv, message):
    """``argv`` (``{}`` for the document's path) on ``doc``: exit code 2, one line naming
    ``message``."""
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    out = str(tmp_path / "out")
    assert main([a.format(path=path, out=out) for a in argv]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert err.startswith("cagegrasp: error: ") and len(err.strip().splitlines()) == 1, err


EXPORT = ["export", "{path}", "--format", "graspnet", "-o", "{out}.npy"]
ACRONYM = ["export", "{path}", "--format", "acronym", "-o", "{out}.h5"]
ESCAPE = ["escape", "{path}", "--runs", "1", "--time", "0.1"]
SHOW = ["show", "{path}", "--html", "{out}.html", "--quiet"]
SIMULATE = ["simulate", "{path}", "--rank", "1", "--quiet"]


def _spec_finger(d, k=0):
    return d["grasps"][0]["spec"]["fingers"][k]


def _jacobians(finger, columns):
    """A prismatic spec finger given as ``jacobians`` of ``columns`` columns (0: none; 2:
    its axis and a second, zero)."""
    axis = finger.pop("joint")
    count = len(finger["contacts"])
    finger["jacobians"] = [
        [[a] * columns if columns < 2 else [a, 0.0] + [0.0] * (columns - 2) for a in axis]
        for _ in range(count)
    ]
    finger["tau_max"] = [finger["tau_max"]] * columns


def _two_columns(d):
    _jacobians(_spec_finger(d), 2)


def _no_columns(d):
    _jacobians(_spec_finger(d), 0)


def _other_jacobian(d):
    """Finger 0 of the gripper (a pad's patch: several contacts) as one-column Jacobians, its
    last contact's along another axis."""
    f = _spec_finger(d)
    _jacobians(f, 1)
    other = [1.0, 0.0, 0.0] if f["jacobians"][-1][0][0] == 0 else [0.0, 0.0, 1.0]
    f["jacobians"][-1] = [[a] for a in other]


# -- bug 1: a prismatic hand's spec fingers are prismatic -----------------------------------------
@pytest.mark.parametrize("argv", [EXPORT, ESCAPE], ids=["export", "escape"])
@pytest.mark.parametrize("edit", [_no_columns, _two_columns], ids=["0 columns", "2 columns"])
@pytest.mark.parametrize("doc", ["t3d_three", "box_parallel"])
def test_a_prismatic_hand_needs_prismatic_spec_fingers(request, tmp_path, capsys, doc, edit, argv):
    d = copy.deepcopy(request.getfixturevalue(doc))
    edit(d)
    message = "grasps[0].spec.fingers[0]: expected a prismatic finger ('joint') for this hand"
    _refused(tmp_path, capsys, d, argv, message)


def test_a_pad_with_two_axes_is_refused(box_parallel, tmp_path, capsys):
    d = copy.deepcopy(box_parallel)
    if len(_spec_finger(d)["contacts"]) < 2:
        pytest.skip("the pad touches at one point")
    _other_jacobian(d)
    _refused(tmp_path, capsys, d, ESCAPE, "grasps[0].spec.fingers[0]: expected a prismatic")


def test_one_column_jacobians_are_a_joint(box_parallel, tmp_path, capsys):
    """The same finger written as one-column ``jacobians`` still reads (it is prismatic)."""
    d = copy.deepcopy(box_parallel)
    _jacobians(_spec_finger(d), 1)
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(d))
    assert main(["export", str(path), "--format", "graspnet", "-o", str(tmp_path / "x.npy")]) == 0


# -- bug 2: a URDF finger's Jacobian is as wide as its chain --------------------------------------
def _narrow(d):
    f = _spec_finger(d)
    f["jacobians"] = [[row[:1] for row in jac] for jac in f["jacobians"]]
    f["tau_max"] = f["tau_max"][:1]
    if "tau_min" in f:
        f["tau_min"] = f["tau_min"][:1]


def _as_joint(d):
    f = _spec_finger(d)
    jac = f.pop("jacobians")
    f["joint"] = [1.0 if i == 0 else 0.0 for i in range(len(jac[0]))]
    f["tau_max"] = 1.0
    f.pop("tau_min", None)


@pytest.mark.parametrize("edit", [_narrow, _as_joint], ids=["narrowed", "joint"])
@pytest.mark.parametrize("argv", [ESCAPE, SHOW], ids=["escape", "show"])
def test_a_urdf_finger_jacobian_has_its_chain_width(box_urdf, tmp_path, capsys, edit, argv):
    d = copy.deepcopy(box_urdf)
    f = _spec_finger(d)
    name = f["name"]
    if name == "palm":
        pytest.skip("finger 0 is the palm")
    width = len(f["jacobians"][0][0])
    assert width >= 2  # (three_finger: 2-3 revolute joints per finger)
    edit(d)
    message = f"grasps[0].spec.fingers[0].jacobians: expected {width} columns, the joints of "
    _refused(tmp_path, capsys, d, argv, f"{message}{name!r}")


def test_a_urdf_finger_without_a_name_is_refused(box_urdf, tmp_path, capsys):
    d = copy.deepcopy(box_urdf)
    _spec_finger(d).pop("name", None)
    message = "grasps[0].spec.fingers[0].name: expected a finger name of the hand or 'palm'"
    _refused(tmp_path, capsys, d, ESCAPE, message)


# -- risk 2: no field the hand kind does not write ------------------------------------------------
def _schema3(d):
    """A /3 fingertips entry relabelled /4: its ``contacts``."""
    spec = _spec_finger(d)
    d["grasps"][0]["contacts"] = [{"position": c["position"]} for c in spec["contacts"]]


@pytest.mark.parametrize("argv", [EXPORT, ESCAPE, SHOW], ids=["export", "escape", "show"])
def test_a_schema_3_entry_is_refused(t3d_three, tmp_path, capsys, argv):
    d = copy.deepcopy(t3d_three)
    _schema3(d)
    _refused(tmp_path, capsys, d, argv, "grasps[0].contacts: a schema 3 field: plan it again")


@pytest.mark.parametrize(
    ("doc", "key", "value"),
    [
        ("t3d_three", "width_m", 0.05),  # a gripper's field
        ("t3d_three", "pose", {}),
        ("box_parallel", "joint_values", [0.0]),  # a URDF hand's
        ("box_parallel", "widht_m", 0.05),  # a typo
    ],
)
def test_a_field_of_another_hand_is_refused(request, tmp_path, capsys, doc, key, value):
    d = copy.deepcopy(request.getfixturevalue(doc))
    d["grasps"][0][key] = value
    _refused(tmp_path, capsys, d, ESCAPE, f"grasps[0].{key}: not a field of a grasp of the hand")


# -- risk 3: the typed fields are checked ---------------------------------------------------------
@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("weakest", "x", "grasps[0].weakest: expected null or an object"),
        ("weakest", {"index": 10**6}, "grasps[0].weakest.index: expected an integer"),
        ("weakest", {"index": "1"}, "grasps[0].weakest.index: expected an integer"),
        ("weakest", {"label": "+x"}, "grasps[0].weakest: missing key 'index'"),
        ("weakest", {"index": 0, "value": "big"}, "grasps[0].weakest.value"),
        ("gaps", "none", "grasps[0].gaps: expected a list"),
        ("gaps", [10**6], "grasps[0].gaps[0]: expected an integer"),
        ("num_blocked", -1, "grasps[0].num_blocked: expected an integer"),
        ("num_blocked", 1.5, "grasps[0].num_blocked: expected an integer"),
        ("error", 3, "grasps[0].error: expected null or a string"),
        ("escape", [], "grasps[0].escape: expected null or an object"),
        ("robust", "yes", "grasps[0].robust: expected null or an object"),
        ("simulation", 1, "grasps[0].simulation: expected null or an object"),
    ],
)
def test_typed_fields_are_checked(box_parallel, tmp_path, capsys, key, value, message):
    d = copy.deepcopy(box_parallel)
    d["grasps"][0][key] = value
    _refused(tmp_path, capsys, d, SHOW, message)


def test_a_failed_grasp_has_no_weakest(t3d_three, tmp_path, capsys):
    d = copy.deepcopy(t3d_three)
    g = d["grasps"][0]
    g.update(status="failed", error="x", holds=False, min=None, profile=[], gaps=[])
    g.update(num_blocked=0, weakest={"index": 0})
    _refused(tmp_path, capsys, d, ESCAPE, "grasps[0].weakest: expected null")
    g.update(weakest=None, gaps=[0])
    _refused(tmp_path, capsys, d, ESCAPE, "grasps[0].gaps: expected []")
    g.update(gaps=[], num_blocked=1)
    _refused(tmp_path, capsys, d, ESCAPE, "grasps[0].num_blocked: expected an integer 0-0")


# -- risk 4: no list shared between records -------------------------------------------------------
def test_failed_records_share_no_values():
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import hand_preset
    from cagegrasp.planner.hands import hand_kind
    from cagegrasp.planner.planning import PlannedGrasp
    from cagegrasp.planner.record import FileFrame, GraspRecord
    from cagegrasp.planner.sampler import Candidate
    from cagegrasp.quality import Contact, Finger, Grasp

    obj = builtin_object("square")
    kind = hand_kind(hand_preset("three"))
    pos = np.array([[0.01, 0.0], [-0.01, 0.005], [0.0, -0.01]])
    nor = -pos / np.linalg.norm(pos, axis=1)[:, None]
    cand = Candidate(pos, nor, nor)
    fingers = [Finger.prismatic([Contact(p, n)], n, 1.0, f"f{k}") for k, (p, n) in
               enumerate(zip(pos, nor, strict=True))]  # fmt: skip
    grasp = Grasp(fingers, 0.1, 1e-5, [0.0, -0.981, 0.0], 0.5)
    frame = FileFrame.of(obj)
    records = []
    for rank in (1, 2):
        pg = PlannedGrasp(rank, cand, grasp, None, error="x", rank=rank)
        records.append(GraspRecord.of(pg, kind, frame, "axes"))
    a, b = records
    assert a.gaps is not b.gaps and a.profile is not b.profile
    out = a.to_dict()
    out["gaps"].append(1)
    out["profile"].append({})
    assert a.gaps == [] and b.gaps == [] and a.profile == [] and b.to_dict()["profile"] == []


def test_to_dict_is_a_fresh_copy(box_parallel):
    from cagegrasp.planner.document import GraspsDocument

    doc = GraspsDocument(copy.deepcopy(box_parallel), "d.json")
    g = doc.grasp(1)
    first = g.to_dict()
    text = json.dumps(first)
    first["profile"][0]["value"] = -1.0
    first["weakest"]["index"] = -1
    first["pose"]["position"][0] = 99.0
    first["spec"]["fingers"][0]["contacts"].clear()
    assert json.dumps(g.to_dict()) == text


# -- nits -----------------------------------------------------------------------------------------
def test_a_planar_object_has_one_scale(square_three, tmp_path, capsys):
    d = copy.deepcopy(square_three)
    d["object"]["scale_m_per_unit"] = [1.0, 1.0, 1.0]
    _refused(tmp_path, capsys, d, ESCAPE, "object.scale_m_per_unit: expected one number")


def test_export_reads_the_scale_as_the_reader_does(box_parallel, tmp_path):
    """A document without ``scale_m_per_unit`` (1 by default) exports."""
    pytest.importorskip("h5py")
    d = copy.deepcopy(box_parallel)
    del d["object"]["scale_m_per_unit"]
    path = tmp_path / "d.json"
    path.write_text(json.dumps(d))
    assert main(["export", str(path), "--format", "acronym", "-o", str(tmp_path / "g.h5")]) == 0


def test_a_gripper_grasp_without_a_pose_names_it(box_parallel, tmp_path, capsys):
    """A gripper entry without its executable fields reads (a placement of no pose), but
    export and simulate need them: each names the field."""
    d = copy.deepcopy(box_parallel)
    for key in ("pose", "pose_com_m", "approach", "closing_axis", "width_m", "pregrasp"):
        for g in d["grasps"]:
            g.pop(key)
    _refused(tmp_path, capsys, d, EXPORT, "grasps[0].pose: missing")
    if importlib.util.find_spec("pybullet") is not None:
        _refused(tmp_path, capsys, d, SIMULATE, "grasps[0].pose_com_m: missing")


@pytest.mark.parametrize("key", ["pose", "width_m", "pregrasp"])
def test_a_gripper_field_without_the_pose_is_refused(box_parallel, tmp_path, capsys, key):
    """Without ``pose_com_m`` the other executable fields are not read (nor checked): none
    may be there."""
    d = copy.deepcopy(box_parallel)
    for k in ("pose", "pose_com_m", "approach", "closing_axis", "width_m", "pregrasp"):
        if k != key:
            d["grasps"][0].pop(k)
    d["grasps"][0][key] = "garbage"
    _refused(tmp_path, capsys, d, EXPORT, f"grasps[0].pose_com_m: missing (the grasp has {key})")


def test_the_library_names_a_missing_pregrasp(box_parallel):
    from cagegrasp.planner.document import GraspsDocument
    from cagegrasp.planner.physics.gripper_scene import pregrasp_of

    d = copy.deepcopy(box_parallel)
    for key in ("pose", "pose_com_m", "approach", "closing_axis", "width_m", "pregrasp"):
        d["grasps"][0].pop(key)
    doc = GraspsDocument(d, "d.json")
    with pytest.raises(InputError, match=r"d\.json: grasps\[0\]\.pregrasp\.distance_m: missing"):
        pregrasp_of(doc.grasp(1))


@pytest.mark.parametrize("argv", [EXPORT, ESCAPE], ids=["export", "escape"])
def test_a_gripper_spec_has_two_fingers(box_parallel, tmp_path, capsys, argv):
    d = copy.deepcopy(box_parallel)
    for g in d["grasps"]:
        g["spec"]["fingers"].pop()
        g["fingers"].pop()
    _refused(tmp_path, capsys, d, argv, "grasps[0].spec.fingers: expected 2 fingers, the hand's")


def test_a_fingertips_spec_has_the_hand_fingers(t3d_three, tmp_path, capsys):
    d = copy.deepcopy(t3d_three)
    for g in d["grasps"]:
        g["spec"]["fingers"].pop()
    _refused(tmp_path, capsys, d, ESCAPE, "grasps[0].spec.fingers: expected 3 fingers, the hand's")
