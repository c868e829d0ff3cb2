"""Warnings that are true of the plan and name the dominant cause with a next step; the
sampler's time budget; progress on stderr (issue 22, items 3-5)."""

import io
import json
import pathlib

import pytest
import trimesh

from cagegrasp.errors import InputError
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.planner.cli import main
from cagegrasp.planner.cli import progress as progress_mod
from cagegrasp.planner.cli.progress import Progress
from cagegrasp.planner.planning import plan

HANDS = pathlib.Path(__file__).parent / "data" / "hands"


def _plan_doc(tmp_path, *args):
    out = tmp_path / "g.json"
    assert main(["plan", *args, "-o", str(out), "--quiet"]) == 0
    return json.loads(out.read_text())


def _warning_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("cagegrasp: warning: ")]


@pytest.fixture(scope="module")
def dumbbell(tmp_path_factory):
    """Two 10 cm cubes joined by a 2 cm bar: wider than the franka everywhere but the bar."""
    a = trimesh.creation.box((100, 100, 100))
    a.apply_translation((-110, 0, 0))
    b = trimesh.creation.box((100, 100, 100))
    b.apply_translation((110, 0, 0))
    bar = trimesh.creation.box((130, 20, 20))
    path = tmp_path_factory.mktemp("dumbbell") / "dumbbell.stl"
    trimesh.boolean.union([a, b, bar]).export(path)
    return str(path)


def test_no_false_nothing_fits_on_an_object_with_a_part_that_fits(tmp_path, dumbbell, capsys):
    doc = _plan_doc(tmp_path, dumbbell, "--units", "mm", "--samples", "6")
    assert doc["holding"] > 0
    text = " ".join(doc["warnings"])
    assert "at its narrowest" not in text and "nothing fits" not in text


def test_a_flat_plate_says_the_table_is_in_the_way_and_what_to_try(tmp_path, capsys):
    plate = tmp_path / "plate.stl"
    trimesh.creation.box((150, 100, 4)).export(plate)
    doc = _plan_doc(tmp_path, str(plate), "--samples", "4")
    (line,) = doc["warnings"]
    assert "only 0 of 4 placements passed" in line and "rejected as below_table" in line
    assert "--pose" in line and "--no-table" in line
    assert _warning_lines(capsys.readouterr().err) == [f"cagegrasp: warning: {line}"]


def test_a_urdf_hand_too_small_for_the_object_says_so(tmp_path, capsys):
    """A 20 cm cube (a 20-unit STL given as cm) for a jaw of 80 mm: the size, not only
    'no grasp holds'."""
    cube = tmp_path / "cube.stl"
    trimesh.creation.box((20, 20, 20)).export(cube)
    hand = str(HANDS / "prismatic_jaw.hand.json")
    doc = _plan_doc(tmp_path, str(cube), "--units", "cm", "--hand", hand, "--samples", "4")
    text = " ".join(doc["warnings"])
    assert "20 cm at its narrowest, wider than the prismatic_jaw's" in text
    assert "are the units right? (read as cm (given); --units)" in text


def test_nothing_holds_is_one_stderr_line_with_its_cause(tmp_path, capsys):
    doc = _plan_doc(tmp_path, "box", "--hand", "three", "--mass", "20", "--samples", "4")
    assert doc["holding"] == 0
    lines = _warning_lines(capsys.readouterr().err)
    assert len(lines) == 1
    assert "no grasp holds among the 4 evaluated: a 196 N object" in lines[0]
    assert "--tau-max" in lines[0]


def test_the_sampling_budget_ends_sampling_and_says_so():
    res = plan(
        builtin_object("torus"), hand_preset("three"), samples=100_000, seed=1, sample_time_s=0.2
    )
    assert res.sampling_stopped and 0 < len(res.grasps) < 100_000
    doc = res.document()
    assert doc["sampling_stopped"] is True and doc["sample_time_s"] == 0.2
    assert any(
        w.startswith("sampling stopped at --sample-time 0.2 s: only ") for w in doc["warnings"]
    )


