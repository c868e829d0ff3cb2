"""The parallel-jaw gripper end to end: holding grasps on curved objects on a table, each with
a pose at which the rebuilt gripper touches the reported contacts without penetrating the
object or the table (checked here with FCL from the document's own numbers)."""

import json
import os

import fcl
import numpy as np
import pytest
from schema3 import contacts_of

from cagegrasp.errors import InputError
from cagegrasp.objects.gripper import GRIPPER_PRESETS, gripper_preset
from cagegrasp.objects.transforms import matrix_from_quaternion
from cagegrasp.planner.cli import main
from cagegrasp.planner.document import load_document
from cagegrasp.planner.export import export_grasps
from cagegrasp.planner.hands.gripper_closing import close_gripper, frame

#: Directions of the measure in these tests (the paper's 76 are cheaper for pad grasps than
#: fewer random ones: their symmetry lets the mode search stop early).
DIRS = "paper"


def _plan(tmp_path, obj, *extra, samples="10"):
    out = tmp_path / "g.json"
    args = ["plan", obj, "--hand", "parallel", "--samples", samples, "--directions", DIRS]
    assert main([*args, *extra, "-o", str(out), "--quiet"]) == 0
    return json.loads(out.read_text())


def _mesh_bvh(doc):
    from cagegrasp.planner.document import GraspsDocument

    obj = GraspsDocument(doc).object
    bvh = fcl.BVHModel()
    bvh.beginModel(len(obj.mesh.vertices), len(obj.mesh.faces))
    bvh.addSubModel(np.asarray(obj.mesh.vertices), np.asarray(obj.mesh.faces))
    bvh.endModel()
    return obj, fcl.CollisionObject(bvh, fcl.Transform())


def _check_grasp(doc, g, obj, bvh):
    """The grasp's pose is consistent, its pads touch its contacts, and the gripper at that
    pose and width penetrates neither the object nor the table."""
    hand = gripper_preset(doc["hand"]["name"]).with_overrides(
        **{k: v for k, v in doc["hand"].items() if k not in ("name", "kind")}
    )
    scale = doc["object"]["scale_m_per_unit"]
    com = np.array(doc["object"]["com_in_file"])
    pose = g["pose"]
    m = np.array(pose["matrix"])
    rot, pos_file = m[:3, :3], m[:3, 3]
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-9)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_allclose(matrix_from_quaternion(pose["quaternion_xyzw"]), rot, atol=1e-9)
    np.testing.assert_allclose(pose["position"], pos_file)
    np.testing.assert_allclose(g["approach"], rot[:, 2], atol=1e-12)
    np.testing.assert_allclose(g["closing_axis"], rot[:, 1], atol=1e-12)
    pre = g["pregrasp"]
    np.testing.assert_allclose(
        pre["position"], pos_file - pre["distance_m"] / scale * rot[:, 2], atol=1e-12
    )
    tcp = (pos_file - com) * scale  # COM frame, m
    w = g["width_m"]
    assert 0 < w <= hand.stroke
    tol = 1e-6 * max(doc["object"]["extents_m"])
    for k, f in enumerate(g["fingers"]):  # where each pad first touches: on the pad's face
        local = rot.T @ (np.array(f["first_touch_com_m"]) - tcp)
        side = -1.0 if k == 0 else 1.0
        assert side * local[1] == pytest.approx(0.5 * w, abs=tol)
    for c in contacts_of(g):
        local = rot.T @ (np.array(c["position_com_m"]) - tcp)
        side = -1.0 if c["finger"] == 0 else 1.0
        gap = side * local[1] - 0.5 * w  # <= 0: inside the pad plane, by at most the compliance
        assert -hand.compliance - tol <= gap <= tol, (c, gap)
        assert abs(local[0]) <= 0.5 * hand.pad_width + tol
        assert abs(local[2]) <= 0.5 * hand.pad_length + tol
        n = np.array(c["normal"])
        assert n @ (-side * rot[:, 1]) > 0  # the pad pushes into the surface
    table = doc["scene"]["table"]
    allowed = 1e-3 * obj.size + 1e-9  # the planner's contact clearance
    for name, centre, size in hand.boxes(w):
        box = fcl.CollisionObject(fcl.Box(*size), fcl.Transform(rot, tcp + rot @ centre))
        req = fcl.CollisionRequest(enable_contact=True, num_max_contacts=20)
        res = fcl.CollisionResult()
        fcl.collide(box, bvh, req, res)
        depth = max((ct.penetration_depth for ct in res.contacts), default=0.0)
        assert depth <= allowed, (name, depth)
        if table is not None:
            corners = np.array(
                [
                    tcp + rot @ (centre + 0.5 * size * np.array([sx, sy, sz]))
                    for sx in (-1, 1)
                    for sy in (-1, 1)
                    for sz in (-1, 1)
                ]
            )
            heights = corners @ np.array(table["normal"]) - table["height_m"]
            assert heights.min() >= -allowed, (name, heights.min())


