"""The escape-path search (OMPL + FCL) on the paper's square cases and a 3D box; agreement
with the measure; the worker's lifecycle (time limits, crashes, death with its parent)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from proc_utils import alive as _alive
from proc_utils import children as _children

from cagegrasp.errors import WorkerError
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import HandModel
from cagegrasp.planner.cli import main
from cagegrasp.planner.document import GraspsDocument
from cagegrasp.planner.escape import (
    PLANNERS,
    EscapeProblem,
    agreement,
    escape_search,
)
from cagegrasp.planner.escape import search as search_module
from cagegrasp.planner.paper import paper_values
from cagegrasp.planner.paper.cases import SQUARE_CASES, square_case_document
from cagegrasp.planner.planning import plan
from cagegrasp.quality import robustness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "benchmarks", "cases")


def _path(key):
    return os.path.join(CASES, f"square_{key}.grasps.json")


def _doc(key) -> GraspsDocument:
    with open(_path(key)) as fh:
        return GraspsDocument(json.load(fh), _path(key))


def _search(key, **kw):
    doc = _doc(key)
    return escape_search(EscapeProblem.of(doc, doc.grasp(1)), **kw)


@pytest.mark.parametrize("key", list(SQUARE_CASES))
def test_shipped_cases_are_what_the_code_writes(key):
    """The shipped documents are current, and their grasps give Table 1 when evaluated."""
    with open(_path(key)) as fh:
        shipped = json.load(fh)
    assert shipped == json.loads(json.dumps(square_case_document(key)))
    g = _doc(key).grasp(1)
    values = paper_values()
    expected = values["cases"][key]["verified_min"]
    assert robustness(g.grasp, g.directions).min == pytest.approx(
        expected, abs=values["tolerance"]["min"]
    )


def test_complete_cage_has_no_escape_and_is_consistent():
    res = _search("fig2e", runs=2, time_limit=0.5, seed=1)
    assert not res.escaped and res.success_rate == 0.0
    assert res.verdict.startswith("no escape found in 2 runs of 0.5 s")
    assert res.energy is None and res.path is None
    g = _doc("fig2e").grasp(1)
    verdict = agreement(g.grasp, res.escaped, g.directions)
    # first order leaves the rotations free, the corners block them at second order
    assert verdict.outcome == "consistent"
    assert verdict.rigid_blocked_directions == 4 and verdict.directions == 14


@pytest.mark.parametrize(
    "key",
    [k if k == "fig1a" else pytest.param(k, marks=pytest.mark.slow) for k in SQUARE_CASES],
)
def test_no_contradiction_on_the_shipped_cases(key):
    g = _doc(key).grasp(1)
    res = _search(key, runs=1, time_limit=0.3, seed=3)
    assert agreement(g.grasp, res.escaped, g.directions).outcome != "contradiction"


def test_the_three_outcomes():
    """Free directions: an escape agrees, none is consistent; every direction blocked: no
    escape agrees, an escape is a contradiction."""
    g = _doc("fig2e").grasp(1)
    assert agreement(g.grasp, True, g.directions).outcome == "agree"
    assert agreement(g.grasp, False, g.directions).outcome == "consistent"
    blocked = _blocked_everywhere_grasp()
    assert agreement(blocked, False).outcome == "agree"
    assert agreement(blocked, True).outcome == "contradiction"


def _blocked_everywhere_grasp():
    """The square held by two fingers per edge near its corners: rigid frictionless fingers
    block every planar direction (the rotations too)."""
    from cagegrasp.quality import Contact, Finger, Grasp

    fingers = []
    for p, n in [
        ((-0.5, -1), (0, 1)),
        ((0.5, -1), (0, 1)),
        ((-0.5, 1), (0, -1)),
        ((0.5, 1), (0, -1)),
        ((-1, -0.5), (1, 0)),
        ((-1, 0.5), (1, 0)),
        ((1, -0.5), (-1, 0)),
        ((1, 0.5), (-1, 0)),
    ]:
        fingers.append(Finger.prismatic([Contact(p, n)], joint=n, tau_max=40.0))
    return Grasp(fingers, 1.0, 2 / 3, [0, -9.8, 0], 0.3)


def test_open_bottom_falls_out_with_no_energy():
    res = _search("fig1b", runs=2, time_limit=0.5, seed=1, energy=True)
    assert res.escaped and res.success_rate == 1.0
    assert res.energy == pytest.approx(0.0, abs=0.05)
    assert np.linalg.norm(res.path[-1][:2]) >= res.goal_radius_m


def test_open_top_escapes_only_by_lifting():
    """Fig. 1(a): the square must rise until its bottom edge clears the side fingertips:
    M0 g (half side + shrunk tip radius) = 1 * 9.8 * (1 + 0.03) = 10.09 J."""
    one_a = _search("fig1a", runs=2, time_limit=0.5, seed=1, energy=True)
    one_b = _search("fig1b", runs=2, time_limit=0.5, seed=1, energy=True)
    assert one_a.escaped
    lo, hi = one_a.energy_bracket
    assert 9.8 * 1.0 < lo <= hi == one_a.energy < 11.0
    assert one_a.energy > one_b.energy + 5.0


@pytest.mark.slow  # two escape searches of 3 runs: 7 s
def test_same_seed_same_result():
    a = _search("fig1a", runs=2, time_limit=0.5, seed=4, energy=True).to_dict(timings=False)
    b = _search("fig1a", runs=2, time_limit=0.5, seed=4, energy=True).to_dict(timings=False)
    assert a == b


def _box_doc(directions) -> GraspsDocument:
    obj = builtin_object("box")
    half = np.array([0.05, 0.03, 0.02])
    pos, nor = [], []
    for axis, sign in directions:
        p = np.zeros(3)
        p[axis] = sign * half[axis]
        pos.append(p)
        nor.append(-p / np.linalg.norm(p))
    hand = HandModel("block", "spread", len(pos), 0.005, 0.004, 0.04, 15.0)
    res = plan(obj, hand, samples=1, top=1, points=(np.array(pos), np.array(nor)))
    return GraspsDocument(json.loads(json.dumps(res.document())))


def test_box_open_along_one_axis_escapes_and_closed_does_not():
    four = _box_doc([(0, 1), (0, -1), (1, 1), (1, -1)])
    res = escape_search(EscapeProblem.of(four, four.grasp(1)), runs=2, time_limit=0.5, seed=2)
    assert res.escaped
    end = np.array(res.path[-1][:3])
    assert abs(end[2]) > 0.9 * np.linalg.norm(end)  # out along z, the open axis
    six = _box_doc([(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)])
    closed = escape_search(EscapeProblem.of(six, six.grasp(1)), runs=2, time_limit=0.5, seed=2)
    assert not closed.escaped
    g4, g6 = four.grasp(1), six.grasp(1)
    assert agreement(g4.grasp, res.escaped, g4.directions).outcome == "agree"
    # frictionless point contacts at face centres leave rotations free to first order, while
    # the box is caged: consistent, not a contradiction
    verdict = agreement(g6.grasp, closed.escaped, g6.directions)
    assert verdict.outcome == "consistent" and "second order" in verdict.reason


def test_escape_cli_json(capsys):
    assert main(["escape", _path("fig1b"), "--runs", "1", "--time", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"escaped", "success_rate", "median_time_s", "min_clearance", "energy"} <= set(out)
    assert out["escaped"] is True and out["energy"] is None
    assert out["agreement"]["outcome"] == "agree"


def test_escape_cli_bad_rank(capsys):
    assert main(["escape", _path("fig1b"), "--rank", "5"]) == 2
    err = capsys.readouterr().err
    assert "no grasp of rank 5" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow  # two plans with escape searches: 10 s
def test_plan_with_escape_keeps_documents_identical(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"g{k}.json"
        args = ["plan", "box", "--samples", "6", "--top", "2", "--escape", "--escape-runs", "1"]
        args += ["--escape-time", "0.2", "-o", str(out), "--quiet"]
        assert main(args) == 0
        outs.append(out.read_bytes())
    doc = json.loads(outs[0])
    for g in doc["grasps"]:
        assert {"escaped", "verdict", "agreement"} <= set(g["escape"])
        assert "median_time_s" not in g["escape"]  # the document holds no timings
    assert outs[0] == outs[1]


# -- the worker's lifecycle -------------------------------------------------------------------
@pytest.mark.parametrize(
    "planner",
    [p if p == "rrtconnect" else pytest.param(p, marks=pytest.mark.slow) for p in PLANNERS],
)
def test_every_planner_honours_its_time(planner):
    """A planner that ran past its time would be stopped by the worker's hard per-run limit
    (``time + RUN_GRACE_S``, timed in the worker around the call alone, so neither the
    worker's start-up nor a loaded machine's slow imports count) and reported as a
    WorkerError (the next test); here the call ends by its own time and reports."""
    res = _search("fig2e", runs=1, time_limit=1.0, seed=0, planner=planner)
    assert not res.escaped  # fig2e is caged: the call ran to its time limit
    assert (res.runs, res.successes, res.time_limit_s) == (1, 0, 1.0)


def test_overrun_of_the_per_run_limit_is_a_worker_error(monkeypatch):
    monkeypatch.setattr(search_module, "RUN_GRACE_S", -0.8)  # a 0.2 s hard limit, 1 s budget
    with pytest.raises(WorkerError, match="did not stop within its per-run limit"):
        _search("fig2e", runs=1, time_limit=1.0, seed=0)


def test_worker_outcomes_map_to_errors():
    with pytest.raises(WorkerError, match="killed by signal SIGSEGV"):
        search_module._read_outcome(-signal.SIGSEGV, b"", b"", "rrt", 11.0)
    with pytest.raises(WorkerError, match=r"exit code 1.*RuntimeError: boom"):
        search_module._read_outcome(1, b"", b"Traceback\nRuntimeError: boom\n", "rrt", 11.0)
    with pytest.raises(Exception, match="collides") as info:
        search_module._read_outcome(2, b"", b"the object collides\n", "rrt", 11.0)
    assert info.type.__name__ == "InputError"


def _start_escape(tmp_path):
    cmd = [sys.executable, "-m", "cagegrasp", "escape", _path("fig2e")]
    cmd += ["--runs", "3", "--time", "5", "--planner", "rrt", "--quiet"]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        kids = _children(proc.pid)
        if kids:
            time.sleep(1.0)  # let the worker get into its search
            return proc, kids[0]
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the escape worker did not start")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killing_the_parent_leaves_no_worker(tmp_path):
    proc, worker = _start_escape(tmp_path)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 30  # a poll: generous for a loaded machine
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(worker)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_worker_is_exit_1_with_its_cause(tmp_path):
    proc, worker = _start_escape(tmp_path)
    os.kill(worker, signal.SIGKILL)
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 1
    assert err.strip() == "cagegrasp: error: escape worker killed by signal SIGKILL"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_stops_the_search_and_its_worker(tmp_path):
    proc, worker = _start_escape(tmp_path)
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM
    assert err.strip() == "cagegrasp: stopped by SIGTERM"
    assert not _alive(worker)


def test_worker_does_not_import_from_the_working_directory(tmp_path):
    """The console script does not put the working directory on sys.path, nor may the
    worker it starts (``python -m`` would)."""
    script = os.path.join(os.path.dirname(sys.executable), "cagegrasp")
    if not os.path.exists(script):
        pytest.skip("no console script beside this interpreter")
    marker = tmp_path / "imported"
    (tmp_path / "statistics.py").write_text(f"open({str(marker)!r}, 'w').write('yes')\n")
    proc = subprocess.run(
        [script, "escape", _path("fig1b"), "--runs", "1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()