def test_a_plan_within_its_budget_is_not_stopped():
    res = plan(builtin_object("box"), hand_preset("three"), samples=3, seed=1, sample_time_s=60)
    assert not res.sampling_stopped and res.document()["sampling_stopped"] is False


@pytest.mark.parametrize("bad", [0, -1, float("nan"), float("inf")])
def test_a_bad_budget_is_refused(bad):
    with pytest.raises(InputError, match="--sample-time: a positive number of seconds"):
        plan(builtin_object("box"), hand_preset("three"), samples=1, sample_time_s=bad)


# -- progress ---------------------------------------------------------------------------------
class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_plain_progress_is_silent_for_short_steps_then_a_line_every_few_seconds():
    out, clock = io.StringIO(), Clock()
    p = Progress(out, live=False, clock=clock, heartbeat=False)
    p("sampling", 0, 10, "passed")
    clock.t = 1.0
    p("sampling", 3, 10, "passed")
    assert out.getvalue() == ""  # under QUIET_BELOW_S
    clock.t = 2.5
    p("sampling", 4, 10, "passed")
    clock.t = 4.0
    p("sampling", 5, 10, "passed")  # within PLAIN_EVERY_S of the last line: nothing
    clock.t = 8.0
    p("sampling", 9, 10, "passed")
    p("evaluating", 0, 9, "candidates")  # a new stage ends the last one
    p.close()
    assert out.getvalue().splitlines() == [
        "cagegrasp: sampling: 4/10 passed (2 s)",
        "cagegrasp: sampling: 9/10 passed (8 s)",
        "cagegrasp: sampling: 9/10 passed, done in 8 s",
    ]


def test_a_short_plan_says_nothing_and_a_quick_step_neither():
    out, clock = io.StringIO(), Clock()
    p = Progress(out, live=False, clock=clock, heartbeat=False)
    with p.step("reading part.stl"):
        clock.t = 1.9
    p.close()
    assert out.getvalue() == ""


def test_live_progress_redraws_one_line_per_step():
    out, clock = io.StringIO(), Clock()
    p = Progress(out, live=True, clock=clock, heartbeat=False)
    p("evaluating", 1, 4, "candidates")
    clock.t = 0.05
    p("evaluating", 2, 4, "candidates")  # within LIVE_EVERY_S: not drawn
    clock.t = 0.5
    p("evaluating", 4, 4, "candidates")
    p.close()
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("evaluating 4/4 candidates ... 0.5 s\n")
    assert "2/4" not in text and "\r\033[K  evaluating 1/4 candidates" in text


def test_the_heartbeat_reports_a_long_step_without_news(monkeypatch):
    import time

    monkeypatch.setattr(progress_mod, "QUIET_BELOW_S", 0.2)
    monkeypatch.setattr(progress_mod, "PLAIN_EVERY_S", 0.3)
    out = io.StringIO()
    with Progress(out, live=False) as p, p.step("finding its resting pose"):
        time.sleep(0.9)
    lines = out.getvalue().splitlines()
    assert len(lines) >= 3 and lines[0].startswith("cagegrasp: finding its resting pose: (")
    assert lines[-1].startswith("cagegrasp: finding its resting pose: done in ")


def test_a_missing_mesh_is_refused_before_the_heavy_imports(capsys):
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from cagegrasp.planner.cli import main\n"
        "rc = main(['plan', '/no/such/part.stl'])\n"
        "heavy = [m for m in ('trimesh', 'fcl', 'pinocchio') if m in sys.modules]\n"
        "print(rc, heavy)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip() == "2 []"
    assert proc.stderr.strip() == "cagegrasp: error: /no/such/part.stl: no such file"


def test_a_step_that_fails_is_not_said_done():
    out, clock = io.StringIO(), Clock()
    p = Progress(out, live=False, clock=clock, heartbeat=False)
    with pytest.raises(RuntimeError), p.step("reading part.stl"):
        clock.t = 3.0
        p._report_locked(force=False)  # what the heartbeat would say
        raise RuntimeError("broken")
    p.close()
    assert out.getvalue().splitlines() == ["cagegrasp: reading part.stl: (3 s)"]
