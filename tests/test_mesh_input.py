"""Bad mesh input: a one-line error and exit code 2 for every class of problem."""

import pytest
import trimesh

from cagegrasp.objects.meshes import Intake, MeshError, load_mesh
from cagegrasp.planner.cli import main


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _cube_obj(size=1.0, nan=False):
    v = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    lines = [f"v {x * size} {y * size} {z * size}" for x, y, z in v]
    if nan:
        lines[6] = "v nan 1 1"
    return "\n".join(lines) + "\n" + FACES


FACES = """f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8
f 3 8 7\nf 4 1 5\nf 4 5 8
"""
CUBE_OBJ = _cube_obj()


def _bad_files(tmp_path):
    files = {}
    files["empty"] = (_write(tmp_path, "empty.stl", ""), "empty file")
    files["garbage"] = (
        _write(tmp_path, "garbage.stl", "solid x\nthis is not stl\n" * 3),
        "malformed STL file: ASCII STL",
    )
    files["nan"] = (
        _write(tmp_path, "nan.obj", _cube_obj(nan=True)),
        "NaN or infinite",
    )
    files["open"] = (
        _write(tmp_path, "open.obj", CUBE_OBJ.rsplit("f 4 1 5", 1)[0]),
        "not a closed solid: 4 open edges in 1 holes",
    )
    files["winding"] = (
        _write(tmp_path, "winding.obj", CUBE_OBJ.replace("f 1 3 2", "f 1 2 3")),
        "inconsistent face winding (try --repair, or --remesh)",
    )
    flat = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n"
    files["flat"] = (
        _write(tmp_path, "flat.obj", flat),
        "zero volume: a surface that bounds no solid (--remesh",
    )
    files["scale"] = (_write(tmp_path, "huge.obj", _cube_obj(500.0)), "absurd size")
    files["format"] = (_write(tmp_path, "mesh.xyz3", "1 2 3"), "unsupported format")
    return files


@pytest.mark.parametrize(
    "kind", ["empty", "garbage", "nan", "open", "winding", "flat", "scale", "format"]
)
def test_bad_mesh_cli(tmp_path, capsys, kind):
    path, message = _bad_files(tmp_path)[kind]
    assert main(["plan", path, "--units", "m", "--samples", "3", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cagegrasp: error: ")
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err
    assert message and message in err


_FACET = b"facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 1 0\n"
_FACET += b" endloop\nendfacet\n"


def _binary_stl(count: int, triangles: int, header: bytes = b"") -> bytes:
    """A binary STL whose header says ``count`` triangles and which holds ``triangles``."""
    import struct

    return header.ljust(80, b"\0") + struct.pack("<I", count) + b"\1" * 50 * triangles


MALFORMED_STL = [
    pytest.param(b"solid x\ngarbage here\n", "(it starts with 'solid') without one", id="ascii"),
    pytest.param(b"solid\nendsolid\n", "(it starts with 'solid') without one", id="ascii-empty"),
    pytest.param(
        b"solid x\n" + _FACET.replace(b" vertex 0 1 0\n", b" vertex 0 1\n") + b"endsolid x\n",
        "cut or garbled: incorrect number of vertices",
        id="ascii-cut-vertex",
    ),
    pytest.param(  # not UTF-8: decoded (or not) before it is found to hold nothing
        "solid caf\u00e9 \u00e8\n".encode("latin-1") * 20, "ASCII STL", id="ascii-latin1"
    ),
    pytest.param(bytes(range(256)) * 2, "has 512 bytes, and not ASCII STL", id="random-bytes"),
    pytest.param(
        _binary_stl(1000, 1),
        "header says 1000 triangles (50084 bytes), the file has 134 bytes",
        id="binary-count-too-big",
    ),
    pytest.param(
        _binary_stl(1, 0) + b"\0" * 40,
        "header says 1 triangle (134 bytes), the file has 124",
        id="binary-cut",
    ),
    pytest.param(
        _binary_stl(3, 1, b"solid binary"), "header says 3 triangles (234 bytes)", id="binary-solid"
    ),
    pytest.param(b"\x00\x01", "2 bytes, shorter than a binary STL's 84-byte", id="2-bytes"),
]


@pytest.mark.parametrize("charset", [True, False], ids=["charset_normalizer", "without"])
@pytest.mark.parametrize(("data", "message"), MALFORMED_STL)
def test_a_malformed_stl_says_so(tmp_path, capsys, monkeypatch, data, message, charset):
    """One line naming what is wrong, never the class of an exception inside trimesh (it
    wanted charset_normalizer for text that is not UTF-8: "(ModuleNotFoundError)")."""
    import sys

    if not charset:  # an install without it still says what is wrong with the file
        monkeypatch.setitem(sys.modules, "charset_normalizer", None)
    path = tmp_path / "part.stl"
    path.write_bytes(data)
    assert main(["plan", str(path), "--samples", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"cagegrasp: error: {path}: malformed STL file: "), err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert "Error)" not in err


def test_an_ascii_stl_in_latin1_is_read(tmp_path):
    """Text that is not UTF-8 is decoded (charset-normalizer, a dependency), not refused."""
    text = trimesh.exchange.stl.export_stl_ascii(trimesh.creation.box((0.05, 0.04, 0.03)))
    path = tmp_path / "part.stl"
    path.write_bytes(text.replace("solid", "solid caf\u00e9", 1).encode("latin-1"))
    assert len(load_mesh(str(path), Intake(units="m")).mesh.faces) == 12


def test_missing_file_and_unknown_builtin(capsys):
    assert main(["plan", "/nonexistent/part.stl", "--quiet"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["plan", "teapot", "--quiet"]) == 2
    assert "unknown object 'teapot'" in capsys.readouterr().err


def test_units_make_a_mm_part_valid(tmp_path):
    path = _write(tmp_path, "part.obj", _cube_obj(500.0))  # a 500 mm cube
    with pytest.raises(MeshError, match="absurd size"):
        load_mesh(path, Intake(units="m"))  # 500 m across: the units must be wrong
    obj = load_mesh(path, Intake(units="mm", mass=0.2))
    assert obj.size == pytest.approx(0.5)
    assert obj.mass == pytest.approx(0.2)


def test_repair_fixes_winding(tmp_path):
    path = _write(tmp_path, "winding.obj", CUBE_OBJ.replace("f 1 3 2", "f 1 2 3"))
    with pytest.raises(MeshError, match="winding"):
        load_mesh(path)
    obj = load_mesh(path, Intake(repair=True))
    assert obj.mesh.is_watertight and obj.notes


def test_formats_round_trip(tmp_path):
    mesh = trimesh.creation.box((0.1, 0.05, 0.02))
    for ext in ("stl", "ply", "off", "glb", "obj"):
        p = tmp_path / f"box.{ext}"
        mesh.export(p)
        obj = load_mesh(str(p), Intake(density=1000))
        assert obj.mass == pytest.approx(0.1, rel=1e-6)
        assert len(obj.sha256) == 64