@pytest.mark.parametrize(
    "name",
    ["box", "cylinder", *(pytest.param(n, marks=pytest.mark.slow) for n in ("sphere", "torus"))],
)
def test_holding_grasps_on_builtin_objects(tmp_path, name):
    doc = _plan(tmp_path, name)
    assert doc["scene"]["table"]["pose"] == "stable:0"
    holding = [g for g in doc["grasps"] if g["holds"]]
    assert holding, doc["warnings"]
    obj, bvh = _mesh_bvh(doc)
    for g in holding:
        _check_grasp(doc, g, obj, bvh)
        assert len(contacts_of(g)) >= 3  # patches, not two point contacts


SCANNED = [
    ("bunny.obj", "0.03"),
    pytest.param("duck_vhacd.obj", "0.05", marks=pytest.mark.slow),  # 9 s
    pytest.param("soccerball.obj", "0.06", marks=pytest.mark.slow),  # 10 s
]


@pytest.mark.parametrize(("name", "scale"), SCANNED)
def test_holding_grasps_on_scanned_meshes(tmp_path, name, scale):
    data = pytest.importorskip("pybullet_data", reason="the 'meshes' extra (pybullet_data)")
    path = os.path.join(data.getDataPath(), name)
    doc = _plan(tmp_path, path, "--scale", scale, "--repair")
    holding = [g for g in doc["grasps"] if g["holds"]]
    assert holding, doc["warnings"]
    obj, bvh = _mesh_bvh(doc)
    for g in holding[:4]:
        _check_grasp(doc, g, obj, bvh)


def test_a_flat_face_keeps_four_corner_contacts():
    """A pad pressed flat on the box's face touches at its four corners."""
    from cagegrasp.objects.builtin import builtin_object

    box = builtin_object("box")
    g = gripper_preset("franka")
    cand = close_gripper(box, g, np.zeros(3), frame(np.array([0.0, 1.0, 0.0]), 0.3))
    assert cand.width == pytest.approx(0.06)
    for k in range(2):
        pts = cand.finger_contacts(k)
        assert len(pts) == 4
        np.testing.assert_allclose(np.abs(pts[:, 1]), 0.03, atol=1e-12)
        np.testing.assert_allclose(cand.finger_normals(k), [[0, 1 - 2 * k, 0]] * 4, atol=1e-12)


def test_a_curved_patch_grows_with_the_compliance():
    from cagegrasp.objects.builtin import builtin_object

    sphere = builtin_object("sphere")
    rot = frame(np.array([1.0, 0.0, 0.0]), 0.0)
    spans = []
    for compliance in (0.0002, 0.001, 0.004):
        g = gripper_preset("wide").with_overrides(compliance=compliance)
        cand = close_gripper(sphere, g, np.zeros(3), rot)
        pts = cand.finger_contacts(0)
        spans.append(float(np.max(np.linalg.norm(pts - pts.mean(axis=0), axis=1))))
    assert spans[0] < spans[1] < spans[2]


def test_wider_than_the_stroke_is_rejected_and_said(tmp_path, capsys):
    doc = _plan(tmp_path, "square3d", samples="3")
    assert doc["evaluated"] == 0 and doc["rejected"]["wider_than_stroke"] == doc["candidates"]
    assert any(
        "100 % rejected as wider_than_stroke" in w
        and "1 m at its narrowest, wider than the franka's 80 mm stroke" in w
        for w in doc["warnings"]
    )
    assert len(doc["warnings"]) == 1  # one cause, one line


