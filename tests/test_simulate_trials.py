"""``cagegrasp simulate --trials N``: each grasp executed N more times with the hand at its
planned pose and the object displaced by the uncertainty model, with a known answer.

The known answer: the gripper opens to its stroke (80 mm between the pads' inner faces) and
comes down from above onto a box pinched across its width ``W`` through its COM.  Displaced
along the closing axis by ``d`` and turned by ``theta`` about the vertical, the box reaches
``W / 2 + |d| + 9 mm |sin theta|`` from the planned centre within the 18 mm of a pad's
width, so a box 76 mm wide (2 mm clearance) collides on the approach when ``|d|`` is past
the clearance and is picked when it is well within it; a box 60 mm wide (10 mm, five sigmas
of the 2 mm error) survives every draw.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cagegrasp.errors import InputError

mujoco = pytest.importorskip("mujoco")

from cagegrasp.planner.cli import main  # noqa: E402
from cagegrasp.planner.document import load_document  # noqa: E402
from cagegrasp.planner.physics.gripper_scene import task_from_document  # noqa: E402
from cagegrasp.planner.physics.simulate import (  # noqa: E402
    TRIALS,
    check_trials,
    simulate_task,
    trial_tasks,
)
from cagegrasp.planner.uncertainty import (  # noqa: E402
    TRIAL_SEED_TAG,
    UNCERTAINTY,
    displacement,
    perturbations,
)


@pytest.fixture(scope="module")
def box_doc(tmp_path_factory):
    """A small plan of the built-in box on its table (3 grasps)."""
    path = tmp_path_factory.mktemp("trials") / "box.json"
    argv = ["plan", "box", "--samples", "4", "--top", "3", "--jobs", "1", "--quiet"]
    assert main([*argv, "-o", str(path)]) == 0
    return path


def _pinch(doc, width: float):
    """A box ``width`` wide across the closing axis (the built-in box's 10 cm length and 4 cm
    height), pinched through its COM from above at mu 0.5."""
    task = task_from_document(doc, 1)
    rot = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # x, y closing, z approach
    pose = np.eye(4)
    pose[:3, :3] = rot
    geometry = dataclasses.replace(task.geometry, box_half=np.array([0.05, 0.5 * width, 0.02]))
    return dataclasses.replace(task, pose=pose, friction=0.5, geometry=geometry)


def test_trial_draws_follow_the_model_and_keep_the_hand_in_the_world(box_doc):
    doc = load_document(str(box_doc))
    task = task_from_document(doc, 1)
    trials = trial_tasks(task, 0, 5, 4)
    again = trial_tasks(task, 0, 5, 4)
    assert [d for _, d in trials] == [d for _, d in again]  # seeded
    up = task.object_pose[:3, :3].T @ [0.0, 0.0, 1.0]
    plan = perturbations(0, 5, {**UNCERTAINTY, "samples": 4}, up)  # the plan's own stream
    mine = perturbations(0, 5, {**UNCERTAINTY, "samples": 4}, up, TRIAL_SEED_TAG)
    for (new, draw), (change, factor), (theirs, _) in zip(trials, mine, plan, strict=True):
        assert not np.allclose(change, theirs)  # not the plan's perturbations
        assert np.allclose(new.grasp_world, task.grasp_world)  # the hand goes where planned
        assert np.allclose(new.object_pose, task.object_pose @ displacement(change))
        assert draw["offset_m"][2] == pytest.approx(0.0, abs=1e-12)  # on the table
        assert new.object_pose[2, 3] == pytest.approx(task.object_pose[2, 3])
        assert new.friction == pytest.approx(0.5 * factor) == draw["friction"]
        assert 0.5 * (1 - TRIALS["friction_drop"]) <= draw["friction"] <= 0.5
        turn = new.object_pose[:3, :3] @ task.object_pose[:3, :3].T
        assert np.degrees(abs(draw["turn_rad"])) < 15  # 2 deg sigma
        assert np.arctan2(turn[1, 0], turn[0, 0]) == pytest.approx(draw["turn_rad"])


def test_wide_box_collides_where_the_draw_passes_the_clearance(box_doc):
    doc = load_document(str(box_doc))
    reach = 0.009  # half a pad's width, m
    for width, clearance in ((0.076, 0.002), (0.060, 0.010)):
        task = _pinch(doc, width)
        assert simulate_task(task).success  # at the planned pose both are picked
        closing = task.grasp_world[:3, 1]
        verdicts = []
        for trial, draw in trial_tasks(task, 0, 0, 6 if width == 0.076 else 4):
            out = simulate_task(trial)
            side = abs(float(np.dot(draw["offset_m"], closing))) + reach * abs(
                np.sin(draw["turn_rad"])
            )
            if side > clearance + 0.0005:
                assert not out.success and out.cause in (
                    "collided_on_approach",
                    "penetrating_at_start",
                ), (width, draw)
                verdicts.append("fails")
            elif side < clearance - 0.0005:
                assert out.success, (width, draw, out.reason)
                verdicts.append("lifts")
        if width == 0.060:
            assert verdicts == ["lifts"] * 4
        else:  # this seed's draws have both kinds
            assert verdicts.count("fails") == 2 and verdicts.count("lifts") >= 3


def _untimed(trials: dict) -> dict:
    return {k: v for k, v in trials.items() if k != "cpu_time_s"}


def test_trials_seeded_and_in_the_document(box_doc, tmp_path, capsys):
    doc = load_document(str(box_doc))
    path = tmp_path / "a.json"
    argv = ["simulate", str(box_doc), "--trials", "2", "--jobs", "1", "--json"]
    assert main([*argv, "-o", str(path)]) == 0
    line = json.loads(capsys.readouterr().out.splitlines()[0])
    t = line["trials"]
    assert t["count"] == 2 and t["protocol"] == "lift" and t["seed"] == doc.data["seed"]
    assert t["success_rate"] == t["successes"] / 2
    assert [r["trial"] for r in t["runs"]] == [0, 1]
    assert t["cpu_time_s"] > 0
    # the draws are trial_tasks' for the grasp's candidate index
    task = task_from_document(doc, 1)
    draws = [d for _, d in trial_tasks(task, doc.data["seed"], doc.grasp(1).candidate_index, 2)]
    assert [{k: r[k] for k in draws[0]} for r in t["runs"]] == draws
    # the document's section holds the same, without timings; the outcome at the planned
    # pose is today's (the trials beside it)
    sim = json.loads(path.read_text())["grasps"][0]["simulation"]
    assert sim["trials"] == _untimed(t)
    assert "trials" not in sim["outcome"]
    assert set(sim["trials"]) == {
        "count",
        "protocol",
        "seed",
        "model",
        "successes",
        "success_rate",
        "runs",
    }
    assert set(sim["trials"]["runs"][0]) == {
        "trial",
        "offset_m",
        "turn_rad",
        "friction",
        "success",
        "phase",
        "cause",
        "reason",
        "slip_m",
        "rotation_rad",
        "rise_m",
    }
    load_document(str(path))
    assert main(["simulate", str(box_doc), "--trials", "1", "--jobs", "1", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "under pose and friction error (1 trial per grasp, lift)" in text
    assert "trials ok" in text


def test_trial_seed_changes_the_draws(box_doc):
    doc = load_document(str(box_doc))
    task = task_from_document(doc, 1)
    seed = doc.data["seed"]
    assert [d for _, d in trial_tasks(task, seed, 0, 2)] != [
        d for _, d in trial_tasks(task, seed + 1, 0, 2)
    ]
    assert [d for _, d in trial_tasks(task, seed, 0, 2)] != [
        d for _, d in trial_tasks(task, seed, 1, 2)
    ]


@pytest.mark.slow
def test_trials_same_bytes_for_every_jobs(box_doc, tmp_path):
    paths = []
    for jobs in (1, 2, 1):
        p = tmp_path / f"out{len(paths)}.json"
        argv = ["simulate", str(box_doc), "--top", "2", "--trials", "2", "--trial-seed", "3"]
        assert main([*argv, "--jobs", str(jobs), "--quiet", "-o", str(p)]) == 0
        paths.append(p)
    assert paths[0].read_bytes() == paths[1].read_bytes() == paths[2].read_bytes()
    sim = json.loads(paths[0].read_text())["grasps"][1]["simulation"]["trials"]
    assert sim["seed"] == 3 and sim["count"] == 2


def test_trials_zero_is_todays_output(box_doc, tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    base = ["simulate", str(box_doc), "--jobs", "1", "--quiet"]
    assert main([*base, "-o", str(a)]) == 0
    assert main([*base, "--trials", "0", "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert "trials" not in json.loads(a.read_text())["grasps"][0]["simulation"]
    capsys.readouterr()
    assert main([*base, "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*base, "--json", "--trials", "0"]) == 0
    zero = json.loads(capsys.readouterr().out)
    assert plain.pop("cpu_time_s") > 0 and zero.pop("cpu_time_s") > 0
    assert zero == plain


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--trials", "-1"], "--trials: expected an integer >= 0"),
        (["--trials", "two"], "--trials: expected an integer"),
        (["--trials", "1001"], "--trials: an integer 0-1000"),
        (["--trial-seed", "-3"], "--trial-seed: expected an integer >= 0"),
    ],
)
def test_cli_bad_trials(box_doc, capsys, argv, message):
    assert main(["simulate", str(box_doc), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_check_trials():
    check_trials(0)
    check_trials(5, 2**62)
    with pytest.raises(InputError, match=r"--trials: an integer 0-1000, got True"):
        check_trials(True)
    with pytest.raises(InputError, match=r"--trials: an integer 0-1000, got 2.5"):
        check_trials(2.5)
    with pytest.raises(InputError, match=r"--trial-seed: an integer 0 to 2\^63 - 1"):
        check_trials(1, 2**63)


@pytest.mark.slow
def test_urdf_hand_trials(tmp_path, capsys):
    """A URDF hand's grasps take trials the same way (the Panda on the box)."""
    path = tmp_path / "panda.json"
    argv = ["plan", "box", "--hand", "panda", "--samples", "2", "--top", "1", "--jobs", "1"]
    assert main([*argv, "--quiet", "-o", str(path)]) == 0
    capsys.readouterr()
    assert main(["simulate", str(path), "--trials", "2", "--jobs", "1", "--json"]) == 0
    line = json.loads(capsys.readouterr().out)
    assert line["trials"]["count"] == 2 and line["trials"]["successes"] == 2
