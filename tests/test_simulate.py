"""``cagegrasp simulate``: planned gripper grasps executed in MuJoCo (approach, close, lift,
hold), with known answers.

The known answer: a box pinched through its COM by two pads at ``tau_max`` each lifts when
``2 mu tau_max > m g`` (friction carries the weight) and stays on the table when not; the
threshold ``mu* = m g / (2 tau_max)`` (0.0168 for the 0.24 kg built-in box at 70 N) is
bracketed within 20 %: the grasp drops at 0.8 mu* and lifts at 1.25 mu*.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np
import pytest

from cagegrasp.errors import ExtraMissingError, InputError

mujoco = pytest.importorskip("mujoco")

from cagegrasp.planner.cli import main  # noqa: E402
from cagegrasp.planner.document import load_document  # noqa: E402
from cagegrasp.planner.physics.gripper_scene import task_from_document  # noqa: E402
from cagegrasp.planner.physics.simulate import (  # noqa: E402
    CAUSES,
    simulate_document,
    simulate_task,
)

G = 9.81


@pytest.fixture(scope="module")
def box_doc(tmp_path_factory):
    """A small plan of the built-in box on its table (3 grasps)."""
    path = tmp_path_factory.mktemp("sim") / "box.json"
    argv = ["plan", "box", "--samples", "4", "--top", "3", "--jobs", "1", "--quiet"]
    assert main([*argv, "-o", str(path)]) == 0
    return path


def _pinch(doc, mu: float, shift=(0.0, 0.0, 0.0)):
    """The box pinched across its 6 cm side through its COM (shifted by ``shift``, m, COM
    frame), approaching from above, at friction ``mu``."""
    task = task_from_document(doc, 1)
    # COM frame: the box is 0.10 x 0.06 x 0.04 m along x, y, z, the table under -z
    assert np.allclose(doc.scene.table.normal, [0, 0, 1])
    rot = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # x, y closing, z approach
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = shift
    return dataclasses.replace(task, pose=pose, friction=mu)


def test_pinch_through_com_lifts_at_mu_half(box_doc):
    doc = load_document(str(box_doc))
    out = simulate_task(_pinch(doc, 0.5))
    assert out.success, out.reason
    assert out.cause is None and out.phase is None
    assert out.rise_m == pytest.approx(0.2, abs=0.005)
    assert out.slip_m < 0.002 and out.rotation_rad < 0.01
    # force control at the limit: each pad squeezes with tau_max
    assert out.squeeze_N == pytest.approx([70.0, 70.0], rel=0.01)
    assert out.sim_time_s == pytest.approx(5.7)
    assert out.cpu_time_s < 5.0
    assert out.geometry == "box primitive"


def test_friction_threshold_bracketed(box_doc):
    doc = load_document(str(box_doc))
    threshold = doc.mass * G / (2 * doc.hand.tau_max)
    assert threshold == pytest.approx(0.0168, abs=1e-4)
    low = simulate_task(_pinch(doc, 0.8 * threshold))
    assert not low.success
    assert low.cause == "slipped" and low.phase == "lift"
    assert low.slip_m > 0.02 and low.rotation_rad < 0.26
    high = simulate_task(_pinch(doc, 1.25 * threshold))
    assert high.success, high.reason
    assert high.rise_m > 0.19


def test_pads_beside_the_object_miss(box_doc):
    doc = load_document(str(box_doc))
    out = simulate_task(_pinch(doc, 0.5, shift=(0.08, 0.0, 0.0)))  # past the 5 cm half-length
    assert not out.success
    assert (out.phase, out.cause) == ("close", "missed")
    assert out.squeeze_N == [0.0, 0.0]
    assert "closed without touching" in out.reason


def test_collision_on_approach_and_penetration(box_doc):
    doc = load_document(str(box_doc))
    # the TCP 1.5 cm above the COM with the fingers across the 10 cm side: a fingertip comes
    # down on the top face
    rot = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])
    task = _pinch(doc, 0.5)
    pose = task.pose.copy()
    pose[:3, :3] = rot
    out = simulate_task(dataclasses.replace(task, pose=pose))
    assert (out.phase, out.cause) == ("approach", "collided_on_approach")
    # a pre-grasp at the grasp (distance 0) inside the box: the pads start inside it
    pose[:3, 3] = [0.0, 0.0, 0.0]
    out = simulate_task(dataclasses.replace(task, pose=pose, pregrasp_m=0.0))
    assert (out.phase, out.cause) == ("start", "penetrating_at_start")
    assert set(CAUSES) >= {out.cause}


def test_document_grasps_deterministic_and_jobs(box_doc):
    doc = load_document(str(box_doc))
    one = simulate_document(doc, [1, 2], jobs=1)
    two = simulate_document(doc, [1, 2], jobs=2)
    for a, b in zip(one, two, strict=True):
        assert a.to_dict(timings=False) == b.to_dict(timings=False)
    assert [o.rank for o in one] == [1, 2]
    assert all(o.success for o in one)  # the planned box grasps at mu 0.5 lift


def test_cli_json_and_output_document(box_doc, tmp_path, capsys):
    out_path = tmp_path / "sim.json"
    argv = ["simulate", str(box_doc), "--top", "2", "--json", "--jobs", "1", "-o", str(out_path)]
    assert main(argv) == 0
    cap = capsys.readouterr()
    lines = [json.loads(x) for x in cap.out.splitlines()]
    assert [x["rank"] for x in lines] == [1, 2]
    keys = {"protocol", "rank", "success", "phase", "cause", "reason", "slip_m"}
    keys |= {"rotation_rad", "rise_m", "squeeze_N", "geometry", "sim_time_s", "cpu_time_s"}
    assert set(lines[0]) == keys
    saved = json.loads(out_path.read_text())
    sims = [g.get("simulation") for g in saved["grasps"]]
    assert sims[0]["protocol"] == "lift" and sims[0]["mujoco"] == mujoco.__version__
    assert sims[0]["outcome"]["success"] == lines[0]["success"]
    assert "cpu_time_s" not in sims[0]["outcome"]  # a document holds no timings
    assert sims[0]["settings"]["protocol"]["lift_m"] == 0.2
    assert sims[2] is None  # rank 3 was not simulated
    load_document(str(out_path))  # still a grasps document
    # the table
    assert main(["simulate", str(box_doc), "--rank", "1", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "1 of 1 grasps lifted and held" in text and "object: box primitive" in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--rank", "9"], "no grasp of rank 9"),
        (["--top", "7"], "--top 7:"),
    ],
)
def test_cli_bad_rank(box_doc, capsys, argv, message):
    assert main(["simulate", str(box_doc), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_cli_bad_input(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and len(err.strip().splitlines()) == 1
    spec = tmp_path / "spec.json"
    spec.write_text('{"dimension": 2}')
    assert main(["simulate", str(spec)]) == 2
    assert "not a cagegrasp.grasps/3 document" in capsys.readouterr().err


def test_cli_refuses_fingertip_document(tmp_path, capsys):
    path = tmp_path / "three.json"
    argv = ["plan", "box", "--hand", "three", "--samples", "2", "--top", "1", "--jobs", "1"]
    assert main([*argv, "--quiet", "-o", str(path)]) == 0
    capsys.readouterr()
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "not a gripper or URDF-hand document" in err and len(err.strip().splitlines()) == 1


def test_missing_extra_names_it(box_doc, monkeypatch, capsys):
    doc = load_document(str(box_doc))
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ExtraMissingError, match=r"cagegrasp\[physics\]"):
        simulate_document(doc, [1])
    assert main(["simulate", str(box_doc)]) == 2
    err = capsys.readouterr().err
    assert "cagegrasp[physics]" in err and len(err.strip().splitlines()) == 1


def test_unknown_protocol_and_setting(box_doc):
    doc = load_document(str(box_doc))
    with pytest.raises(InputError, match="unknown protocol"):
        simulate_document(doc, [1], protocol="shake")
    with pytest.raises(InputError, match="unknown simulation settings: lift_cm"):
        simulate_document(doc, [1], settings={"lift_cm": 20})


def test_object_geometry_of_non_convex_builtin_is_its_hull(tmp_path):
    from cagegrasp.planner.physics.gripper_scene import object_geometry

    path = tmp_path / "torus.json"
    argv = ["plan", "torus", "--samples", "2", "--top", "1", "--jobs", "1", "--quiet"]
    assert main([*argv, "-o", str(path)]) == 0
    geo = object_geometry(load_document(str(path)))
    assert geo.kind == "convex hull" and "convex hull of a non-convex mesh" in geo.note
    assert len(geo.parts) == 1 and len(geo.parts[0]) <= 1000


@pytest.mark.slow
def test_vhacd_mesh_as_its_parts(tmp_path):
    """pybullet's VHACD duck (the 'meshes' extra): its 5 bodies become 5 convex parts in the
    document's COM frame, and the top grasp lifts (3 s at load 3.5)."""
    import os

    from cagegrasp.planner.physics.gripper_scene import object_geometry

    data = pytest.importorskip("pybullet_data", reason="the 'meshes' extra (pybullet_data)")
    path = tmp_path / "duck.json"
    mesh = os.path.join(data.getDataPath(), "duck_vhacd.obj")
    argv = ["plan", mesh, "--units", "m", "--scale", "0.05", "--samples", "6", "--top", "2"]
    assert main([*argv, "--jobs", "1", "--quiet", "-o", str(path)]) == 0
    doc = load_document(str(path))
    geo = object_geometry(doc)
    assert geo.kind == "convex parts" and len(geo.parts) == 5
    lo, hi = doc.object.mesh.bounds
    allv = np.vstack(geo.parts)
    assert np.allclose(allv.min(axis=0), lo, atol=2e-3)
    assert np.allclose(allv.max(axis=0), hi, atol=2e-3)
    (out,) = simulate_document(doc, [1])
    assert out.success, out.reason