def test_heavy_object_warning(tmp_path):
    doc = _plan(tmp_path, "box", "--mass", "50", samples="3")
    assert any(
        "no grasp holds among the 3 evaluated: a 490 N object, the grip carries at most "
        "2 x mu 0.5 x 70 N = 70 N" in w
        for w in doc["warnings"]
    )
    assert doc["holding"] == 0


def test_samples_count_grasps_that_pass(tmp_path):
    doc = _plan(tmp_path, "cylinder", samples="7")
    assert doc["evaluated"] == 7
    assert doc["candidates"] == 7 + sum(doc["rejected"].values())


def test_pose_options_and_no_table(tmp_path):
    as_is = _plan(tmp_path, "cylinder", "--pose", "as-is", samples="2")
    assert as_is["scene"]["table"]["pose"] == "as-is"
    assert as_is["scene"]["table"]["normal"] == [0.0, 0.0, 1.0]
    other = _plan(tmp_path, "box", "--pose", "2", samples="2")
    assert other["scene"]["table"]["pose"] == "stable:2"
    assert other["gravity_m_s2"] == pytest.approx(
        (-9.81 * np.array(other["scene"]["table"]["normal"])).tolist()
    )
    free = _plan(tmp_path, "box", "--no-table", samples="2")
    assert free["scene"]["table"] is None and free["gravity_m_s2"] == [0.0, 0.0, -9.81]


def test_presets_are_consistent():
    franka = GRIPPER_PRESETS["franka"]
    assert franka.tcp_depth == pytest.approx(0.1034)  # the Franka Hand's flange-to-TCP
    assert franka.stroke == 0.08 and GRIPPER_PRESETS["wide"].stroke == 0.14
    assert gripper_preset("parallel") is franka


@pytest.fixture(scope="module")
def box_doc(tmp_path_factory):
    return _plan(tmp_path_factory.mktemp("export"), "box", samples="5")


def _doc_poses_m(doc):
    s = doc["object"]["scale_m_per_unit"]
    out = []
    for g in doc["grasps"]:
        if g["holds"]:
            m = np.array(g["pose"]["matrix"])
            m[:3, 3] *= s
            out.append((g, m))
    return out


def test_export_graspnet_round_trip(box_doc, tmp_path, capsys):
    path = tmp_path / "doc.json"
    path.write_text(json.dumps(box_doc))
    out = tmp_path / "grasps.npy"
    assert main(["export", str(path), "--format", "graspnet", "-o", str(out)]) == 0
    rows = np.load(out)  # a plain numpy.load, as graspnetAPI's GraspGroup().from_npy does
    poses = _doc_poses_m(box_doc)
    assert rows.shape == (len(poses), 17)
    for row, (g, m) in zip(rows, poses, strict=True):
        score, width, height, depth = row[:4]
        rot, t = row[4:13].reshape(3, 3), row[13:16]
        np.testing.assert_allclose(rot[:, 0], m[:3, 2], atol=1e-12)  # x: the approach
        np.testing.assert_allclose(rot[:, 1], m[:3, 1], atol=1e-12)  # y: the closing axis
        np.testing.assert_allclose(t, m[:3, 3], atol=1e-12)  # the grasp centre
        assert width == g["width_m"] and score == pytest.approx(g["min"])
        assert height == 0.02 and depth == pytest.approx(0.0086) and row[16] == 0


def test_export_acronym_round_trip(box_doc, tmp_path):
    h5py = pytest.importorskip("h5py", reason="the 'export' extra")
    from cagegrasp.objects.gripper import gripper_preset

    path = tmp_path / "doc.json"
    path.write_text(json.dumps(box_doc))
    out = tmp_path / "grasps.h5"
    assert main(["export", str(path), "--format", "acronym", "-o", str(out)]) == 0
    with h5py.File(out, "r") as f:  # what ACRONYM's acronym_tools.load_grasps reads
        transforms = np.array(f["grasps/transforms"])
        success = np.array(f["grasps/qualities/flex/object_in_gripper"])
        scale = f["object/scale"][()]
    poses = _doc_poses_m(box_doc)
    assert transforms.shape == (len(poses), 4, 4) and success.tolist() == [1] * len(poses)
    assert scale == box_doc["object"]["scale_m_per_unit"]
    depth = gripper_preset("franka").tcp_depth
    for t, (_, m) in zip(transforms, poses, strict=True):
        np.testing.assert_allclose(t[:3, 2], m[:3, 2], atol=1e-12)  # z: the approach
        np.testing.assert_allclose(t[:3, 0], m[:3, 1], atol=1e-12)  # x: the closing axis
        np.testing.assert_allclose(t[:3, 3] + depth * t[:3, 2], m[:3, 3], atol=1e-12)
        np.testing.assert_allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(t[:3, :3]) == pytest.approx(1.0)


