"""Limits on every stage (issue 27, item 6): each checked before the expensive work, each a
one-line answer."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest

from cagegrasp import fileio
from cagegrasp.errors import InputError
from cagegrasp.planner.cli import main


# -- outputs: a named pipe ------------------------------------------------------------------
def test_a_named_pipe_without_a_reader_is_refused_in_time(tmp_path, monkeypatch):
    """``plan -o FIFO`` with no reader hung after all its work (issue 27, item 6)."""
    monkeypatch.setattr(fileio, "FIFO_WAIT_S", 0.3)
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="named pipe that no process opened for reading"):
        fileio.write_text(str(fifo), "{}\n")


def test_a_named_pipe_whose_reader_stops_is_refused_in_time(tmp_path, monkeypatch):
    monkeypatch.setattr(fileio, "FIFO_WAIT_S", 0.3)
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # a reader that never reads
    try:
        with pytest.raises(InputError, match=r"reader took nothing for 0\.3 s"):
            fileio.write_bytes(str(fifo), b"x" * (1 << 22))  # more than the pipe buffer
    finally:
        os.close(fd)


def test_a_named_pipe_with_a_reader_gets_everything(tmp_path):
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    data = os.urandom(1 << 20)
    got = []

    def read():
        with open(fifo, "rb") as fh:
            got.append(fh.read())

    reader = threading.Thread(target=read)
    reader.start()
    fileio.write_bytes(str(fifo), data)
    reader.join(10)
    assert got == [data]
    assert fifo.is_fifo()  # written through, not replaced by a file


# -- bench: a scheduler that says nothing ----------------------------------------------------
@pytest.fixture
def silent_port():
    """A port that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    accepted = []

    def accept():
        while True:
            try:
                accepted.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield server.getsockname()[1]
    server.close()
    for c in accepted:
        c.close()


def test_a_scheduler_that_says_nothing_is_refused_in_time(
    tmp_path, monkeypatch, capsys, silent_port
):
    """Only the connect had a timeout: a port that accepts and says nothing hung ``bench``
    (issue 27, item 6)."""
    pytest.importorskip("distributed")
    from cagegrasp.planner.bench import run

    monkeypatch.setattr(run, "CONNECT_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    rc = main(
        [
            "bench",
            "builtin",
            "--out",
            str(tmp_path / "r"),
            "--quiet",
            "--scheduler",
            f"tcp://127.0.0.1:{silent_port}",
        ]
    )
    assert rc == 2
    assert time.monotonic() - t0 < 30
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "accepted the connection but did not answer as a Dask scheduler within 1 s" in err


