"""Defects of a red-team pass (one test each): destructive writes, lost work, tracebacks
instead of one-line errors, missing limits, silent wrong answers."""

import copy
import io
import json
import os
import stat
import subprocess
import sys
import time

import numpy as np
import pytest
from test_spec import GOOD, GOOD_3D

from cagegrasp.errors import SolverError
from cagegrasp.planner.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "square_fig1a.json")
CASE = os.path.join(ROOT, "benchmarks", "cases", "square_fig1b.grasps.json")


def _one_line_error(err: str, *parts: str) -> None:
    assert err.startswith("cagegrasp: error: "), err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    for p in parts:
        assert p in err, err


def _run(*args, stdin=None, cwd=None, stdout=subprocess.PIPE):
    return subprocess.run(
        [sys.executable, "-m", "cagegrasp", *args],
        input=stdin,
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
    )


# -- 1. writes ---------------------------------------------------------------------------------
PLAN = ["plan", "box", "--samples", "4", "--quiet"]


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="needs /dev/null")
def test_output_to_a_device_writes_through():
    before = os.stat("/dev/null")
    assert main([*PLAN, "-o", "/dev/null"]) == 0
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_output_to_dev_stdout_goes_to_the_pipe():
    proc = _run(*PLAN, "-o", "/dev/stdout")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["schema"] == "cagegrasp.grasps/4"
    assert os.path.islink("/dev/stdout") or not os.path.isfile("/dev/stdout")