def test_export_acronym_labels_come_from_the_simulation_where_there_is_one(box_doc, tmp_path):
    """``object_in_gripper`` is a grasp's simulated success where its document entry has a
    ``simulation`` section (as ``simulate -o`` writes), else the measure's verdict."""
    h5py = pytest.importorskip("h5py", reason="the 'export' extra")
    doc = json.loads(json.dumps(box_doc))
    assert len(doc["grasps"]) >= 3 and all(g["holds"] for g in doc["grasps"][:3])
    doc["grasps"][0]["simulation"] = {"protocol": "lift", "outcome": {"success": True}}
    doc["grasps"][1]["simulation"] = {"protocol": "tug", "outcome": {"success": False}}
    path, out = tmp_path / "doc.json", tmp_path / "grasps.h5"
    path.write_text(json.dumps(doc))
    assert main(["export", str(path), "--format", "acronym", "-o", str(out)]) == 0
    with h5py.File(out, "r") as f:
        labels = np.array(f["grasps/qualities/flex/object_in_gripper"]).tolist()
        simulated = np.array(f["grasps/qualities/cagegrasp/simulated"]).tolist()
        protocols = [x.decode() for x in f["grasps/qualities/cagegrasp/protocol"][()]]
    n = len(labels)
    assert labels == [1, 0] + [1] * (n - 2)
    assert simulated == [True, True] + [False] * (n - 2)
    assert protocols == ["lift", "tug"] + [""] * (n - 2)
    doc["grasps"][1]["simulation"] = {"protocol": "tug", "outcome": {"success": "no"}}
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="grasp 2: simulation: expected a protocol name"):
        export_grasps(load_document(str(path)), str(out), "acronym")


def test_export_refuses_fingertip_documents(tmp_path, capsys):
    out = tmp_path / "d.json"
    assert (
        main(["plan", "box", "--hand", "three", "--samples", "3", "-o", str(out), "--quiet"]) == 0
    )
    assert main(["export", str(out), "--format", "graspnet", "-o", str(tmp_path / "x.npy")]) == 2
    assert "needs a gripper's grasps" in capsys.readouterr().err


def test_contact_surface_window_keeps_what_the_full_projection_keeps():
    """The per-object surface's cheap window test (centroids and radii) drops no triangle the
    exact test keeps: the projected triangles, their order and the hits are those of the
    projection of every triangle, on random closing axes and windows."""
    import trimesh

    from cagegrasp.objects.parallel_rays import ContactSurface, ProjectedMesh

    mesh = trimesh.creation.torus(0.05, 0.02, major_sections=40, minor_sections=20)
    tris, normals = mesh.triangles, mesh.face_normals
    surface = ContactSurface(tris, normals)
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(50):
        rot = frame(rng.normal(size=3), rng.uniform(0, 2 * np.pi))
        x, y, z = rot[:, 0], rot[:, 1], rot[:, 2]
        cu, cv = rng.uniform(-0.07, 0.07, size=2)
        w, h = rng.uniform(0.001, 0.03, size=2)
        window = (cu - w, cu + w, cv - h, cv + h)
        full = ProjectedMesh(tris, normals, y, x, z, window)
        fast = surface.projected(y, x, z, window)
        np.testing.assert_array_equal(fast.proj, full.proj)
        np.testing.assert_array_equal(fast.normals, full.normals)
        uv = np.column_stack([rng.uniform(cu - w, cu + w, 9), rng.uniform(cv - h, cv + h, 9)])
        np.testing.assert_array_equal(fast.crossings(uv), full.crossings(uv))
        seen += len(full.proj) > 0
    assert seen > 20