# -- processes -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv", [["plan", "--jobs", "1000"], ["bench", "builtin", "--out", "r", "--workers", "500"]]
)
def test_more_processes_than_the_machine_runs_are_refused(argv, capsys, tmp_path, monkeypatch):
    """``--jobs`` was not capped by the CPU count (issue 27, item 6)."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "processes this machine runs at once" in err
    assert not (tmp_path / "r").exists()


def test_the_pool_refuses_too_many_processes():
    from cagegrasp.planner.workers import OrderedPool, max_jobs

    with pytest.raises(InputError, match="processes this machine runs at once"):
        OrderedPool(abs, max_jobs() + 1)


# -- suites ----------------------------------------------------------------------------------
def _suite(tmp_path, body: str):
    path = tmp_path / "s.toml"
    path.write_text(body)
    return str(path)


def test_a_suite_of_a_million_tasks_is_refused_before_expanding(tmp_path, capsys):
    """A suite of 10^6 tasks took 54 s and 530 MB to load, then a 372 MB suite.json
    (issue 27, item 6): the count is checked before any task is made."""
    seeds = ", ".join(str(i) for i in range(1000))
    names = ", ".join(['"box"'] * 1000)
    path = _suite(
        tmp_path,
        f'seeds = [{seeds}]\n[[objects]]\nnames = [{names}]\n[[hands]]\nnames = ["parallel"]\n',
    )
    t0 = time.monotonic()
    assert main(["bench", path, "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "1000 objects x 1 hands x 1000 seeds = 1000000 tasks, more than 10000" in err
    assert not (tmp_path / "r").exists()


def test_a_suite_file_too_large_or_not_a_file_is_refused_before_reading(tmp_path):
    from cagegrasp.planner.bench.suite import load_suite

    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    with pytest.raises(InputError, match="1048579 bytes, more than the 1048576 a suite may have"):
        load_suite(str(big))
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"pipe\.toml: is a named pipe, not a regular file"):
        load_suite(str(fifo))  # opening it would block


def test_a_glob_of_too_many_files_is_refused(tmp_path, monkeypatch):
    from cagegrasp.planner.bench import suite

    monkeypatch.setattr(suite, "MAX_GLOB_FILES", 3)
    for i in range(5):
        (tmp_path / f"m{i}.stl").write_text("solid x\nendsolid x\n")
    path = _suite(tmp_path, '[[objects]]\nglob = "*.stl"\n[[hands]]\nnames = ["parallel"]\n')
    with pytest.raises(InputError, match=r"glob '\*\.stl' matches more than 3 files"):
        suite.load_suite(path)


def test_each_object_file_is_hashed_once(tmp_path, monkeypatch):
    from cagegrasp.planner.bench import suite

    (tmp_path / "m.stl").write_text("solid x\nendsolid x\n")
    calls = []
    real = suite.file_sha256
    monkeypatch.setattr(suite, "file_sha256", lambda p: calls.append(p) or real(p))
    path = _suite(
        tmp_path,
        'seeds = [0, 1, 2]\n[[objects]]\npath = "m.stl"\n'
        '[[hands]]\nnames = ["parallel", "three"]\n',
    )
    assert len(suite.load_suite(path).tasks) == 6
    assert calls == [str(tmp_path / "m.stl")]


# -- mesh files: counted before loading ------------------------------------------------------
def _export_all(tmp_path, mesh):
    paths = []
    for name, kw in [
        ("m.stl", {}),
        ("ascii.stl", {"file_type": "stl_ascii"}),
        ("m.ply", {}),
        ("ascii.ply", {"encoding": "ascii"}),
        ("m.off", {}),
        ("m.obj", {}),
        ("m.glb", {}),
        ("m.gltf", {}),
    ]:
        path = tmp_path / name
        if name == "m.gltf":
            for fname, data in mesh.export(file_type="gltf").items():
                (tmp_path / fname).write_bytes(data)
            path = tmp_path / "model.gltf"
        else:
            data = mesh.export(file_type=kw.pop("file_type", name.rsplit(".", 1)[1]), **kw)
            path.write_bytes(data if isinstance(data, bytes) else data.encode())
        paths.append(path)
    return paths


@pytest.mark.parametrize("shape", ["box", "torus"])
def test_face_counts_before_loading_are_what_trimesh_builds(tmp_path, shape):
    trimesh = pytest.importorskip("trimesh")
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.preflight import count_faces

    mesh = builtin_object(shape).mesh
    for path in _export_all(tmp_path, mesh):
        loaded = trimesh.load(str(path), force="mesh", process=False)
        assert count_faces(str(path)) == len(loaded.faces) == len(mesh.faces), path.name


def test_an_obj_polygon_counts_as_its_triangles(tmp_path):
    from cagegrasp.objects.preflight import count_faces

    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\n  f 1 2 5\n")
    assert count_faces(str(path)) == 3


def _instanced_gltf(path, depth: int, fanout: int):
    """One triangle placed fanout**depth times by a chain of nodes (each places the next
    ``fanout`` times): a file of a few hundred bytes."""
    import base64
    import json

    import numpy as np

    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32).tobytes()
    nodes = [{"children": [i + 1] * fanout} for i in range(depth)] + [{"mesh": 0}]
    gltf = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            }
        ],
        "bufferViews": [{"buffer": 0, "byteLength": len(tri)}],
        "buffers": [
            {
                "byteLength": len(tri),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(tri).decode(),
            }
        ],
    }
    path.write_text(json.dumps(gltf))


def test_an_instanced_gltf_is_refused_before_it_is_built(tmp_path, capsys):
    """A 1.5 MB glTF of instanced meshes took 4.3 GB before --max-faces refused it
    (issue 27, item 6): its faces are counted from the JSON."""
    path = tmp_path / "bomb.gltf"
    _instanced_gltf(path, depth=18, fanout=2)  # 2**18 triangles from 19 nodes
    assert path.stat().st_size < 2000
    t0 = time.monotonic()
    assert main(["plan", str(path), "--quiet", "-o", str(tmp_path / "g.json")]) == 2
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "262144 faces (counted before loading), more than --max-faces 200000" in err


def test_gltf_scene_graphs_beyond_the_limits_are_refused(tmp_path):
    from cagegrasp.objects.preflight import check_mesh_file

    deep = tmp_path / "deep.gltf"
    _instanced_gltf(deep, depth=100, fanout=1)
    with pytest.raises(InputError, match="nested more than 64 deep"):
        check_mesh_file(str(deep), None)
    wide = tmp_path / "wide.gltf"
    _instanced_gltf(wide, depth=30, fanout=3)  # 3**30 placements of 31 nodes
    with pytest.raises(InputError, match="places nodes over 1000000 times"):
        check_mesh_file(str(wide), None)
    many = tmp_path / "many.gltf"
    many.write_text('{"asset": {"version": "2.0"}, "nodes": [' + ", ".join(["{}"] * 10001) + "]}")
    with pytest.raises(InputError, match="10001 nodes in its scene graph, more than 10000"):
        check_mesh_file(str(many), None)
    loop = tmp_path / "loop.gltf"
    loop.write_text('{"scenes": [{"nodes": [0]}], "nodes": [{"children": [1]}, {"children": [0]}]}')
    with pytest.raises(InputError, match="places node 0 inside itself"):
        check_mesh_file(str(loop), None)


def test_a_binary_stl_header_is_read_for_its_count(tmp_path):
    import struct

    from cagegrasp.objects.preflight import check_mesh_file

    path = tmp_path / "big.stl"
    n = 300_000
    with open(path, "wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", n))
        fh.truncate(84 + 50 * n)  # sparse: 15 MB of zeros that are never read
    with pytest.raises(InputError, match="300000 faces"):
        check_mesh_file(str(path), 200_000)


# -- mesh intake: a time limit ---------------------------------------------------------------
def test_mesh_intake_honours_its_time_limit(tmp_path, capsys):
    """Intake ignored every limit: a file of thousands of bodies took over 150 s
    (issue 27, item 6).  This one (4000 boxes) takes over 40 s to take apart (1500 took 16 s
    on a quiet machine): a bound of 20 s for a 1 s limit is generous on a loaded machine and
    still far from the work done without the limit."""
    trimesh = pytest.importorskip("trimesh")
    import numpy as np

    rng = np.random.default_rng(0)
    box = trimesh.creation.box(extents=[0.01, 0.01, 0.01])
    n = 4000
    offsets = rng.uniform(-0.1, 0.1, (n, 1, 3))
    vertices = (box.vertices[None] + offsets).reshape(-1, 3)
    faces = (box.faces[None] + len(box.vertices) * np.arange(n)[:, None, None]).reshape(-1, 3)
    path = tmp_path / "many.obj"
    trimesh.Trimesh(vertices, faces, process=False).export(str(path))
    t0 = time.monotonic()
    rc = main(["plan", str(path), "--quiet", "--intake-time", "1", "-o", str(tmp_path / "g.json")])
    assert rc == 2
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "ran past its limit of 1 s (--intake-time" in err


def test_a_time_limit_swallowed_by_a_library_is_raised_at_the_end():
    from cagegrasp.alarms import TimeLimitError, time_limit

    t0 = time.monotonic()
    with pytest.raises(TimeLimitError, match="too slow"), time_limit(0.2, "too slow"):
        try:
            time.sleep(60)  # what the limit cuts short (a bound far below it: a loaded machine)
        except BaseException:  # what trimesh's optional imports do
            pass
    assert time.monotonic() - t0 < 30


def test_an_outer_alarm_is_kept_and_restored():
    import signal

    from cagegrasp.alarms import TimeLimitError, time_limit

    with pytest.raises(TimeLimitError, match="outer"), time_limit(0.6, "outer"):
        with time_limit(60.0, "inner"):  # the outer limit is shorter: it stays in charge
            time.sleep(0.1)
        time.sleep(60)
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    with time_limit(60.0, "outer"):
        with time_limit(0.1, "inner"):
            pass
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        # the outer alarm goes on with what it had left (not the inner 0.1 s, not a new 60 s:
        # the margin is for a loaded machine)
        assert 30.0 < left < 60.0
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


# -- validate: a time limit ------------------------------------------------------------------
def test_validate_honours_its_time_limit(capsys):
    """``validate`` with thousands of directions had no time limit (issue 27, item 6)."""
    pytest.importorskip("mujoco")
    t0 = time.monotonic()
    rc = main(
        ["validate", "paper:fig1a", "--directions", "uniform:2000", "--time-limit", "1", "--quiet"]
    )
    assert rc == 2
    assert time.monotonic() - t0 < 30  # the 2000 directions take over 40 s
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "validate ran past its limit of 1 s (--time-limit)" in err


# -- URDF hands: sizes before pinocchio ------------------------------------------------------
HANDS = os.path.join(os.path.dirname(__file__), "data", "hands")


def _jaw_copy(tmp_path, urdf_text: str) -> str:
    """The prismatic jaw's description beside a changed URDF."""
    import shutil

    shutil.copy(os.path.join(HANDS, "prismatic_jaw.hand.json"), tmp_path / "jaw.hand.json")
    text = (tmp_path / "jaw.hand.json").read_text().replace("prismatic_jaw.urdf", "jaw.urdf")
    (tmp_path / "jaw.hand.json").write_text(text)
    (tmp_path / "jaw.urdf").write_text(urdf_text)
    return str(tmp_path / "jaw.hand.json")


