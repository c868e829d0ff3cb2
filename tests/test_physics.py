"""The physics check of the measure (MuJoCo): the fast subset.

The full set (all Table 1 directions, the 3D box grasps, planned grasps) is
``benchmarks/physics_validation.py``; its figures are in the README.
"""

import json
import math
import sys

import numpy as np
import pytest

from cagegrasp.errors import ExtraMissingError
from cagegrasp.planner.paper import square_case, t_case_2d
from cagegrasp.planner.physics.statics import classify_contacts, coulomb_statics
from cagegrasp.quality import Contact, Finger, Grasp

mujoco = pytest.importorskip("mujoco")

from cagegrasp.planner.physics import REFERENCE, build_model, check_grasp  # noqa: E402


def _pinch_3d(tau=10.0, mu=0.4, half=0.03, mass=0.2):
    """Two opposed point fingers on a 3D block (no gravity): the analytic case."""
    fingers = [
        Finger.prismatic([Contact([0, half, 0], [0, -1, 0], [1, 0, 0])], [0, -1, 0], tau),
        Finger.prismatic([Contact([0, -half, 0], [0, 1, 0], [1, 0, 0])], [0, 1, 0], tau),
    ]
    inertia = np.diag([1.0, 1.0, 1.0]) * mass * half**2
    return Grasp(fingers, mass=mass, inertia=inertia, known_wrench=np.zeros(6), friction=mu)


def test_table1_fig1a_directions_agree():
    # +x, -y, +mz and a mixed direction of Fig. 1(a); the full 98 are the benchmark
    dirs = np.array(
        [[1, 0, 0], [0, -1, 0], [0, 0, 1], np.array([1, -1, 1]) / math.sqrt(3)], dtype=float
    )
    check = check_grasp(square_case("fig1a").grasp, directions=dirs, name="fig1a")
    assert check.holds
    for d in check.directions:
        assert d.simulated is not None, d.label
        assert abs(d.error) <= 0.05, (d.label, d.predicted, d.simulated)
    s = check.summary()
    assert s["median_abs_error"] <= 0.02
    json.dumps(check.to_dict())


def test_blocked_direction_holds_three_times_the_largest_finite():
    # Fig. 3(a): the jaws' hooks block +y; +x is finite
    dirs = np.array([[0, 1, 0], [1, 0, 0]], dtype=float)
    check = check_grasp(t_case_2d(False).grasp, directions=dirs)
    blocked, free = check.directions
    assert blocked.predicted == math.inf
    assert blocked.held_to is not None and blocked.held_to >= 3 * free.predicted * 0.999
    assert check.to_dict()["directions"][0]["blocked"] is True
    assert check.to_dict()["directions"][0]["predicted"] is None


def test_small_object_in_reference_units():
    # a 3 cm, 0.2 kg pinch is simulated at the paper square's scale and read back in N
    grasp = _pinch_3d()
    gm = build_model(grasp)
    body = gm.model.body("object").id
    assert gm.model.body_mass[body] == pytest.approx(REFERENCE["mass_kg"])
    assert gm.size == pytest.approx(REFERENCE["size_m"])
    check = check_grasp(grasp, directions=np.array([[1, 0, 0, 0, 0, 0.0]]))
    (d,) = check.directions
    # two sliding contacts at the force limit: 2 mu tau
    assert d.predicted == pytest.approx(2 * 0.4 * 10.0, rel=1e-3)
    assert d.simulated == pytest.approx(8.0, rel=0.05)
    assert d.contact_states == ["slide", "slide"]
    assert d.coulomb == pytest.approx(8.0, rel=1e-6)


