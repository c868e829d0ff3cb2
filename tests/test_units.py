"""``--units auto`` on meshes the tests write with known true sizes, in every unit and format
(issue 22): what the file says first, then the hand in use, then the format's convention."""

import json
import os

import numpy as np
import pytest
import trimesh

from cagegrasp.errors import InputError
from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.meshes import Intake, load_mesh
from cagegrasp.objects.units import UNITS, UnitReading, declared_unit, read_units
from cagegrasp.planner.cli import main


def _write(tmp_path, sides_m, unit, fmt, header=None, name="part", shape="box"):
    """A box (or a rod along z) of true sides ``sides_m`` (m) written in ``unit``."""
    sides = np.asarray(sides_m, dtype=float) / UNITS[unit]
    if shape == "rod":
        mesh = trimesh.creation.cylinder(radius=sides[0] / 2, height=sides[2], sections=48)
    else:
        mesh = trimesh.creation.box(sides)
    path = tmp_path / f"{name}.{fmt}"
    if fmt == "stl" and header is not None:  # an ASCII STL whose solid line says more
        text = trimesh.exchange.stl.export_stl_ascii(mesh)
        path.write_text(text.replace("solid", f"solid {header}", 1))
    elif header is not None:  # a comment line first (OBJ, OFF: '#'; PLY: in its header)
        body = mesh.export(file_type=fmt, encoding="ascii") if fmt == "ply" else None
        body = body if body is not None else mesh.export(file_type=fmt)
        body = body.decode() if isinstance(body, bytes) else body
        lines = body.split("\n")
        if fmt == "ply":  # after 'ply' and 'format ...'
            lines.insert(2, f"comment {header}")
        elif fmt == "off":  # after 'OFF'
            lines.insert(1, f"# {header}")
        else:
            lines.insert(0, f"# {header}")
        path.write_text("\n".join(lines))
    else:
        mesh.export(path)
    return str(path)


# (true sides m, unit written, format, header, hand, shape): the unit expected and why
CASES = [
    # CAD parts in mm: the hand decides (only mm fits the gripper), STL's convention agrees
    ((0.02, 0.02, 0.02), "mm", "stl", None, "parallel", "box", "mm", "hand"),
    ((0.012, 0.012, 0.061), "mm", "stl", None, "parallel", "rod", "mm", "hand"),
    ((0.03, 0.04, 0.06), "mm", "stl", None, "three", "box", "mm", "hand"),
    ((0.004, 0.01, 0.01), "mm", "stl", None, "parallel", "box", "mm", "format"),
    # parts drawn in inches: the reading that suits the hand best
    ((0.0127, 0.0254, 0.0508), "in", "stl", None, "parallel", "box", "in", "hand"),
    ((0.0254, 0.0508, 0.0762), "in", "stl", None, "three", "box", "in", "hand"),
    # the file says so
    ((0.0127, 0.0254, 0.0508), "in", "stl", "part UNITS=in", "parallel", "box", "in", "file"),
    ((0.05, 0.03, 0.02), "cm", "obj", "units: cm", "three", "box", "cm", "file"),
    ((0.05, 0.03, 0.02), "mm", "ply", "units mm", "parallel", "box", "mm", "file"),
    ((0.05, 0.03, 0.02), "mm", "off", "Units = millimetres", "parallel", "box", "mm", "file"),
    ((0.05, 0.03, 0.02), "m", "glb", None, "parallel", "box", "m", "file"),
    ((0.05, 0.03, 0.02), "m", "gltf", None, "three", "box", "m", "file"),
    # scans and models without a word: the hand, then the typical size for it
    ((0.06, 0.04, 0.03), "m", "off", None, "parallel", "box", "m", "hand"),
    ((0.08, 0.08, 0.10), "cm", "obj", None, "parallel", "box", "cm", "hand"),
    ((0.05, 0.07, 0.09), "cm", "ply", None, "three", "box", "cm", "hand"),
    # Blender writes metres: a 1 m pole, which as centimetres would be a 1 cm pin
    ((0.05, 0.05, 1.0), "m", "obj", "Blender v3.6.0 OBJ File", "parallel", "box", "m", "format"),
]


