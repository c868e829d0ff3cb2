"""URDF hands end to end: descriptions, pinocchio kinematics, grasps whose links (placed here
by pinocchio's forward kinematics straight from the URDF, independently of the planner's own
kinematic model) touch the reported contacts without penetrating the object or the table,
the one-joint cross-check against the built-in parallel gripper, and the presets of the
``robots`` extra.

The test hands (``tests/data/hands``) are small URDFs of primitive links: a two-finger
revolute gripper, a three-finger hand with 2-3 revolute joints per finger, and a prismatic
two-jaw hand shaped like a parallel gripper."""

import json
import math
import os
import shutil
import warnings
from dataclasses import replace

import fcl
import numpy as np
import pytest
from extras import needs_robots
from schema3 import contacts_of

from cagegrasp.errors import InputError
from cagegrasp.objects import builtin_object
from cagegrasp.objects.gripper import GRIPPER_PRESETS, GripperModel
from cagegrasp.objects.transforms import rotation_onto
from cagegrasp.objects.urdf_hand import urdf_hand_from_dict, urdf_hand_from_file
from cagegrasp.objects.urdf_kinematics import kinematic_hand
from cagegrasp.planner.cli import main
from cagegrasp.planner.hands.gripper_closing import close_gripper
from cagegrasp.planner.hands.urdf_closing import HandCandidate, HandPlacer
from cagegrasp.planner.planning import grasp_of_candidate
from cagegrasp.quality import parse_directions, robustness
from cagegrasp.quality.spec import parse_spec

HANDS = os.path.join(os.path.dirname(__file__), "data", "hands")


def _hand_file(name: str) -> str:
    return os.path.join(HANDS, f"{name}.hand.json")


# -- descriptions -------------------------------------------------------------------------------
def _description(**changes) -> dict:
    with open(_hand_file("three_finger")) as fh:
        data = json.load(fh)
    data.update(changes)
    return data


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"palm_link": "palm"}, "unknown key 'palm_link'"),
        ({"urdf": "nope.urdf"}, "urdf: no such file"),
        ({"approach": [0, 0, 0]}, "approach: zero vector"),
        ({"depth": -1}, "depth: must be a length"),
        ({"tau_max": -2}, "tau_max: expected"),
        ({"fingers": []}, "fingers: expected a non-empty list"),
        (
            {"fingers": [{"name": "f0", "joints": ["f0_j0"], "closing": [2]}]},
            r"closing: entries must be \+1, -1 or 0",
        ),
        (
            {"fingers": [{"name": "f0", "joints": ["f0_j0"], "closing": [0]}]},
            "no joint closes this finger",
        ),
        (
            {
                "fingers": [
                    {"name": "a", "joints": ["f0_j0"], "closing": [-1]},
                    {"name": "b", "joints": ["f0_j0"], "closing": [-1]},
                ]
            },
            "'f0_j0' is in more than one finger",
        ),
    ],
)
def test_bad_descriptions_are_refused(changes, match):
    with pytest.raises(InputError, match=match):
        urdf_hand_from_dict(_description(**changes), "hand", HANDS)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"palm": "wrist"}, "no link 'wrist'"),
        ({"fingers": [{"name": "f0", "joints": ["knuckle"], "closing": [1]}]}, "no joint"),
        ({"preshape": {"f0_j0": 3.0}}, r"f0_j0 = 3 is outside its limits \[-1.2, 0.5\]"),
        ({"preshape": {"f0_j0": -1.2}}, "does not close from -1.2 to -1.2"),
        ({"locked": {"f0_j0": 0.0}}, "locked: 'f0_j0' is not a movable joint"),
    ],
)
def test_descriptions_that_do_not_fit_the_urdf_are_refused(changes, match):
    hand = urdf_hand_from_dict(_description(**changes), "hand", HANDS)
    with pytest.raises(InputError, match=match):
        kinematic_hand(hand)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda text: "<robot", "XML_ERROR_PARSING_ELEMENT"),
        (
            lambda text: text.replace(
                '<sphere radius="0.007"/>', '<mesh filename="package://nowhere/tip.stl"/>', 1
            ),
            "Mesh package://nowhere/tip.stl could not be found",
        ),
        (
            lambda text: text.replace('type="revolute"', 'type="continuous"', 1),
            "joint f0_j0 is continuous",
        ),
    ],
)
def test_a_broken_urdf_is_one_line_and_nothing_else(tmp_path, capfd, edit, match):
    """urdfdom and pinocchio print their diagnostics from C++; the user sees one line."""
    with open(os.path.join(HANDS, "three_finger.urdf")) as fh:
        (tmp_path / "h.urdf").write_text(edit(fh.read()))
    desc = _description(urdf="h.urdf")
    (tmp_path / "h.hand.json").write_text(json.dumps(desc))
    assert main(["plan", "box", "--hand", str(tmp_path / "h.urdf"), "--samples", "2"]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], err


