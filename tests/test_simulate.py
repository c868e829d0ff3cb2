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
    PULL_DIRECTIONS,
    SHAKE,
    TUG,
    pull_verdict,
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


def _pull_kinds(task) -> dict:
    """Per pull direction of the pinch: ``closing`` (along the closing axis), ``up``,
    ``down`` or ``side`` (horizontal, along the pads)."""
    closing = (task.object_pose[:3, :3] @ task.pose[:3, :3])[:, 1]
    kinds = {}
    for name, u in PULL_DIRECTIONS.items():
        u = np.asarray(u)
        if abs(u @ closing) > 0.99:
            kinds[name] = "closing"
        elif abs(u[2]) > 0.99:
            kinds[name] = "up" if u[2] > 0 else "down"
        else:
            kinds[name] = "side"
    return kinds


def test_tug_break_away_forces_are_the_friction_limits(box_doc):
    """Pulls on a box pinched through its COM at mu 0.05 (friction capacity 2 mu tau = 7 N):
    down it breaks away at 2 mu tau - m g, up at 2 mu tau + m g, sideways along the pads at
    sqrt((2 mu tau)^2 - (m g)^2); along the closing axis the pads hold to the cap.  The
    simulation reads each 1-10 % past the exact value (the onset of the slide)."""
    doc = load_document(str(box_doc))
    task = _pinch(doc, 0.05)
    out = simulate_task(task, "tug")
    weight, capacity = doc.mass * G, 2 * 0.05 * doc.hand.tau_max
    exact = {
        "down": capacity - weight,
        "up": capacity + weight,
        "side": np.sqrt(capacity**2 - weight**2),
    }
    kinds = _pull_kinds(task)
    assert sorted(kinds.values()) == ["closing", "closing", "down", "side", "side", "up"]
    for pull in out.pulls:
        kind = kinds[pull["direction"]]
        if kind == "closing":
            assert pull["broke_at_N"] is None
        else:
            assert exact[kind] <= pull["broke_at_N"] <= 1.1 * exact[kind], pull
    assert out.success  # every pull held 1 g x mass
    assert out.disturbance_N == min(p["broke_at_N"] for p in out.pulls if p["broke_at_N"])
    assert out.disturbance_capped is False
    assert out.sim_time_s > 5.7  # the pulls' time counts


def test_tug_at_mu_half_holds_to_the_cap_and_low_friction_tugs_out(box_doc):
    doc = load_document(str(box_doc))
    weight = doc.mass * G
    strong = simulate_task(_pinch(doc, 0.5), "tug")
    assert strong.success and strong.disturbance_capped
    assert strong.disturbance_N == pytest.approx(10.0 * weight)
    assert all(p["broke_at_N"] is None for p in strong.pulls)
    # mu 0.03: lifts (2 mu tau = 4.2 N > m g = 2.35 N), but a 1 g pull down needs 4.7 N
    weak = simulate_task(_pinch(doc, 0.03), "tug")
    assert (weak.phase, weak.cause) == ("tug", "tugged_out")
    assert weak.disturbance_N < weight and "along" in weak.reason
    # a grasp that fails before the pulls held no pull
    missed = simulate_task(_pinch(doc, 0.5, shift=(0.08, 0.0, 0.0)), "tug")
    assert missed.cause == "missed" and missed.disturbance_N == 0.0 and missed.pulls is None


def test_shake_threshold_bracketed(box_doc):
    """The vertical shake's peak acceleration a = A (2 pi f)^2 = 3.2 m/s^2 adds to g: the
    pinch through the COM holds it when 2 mu tau > m (g + a), mu > 0.0222."""
    doc = load_document(str(box_doc))
    p = SHAKE
    a = p["shake_amplitude_m"] * (2 * np.pi * p["shake_hz"]) ** 2
    threshold = doc.mass * (G + a) / (2 * doc.hand.tau_max)
    low = simulate_task(_pinch(doc, 0.9 * threshold), "shake")
    assert (low.phase, low.cause) == ("shake", "shaken_out")
    assert "along z" in low.reason and 4.0 < low.shake_survived_s < 6.0
    high = simulate_task(_pinch(doc, 1.15 * threshold), "shake")
    assert high.success, high.reason
    assert high.shake_survived_s == pytest.approx(3 * p["shake_s"])
    assert high.disturbance_N is None and high.pulls is None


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
    keys |= {"disturbance_N", "disturbance_capped", "pulls", "shake_survived_s"}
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
    assert "not a cagegrasp.grasps/4 document" in capsys.readouterr().err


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
        simulate_document(doc, [1], protocol="wiggle")
    with pytest.raises(InputError, match="unknown simulation settings: lift_cm"):
        simulate_document(doc, [1], settings={"lift_cm": 20})