def test_output_through_a_link_keeps_the_link_and_the_mode(tmp_path):
    target = tmp_path / "target.json"
    target.write_text("{}")
    os.chmod(target, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert main([*PLAN, "-o", str(link)]) == 0
    assert link.is_symlink()
    assert json.loads(target.read_text())["schema"] == "cagegrasp.grasps/4"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: str(d), "is a directory"),
        (lambda d: "", "empty path"),
        (lambda d: str(d / "missing" / "g.json"), "no such directory"),
        (lambda d: _read_only(d / "ro.json"), "read-only"),
        (lambda d: _broken_link(d), "broken symbolic link"),
    ],
)
def test_refused_output_paths(tmp_path, capsys, make, message):
    path = make(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([*PLAN, "-o", path]) == 2
    _one_line_error(capsys.readouterr().err, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def _read_only(path):
    path.write_text("{}")
    os.chmod(path, 0o444)
    return str(path)


def _broken_link(d):
    link = d / "dangling.json"
    link.symlink_to(d / "nowhere.json")
    return str(link)


def test_show_never_overwrites_its_input(tmp_path, capsys):
    doc = tmp_path / "g.json"
    assert main([*PLAN, "-o", str(doc)]) == 0
    data = doc.read_bytes()
    assert main(["show", str(doc), "--html", str(doc)]) == 2
    _one_line_error(capsys.readouterr().err, "must end in .html")
    weird = tmp_path / "grasps.png"  # a document named like its default picture
    weird.write_bytes(data)
    assert main(["show", str(weird)]) == 2
    _one_line_error(capsys.readouterr().err, "would overwrite the input")
    assert weird.read_bytes() == data and doc.read_bytes() == data
    assert main(["show", str(doc), "--png", str(tmp_path / "no" / "x.png")]) == 2
    _one_line_error(capsys.readouterr().err, "no such directory")
    assert main(["show", str(doc), "--png", str(tmp_path / "x.jpg")]) == 2
    _one_line_error(capsys.readouterr().err, "must end in .png")


def test_plan_refuses_to_overwrite_its_mesh(tmp_path, capsys):
    from test_mesh_input import _cube_obj

    mesh = tmp_path / "cube.obj"
    mesh.write_text(_cube_obj(0.05))
    assert main(["plan", str(mesh), "--quiet", "-o", str(mesh)]) == 2
    _one_line_error(capsys.readouterr().err, "would overwrite the input")
    assert mesh.read_text() == _cube_obj(0.05)


# -- 4. truncated output -------------------------------------------------------------------------
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_disk_is_exit_1():
    with open("/dev/full", "w") as full:
        proc = _run("evaluate", EXAMPLE, "--json", stdout=full)  # JSON onto a full device
    assert proc.returncode == 1
    _one_line_error(proc.stderr, "cannot write to standard output", "No space left")
    proc = _run(*PLAN, "-o", "/dev/full")
    assert proc.returncode == 1
    _one_line_error(proc.stderr, "-o /dev/full: cannot write", "No space left")


# -- 5. limits -----------------------------------------------------------------------------------
def _many_contacts_3d(count):
    rng = np.random.default_rng(0)
    fingers = []
    for _ in range(count):
        n = rng.standard_normal(3)
        n /= np.linalg.norm(n)
        fingers.append(
            {"joint": n.tolist(), "contacts": [{"position": (-n).tolist(), "normal": n.tolist()}]}
        )
    spec = copy.deepcopy(GOOD_3D)
    spec["fingers"] = fingers
    spec["tau_max"] = 20.0
    return spec


def test_a_long_evaluation_stops_at_its_time_limit(tmp_path):
    """The paper's 3D T (8 contacts) over 3,000 directions (about 0.2 s in the compiled core)
    against a 0.01 s budget (counted from the start of its run, after its spec is read)."""
    from cagegrasp.planner.paper import t_case_3d
    from cagegrasp.quality.spec import grasp_to_spec

    p = tmp_path / "t3d.json"
    p.write_text(json.dumps(grasp_to_spec(t_case_3d(True).grasp, "uniform:3000:1")))
    t0 = time.monotonic()
    proc = _run("evaluate", str(p), EXAMPLE, "--json", "--time-limit", "0.01")
    assert time.monotonic() - t0 < 30
    assert proc.returncode == 1
    lines = [json.loads(x) for x in proc.stdout.splitlines()]
    assert "time limit of 0.01 s" in lines[0]["error"] and "--time-limit" in lines[0]["error"]
    assert len(lines) == 2 and lines[1]["spec"] == EXAMPLE  # the next spec still gets its line
    assert "time limit" in proc.stderr.splitlines()[0]


def test_the_deadline_stops_a_search(monkeypatch):
    """With a clock that jumps past the budget, the fast path gives up with a SolverError that
    names the option; within the budget it answers."""
    from cagegrasp.planner.paper import t_case_3d
    from cagegrasp.quality import limits, robustness

    grasp = t_case_3d(True).grasp
    assert robustness(grasp, time_limit_s=1000).holds
    clock = iter(np.arange(0.0, 1e6, 10.0))  # ten seconds per look at the clock
    monkeypatch.setattr(limits.time, "monotonic", lambda: float(next(clock)))
    with pytest.raises(SolverError, match=r"time limit of 30 s per grasp.*--time-limit"):
        robustness(grasp, time_limit_s=30)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "box", "--samples", "10000000"], "more than 100000"),
        (["plan", "box", "--max-faces", "10"], "more than --max-faces 10"),
        (["show", CASE, "--top", "1467"], "at most 12"),
        (["escape", CASE, "--time", "1e9"], "--time must be > 0 and <= 3600"),
        (["escape", CASE, "--runs", "100000"], "--runs must be an integer 1-1000"),
    ],
)
def test_limits_are_one_line_errors(tmp_path, capsys, args, message):
    if "--max-faces" in args:
        from test_mesh_input import _cube_obj

        mesh = tmp_path / "cube.obj"
        mesh.write_text(_cube_obj(0.05))
        args = ["plan", str(mesh), "--max-faces", "10"]
    assert main([*args, "--quiet"] if args[0] == "plan" else args) == 2
    _one_line_error(capsys.readouterr().err, message)


def test_cone_edges_and_contacts_are_capped():
    from cagegrasp import SpecError
    from cagegrasp.quality.spec import parse_spec

    spec = copy.deepcopy(GOOD_3D)
    spec["cone_edges"] = 100000
    with pytest.raises(SpecError, match="cone_edges 100000 is above the limit of 64"):
        parse_spec(spec)
    with pytest.raises(SpecError, match="65 contacts is above the limit of 64"):
        parse_spec(_many_contacts_3d(65))