def test_a_urdf_without_its_description_is_refused(tmp_path):
    urdf = tmp_path / "lone.urdf"
    shutil.copy(os.path.join(HANDS, "three_finger.urdf"), urdf)
    with pytest.raises(InputError, match=r"needs its description beside it \(lone.hand.json"):
        urdf_hand_from_file(str(urdf))
    assert main(["plan", "box", "--hand", str(urdf), "--samples", "2", "--quiet"]) == 2


def test_a_urdf_with_its_description_beside_it_loads(tmp_path):
    for name in ("three_finger.urdf", "three_finger.hand.json"):
        shutil.copy(os.path.join(HANDS, name), tmp_path / name)
    hand = urdf_hand_from_file(str(tmp_path / "three_finger.urdf"))
    assert hand.fingers == 3
    assert hand.urdf == str(tmp_path / "three_finger.urdf")


# -- kinematics ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["three_finger", "two_finger_revolute", "prismatic_jaw"])
def test_contact_jacobians_match_finite_differences(name):
    """The closing Jacobian of points on every finger link against numeric differentiation
    of the link placements along ``theta = closing * q`` (seeded configurations)."""
    kin = kinematic_hand(urdf_hand_from_file(_hand_file(name)))
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(kin.lower, kin.upper)
        poses = kin.placements(q)
        for k, g in enumerate(kin.geometries):
            if g.finger < 0:
                continue
            local = g.samples[rng.integers(len(g.samples))]
            p = poses[k][:3, :3] @ local + poses[k][:3, 3]
            jac = kin.contact_jacobian(q, k, p)
            h = 1e-7
            for c, idx in enumerate(kin.finger_q[g.finger]):
                sign = kin.closing[g.finger][c]
                if sign == 0:  # held by position control: no joint motion
                    np.testing.assert_array_equal(jac[:, c], 0.0)
                    continue
                dq = q.copy()
                dq[idx] += h * sign
                m = kin.placements(dq)[k]
                numeric = (m[:3, :3] @ local + m[:3, 3] - p) / h
                np.testing.assert_allclose(jac[:, c], numeric, atol=1e-6)


