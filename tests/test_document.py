"""The grasps document as the contract between plan and the later commands: intake and scene
options recorded, the object rebuilt as planned, changed sources refused, bad documents
reported in one line."""

import copy
import json

import numpy as np
import pytest
from test_mesh_input import _cube_obj

from cagegrasp.errors import InputError
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import HandModel
from cagegrasp.planner.cli import main
from cagegrasp.planner.document import SCHEMA, GraspsDocument, load_document
from cagegrasp.planner.escape import EscapeProblem, escape_search
from cagegrasp.planner.planning import plan
from cagegrasp.planner.scene import Scene, Table, table_for


def _plan(tmp_path, *args):
    out = tmp_path / "d.json"
    assert main(["plan", *args, "--samples", "6", "-o", str(out), "--quiet"]) == 0
    return out


def _both_work(capsys, doc_path):
    assert main(["show", str(doc_path), "--top", "1"]) == 0
    assert main(["escape", str(doc_path), "--runs", "1", "--time", "0.2", "--json"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert json.loads(lines[-1])["rank"] == 1


def test_repaired_mesh_document_works_downstream(tmp_path, capsys):
    mesh = tmp_path / "wind.obj"
    mesh.write_text(_cube_obj(0.05).replace("f 1 3 2", "f 1 2 3"))
    assert main(["plan", str(mesh), "--quiet"]) == 2  # needs --repair
    doc = _plan(tmp_path, str(mesh), "--repair")
    data = json.loads(doc.read_text())
    assert data["object"]["intake"]["repair"] is True
    _both_work(capsys, doc)


def test_units_and_scale_are_recorded_and_reused(tmp_path, capsys):
    mesh = tmp_path / "part.obj"
    mesh.write_text(_cube_obj(50.0))  # 50 mm
    doc = _plan(tmp_path, str(mesh), "--units", "mm", "--scale", "1.5", "--mass", "0.3")
    data = json.loads(doc.read_text())
    assert data["object"]["intake"] == {
        "units": "mm",
        "scale": 1.5,
        "mass_kg": 0.3,
        "density_kg_m3": None,
        "repair": False,
        "body": None,
        "remesh": False,
    }
    loaded = load_document(str(doc))
    assert loaded.object.size == pytest.approx(0.075)
    assert loaded.object.mass == pytest.approx(0.3)
    _both_work(capsys, doc)


def test_changed_or_missing_source_is_refused(tmp_path, capsys):
    mesh = tmp_path / "cube.obj"
    mesh.write_text(_cube_obj(0.05))
    doc = _plan(tmp_path, str(mesh))
    assert "cagegrasp: read as m:" in capsys.readouterr().err  # the guess, said
    mesh.write_text(_cube_obj(0.06))
    for cmd in (["show", str(doc)], ["escape", str(doc), "--runs", "1", "--time", "0.1"]):
        assert main(cmd) == 2
        err = capsys.readouterr().err
        assert "the file changed since it was planned" in err
        assert len(err.strip().splitlines()) == 1
    mesh.unlink()
    assert main(["show", str(doc)]) == 2
    assert "mesh file is gone" in capsys.readouterr().err


def _side_grasp_doc(table):
    """The box held at the centres of its four side faces (open along z)."""
    obj = builtin_object("box")
    half = np.array([0.05, 0.03, 0.02])
    pos, nor = [], []
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        p = np.zeros(3)
        p[axis] = sign * half[axis]
        pos.append(p)
        nor.append(-p / np.linalg.norm(p))
    hand = HandModel("block", "spread", 4, 0.005, 0.004, 0.04, 15.0)
    res = plan(
        obj,
        hand,
        samples=1,
        top=1,
        points=(np.array(pos), np.array(nor)),
        scene=Scene(table),
    )
    return GraspsDocument(json.loads(json.dumps(res.document())))


def test_table_travels_with_the_document():
    free = _side_grasp_doc(None)
    table = _side_grasp_doc(Table([0.0, 0.0, 1.0], -0.021))  # just below the bottom face
    assert table.scene.table.height == -0.021
    assert table.scene.table.normal.tolist() == [0.0, 0.0, 1.0]
    down = escape_search(EscapeProblem.of(free, free.grasp(1)), runs=1, time_limit=0.3)
    up = escape_search(EscapeProblem.of(table, table.grasp(1)), runs=1, time_limit=0.3)
    assert down.escaped and up.escaped
    assert down.path[-1][2] < 0  # with nothing below, it falls out
    assert up.path[-1][2] > 0  # the plane leaves only the way up


def test_a_table_is_refused_for_planar_objects():
    from cagegrasp.errors import InputError
    from cagegrasp.objects.hands import hand_preset
    from cagegrasp.planner.scene import table_for

    square = builtin_object("square")
    with pytest.raises(InputError, match="3D objects only"):
        table_for(square)
    with pytest.raises(InputError, match="3D objects only"):
        plan(square, hand_preset("three"), scene=Scene(Table([0, 0, 1], -1.0)))


@pytest.fixture(scope="module")
def box_document(tmp_path_factory):
    return json.loads(_plan(tmp_path_factory.mktemp("box"), "box").read_text())


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(schema="cagegrasp.grasps/1"), "plan it again"),
        (lambda d: d.pop("grasps"), "missing key 'grasps'"),
        (lambda d: d.pop("scene"), "missing key 'scene'"),
        (lambda d: d["grasps"][0].pop("spec"), "grasps[0]: missing key 'spec'"),
        (
            lambda d: d.update(schema="cagegrasp.grasps/3"),
            "a cagegrasp.grasps/3 document: this cagegrasp reads cagegrasp.grasps/4; plan it again",
        ),
        (
            lambda d: d["grasps"][0]["spec"]["fingers"][0]["contacts"][0].update(normal=[0, 0, 0]),
            "grasps[0].spec: fingers[0].contacts[0].normal: zero vector",
        ),
        (
            lambda d: d["grasps"][0]["spec"]["fingers"][0]["contacts"][0].update(
                position=[0, "x", 0]
            ),
            "grasps[0].spec: fingers[0].contacts[0].position[1]: expected a number",
        ),
        (
            lambda d: d["grasps"][0]["fingers"][1].update(first_touch_normal=[0, 0, 0]),
            "grasps[0].fingers[1].first_touch_normal: zero vector",
        ),
        (lambda d: d["grasps"][0]["fingers"].pop(), "grasps[0].fingers: expected a list of 2"),
        (lambda d: d["object"].update(com_in_file=[0, 0]), "object.com_in_file"),
        (lambda d: d["hand"].update(stroke=True), "stroke must be a length"),
        (lambda d: d["object"]["intake"].update(units="inch"), "intake.units"),
        (lambda d: d["scene"]["table"].update(height_m="low"), "table.height_m"),
        (lambda d: d["grasps"][0].update(pose_com_m=[[1, 0], [0, 1]]), "pose_com_m"),
        (lambda d: d["grasps"][0]["spec"].update(mass=-1), "grasps[0].spec: mass: must be > 0"),
    ],
)
def test_bad_documents_are_one_line_errors(box_document, tmp_path, capsys, edit, message):
    doc = copy.deepcopy(box_document)
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    assert main(["escape", str(path), "--runs", "1", "--time", "0.1"]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert err.startswith("cagegrasp: error: ") and len(err.strip().splitlines()) == 1


def test_document_round_trip_rebuilds_candidates(tmp_path):
    obj = builtin_object("cylinder")
    res = plan(obj, _gripper(), samples=6, seed=1, top=6, scene=Scene(table_for(obj)))
    doc = GraspsDocument(json.loads(json.dumps(res.document())))
    assert doc.ranks == list(range(1, len(res.top) + 1))
    for pg in res.top:
        g = doc.grasp(pg.rank)
        np.testing.assert_allclose(g.candidate.positions, pg.candidate.positions)
        np.testing.assert_allclose(g.candidate.joints, pg.candidate.joints)
        for k in range(len(pg.candidate.positions)):
            np.testing.assert_allclose(
                g.candidate.finger_contacts(k), pg.candidate.finger_contacts(k)
            )
            np.testing.assert_allclose(
                g.candidate.finger_normals(k), pg.candidate.finger_normals(k)
            )
        np.testing.assert_allclose(g.candidate.pose, pg.candidate.pose)
        assert g.candidate.width == pg.candidate.width
    with pytest.raises(InputError, match="no grasp of rank 99"):
        doc.grasp(99)
    assert SCHEMA == doc.data["schema"]


def _gripper():
    from cagegrasp.objects.hands import hand_preset

    return hand_preset("parallel")