# -- 6. lost work --------------------------------------------------------------------------------
def test_a_failing_candidate_does_not_lose_the_plan(monkeypatch):
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import hand_preset
    from cagegrasp.planner import planning as plan_module

    real = plan_module.measure
    calls = {"n": 0}

    def flaky(grasp, directions, time_limit_s=None):
        calls["n"] += 1
        if calls["n"] == 2:
            raise SolverError("numerical trouble (injected)")
        return real(grasp, directions, time_limit_s=time_limit_s)

    monkeypatch.setattr(plan_module, "measure", flaky)
    res = plan_module.plan(builtin_object("box"), hand_preset("three"), samples=6, top=6)
    assert res.failed == 1 and len(res.grasps) == 6
    last = res.grasps[-1]
    assert last.status == "failed" and "injected" in last.error
    doc = res.document()
    entry = doc["grasps"][-1]
    assert entry["status"] == "failed" and entry["min"] is None and doc["failed"] == 1
    assert all(g["status"] != "failed" for g in doc["grasps"][:-1])


# -- 7. tracebacks -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"\xff\xfe{}", "not UTF-8 text"),
        (b"[" * 100000 + b"]" * 100000, "nested too deeply"),
        (json.dumps(dict(GOOD, mass=10**400)).encode(), "mass: number out of range"),
        (json.dumps(dict(GOOD, dimension=2.0)).encode(), "dimension: must be 2 or 3"),
        (json.dumps(dict(GOOD, directions="uniform:5:-1")).encode(), "seed must be an integer"),
        (json.dumps(dict(GOOD, directions="uniform:100000000000")).encode(), "count must be"),
        (json.dumps(dict(GOOD, directions=[[True, 0, 0]])).encode(), "true/false"),
    ],
)
def test_bad_spec_files_are_one_line_errors(tmp_path, capsys, content, message):
    p = tmp_path / "spec.json"
    p.write_bytes(content)
    assert main(["evaluate", str(p)]) == 2
    _one_line_error(capsys.readouterr().err, message)


