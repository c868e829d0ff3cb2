"""The escape-path search (OMPL + FCL) on the paper's square cases and a 3D box."""

import json
import os

import numpy as np
import pytest

from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import HandModel
from cagegrasp.planner.cli import main
from cagegrasp.planner.escape import agreement, escape_search
from cagegrasp.planner.plan import plan

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "benchmarks", "cases")


def _case(key):
    with open(os.path.join(CASES, f"square_{key}.grasps.json")) as fh:
        return json.load(fh)


def test_shipped_cases_match_table1():
    expected = {
        "fig1a": 24.23,
        "fig1b": 10.18,
        "fig2a": 10.18,
        "fig2b": 12.99,
        "fig2c": 12.99,
        "fig2d": 12.99,
        "fig2e": 52.61,
    }
    for key, z in expected.items():
        assert _case(key)["grasps"][0]["min"] == pytest.approx(z, abs=0.01)


def test_complete_cage_has_no_escape():
    res = escape_search(_case("fig2e"), runs=2, time_limit=0.5, seed=1)
    assert not res.escaped and res.success_rate == 0.0
    assert res.verdict.startswith("no escape found in 2 runs of 0.5 s")
    assert res.energy is None and res.path is None


def test_open_bottom_falls_out_with_no_energy():
    res = escape_search(_case("fig1b"), runs=2, time_limit=0.5, seed=1, energy=True)
    assert res.escaped and res.success_rate == 1.0
    assert res.energy == pytest.approx(0.0, abs=0.05)
    assert np.linalg.norm(res.path[-1][:2]) >= res.goal_radius_m


def test_open_top_escapes_only_by_lifting():
    """Fig. 1(a): the square must rise until its bottom edge clears the side fingertips:
    M0 g (half side + shrunk tip radius) = 1 * 9.8 * (1 + 0.03) = 10.09 J."""
    one_a = escape_search(_case("fig1a"), runs=2, time_limit=0.5, seed=1, energy=True)
    one_b = escape_search(_case("fig1b"), runs=2, time_limit=0.5, seed=1, energy=True)
    assert one_a.escaped
    lo, hi = one_a.energy_bracket
    assert 9.8 * 1.0 < lo <= hi == one_a.energy < 11.0
    assert one_a.energy > one_b.energy + 5.0


def test_same_seed_same_result():
    a = escape_search(_case("fig1a"), runs=2, time_limit=0.5, seed=4, energy=True).to_dict()
    b = escape_search(_case("fig1a"), runs=2, time_limit=0.5, seed=4, energy=True).to_dict()
    for key in ("median_time_s",):
        a.pop(key)
        b.pop(key)
    assert a == b


def _box_doc(directions):
    obj = builtin_object("box")
    half = np.array([0.05, 0.03, 0.02])
    pos, nor = [], []
    for axis, sign in directions:
        p = np.zeros(3)
        p[axis] = sign * half[axis]
        pos.append(p)
        nor.append(-p / np.linalg.norm(p))
    hand = HandModel("block", "spread", len(pos), 0.005, 0.004, 0.04, 15.0)
    return plan(obj, hand, samples=1, top=1, points=(np.array(pos), np.array(nor))).document


def test_box_open_along_one_axis_escapes_and_closed_does_not():
    four = _box_doc([(0, 1), (0, -1), (1, 1), (1, -1)])
    res = escape_search(four, runs=2, time_limit=0.5, seed=2)
    assert res.escaped
    end = np.array(res.path[-1][:3])
    assert abs(end[2]) > 0.9 * np.linalg.norm(end)  # out along z, the open axis
    six = _box_doc([(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)])
    closed = escape_search(six, runs=2, time_limit=0.5, seed=2)
    assert not closed.escaped
    assert agreement(four["grasps"][0], res)["agree"]
    # frictionless point contacts at face centres leave rotations free to first order, while
    # the box is caged: the disagreement is listed, not hidden
    verdict = agreement(six["grasps"][0], closed)
    assert not verdict["agree"] and "no escape was found" in verdict["reason"]


def test_escape_cli_json(capsys):
    path = os.path.join(CASES, "square_fig1b.grasps.json")
    assert main(["escape", path, "--runs", "1", "--time", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"escaped", "success_rate", "median_time_s", "min_clearance", "energy"} <= set(out)
    assert out["escaped"] is True and out["energy"] is None
    assert out["agreement"]["agree"] is True


def test_escape_cli_bad_rank(capsys):
    path = os.path.join(CASES, "square_fig1b.grasps.json")
    assert main(["escape", path, "--rank", "5"]) == 2
    assert "no grasp of rank 5" in capsys.readouterr().err


def test_plan_with_escape(tmp_path):
    out = tmp_path / "g.json"
    args = [
        "plan",
        "box",
        "--samples",
        "6",
        "--top",
        "2",
        "--escape",
        "--escape-runs",
        "1",
        "--escape-time",
        "0.2",
        "-o",
        str(out),
        "--quiet",
    ]
    assert main(args) == 0
    doc = json.loads(out.read_text())
    for g in doc["grasps"]:
        assert {"escaped", "verdict", "agreement"} <= set(g["escape"])
