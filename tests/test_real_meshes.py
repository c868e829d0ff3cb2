"""Meshes as they come: several bodies, holes, wrong units; and, with the 'meshes' extra, real
meshes of pybullet_data."""

import json
import os

import numpy as np
import pytest
import trimesh
from schema3 import contacts_of
from test_planner import _inside

from cagegrasp.objects.meshes import Intake, MeshError, load_mesh
from cagegrasp.objects.units import size_rule
from cagegrasp.planner.cli import main


def _export(tmp_path, mesh, name="m.obj"):
    path = tmp_path / name
    mesh.export(path)
    return str(path)


def _two_boxes(offset):
    a = trimesh.creation.box((0.04, 0.04, 0.04))
    b = trimesh.creation.box((0.04, 0.04, 0.04))
    b.apply_translation([offset, 0.0, 0.0])
    return trimesh.util.concatenate([a, b])


def test_overlapping_bodies_are_merged_into_their_union(tmp_path):
    obj = load_mesh(_export(tmp_path, _two_boxes(0.02)), Intake(units="m", density=1000))
    union = 0.04 * 0.04 * 0.06  # two 4 cm cubes overlapping by half
    assert obj.mass == pytest.approx(1000 * union, rel=1e-6)
    assert any("merged into one solid" in n for n in obj.notes)
    assert obj.mesh.is_watertight and len(obj.mesh.split(only_watertight=False)) == 1


def test_separate_pieces_are_an_error_unless_one_is_picked(tmp_path):
    far = _two_boxes(0.5)
    far.apply_scale(1.0)
    path = _export(tmp_path, far)
    with pytest.raises(MeshError, match=r"2 separate pieces .*--body K"):
        load_mesh(path, Intake(units="m"))
    one = load_mesh(path, Intake(units="m", body=0, density=1000))
    assert one.mass == pytest.approx(1000 * 0.04**3, rel=1e-6)
    with pytest.raises(MeshError, match="--body 5: the mesh has 2 pieces"):
        load_mesh(path, Intake(units="m", body=5))


def _open_box(tmp_path):
    box = trimesh.creation.box((0.05, 0.03, 0.02))
    box.update_faces(np.arange(len(box.faces)) >= 2)  # one face of the box missing
    return _export(tmp_path, box, "open.obj")


def test_holes_are_counted_and_repaired(tmp_path):
    path = _open_box(tmp_path)
    with pytest.raises(MeshError, match=r"not a closed solid: 4 open edges in 1 holes"):
        load_mesh(path, Intake(units="m"))
    obj = load_mesh(path, Intake(units="m", repair=True, density=1000))
    assert obj.mesh.is_watertight
    assert obj.mass == pytest.approx(1000 * 0.05 * 0.03 * 0.02, rel=1e-6)
    assert any("4 open edges in 1 holes -> no problems left" in n for n in obj.notes)


def test_remesh_tries_the_repairs_first(tmp_path):
    obj = load_mesh(_open_box(tmp_path), Intake(units="m", remesh=True, density=1000))
    assert obj.mesh.is_watertight
    assert any("repaired" in n for n in obj.notes) and not any("voxels" in n for n in obj.notes)


@pytest.mark.slow
def test_remesh_by_voxels_when_repair_cannot_close_it(tmp_path):
    pytest.importorskip("skimage", reason="the 'remesh' extra")
    # a 3.2 cm brick (the file is in decimetres), non-manifold where repair cannot help
    obj = load_mesh(_data("lego/lego.obj"), Intake(units="m", scale=0.1, remesh=True, density=1000))
    assert obj.mesh.is_watertight and obj.contact_faces is None
    # the brick is open below: a shell, thickened (its volume well under its hull's)
    assert any(
        "a surface thickened into a solid from voxels (64 cells across" in n for n in obj.notes
    )
    assert obj.size == pytest.approx(0.0318, rel=0.05)


@pytest.mark.parametrize(
    ("extent", "unit"), [(0.3, "m"), (1.0, "m"), (2.0, "cm"), (80.0, "cm"), (150.0, "mm")]
)
def test_units_auto_without_a_hand_falls_back_on_the_size(extent, unit):
    assert size_rule(extent) == unit


def test_units_auto_says_what_it_read(tmp_path):
    box = trimesh.creation.box((8.0, 6.0, 4.0))  # 8 "m" in an OBJ, no hand: centimetres
    obj = load_mesh(_export(tmp_path, box), Intake(density=1000))
    assert obj.size == pytest.approx(0.08) and obj.intake.units == "auto"
    assert (obj.units.unit, obj.units.basis) == ("cm", "size")
    assert obj.units.message().startswith(
        "read as cm: 4 x 6 x 8 units -> 40 x 60 x 80 mm (OBJ; fits a hand-sized object "
        "(5 mm to 0.5 m) best (so would mm, in)); --units to override"
    )
    exact = load_mesh(_export(tmp_path, box), Intake(units="m", mass=1.0))
    assert exact.size == pytest.approx(8.0)


# -- real meshes (pybullet_data) ------------------------------------------------------------------
def _data(name):
    data = pytest.importorskip("pybullet_data", reason="the 'meshes' extra (pybullet_data)")
    return os.path.join(data.getDataPath(), name)


