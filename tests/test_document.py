"""The grasps document as the contract between plan and the later commands: intake and scene
options recorded, the object rebuilt as planned, changed sources refused, bad documents
reported in one line."""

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
from cagegrasp.planner.scene import Scene


def _plan(tmp_path, *args):
    out = tmp_path / "d.json"
    assert main(["plan", *args, "--samples", "8", "-o", str(out), "--quiet"]) == 0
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
    }
    loaded = load_document(str(doc))
    assert loaded.object.size == pytest.approx(0.075)
    assert loaded.object.mass == pytest.approx(0.3)
    _both_work(capsys, doc)


def test_changed_or_missing_source_is_refused(tmp_path, capsys):
    mesh = tmp_path / "cube.obj"
    mesh.write_text(_cube_obj(0.05))
    doc = _plan(tmp_path, str(mesh))
    mesh.write_text(_cube_obj(0.06))
    for cmd in (["show", str(doc)], ["escape", str(doc), "--runs", "1", "--time", "0.1"]):
        assert main(cmd) == 2
        err = capsys.readouterr().err
        assert "the file changed since it was planned" in err
        assert len(err.strip().splitlines()) == 1
    mesh.unlink()
    assert main(["show", str(doc)]) == 2
    assert "mesh file is gone" in capsys.readouterr().err


def _side_grasp_doc(support_plane):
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
        scene=Scene(support_plane),
    )
    return GraspsDocument(json.loads(json.dumps(res.document())))


def test_support_plane_travels_with_the_document():
    free = _side_grasp_doc(None)
    table = _side_grasp_doc(-0.021)  # just below the bottom face
    assert table.scene.support_plane == -0.021
    down = escape_search(EscapeProblem.from_document(free, 1), runs=1, time_limit=0.3)
    up = escape_search(EscapeProblem.from_document(table, 1), runs=1, time_limit=0.3)
    assert down.escaped and up.escaped
    assert down.path[-1][2] < 0  # with nothing below, it falls out
    assert up.path[-1][2] > 0  # the plane leaves only the way up


def test_support_plane_is_refused_for_planar_objects(capsys):
    assert main(["plan", "square", "--support-plane", "0", "--quiet"]) == 2
    assert "3D objects only" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(schema="cagegrasp.grasps/1"), "plan it again"),
        (lambda d: d.pop("grasps"), "missing key 'grasps'"),
        (lambda d: d.pop("scene"), "missing key 'scene'"),
        (lambda d: d["grasps"][0].pop("spec"), "grasps[0]: missing key 'spec'"),
        (
            lambda d: d["grasps"][0]["contacts"][0].update(normal=[0, 0, 0]),
            "grasps[0].contacts[0].normal: zero vector",
        ),
        (
            lambda d: d["grasps"][0]["contacts"][0].update(position_com_m=[0, "x", 0]),
            "position_com_m[1]: expected a number",
        ),
        (lambda d: d["hand"].update(fingers=True), "fingers must be an integer"),
        (lambda d: d["object"]["intake"].update(units="inch"), "intake.units"),
        (lambda d: d["scene"].update(support_plane_z_m="low"), "support_plane_z_m"),
        (lambda d: d["grasps"][0]["spec"].update(mass=-1), "grasps[0].spec: mass: must be > 0"),
    ],
)
def test_bad_documents_are_one_line_errors(tmp_path, capsys, edit, message):
    doc = json.loads(_plan(tmp_path, "box").read_text())
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    assert main(["escape", str(path), "--runs", "1", "--time", "0.1"]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert err.startswith("cagegrasp: error: ") and len(err.strip().splitlines()) == 1


def test_document_round_trip_rebuilds_candidates(tmp_path):
    res = plan(builtin_object("cylinder"), _parallel_pads(), samples=10, seed=1, top=10)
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
    with pytest.raises(InputError, match="no grasp of rank 99"):
        doc.grasp(99)
    assert SCHEMA == doc.data["schema"]


def _parallel_pads():
    from cagegrasp.objects.hands import hand_preset

    return hand_preset("parallel")