def test_force_limits_default_to_the_urdf_effort_and_closing_zero_is_held():
    kin = kinematic_hand(urdf_hand_from_file(_hand_file("three_finger")))
    assert [list(t) for t in kin.tau_max] == [[2.0, 2.0, 2.0], [2.0, 2.0], [2.0, 2.0]]
    assert [list(t) for t in kin.tau_min] == [[0.0, 0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    data = _description()
    data["fingers"][1]["closing"] = [0, -1]
    data["fingers"][2]["closing"] = [0, -1]
    data["tau_max"] = {"f0_j0": 1.5, "f2_j1": None, "f2_j0": None}
    kin = kinematic_hand(urdf_hand_from_dict(data, "hand", HANDS))
    assert list(kin.tau_max[0]) == [1.5, 2.0, 2.0]
    # held at the pre-shape by its motor: the URDF's effort, both ways
    assert list(kin.tau_max[1]) == [2.0, 2.0] and list(kin.tau_min[1]) == [-2.0, 0.0]
    # held without a limit: rigid
    assert list(kin.tau_max[2]) == [math.inf, math.inf] and list(kin.tau_min[2]) == [0.0, 0.0]


# -- planning: the grasps are executable ----------------------------------------------------------
def _plan(tmp_path, obj, hand, *extra, samples="12", name="g.json"):
    out = tmp_path / name
    args = ["plan", obj, "--hand", hand, "--samples", samples, "--seed", "2", *extra]
    assert main([*args, "-o", str(out), "--quiet"]) == 0
    return out, json.loads(out.read_text())


class _Rebuilt:
    """The hand rebuilt from its URDF with pinocchio directly (not through the planner's
    model): each collision geometry as a python-fcl object at a configuration."""

    def __init__(self, hand_doc):
        import pinocchio as pin

        self.pin = pin
        urdf = hand_doc["urdf"]
        if urdf.startswith("example-robot-data:"):
            urdf = kinematic_hand(urdf_hand_from_dict(hand_doc)).hand.urdf_path
        self.model = pin.buildModelFromUrdf(urdf)
        dirs = [os.path.dirname(urdf), os.path.dirname(os.path.dirname(os.path.dirname(urdf)))]
        with warnings.catch_warnings():  # pinocchio's note on package dirs given twice
            warnings.simplefilter("ignore")
            self.geom = pin.buildGeomFromUrdf(self.model, urdf, pin.GeometryType.COLLISION, dirs)
        self.palm = self.model.getFrameId(hand_doc["palm"])
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)

    def bodies(self, names, values, pose_com):
        pin = self.pin
        q = pin.neutral(self.model)
        for n, v in zip(names, values, strict=True):
            q[self.model.joints[self.model.getJointId(n)].idx_q] = v
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
        to_obj = np.asarray(pose_com) @ self.data.oMf[self.palm].inverse().homogeneous
        out = {}
        for k, go in enumerate(self.geom.geometryObjects):
            g = go.geometry
            kind = type(g).__name__
            if kind == "Box":
                shape = fcl.Box(*(2 * np.asarray(g.halfSide)))
            elif kind == "Sphere":
                shape = fcl.Sphere(g.radius)
            elif kind == "Cylinder":
                shape = fcl.Cylinder(g.radius, 2 * g.halfLength)
            else:
                continue  # meshes: the arm of a preset, not part of the test hands
            m = to_obj @ self.gdata.oMg[k].homogeneous
            link = self.model.frames[go.parentFrame].name
            out.setdefault(link, []).append(
                (fcl.CollisionObject(shape, fcl.Transform(m[:3, :3], m[:3, 3])), m)
            )
        return out


def _object_bvh(doc):
    from cagegrasp.planner.collision import object_bvh
    from cagegrasp.planner.document import GraspsDocument

    obj = GraspsDocument(doc).object  # rebuilt from the document, as a user would
    return obj, object_bvh(obj)


def _check_executable(doc):
    """Every grasp: joint values within the URDF limits, each contact within the hand's
    compliance of the link it names, no link penetrating the object, none below the table."""
    from cagegrasp.planner.document import GraspsDocument

    rebuilt = _Rebuilt(doc["hand"])
    _obj, target = _object_bvh(doc)
    compliance = doc["hand"]["compliance"]
    table = GraspsDocument(doc).scene.table
    model = rebuilt.model
    for g in doc["grasps"]:
        for n, v in zip(g["joint_names"], g["joint_values"], strict=True):
            idx = model.joints[model.getJointId(n)].idx_q
            assert model.lowerPositionLimit[idx] - 1e-9 <= v <= model.upperPositionLimit[idx] + 1e-9
        bodies = rebuilt.bodies(g["joint_names"], g["joint_values"], g["pose_com_m"])
        for link, parts in bodies.items():
            for body, _m in parts:
                hit = fcl.collide(body, target, fcl.CollisionRequest(), fcl.CollisionResult())
                assert hit == 0, (g["rank"], link)
                if table is not None:  # a slab below the table plane
                    rot = rotation_onto(np.array([0.0, 0.0, 1.0]), table.normal)
                    centre = (table.height - 0.5 - 1e-6) * table.normal
                    slab = fcl.CollisionObject(fcl.Box(10.0, 10.0, 1.0), fcl.Transform(rot, centre))
                    below = fcl.collide(body, slab, fcl.CollisionRequest(), fcl.CollisionResult())
                    assert below == 0, (g["rank"], link, "below the table")
        for c in contacts_of(g):
            point = fcl.CollisionObject(
                fcl.Sphere(1e-9), fcl.Transform(np.array(c["position_com_m"]))
            )
            d = min(
                fcl.distance(body, point, fcl.DistanceRequest(), fcl.DistanceResult())
                for body, _ in bodies[c["link"]]
            )
            assert d <= compliance + 1e-6, (g["rank"], c["link"], d)


@pytest.mark.parametrize(
    ("obj", "hand", "samples"),
    [
        ("box", "three_finger", "12"),
        pytest.param("cylinder", "two_finger_revolute", "20", marks=pytest.mark.slow),
        pytest.param("sphere", "three_finger", "12", marks=pytest.mark.slow),
    ],
)
def test_urdf_hand_grasps_hold_and_are_executable(tmp_path, obj, hand, samples):
    _, doc = _plan(tmp_path, obj, _hand_file(hand), samples=samples)
    assert doc["holding"] >= 1, doc["warnings"]
    assert doc["hand"]["urdf_sha256"] and doc["rolls"] == 4
    _check_executable(doc)
    g = doc["grasps"][0]
    assert g["status"] == "holds"
    assert set(g["pregrasp"]) >= {"position", "quaternion_xyzw", "matrix", "joint_values"}
    chains = {c["name"]: c["joints"] for c in doc["hand"]["fingers"]}
    for f in g["spec"]["fingers"]:  # each a finger of the hand, a force limit per joint
        tau = f["tau_max"] if isinstance(f["tau_max"], list) else [f["tau_max"]]
        assert chains[f["name"]] and len(tau) == len(chains[f["name"]])
    assert all(c["link"] for c in contacts_of(g))


def test_command_line_overrides_of_a_urdf_hand(tmp_path, capsys):
    hand = _hand_file("three_finger")
    _, doc = _plan(tmp_path, "box", hand, "--compliance", "0.002", "--tau-max", "1.5", samples="2")
    assert doc["hand"]["compliance"] == 0.002 and doc["hand"]["tau_max"] == 1.5
    assert all(
        t == 1.5
        for g in doc["grasps"]
        for f in g["spec"]["fingers"]
        for t in (f["tau_max"] if isinstance(f["tau_max"], list) else [f["tau_max"]])
    )
    assert main(["plan", "box", "--hand", hand, "--tip-radius", "0.01", "--quiet"]) == 2
    assert "--tip-radius: applies to free fingertips" in capsys.readouterr().err


def test_the_executability_check_catches_a_wrong_pose(tmp_path):
    """The check above fails on a grasp moved 3 mm along its approach (into the object)."""
    _, doc = _plan(tmp_path, "box", _hand_file("three_finger"), samples="3")
    for g in doc["grasps"]:
        m = np.array(g["pose_com_m"])
        m[:3, 3] += 0.003 * np.array(g["approach"])
        g["pose_com_m"] = m.tolist()
    with pytest.raises(AssertionError):
        _check_executable(doc)


def test_urdf_hand_grasps_without_a_table(tmp_path):
    _, doc = _plan(tmp_path, "torus", _hand_file("three_finger"), "--no-table", samples="8")
    assert doc["scene"]["table"] is None
    _check_executable(doc)


def test_a_palm_contact_is_a_body_that_blocks_motion_into_the_palm(tmp_path):
    """Aimed with its palm at the object, the hand stops on it (the guarded approach): the
    palm is a contact body without joints, and the object cannot be pushed into it."""
    data = _description(centre=[0.0, 0.0, 0.0], urdf=os.path.join(HANDS, "three_finger.urdf"))
    desc = tmp_path / "palm_first.json"
    desc.write_text(json.dumps(data))
    _, doc = _plan(
        tmp_path, "sphere", str(desc), "--no-table", "--directions", "uniform:6", samples="4"
    )
    for g in doc["grasps"]:
        palm = [f for f in g["spec"]["fingers"] if f["name"] == "palm"]
        assert palm and palm[0]["tau_max"] == []  # no joints
        assert "palm" not in {c["name"] for c in doc["hand"]["fingers"]}
        assert any(c["link"] == "palm" for c in contacts_of(g))
        # a push along -approach presses the object into the palm: it cannot move that way
        parsed = parse_spec(g["spec"])
        assert parsed.grasp.fingers[-1].num_joints == 0
        push = np.concatenate([-np.array(g["approach"]), np.zeros(3)])
        res = robustness(parsed.grasp, push[None, :])
        assert res.profile[0].blocked, res.profile[0]


def _same_values(ours, theirs):
    """Profiles equal to 1e-9 relative (the spec's unit vectors are normalised again on
    reading, which moves the LPs' last bits), blocked directions exactly."""
    assert [p["blocked"] for p in ours] == [p["blocked"] for p in theirs]
    for a, b in zip(ours, theirs, strict=True):
        assert (a["value"] is None) == (b["value"] is None)
        if a["value"] is not None:
            assert a["value"] == pytest.approx(b["value"], rel=1e-9, abs=1e-9)


def test_the_spec_reproduces_each_grasp(tmp_path):
    _, doc = _plan(tmp_path, "box", _hand_file("three_finger"), samples="6")
    for g in doc["grasps"]:
        parsed = parse_spec(g["spec"])
        assert any("jacobians" in f for f in g["spec"]["fingers"])
        res = robustness(parsed.grasp, parsed.directions)
        assert res.status == g["status"]
        _same_values(res.to_dict()["profile"], g["profile"])


@pytest.mark.slow  # test_planner checks the same bytes across jobs on every default run
def test_the_document_does_not_depend_on_jobs(tmp_path):
    a, _ = _plan(tmp_path, "box", _hand_file("two_finger_revolute"), samples="6", name="a.json")
    b, _ = _plan(
        tmp_path,
        "box",
        _hand_file("two_finger_revolute"),
        "--jobs",
        "2",
        samples="6",
        name="b.json",
    )
    assert a.read_bytes() == b.read_bytes()


def test_show_and_escape_use_the_links(tmp_path, capsys):
    out, _doc = _plan(tmp_path, "box", _hand_file("three_finger"), samples="4")
    png, html = tmp_path / "s.png", tmp_path / "s.html"
    assert main(["show", str(out), "--png", str(png), "--html", str(html), "--top", "2"]) == 0
    assert png.stat().st_size > 10_000 and "rank 1: " in html.read_text()
    capsys.readouterr()
    # 0: escape succeeds whether or not it finds a path (exit 1 would be a failed worker or
    # solver, i.e. the links' bodies not built for the search: the bug this checks for)
    assert main(["escape", str(out), "--runs", "1", "--time", "0.5", "--json"]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    found = json.loads(line)
    assert found["rank"] == 1 and isinstance(found["escaped"], bool)
    assert found["agreement"]["outcome"] != "contradiction", found["agreement"]


def test_a_changed_urdf_is_refused(tmp_path):
    for name in ("three_finger.urdf", "three_finger.hand.json"):
        shutil.copy(os.path.join(HANDS, name), tmp_path / name)
    out, _ = _plan(tmp_path, "box", str(tmp_path / "three_finger.hand.json"), samples="2")
    urdf = tmp_path / "three_finger.urdf"
    urdf.write_text(urdf.read_text().replace('effort="2.0"', 'effort="3.0"'))
    from cagegrasp.objects.urdf_kinematics import _cached

    _cached.cache_clear()
    assert main(["show", str(out), "--png", str(tmp_path / "x.png")]) == 2


def test_a_configuration_outside_the_limits_is_refused():
    hand = urdf_hand_from_file(_hand_file("three_finger"))
    placer = HandPlacer(builtin_object("box"), hand)
    q = placer.kin.q_preshape.copy()
    q[0] = 9.0
    with pytest.raises(InputError, match="outside the URDF's joint limits"):
        placer.at(np.eye(4), q)


def test_a_planar_object_is_refused():
    with pytest.raises(InputError, match="URDF hands apply to 3D objects"):
        HandPlacer(builtin_object("square"), urdf_hand_from_file(_hand_file("three_finger")))


# -- the one-joint cross-check ------------------------------------------------------------------
def _same_profile_as_builtin(hand, gripper: GripperModel, tcp_palm, joint_value):
    """The URDF hand and the built-in gripper at the same pose and width on the box: the same
    contacts and the same profile.  ``tcp_palm`` is the pads' centre in the palm frame;
    ``joint_value(width)`` a finger joint's value at an opening ``width`` (m)."""
    obj = builtin_object("box")  # 0.10 x 0.06 x 0.04 m: grasped across its 0.04 m
    # gripper frame: closing y along -z of the object, approach z along +y
    rot = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    # the pads' inner edge 2 mm inside the face y = -0.03 the hand comes from
    tcp = np.array([0.01, -0.03 + 0.5 * gripper.pad_length + 0.002, 0.0])
    cand = close_gripper(obj, gripper, tcp, rot)
    assert cand.width == pytest.approx(0.04)
    g_builtin = grasp_of_candidate(obj, gripper, cand, 0.5, (0.0, 0.0, -9.81))
    placer = HandPlacer(obj, hand)
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = cand.pose[:3, 3] - rot @ tcp_palm
    # 1 um open: touching, within the compliance, without FCL calling it a collision
    q = np.full(placer.kin.model.nq, joint_value(cand.width + 2e-6))
    urdf_cand = placer.at(pose, q)
    assert isinstance(urdf_cand, HandCandidate), urdf_cand
    g_urdf = grasp_of_candidate(obj, hand, urdf_cand, 0.5, (0.0, 0.0, -9.81))
    ours = sorted(map(tuple, np.round(g_urdf.p, 7)))
    theirs = sorted(map(tuple, np.round(g_builtin.p, 7)))
    np.testing.assert_allclose(ours, theirs, atol=1e-7)
    dirs = parse_directions("paper", 3)
    a = robustness(g_builtin, dirs)
    b = robustness(g_urdf, dirs)
    assert a.status == b.status == "holds"
    va = np.array([p["value"] for p in a.to_dict()["profile"]], dtype=float)
    vb = np.array([p["value"] for p in b.to_dict()["profile"]], dtype=float)
    np.testing.assert_allclose(vb, va, rtol=1e-7)


def test_prismatic_urdf_hand_equals_the_builtin_gripper():
    hand = urdf_hand_from_file(_hand_file("prismatic_jaw"))
    # the jaws' pad boxes: inner faces 0.02 x 0.026 m at y = -+q, centred 0.033 m ahead
    gripper = replace(GRIPPER_PRESETS["franka"], name="same", pad_length=0.026, pad_width=0.02)
    _same_profile_as_builtin(hand, gripper, np.array([0.0, 0.0, 0.033]), lambda w: 0.5 * w)


@needs_robots
def test_panda_from_urdf_equals_the_builtin_gripper():
    from cagegrasp.objects.urdf_hand import urdf_hand_preset

    hand = urdf_hand_preset("panda")
    # the rubber tips of the Panda URDF: 17.5 mm (x) by 18.5 mm (z), centred 0.10365 m in
    # front of panda_hand, inner faces 0.02 mm inside y = +-q
    gripper = replace(
        GRIPPER_PRESETS["franka"],
        name="panda-tips",
        finger_width=0.0175,
        pad_length=0.0185,
        pad_width=0.0175,
    )
    tcp = np.array([0.0, 0.0, 0.0584 + 0.04525])
    _same_profile_as_builtin(hand, gripper, tcp, lambda w: 0.5 * w + 0.00002)


# -- presets (the robots extra) -------------------------------------------------------------------
def test_a_preset_without_the_robots_extra_says_which_extra(monkeypatch, capsys):
    import importlib.metadata

    from cagegrasp.objects.urdf_kinematics import _cached

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    _cached.cache_clear()
    assert main(["plan", "box", "--hand", "allegro", "--samples", "2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "cagegrasp: error: hand allegro needs the robots extra: pip install 'cagegrasp[robots]'"
    ]


def test_export_of_a_urdf_hand_document_says_where_its_grasps_are(tmp_path, capsys):
    out, _ = _plan(tmp_path, "box", _hand_file("three_finger"), samples="2")
    args = ["export", str(out), "--format", "graspnet", "-o", str(tmp_path / "x.npy")]
    assert main(args) == 2
    assert "parallel-jaw formats" in capsys.readouterr().err


@needs_robots
@pytest.mark.parametrize("obj", ["box", pytest.param("cylinder", marks=pytest.mark.slow)])
def test_allegro_holds_box_and_cylinder(tmp_path, obj):
    _, doc = _plan(tmp_path, obj, "allegro", samples="10")
    assert doc["holding"] >= 1
    assert len(doc["grasps"][0]["joint_names"]) == 16
    assert doc["hand"]["urdf"].startswith("example-robot-data:")
    _check_executable(doc)


@needs_robots
@pytest.mark.parametrize(
    ("clearance", "samples"),
    [
        # Grasps of the 20 cm, 2.4 kg duck that hold are rare: without the safety margin 1 of
        # the first 10 placements (and 1 of 40), with the default 2 mm none of the first 20
        # and 2 of 40 (issue 26: its table raised by the margin, its links kept 2 mm off
        # the duck).  The quick run plans the 10 without it, as before the margin; the slow
        # one the 40 with it.
        ("0", "10"),
        pytest.param("0.002", "40", marks=pytest.mark.slow),
    ],
)
def test_allegro_holds_a_scanned_mesh(tmp_path, clearance, samples):
    data = pytest.importorskip("pybullet_data", reason="the 'meshes' extra (pybullet_data)")
    duck = os.path.join(data.getDataPath(), "duck.obj")
    _, doc = _plan(
        tmp_path, duck, "allegro", "--scale", "5", "--clearance", clearance, samples=samples
    )
    assert doc["holding"] >= 1
    _check_executable(doc)


@needs_robots
@pytest.mark.slow
@pytest.mark.parametrize("obj", ["sphere", "torus", "cup", "l"])
def test_allegro_on_every_builtin_shape_is_executable_and_reproducible(tmp_path, obj):
    """The slow cross-check: Allegro grasps of the other built-in shapes, planned in two
    processes, are executable (independent rebuild) and their specs give their profiles.  The
    L without the safety margin: with the default 2 mm no Allegro placement of it passes (the
    table raised by the margin, its fingers miss the 3 cm bar or touch it with one body; of
    5000 drawn none, README "Clearance"), and there would be no grasp to check."""
    extra = ("--clearance", "0") if obj == "l" else ()
    _, doc = _plan(tmp_path, obj, "allegro", "--jobs", "2", *extra, samples="12")
    assert doc["grasps"], doc["warnings"]
    _check_executable(doc)
    for g in doc["grasps"]:
        parsed = parse_spec(g["spec"])
        res = robustness(parsed.grasp, parsed.directions)
        assert res.status == g["status"]
        _same_values(res.to_dict()["profile"], g["profile"])


# -- mimic joints (issue 22) --------------------------------------------------------------------
def _joints_of(g) -> dict:
    return dict(zip(g["joint_names"], g["joint_values"], strict=True))


def test_a_mimic_jaw_closes_with_its_leader_and_the_grasp_is_executable(tmp_path):
    """The second jaw mimics the first (one motor): every grasp has q1 = q0 exactly, the palm
    centred between the touches, both jaws touching, and the links where the document says."""
    _, doc = _plan(tmp_path, "box", _hand_file("mimic_jaw"), samples="8")
    assert doc["holding"] >= 1
    for g in doc["grasps"]:
        q = _joints_of(g)
        assert q["slide1"] == q["slide0"]
        assert g["pregrasp"]["joint_values"][0] == g["pregrasp"]["joint_values"][1]
    for g in doc["grasps"]:
        if g["status"] == "holds":
            assert {c["link"] for c in contacts_of(g)} == {"jaw0", "jaw1"}
    _check_executable(doc)


@needs_robots
def test_the_panda_fingers_take_values_a_robot_can(tmp_path):
    _, doc = _plan(tmp_path, "box", "panda", samples="6")
    assert doc["grasps"]
    for g in doc["grasps"]:
        q = _joints_of(g)
        assert q["panda_finger_joint2"] == q["panda_finger_joint1"]  # its URDF's <mimic>


@pytest.mark.parametrize(
    ("mimic", "closing", "match"),
    [
        ('<mimic joint="slide0" multiplier="-1"/>', [-1, -1], "must close together"),
        ('<mimic joint="slide0" multiplier="x"/>', [-1, -1], r"multiplier value \(x\) is not a"),
        ('<mimic joint="palm"/>', [-1, -1], "mimics palm, which is not a finger joint"),
    ],
)
def test_a_mimic_the_closing_cannot_honour_is_refused(tmp_path, mimic, closing, match):
    urdf = tmp_path / "m.urdf"
    text = open(os.path.join(HANDS, "prismatic_jaw.urdf")).read()
    text = text.replace(
        'velocity="1"/></joint>\n</robot>', f'velocity="1"/>{mimic}</joint>\n</robot>'
    )
    urdf.write_text(text)
    data = json.load(open(_hand_file("prismatic_jaw")))
    data["urdf"] = str(urdf)
    for f, c in zip(data["fingers"], closing, strict=True):
        f["closing"] = [c]
    with pytest.raises(InputError, match=match):
        kinematic_hand(urdf_hand_from_dict(data, "hand", str(tmp_path)))