def test_non_convex_object_as_its_cached_coacd_parts(tmp_path, monkeypatch):
    """The built-in L (non-convex, no decomposition in its file) becomes its CoACD parts; the
    second time they come from the cache (CoACD is not called), and a damaged cache file is
    decomposed again, to the same parts."""
    pytest.importorskip("coacd", reason="the 'physics' extra (coacd)")
    import coacd

    from cagegrasp.planner.physics import decomposition
    from cagegrasp.planner.physics.gripper_scene import object_geometry

    monkeypatch.setenv("CAGEGRASP_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "l.json"
    argv = ["plan", "l", "--samples", "2", "--top", "1", "--jobs", "1", "--quiet"]
    assert main([*argv, "-o", str(path)]) == 0
    doc = load_document(str(path))
    geo = object_geometry(doc)
    assert geo.kind == "convex parts" and "CoACD decomposition" in geo.note
    assert len(geo.parts) == 2  # the L's two bars
    (cached,) = (tmp_path / "cache").iterdir()
    assert cached.name.startswith("coacd-") and cached.suffix == ".npz"
    with monkeypatch.context() as m:
        m.setattr(coacd, "run_coacd", lambda *a, **k: pytest.fail("not from the cache"))
        again = object_geometry(load_document(str(path)))
    for a, b in zip(geo.parts, again.parts, strict=True):
        np.testing.assert_array_equal(a, b)
    whole = cached.read_bytes()
    mesh = doc.object.mesh
    for damaged in (b"not an npz", whole[: len(whole) // 2]):  # garbage, a truncated zip
        cached.write_bytes(damaged)
        parts, from_cache = decomposition.convex_parts(mesh.vertices, mesh.faces)
        assert not from_cache and len(parts) == 2
        assert len(decomposition._read(str(cached))) == 2  # rewritten whole
    assert decomposition.convex_parts(mesh.vertices, mesh.faces)[1]


def test_missing_coacd_names_the_extra(monkeypatch):
    from cagegrasp.planner.physics.decomposition import convex_parts

    monkeypatch.setitem(sys.modules, "coacd", None)
    with pytest.raises(ExtraMissingError, match=r"coacd: pip install 'cagegrasp\[physics\]'"):
        convex_parts(np.zeros((4, 3)), np.zeros((4, 3), dtype=int))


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


def test_cli_tug_table_and_section(box_doc, tmp_path, capsys):
    out_path = tmp_path / "tug.json"
    argv = ["simulate", str(box_doc), "--rank", "1", "--protocol", "tug", "--quiet"]
    assert main([*argv, "-o", str(out_path)]) == 0
    text = capsys.readouterr().out
    assert "held 1 g pulls" in text and "pull held [N]" in text
    sim = json.loads(out_path.read_text())["grasps"][0]["simulation"]
    assert sim["protocol"] == "tug" and sim["settings"]["protocol"]["tug_g"] == 1.0
    assert len(sim["outcome"]["pulls"]) == 6


def test_pull_verdict_with_a_break_at_the_cap():
    """A pull that broke away at the cap itself (its last chunk) beside pulls that held: the
    weakest is the one that broke (a crash of the first suite that simulated the cup)."""
    weight, cap = 2.0, TUG["tug_max_g"] * 2.0
    pulls = [{"direction": "+x", "broke_at_N": None}, {"direction": "-x", "broke_at_N": cap}]
    result = {}
    assert pull_verdict(pulls, weight, TUG, result) is None
    assert result["disturbance_N"] == cap and result["disturbance_capped"] is False
    pulls.append({"direction": "+z", "broke_at_N": 1.5})  # under 1 g x mass
    phase, cause, reason = pull_verdict(pulls, weight, TUG, result)
    assert (phase, cause) == ("tug", "tugged_out") and "along +z" in reason
    assert result["disturbance_N"] == 1.5
    held = [{"direction": "+x", "broke_at_N": None}]
    assert pull_verdict(held, weight, TUG, result) is None
    assert result["disturbance_N"] == cap and result["disturbance_capped"] is True