def test_closed_stdin_is_a_one_line_error():
    proc = subprocess.run(
        [sys.executable, "-m", "cagegrasp", "evaluate", "-"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0 and proc.stdout == ""  # empty input: nothing to do
    proc = subprocess.run(
        f"{sys.executable} -m cagegrasp evaluate - <&-",
        shell=True,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    _one_line_error(proc.stderr, "standard input is closed")


def test_non_utf8_on_stdin(monkeypatch, capsys):
    class Stdin(io.TextIOWrapper):
        pass

    raw = io.BytesIO(b"\xff\n" + json.dumps(GOOD).encode() + b"\n")
    monkeypatch.setattr(sys, "stdin", Stdin(raw, encoding="utf-8"))
    assert main(["evaluate", "-", "--json"]) == 2
    cap = capsys.readouterr()
    lines = [json.loads(x) for x in cap.out.splitlines()]
    assert "not UTF-8" in lines[0]["error"] and lines[1]["holds"]


@pytest.mark.parametrize(
    ("hand", "message"),
    [
        ({"preset": ["three"]}, "preset must be a preset's name"),
        ({"preset": "three", "fingers": True}, "fingers must be an integer"),
        ({"preset": "three", "tip_radius": True}, "tip_radius must be a length"),
        ({"preset": "three", "tau_max": True}, "tau_max must be a number"),
        ({"name": "x", "kind": "spread"}, "missing key 'fingers'"),
        ([1, 2], "expected a JSON object"),
    ],
)
def test_bad_hand_files_are_one_line_errors(tmp_path, capsys, hand, message):
    p = tmp_path / "hand.json"
    p.write_text(json.dumps(hand))
    assert main(["plan", "box", "--hand", str(p), "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, message)


# -- 9. silent wrong answers ---------------------------------------------------------------------
def test_huge_vector_components_keep_their_direction(tmp_path):
    from cagegrasp.quality import robustness
    from cagegrasp.quality.spec import parse_spec

    scaled = copy.deepcopy(GOOD)
    for f in scaled["fingers"]:
        f["joint"] = [1e200 * x for x in f["joint"]]
        for c in f["contacts"]:
            c["normal"] = [1e200 * x for x in c["normal"]]
    a = robustness(parse_spec(GOOD).grasp)
    b = robustness(parse_spec(scaled).grasp)
    assert b.min == pytest.approx(a.min, rel=1e-12) and a.min == pytest.approx(24.23, abs=0.01)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (dict(mass=1e-50), "mass 1e-50 is outside the accepted range"),
        (dict(inertia=1e50), "radius of gyration"),
        (dict(friction=1e308), "friction 1e+308 is outside"),
        (dict(known_wrench=[0, -1e300, 0]), "known_wrench"),
    ],
)
def test_absurd_magnitudes_are_refused(tmp_path, capsys, edit, message):
    p = tmp_path / "spec.json"
    p.write_text(json.dumps(dict(GOOD, **edit)))
    assert main(["evaluate", str(p)]) == 2
    _one_line_error(capsys.readouterr().err, message)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "box", "--compliance", "nan"], "expected a finite number"),
        (["plan", "box", "--pose", "99"], "the object has 6 stable poses"),
        (["plan", "box", "--gravity", "1,0,0"], "with a table, gravity points into it"),
        (["plan", "box", "--tip-radius", "0.01"], "applies to free fingertips"),
        (["plan", "box", "--hand", "three", "--compliance", "0.002"], "applies to the gripper"),
        (["plan", "box", "--scale", "2"], "apply to mesh files"),
        (["plan", "box", "--units", "mm"], "apply to mesh files"),
        (["plan", "box", "--mu", "1e308"], "--mu 1e+308 is outside"),
    ],
)
def test_ignored_or_absurd_options_are_refused(capsys, args, message):
    assert main([*args, "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, message)


def test_a_document_with_nan_gravity_is_refused(tmp_path, capsys):
    doc = json.loads(open(CASE).read())
    doc["gravity_m_s2"] = [0.0, float("nan")]
    p = tmp_path / "nan.json"
    p.write_text(json.dumps(doc))  # Python writes NaN, a reader must refuse it
    assert main(["escape", str(p), "--runs", "1"]) == 2
    _one_line_error(capsys.readouterr().err, "gravity_m_s2[1]: not finite")


# -- outputs onto inputs, read through a hand or a document (issue 27, item 2) --------------------
@pytest.fixture
def hand_folder(tmp_path):
    import shutil

    from test_units import _write

    here = os.path.join(os.path.dirname(__file__), "data", "hands")
    for name in ("prismatic_jaw.urdf", "prismatic_jaw.hand.json"):
        shutil.copy(os.path.join(here, name), tmp_path / name)
    mesh = _write(tmp_path, (0.02, 0.03, 0.04), "mm", "stl", name="part")
    return tmp_path, mesh


def _digests(folder) -> dict:
    import hashlib

    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir() if p.is_file()
    }


@pytest.mark.parametrize(
    ("hand", "output"),
    [
        ("prismatic_jaw.hand.json", "prismatic_jaw.urdf"),  # the URDF a description names
        ("prismatic_jaw.urdf", "prismatic_jaw.hand.json"),  # the description beside a URDF
    ],
)
def test_plan_never_writes_onto_a_hand_file(hand_folder, capsys, hand, output):
    folder, mesh = hand_folder
    before = _digests(folder)
    args = ["plan", mesh, "--hand", str(folder / hand), "--samples", "2", "--quiet"]
    assert main([*args, "-o", str(folder / output)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert _digests(folder) == before


def test_document_commands_never_write_onto_the_documents_mesh(hand_folder, capsys):
    folder, mesh = hand_folder
    doc = folder / "g.json"
    assert main(["plan", mesh, "--samples", "2", "-o", str(doc), "--quiet"]) == 0
    capsys.readouterr()
    before = _digests(folder)
    for cmd in (
        ["export", str(doc), "--format", "graspnet", "-o", mesh],
        ["validate", str(doc), "-o", mesh, "--quiet"],
        ["simulate", str(doc), "-o", mesh, "--quiet"],
    ):
        assert main(cmd) == 2, cmd
        err = capsys.readouterr().err
        assert f"would overwrite the input {mesh}" in err, (cmd, err)
    assert _digests(folder) == before


def test_a_urdf_hands_document_never_writes_onto_its_urdf(hand_folder, capsys):
    folder, mesh = hand_folder
    doc = folder / "g.json"
    hand = str(folder / "prismatic_jaw.hand.json")
    assert main(["plan", mesh, "--hand", hand, "--samples", "2", "-o", str(doc), "--quiet"]) == 0
    capsys.readouterr()
    before = _digests(folder)
    urdf = str(folder / "prismatic_jaw.urdf")
    assert main(["validate", str(doc), "-o", urdf, "--quiet"]) == 2
    assert f"would overwrite the input {urdf}" in capsys.readouterr().err
    assert _digests(folder) == before


# -- integrity that cannot be switched off (issue 27, item 3) -------------------------------------
def test_a_mesh_documents_hash_cannot_be_null(hand_folder, capsys):
    folder, mesh = hand_folder
    doc = folder / "g.json"
    assert main(["plan", mesh, "--samples", "2", "-o", str(doc), "--quiet"]) == 0
    data = json.loads(doc.read_text())
    data["object"]["sha256"] = None
    doc.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["show", str(doc), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "object.sha256: a mesh file's document must carry the file's SHA-256" in err


def test_a_link_mesh_changed_since_planning_is_refused(tmp_path, capsys):
    """A URDF hand whose jaw is a mesh: the recorded hash covers the mesh, so editing it makes
    the document's hand another hand."""
    import shutil

    import trimesh

    here = os.path.join(os.path.dirname(__file__), "data", "hands")
    urdf = open(os.path.join(here, "prismatic_jaw.urdf")).read()
    pad = '<geometry><box size="0.02 0.012 0.026"/></geometry>'
    assert urdf.count(pad) == 2
    urdf = urdf.replace(pad, '<geometry><mesh filename="pad.stl"/></geometry>')
    (tmp_path / "prismatic_jaw.urdf").write_text(urdf)
    shutil.copy(os.path.join(here, "prismatic_jaw.hand.json"), tmp_path)
    trimesh.creation.box((0.02, 0.012, 0.026)).export(tmp_path / "pad.stl")
    doc = tmp_path / "g.json"
    hand = str(tmp_path / "prismatic_jaw.hand.json")
    assert main(["plan", "box", "--hand", hand, "--samples", "2", "-o", str(doc), "--quiet"]) == 0
    capsys.readouterr()
    trimesh.creation.box((0.02, 0.014, 0.026)).export(tmp_path / "pad.stl")  # a thicker pad
    assert main(["escape", str(doc), "--runs", "1", "--time", "0.1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "or a mesh it names changed since the grasps were planned" in err


# -- unchecked fields (issue 27, item 4) ----------------------------------------------------------
@pytest.fixture(scope="module")
def box_doc(tmp_path_factory):
    path = tmp_path_factory.mktemp("export") / "g.json"
    assert main(["plan", "box", "--samples", "3", "-o", str(path), "--quiet"]) == 0
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    ("tamper", "match"),
    [
        (lambda g: g["pose"]["matrix"][0].__setitem__(3, float("nan")), "pose.matrix"),
        (lambda g: g["pose_com_m"][1].__setitem__(1, 2.0), "not a rigid transform"),
        (lambda g: g.__setitem__("width_m", -5.0), "width_m: -5 m is not an opening"),
        (lambda g: g.__setitem__("width_m", 1e300), "width_m: 1e\\+300 m is not an opening"),
        (lambda g: g.__setitem__("holds", "yes"), "holds: expected true or false"),
        (lambda g: g.__setitem__("min", -3.0), "min: expected a number >= 0"),
        (lambda g: g.__setitem__("status", "great"), "status: one of holds"),
    ],
)
def test_export_refuses_a_tampered_field(box_doc, tmp_path, capsys, tamper, match):
    import re

    data = json.loads(json.dumps(box_doc))
    tamper(data["grasps"][0])
    doc = tmp_path / "t.json"
    doc.write_text(json.dumps(data, allow_nan=True))
    assert main(["export", str(doc), "--format", "graspnet", "-o", str(tmp_path / "o.npy")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(match, err), err
    assert not (tmp_path / "o.npy").exists()


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (
            '<box size="0.02 0.016 0.02"/>',
            '<box size="0.02 nan 0.02"/>',
            "Unable to parse component",
        ),
        ('<box size="0.02 0.016 0.02"/>', '<box size="0.02 -0.016 0.02"/>', "every size must be"),
        ('<axis xyz="0 -1 0"/>', '<axis xyz="0 0 0"/>', "joint slide0 does not move"),
    ],
)
def test_bad_urdf_geometry_is_one_line(tmp_path, capsys, old, new, match):
    import shutil

    here = os.path.join(os.path.dirname(__file__), "data", "hands")
    text = open(os.path.join(here, "prismatic_jaw.urdf")).read()
    assert old in text
    (tmp_path / "prismatic_jaw.urdf").write_text(text.replace(old, new, 1))
    shutil.copy(os.path.join(here, "prismatic_jaw.hand.json"), tmp_path)
    hand = str(tmp_path / "prismatic_jaw.hand.json")
    assert main(["plan", "box", "--hand", hand, "--samples", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and match in err, err


# -- messages (issue 27, item 9) -----------------------------------------------------------------
@pytest.fixture
def never_blocks():
    """Fail, not hang, if a command opens a named pipe (an open blocks until a writer comes):
    SIGALRM interrupts the open and raises here."""
    import signal

    def stop(signum, frame):
        signal.alarm(2)  # again, in case a library swallows this one (trimesh: BaseException)
        raise AssertionError("blocked: a named pipe was opened")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(30)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _special(tmp_path, kind: str, name: str) -> str:
    """A path ``name`` in ``tmp_path`` that is a named pipe, or a link to a device."""
    path = tmp_path / name
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(kind)
    return str(path)


SPECIAL = [
    ("fifo", "is a named pipe, not a regular file"),
    ("/dev/zero", "is a device (/dev/zero), not a regular file"),
    ("/dev/null", "is a device (/dev/null), not a regular file"),
]


@pytest.mark.skipif(not hasattr(os, "mkfifo") or not os.path.exists("/dev/zero"), reason="POSIX")
@pytest.mark.parametrize(("kind", "message"), SPECIAL)
@pytest.mark.parametrize(
    ("name", "argv"),
    [
        ("part.stl", lambda p: ["plan", p, "--quiet"]),
        ("part", lambda p: ["plan", p, "--quiet"]),  # no extension: an existing path is a file
        ("hand.json", lambda p: ["plan", "box", "--hand", p, "--quiet"]),
        ("hand.urdf", lambda p: ["plan", "box", "--hand", p, "--quiet"]),
        ("spec.json", lambda p: ["evaluate", p]),
        ("g.json", lambda p: ["show", p, "--quiet"]),
        ("g.json", lambda p: ["escape", p, "--quiet"]),
        ("g.json", lambda p: ["export", p, "--format", "graspnet", "-o", p + ".h5"]),
        ("g.json", lambda p: ["validate", p, "--quiet"]),
        ("g.json", lambda p: ["simulate", p, "--quiet"]),
        ("suite.toml", lambda p: ["bench", p, "--out", p + ".out", "--quiet"]),
    ],
)
def test_an_input_that_is_a_pipe_or_a_device_is_named(
    tmp_path, capsys, never_blocks, kind, message, name, argv
):
    path = _special(tmp_path, kind, name)
    assert main(argv(path)) == 2
    _one_line_error(capsys.readouterr().err, f"{path}: {message}")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX")
def test_files_read_through_a_hand_or_a_document_are_checked(hand_folder, capsys, never_blocks):
    """A URDF a description names, a mesh a URDF names, a document's mesh, a stored result:
    each a named pipe, each refused by name before anything opens it."""
    folder, mesh = hand_folder
    hand = str(folder / "prismatic_jaw.hand.json")
    doc = folder / "g.json"
    assert main(["plan", mesh, "--hand", hand, "--samples", "2", "-o", str(doc), "--quiet"]) == 0
    capsys.readouterr()
    os.unlink(mesh)
    os.mkfifo(mesh)  # the document's mesh
    assert main(["show", str(doc), "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, f"{mesh}: is a named pipe, not a regular file")
    other = folder / "other"  # another hand (a hand is read once per process)
    other.mkdir()
    urdf = other / "prismatic_jaw.urdf"
    text = (folder / "prismatic_jaw.urdf").read_text()
    pad = '<geometry><box size="0.02 0.012 0.026"/></geometry>'
    urdf.write_text(text.replace(pad, '<geometry><mesh filename="pad.stl"/></geometry>'))
    hand = str(other / "prismatic_jaw.hand.json")
    (other / "prismatic_jaw.hand.json").write_text((folder / "prismatic_jaw.hand.json").read_text())
    os.mkfifo(other / "pad.stl")  # a mesh the URDF names (assimp would open it)
    assert main(["plan", "box", "--hand", hand, "--samples", "2", "--quiet"]) == 2
    _one_line_error(
        capsys.readouterr().err,
        f"mesh pad.stl ({other / 'pad.stl'}): is a named pipe, not a regular file",
    )
    os.unlink(urdf)
    os.mkfifo(urdf)  # the URDF the description names
    assert main(["plan", "box", "--hand", hand, "--samples", "2", "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, f"{urdf}: is a named pipe, not a regular file")


def test_the_input_check_names_every_kind(tmp_path):
    import socket

    from cagegrasp.errors import InputError
    from cagegrasp.fileio import check_input_file, read_input_bytes

    (tmp_path / "ok.json").write_text("{}")
    assert read_input_bytes(str(tmp_path / "ok.json")) == b"{}"
    (tmp_path / "gone").symlink_to(tmp_path / "nothing")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(tmp_path / "s.sock"))
    try:
        for name, message in [
            ("missing.stl", "no such file"),
            ("gone", "a broken symbolic link"),
            (".", "is a directory"),
            ("s.sock", "is a socket, not a regular file"),
        ]:
            with pytest.raises(InputError, match=message):
                check_input_file(str(tmp_path / name))
    finally:
        sock.close()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX")
def test_report_refuses_a_stored_result_that_is_a_pipe(tmp_path, capsys, never_blocks):
    (tmp_path / "results").mkdir()
    os.mkfifo(tmp_path / "results" / "0123.json")
    assert main(["report", str(tmp_path)]) == 2
    _one_line_error(capsys.readouterr().err, "0123.json: is a named pipe, not a regular file")


def test_a_documents_short_normal_keeps_its_direction(box_doc, capsys):
    """Normals of 1e-160 (squared, 0) in a document: the same grasp; zeros still refused."""
    from cagegrasp.errors import InputError
    from cagegrasp.planner.document import GraspsDocument

    doc = copy.deepcopy(box_doc)
    entry = doc["grasps"][0]  # the spec the measure evaluated: the one source of its contacts
    spec_contacts = [c for f in entry["spec"]["fingers"] for c in f["contacts"]]
    for c in spec_contacts:
        c["normal"] = [1e-160 * x for x in c["normal"]]
    short, plain = GraspsDocument(doc).grasp(1).grasp, GraspsDocument(box_doc).grasp(1).grasp
    for fa, fb in zip(short.fingers, plain.fingers, strict=True):
        for ca, cb in zip(fa.contacts, fb.contacts, strict=True):
            np.testing.assert_allclose(ca.normal, cb.normal, rtol=0, atol=1e-15)
    doc["grasps"][0]["spec"]["fingers"][0]["contacts"][0]["normal"] = [0.0, -0.0, 0.0]
    with pytest.raises(
        InputError, match=r"grasps\[0\]\.spec: fingers\[0\]\.contacts\[0\]\.normal: zero vector"
    ):
        GraspsDocument(doc)


def test_summary_csv_cells_never_run_as_formulas(tmp_path):
    """A mesh named ``=HYPERLINK(...)``, a hand file named ``@SUM(...)``, a warning starting
    with ``-``: text cells that start like a formula are written with a single quote in front
    (OWASP); numbers, negative ones too, are written as numbers."""
    import csv

    from cagegrasp.planner.bench import ResultStore, load_suite
    from cagegrasp.planner.bench.report import csv_cell, write_report
    from cagegrasp.planner.bench.task import run_task

    link = '=HYPERLINK("https:example.org","open me").stl'
    (tmp_path / link).write_text("")  # empty: the task fails at intake, its label stays
    hand = tmp_path / "@SUM(1+1).json"
    hand.write_text('{"preset": "three"}')
    suite = tmp_path / "s.toml"
    suite.write_text(
        f"name = 's'\nsamples = 2\ntop = 1\n[[objects]]\npath = '{link}'\n"
        f"[[hands]]\nnames = ['{hand.name}']\n"
    )
    out = tmp_path / "res"
    store = ResultStore(str(out))
    tasks = load_suite(str(suite))
    store.write_suite(tasks)
    (task,) = tasks.tasks
    store.put(task.key, task.spec, run_task(task.spec))
    # a task that ran (the built-in box), its label, warnings and epsilon made hostile
    ok = dict(task.spec, object="box", label="+cmd|' /C calc'!A0", seed=1, hand="three")
    result = run_task(ok)
    assert result["status"] == "ok" and result["top"], result
    result["top"][0].update(status="holds", min=2.5, all_blocked=False, epsilon=0.25)
    result["warnings"] = ["-2 placements", "\tx", "\rx"]
    store.put("f" * 24, ok, result)
    write_report(str(out))
    rows = {r["seed"]: r for r in csv.DictReader(open(out / "summary.csv", newline=""))}
    failed, ran = rows["0"], rows["1"]
    assert failed["object"] == "'" + link and failed["hand"] == "'" + hand.name
    assert failed["status"] == "failed" and failed["error_class"] == "MeshError"
    assert ran["object"] == "'+cmd|' /C calc'!A0"
    assert ran["warnings"] == "'-2 placements | \tx | \rx"
    assert ran["best_epsilon"] == "0.25" and ran["best_min_N"] == "2.5"  # numbers as numbers
    assert csv_cell(-1.5) == -1.5 and csv_cell("-1.5 N") == "'-1.5 N"  # a number stays one
    for row in rows.values():
        for key, cell in row.items():
            assert not cell.startswith(("=", "+", "@", "\t", "\r")), (key, cell)
            assert not cell.startswith("-") or float(cell) < 0, (key, cell)
    page = (out / "index.html").read_text()
    assert "=HYPERLINK(&quot;https:example.org&quot;" in page  # the page shows the name as is


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX")
def test_files_a_mesh_names_are_never_opened_when_pipes(tmp_path, never_blocks):
    """An OBJ's material library and a glTF's buffers are read through trimesh's resolver:
    regular files only.  Materials are not needed (the OBJ is read without them); a buffer is
    (the glTF is refused, naming it)."""
    import trimesh

    from cagegrasp.objects.meshes import Intake, MeshError, load_mesh

    box = trimesh.creation.box((0.05, 0.04, 0.03))
    obj = tmp_path / "part.obj"
    obj.write_text("mtllib part.mtl\nusemtl steel\n" + box.export(file_type="obj"))
    os.mkfifo(tmp_path / "part.mtl")
    assert len(load_mesh(str(obj), Intake(units="m")).mesh.faces) == 12
    gltf = tmp_path / "part.gltf"
    box.export(gltf)
    buffers = sorted(p for p in os.listdir(tmp_path) if p.endswith(".bin"))
    assert buffers
    for name in buffers:
        os.unlink(tmp_path / name)
        os.mkfifo(tmp_path / name)
    with pytest.raises(MeshError, match=r"part\.gltf: gltf_buffer_\d\.bin: is a named pipe"):
        load_mesh(str(gltf), Intake(units="m"))
    for name in buffers:
        os.unlink(tmp_path / name)
    with pytest.raises(MeshError, match=r"part\.gltf: a file it names is missing: gltf_buffer"):
        load_mesh(str(gltf), Intake(units="m"))