def test_coulomb_statics_against_the_slip_is_exact():
    grasp = _pinch_3d(tau=5.0, mu=0.5)
    l_x = np.array([1.0, 0, 0, 0, 0, 0])
    slip = [np.array([1.0, 0, 0])] * 2
    assert coulomb_statics(grasp, l_x, ["slide", "slide"], slip) == pytest.approx(5.0)
    # a slip at 45 degrees to the load: friction against it would push along z too, which
    # nothing balances, so only zero load holds (the measure's sign-wise friction, eq. 7,
    # would let it resist along -x alone)
    diag = [np.array([1.0, 0, 1.0]) / math.sqrt(2)] * 2
    assert coulomb_statics(grasp, l_x, ["slide", "slide"], diag) == pytest.approx(0.0, abs=1e-9)
    # one sliding along x, one sticking: the moment about z makes the sticking one carry the
    # same friction, so 2 mu tau again
    got = coulomb_statics(grasp, l_x, ["slide", "stick"], [slip[0], None])
    assert got == pytest.approx(5.0, rel=1e-6)
    # both free: nothing resists
    assert coulomb_statics(grasp, l_x, ["free", "free"], [None, None]) in (None, 0.0)


def test_classify_contacts():
    normals = np.array([[0, -1.0, 0], [0, 1.0, 0], [1.0, 0, 0]])
    motion = np.array([[1e-3, 0, 0], [1e-5, 0, 0], [5e-4, 0, 0]])
    states, slips = classify_contacts(normals, motion)
    assert states == ["slide", "stick", "free"]
    assert np.allclose(slips[0], [1, 0, 0])
    assert slips[1] is None and slips[2] is None


def test_missing_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ExtraMissingError, match=r"cagegrasp\[physics\]"):
        build_model(square_case("fig1a").grasp)