@pytest.mark.parametrize(
    ("sides", "unit", "fmt", "header", "hand", "shape", "want", "basis"), CASES
)
def test_units_auto_reads_the_true_size(
    tmp_path, sides, unit, fmt, header, hand, shape, want, basis
):
    path = _write(tmp_path, sides, unit, fmt, header, shape=shape)
    graspable = hand_preset(hand).graspable(0.5)
    obj = load_mesh(path, graspable=graspable)
    assert (obj.units.unit, obj.units.basis) == (want, basis), obj.units.reason
    true = np.sort(sides)
    assert np.sort(obj.mesh.extents) == pytest.approx(true, rel=0.02)
    assert obj.units.guessed and obj.intake.units == "auto"


def test_given_units_are_taken_and_said_as_given(tmp_path):
    path = _write(tmp_path, (0.02, 0.02, 0.02), "mm", "stl")
    obj = load_mesh(path, Intake(units="cm"))
    assert obj.size == pytest.approx(0.2)
    assert obj.units.basis == "given" and not obj.units.guessed


def test_inches_can_be_given(tmp_path):
    path = _write(tmp_path, (0.0254, 0.0508, 0.0762), "in", "obj")
    assert load_mesh(path, Intake(units="in")).size == pytest.approx(0.0762)


def test_a_20_cm_cube_is_no_reading_of_a_20_unit_stl_for_the_franka(tmp_path):
    """The issue's case: 20 units in an STL, the franka's 80 mm stroke: only mm fits."""
    path = _write(tmp_path, (0.02, 0.02, 0.02), "mm", "stl")
    r = read_units(
        path, trimesh.load(path).vertices, graspable=hand_preset("parallel").graspable(0.5)
    )
    assert r.message() == (
        "read as mm: 20 x 20 x 20 units -> 20 x 20 x 20 mm (STL; the only reading that fits "
        "the franka's 80 mm stroke); --units to override"
    )


def test_a_unit_in_a_comment_is_found_but_not_in_other_lines(tmp_path):
    p = tmp_path / "a.obj"
    p.write_text("# exported, units in millimeters\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert declared_unit(str(p))[0] == "mm"
    q = tmp_path / "b.obj"
    q.write_text("o unit_cube_m\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")  # a name, no comment
    assert declared_unit(str(q)) is None


def test_the_reading_is_printed_once_on_stderr_and_kept_in_the_document(tmp_path, capsys):
    path = _write(tmp_path, (0.02, 0.03, 0.05), "mm", "stl")
    out = tmp_path / "g.json"
    args = ["plan", path, "--samples", "3", "-o", str(out), "--quiet"]
    assert main(args) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert [ln for ln in err if "read as" in ln] == [
        "cagegrasp: read as mm: 20 x 30 x 50 units -> 20 x 30 x 50 mm (STL; the only reading "
        "that fits the franka's 80 mm stroke); --units to override"
    ]
    doc = json.loads(out.read_text())
    assert doc["object"]["units"]["unit"] == "mm" and doc["object"]["units"]["basis"] == "hand"
    assert doc["object"]["scale_m_per_unit"] == pytest.approx(0.001)
    # the document rebuilds the object in the recorded unit (no hand needed to decide again)
    from cagegrasp.planner.document import GraspsDocument

    assert GraspsDocument(doc).object.size == pytest.approx(0.05)
    # given units print nothing
    assert main([*args[:-1], "--units", "mm", "--quiet"]) == 0
    assert "read as" not in capsys.readouterr().err


def test_a_document_with_a_bad_units_record_is_refused(tmp_path):
    path = _write(tmp_path, (0.02, 0.03, 0.05), "mm", "stl")
    out = tmp_path / "g.json"
    assert main(["plan", path, "--samples", "2", "-o", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    from cagegrasp.planner.document import GraspsDocument

    bad = json.loads(json.dumps(doc))
    bad["object"]["units"]["unit"] = "furlong"
    with pytest.raises(InputError, match=r"object\.units\.unit: one of m, cm, mm, in"):
        GraspsDocument(bad)
    gone = json.loads(json.dumps(doc))
    gone["object"]["units"] = None
    with pytest.raises(InputError, match="must say its units"):
        GraspsDocument(gone)


def test_a_unit_reading_round_trips():
    r = UnitReading("in", "hand", "why", (1.0, 2.0, 3.0))
    assert UnitReading.from_dict(r.to_dict()) == r
    assert os.sep not in r.message()