def _plan_with(hand: str, tmp_path, capsys) -> str:
    t0 = time.monotonic()
    assert (
        main(
            [
                "plan",
                "box",
                "--hand",
                hand,
                "--samples",
                "2",
                "--quiet",
                "-o",
                str(tmp_path / "g.json"),
            ]
        )
        == 2
    )
    assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    return err


def test_a_urdf_of_thousands_of_links_is_refused_before_pinocchio(tmp_path, capsys):
    pytest.importorskip("pinocchio")
    with open(os.path.join(HANDS, "prismatic_jaw.urdf")) as fh:
        base = fh.read()
    extra = "".join(
        f'<link name="x{i}"/><joint name="jx{i}" type="fixed"><parent link="palm"/>'
        f'<child link="x{i}"/></joint>'
        for i in range(3000)
    )
    hand = _jaw_copy(tmp_path, base.replace("</robot>", extra + "</robot>"))
    err = _plan_with(hand, tmp_path, capsys)
    assert "3003 links and 3002 joints, more than the 256 and 256 a hand may have" in err


def test_a_link_mesh_of_millions_of_faces_is_refused_before_pinocchio(tmp_path, capsys):
    import struct

    pytest.importorskip("pinocchio")
    big = tmp_path / "pad.stl"
    n = 2_000_000
    with open(big, "wb") as fh:  # sparse: 100 MB of zeros never read
        fh.write(b"\0" * 80 + struct.pack("<I", n))
        fh.truncate(84 + 50 * n)
    with open(os.path.join(HANDS, "prismatic_jaw.urdf")) as fh:
        base = fh.read()
    text = base.replace(
        '<geometry><box size="0.02 0.012 0.026"/></geometry>',
        '<geometry><mesh filename="pad.stl"/></geometry>',
        1,
    )
    err = _plan_with(_jaw_copy(tmp_path, text), tmp_path, capsys)
    assert "collision mesh" in err and "2000000 faces (counted before loading)" in err