# -- the command line -------------------------------------------------------------------------
def test_validate_spec_json_output_and_plot(tmp_path, capsys):
    import os

    from cagegrasp.planner.cli import main

    example = os.path.join(
        os.path.dirname(os.path.dirname(__file__)), "examples", "square_fig1a.json"
    )
    out, png = tmp_path / "check.json", tmp_path / "check.png"
    argv = ["validate", example, "--directions", "uniform:3:1", "--json", "-o", str(out)]
    assert main([*argv, "--plot", str(png)]) == 0
    cap = capsys.readouterr()
    (line,) = cap.out.splitlines()
    doc = json.loads(line)
    assert doc["holds"] and len(doc["directions"]) == 3
    assert doc["summary"]["max_abs_error"] <= 0.05
    saved = json.loads(out.read_text())
    assert saved["schema"] == "cagegrasp.physics/1"
    assert saved["checks"][0]["directions"] == doc["directions"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_validate_table(capsys):
    from cagegrasp.planner.cli import main

    assert main(["validate", "paper:fig2e", "--directions", "uniform:2:3"]) == 0
    out = capsys.readouterr().out
    assert "2D physics check (MuJoCo)" in out and "median |error|" in out


def _cells(line: str, label: str) -> list[str]:
    """A row of validate's table: its label (spaces and all), then the cells after it, each
    apart from the next."""
    assert line.startswith("  " + label + " "), line
    return [label, *line[2 + len(label) :].split()]


def test_validate_columns_never_run_together(tmp_path, capsys):
    """Resistances of about 1e9 N (the largest accepted mass and finger force) and labels of
    21 characters: the table's cells stay apart and say what the JSON says."""
    from test_cli import _big
    from test_spec import GOOD

    from cagegrasp.planner.cli import main

    spec = tmp_path / "big.json"
    spec.write_text(json.dumps(_big(GOOD)))
    out = tmp_path / "check.json"
    argv = ["validate", str(spec), "--directions", "uniform:2:1", "-o", str(out), "--quiet"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    (check,) = json.loads(out.read_text())["checks"]
    head = next(i for i, line in enumerate(lines) if line.lstrip().startswith("direction"))
    for line, d in zip(lines[head + 1 :], check["directions"], strict=False):
        _, predicted, simulated, error, *states = _cells(line, d["label"])
        assert float(predicted) == pytest.approx(d["predicted"], rel=1e-9) and d["predicted"] > 1e8
        assert float(simulated) == pytest.approx(d["simulated"], rel=1e-9), line
        assert error == f"{100 * d['error']:+.1f}%" and states == d["contact_states"], line


def test_validate_table_of_a_teranewton():
    """1e12 N and a long label, beyond what a spec can give: still apart, still aligned."""
    from cagegrasp.planner.cli.formatting import format_physics
    from cagegrasp.planner.physics.breakaway import DirectionCheck, PhysicsCheck

    long = "(+0.27, -0.69, +0.67, +0.01, -0.02, +0.03)"
    dirs = [
        DirectionCheck(0, long, 1.25e12, simulated=1.3e12, error=0.04, contact_states=["slide"]),
        DirectionCheck(1, "+x", math.inf, held_to=4.5e12, contact_states=["stick"]),
        DirectionCheck(2, "-x", 3.0, simulated=3.1, error=1 / 30, contact_states=["free"]),
    ]
    check = PhysicsCheck("big", 3, True, dirs, 64, True, 1.0, {}, {})
    lines = format_physics("big", check).splitlines()
    head = next(i for i, line in enumerate(lines) if line.lstrip().startswith("direction"))
    rows = lines[head + 1 : head + 4]
    assert _cells(rows[0], long) == [
        long,
        "1250000000000.000",
        "1300000000000.000",
        "+4.0%",
        "slide",
    ]
    assert _cells(rows[1], "+x") == ["+x", "blocked", ">4500000000000.000", "stick"]
    assert _cells(rows[2], "-x") == ["-x", "3.000", "3.100", "+3.3%", "free"]
    columns = [len(line) - len(line.split("  ")[-1]) for line in [lines[head], *rows]]
    assert len(set(columns)) == 1  # the states column starts at one place on every line


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["validate", "paper:fig9"], "no such paper case"),
        (["validate", "/nonexistent/spec.json"], "no such file"),
        (["validate", "paper:fig1a", "--plot", "x.jpg"], "must end in .png"),
        (["validate", "paper:fig1a", "--cone-edges", "2"], "--cone-edges"),
    ],
)
def test_validate_bad_input(argv, message, capsys):
    from cagegrasp.planner.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_finger_travel_is_named():
    # a planned three-finger box grasp (seed 10, rank 3): a pinch along x and a finger pushing
    # down on top; a load that turns the box about the pinch axis lifts it off the top finger,
    # whose servo follows only to its set-point, while the measure's finger keeps pushing
    fingers = [
        Finger.prismatic([Contact([0.0263, 0.0062, 0.02], [0, 0, -1])], [0, 0, -1], 15.0),
        Finger.prismatic([Contact([-0.05, -0.0174, -0.0112], [1, 0, 0])], [1, 0, 0], 15.0),
        Finger.prismatic([Contact([0.05, 0.0052, -0.0089], [-1, 0, 0])], [-1, 0, 0], 15.0),
    ]
    grasp = Grasp(
        fingers,
        mass=0.24,
        inertia=np.diag([0.000104, 0.000232, 0.000272]),
        known_wrench=[0, 0, -2.3544, 0, 0, 0],
        friction=0.5,
    )
    l_i = np.array([0.06, -0.16, -0.12, -0.74, 0.54, 0.35])
    check = check_grasp(grasp, directions=(l_i / np.linalg.norm(l_i))[None])
    (d,) = check.directions
    assert check.settled
    assert d.error < -0.5
    assert d.contact_states[0] == "free"
    assert d.note.startswith("finger travel: contacts [0]")


def test_non_prismatic_finger_is_refused():
    from cagegrasp.errors import InputError

    c = Contact([0, 0.03, 0], [0, -1, 0], [1, 0, 0])
    two_joints = Finger([c], np.array([[[0, 1], [-1, 0], [0, 0]]], dtype=float), [5.0, 5.0], "f")
    grasp = Grasp(
        [two_joints, _pinch_3d().fingers[1]],
        mass=0.2,
        inertia=np.eye(3) * 1e-4,
        known_wrench=np.zeros(6),
        friction=0.4,
    )
    with pytest.raises(InputError, match="f: the physics check models prismatic fingers only"):
        build_model(grasp)