@pytest.mark.parametrize(
    ("name", "extra", "note"),
    [
        ("random_urdfs/008/008.obj", [], "8 touching or overlapping bodies merged"),
        ("objects/mug.obj", ["--repair"], "24 open edges in 2 holes -> no problems left"),
        ("bunny.obj", ["--units", "cm"], "density 1000 kg/m^3 assumed"),
    ],
)
def test_real_meshes_plan_with_no_contact_inside(tmp_path, name, extra, note):
    out = tmp_path / "g.json"
    args = ["plan", _data(name), *extra, "--hand", "three", "--samples", "8", "--no-table"]
    assert main([*args, "-o", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert any(note in n for n in doc["object"]["notes"]), doc["object"]["notes"]
    from cagegrasp.planner.document import GraspsDocument

    obj = GraspsDocument(doc).object
    eps = 1e-3 * obj.size
    assert doc["grasps"]
    for g in doc["grasps"]:
        for c in contacts_of(g):
            outside = np.array(c["position_com_m"]) - eps * np.array(c["normal"])
            assert not _inside(obj.mesh, outside), (name, c)


def test_a_scale_per_axis(tmp_path):
    box = trimesh.creation.box((8.0, 6.0, 4.0))
    obj = load_mesh(_export(tmp_path, box), Intake(units="cm", scale=(1.0, 2.0, 0.5), density=1000))
    np.testing.assert_allclose(obj.mesh.extents, [0.08, 0.12, 0.02])
    assert obj.mass == pytest.approx(1000 * 0.08 * 0.12 * 0.02, rel=1e-6)
    assert obj.intake.scale == (1.0, 2.0, 0.5)
    np.testing.assert_allclose(obj.scale, [0.01, 0.02, 0.005])


def test_the_up_axis_of_a_y_up_file(tmp_path):
    """A file exported Y-up: --up y puts +y up, for the table (--pose as-is) and for gravity
    without a table; the document records both."""
    path = _export(tmp_path, trimesh.creation.box((0.1, 0.04, 0.06)))
    out = tmp_path / "g.json"
    base = ["plan", path, "--units", "m", "--hand", "three", "--samples", "2", "--up", "y"]
    assert main([*base, "--pose", "as-is", "-o", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["scene"]["table"]["normal"] == [0.0, 1.0, 0.0]
    assert doc["scene"]["table"]["height_m"] == pytest.approx(-0.02)
    assert doc["gravity_m_s2"] == [0.0, -9.81, 0.0]
    assert (
        main(
            [
                "plan",
                path,
                "--units",
                "m",
                "--hand",
                "three",
                "--samples",
                "2",
                "--up=-x",
                "--no-table",
                "-o",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    assert json.loads(out.read_text())["gravity_m_s2"] == [9.81, 0.0, 0.0]


# -- surfaces that bound no volume (issue 22, item 10) --------------------------------------------
def _two_sheets(tmp_path):
    a = trimesh.Trimesh(
        vertices=[[0, 0, 0], [50, 0, 0], [50, 50, 0], [0, 50, 0]], faces=[[0, 1, 2], [0, 2, 3]]
    )
    b = a.copy()
    b.apply_translation([0, 0, 20])
    return _export(tmp_path, trimesh.util.concatenate([a, b]), "sheets.stl")


def test_two_open_sheets_lead_somewhere(tmp_path):
    pytest.importorskip("skimage", reason="the 'remesh' extra (scikit-image)")
    path = _two_sheets(tmp_path)
    with pytest.raises(MeshError, match="open surfaces: --remesh makes solids of them"):
        load_mesh(path, Intake(units="mm"))
    with pytest.raises(MeshError, match=r"zero volume: a surface that bounds no solid \(--remesh"):
        load_mesh(path, Intake(units="mm", body=0, repair=True))
    # --remesh thickens them; their pieces then have volumes to choose by
    with pytest.raises(MeshError, match=r"2 separate pieces \(volumes 1\.\d+, 1\.\d+ cm\^3"):
        load_mesh(path, Intake(units="mm", remesh=True))
    obj = load_mesh(path, Intake(units="mm", remesh=True, body=0))
    assert obj.mesh.is_watertight and obj.mesh.volume > 0
    assert any("a surface thickened into a solid" in n for n in obj.notes)


def test_the_remesh_note_states_the_distance_it_measured(tmp_path):
    """The note's largest distance is the surface's: every vertex of the remeshed solid is
    within it (2 % slack for the thinned sample) of the file's surface."""
    import re

    pytest.importorskip("skimage", reason="the 'remesh' extra (scikit-image)")

    from cagegrasp.objects.repair import surface_distance

    path = _two_sheets(tmp_path)
    obj = load_mesh(path, Intake(units="mm", remesh=True, body=0))
    note = next(n for n in obj.notes if "from voxels" in n)
    stated = float(re.search(r"([\d.]+) mm at most \(measured\)", note).group(1)) * 1e-3
    original = trimesh.load(path, force="mesh")
    original.apply_scale(1e-3)
    original.apply_translation(-obj.com_in_file * 1e-3)  # the COM frame, m
    _, worst = surface_distance(obj.mesh, original)
    assert worst <= stated * 1.02 + 1e-6