def test_the_robots_collision_meshes_are_found_and_counted():
    """The preflight resolves a URDF's meshes as pinocchio does (else it checks nothing)."""
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        pytest.skip("the 'robots' extra (example-robot-data)")
    from cagegrasp.objects.urdf_hand import urdf_hand_preset
    from cagegrasp.objects.urdf_kinematics import kinematic_hand, urdf_mesh_files

    share = str(dist.locate_file("cmeel.prefix/share"))  # where package:// URIs point

    for name in ("allegro", "panda"):
        hand = urdf_hand_preset(name)
        kin = kinematic_hand(hand)
        urdf = hand.urdf_path
        dirs = [*hand.package_dirs, share, os.path.dirname(urdf)]
        found = {os.path.abspath(p) for _, p in urdf_mesh_files(urdf, dirs, collision_only=True)}
        assert found == set(kin.files[1:]), name  # the Allegro's collisions are primitives
    assert found  # the Panda's are meshes


def test_a_time_limit_raised_in_a_callback_rings_again():
    """The alarm landed in a weakref callback, where Python prints and swallows what is
    raised: intake ran on for 13 s past a 1 s limit (issue 27, item 6; a CI run)."""
    import weakref

    from cagegrasp.alarms import TimeLimitError, time_limit

    class Thing:
        pass

    t0 = time.monotonic()
    with pytest.raises(TimeLimitError, match="too slow"), time_limit(0.2, "too slow"):
        weakref.ref(Thing(), lambda r: time.sleep(0.4))  # the limit passes in there
        while time.monotonic() - t0 < 60:
            time.sleep(0.01)
    assert time.monotonic() - t0 < 30  # rang again within the loop, far before its end


def test_an_error_after_the_limit_is_the_limits():
    from cagegrasp.alarms import TimeLimitError, time_limit

    with pytest.raises(TimeLimitError, match="too slow"), time_limit(0.1, "too slow"):
        try:
            time.sleep(5)
        except BaseException:
            pass
        raise ValueError("a failure on the way out")
