"""The planner on built-in objects: contacts on the surface, no penetration, ranking, specs,
determinism, and the paper's square."""

import itertools
import json
import math

import numpy as np
import pytest
from schema3 import contacts_of, fingertips_of

from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.rays import RayCaster
from cagegrasp.planner.cli import main
from cagegrasp.planner.collision import CLEARANCE_FRACTION
from cagegrasp.planner.planning import plan
from cagegrasp.planner.sampler import edge_midpoints
from cagegrasp.planner.scene import Scene, table_for
from cagegrasp.quality import robustness
from cagegrasp.quality.spec import parse_spec

CASES = [("box", "three"), ("cup", "three"), ("torus", "four"), ("cylinder", "three")]


@pytest.fixture(scope="module")
def plans():
    out = {}
    for name, hand in CASES:
        obj = builtin_object(name)
        scene = Scene(table_for(obj)) if name != "torus" else Scene()
        res = plan(obj, hand_preset(hand), samples=25, seed=3, top=25, scene=scene)
        out[(name, hand)] = (obj, res.document())
    return out


def _surface_distance(mesh, p):
    """Distance from p to the nearest triangle whose plane passes within it (exact for points
    on a face), and that face's inward normal."""
    tris = mesh.triangles
    n = mesh.face_normals
    dist_plane = np.abs(np.einsum("ij,ij->i", p - tris[:, 0], n))
    # barycentric inside test on the projected point
    q = p - ((p - tris[:, 0]) * n).sum(1, keepdims=True) * n
    v0, v1, v2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0], q - tris[:, 0]
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = d00 * d11 - d01 * d01
    b = (d11 * d20 - d01 * d21) / den
    c = (d00 * d21 - d01 * d20) / den
    inside = (b >= -1e-9) & (c >= -1e-9) & (b + c <= 1 + 1e-9)
    k = int(np.argmin(np.where(inside, dist_plane, np.inf)))
    return float(dist_plane[k]), -n[k]


def _inside(mesh, point) -> bool:
    """Point in mesh by ray parity (three rays must agree), independent of FCL."""
    votes = 0
    caster = RayCaster(mesh.triangles)
    for direction in ([0.577, 0.577, 0.578], [-0.3, 0.8, 0.52], [0.1, -0.2, -0.975]):
        d = np.asarray(direction) / np.linalg.norm(direction)
        hits = 0
        origin = np.asarray(point, dtype=float)
        for _ in range(64):
            t, k = caster.hit(origin, d)
            if k < 0:
                break
            hits += 1
            origin = origin + (t + 1e-9) * d
        votes += hits % 2
    return votes >= 2


@pytest.mark.parametrize("case", CASES)
def test_contacts_on_surface_with_inward_normals(plans, case):
    obj, doc = plans[case]
    assert doc["grasps"]
    for g in doc["grasps"]:
        for c in contacts_of(g):
            p = np.array(c["position_com_m"])
            dist, inward = _surface_distance(obj.mesh, p)
            assert dist <= 1e-6 * obj.size
            np.testing.assert_allclose(c["normal"], inward, atol=1e-9)


@pytest.mark.parametrize("case", CASES)
def test_no_finger_penetrates(plans, case):
    obj, doc = plans[case]
    hand = hand_preset(case[1])
    shrink = CLEARANCE_FRACTION * obj.size
    for g in doc["grasps"]:
        segs = []
        for f in fingertips_of(g):
            p, n, m = (np.array(x) for x in f)
            centre = p - hand.tip_radius * n
            segs.append((centre, centre - hand.body_length * m))
            # points of the finger's axis (inside its body) must lie outside the object
            for s in np.linspace(0.0, 1.0, 7):
                q = centre - s * hand.body_length * m
                assert not _inside(obj.mesh, q), (case, g["rank"], s)
            table = doc["scene"]["table"]
            if table is not None:  # no finger below the table (the bodies are shrunk)
                up, h = np.array(table["normal"]), table["height_m"]
                end = centre - hand.body_length * m
                assert centre @ up - h >= hand.tip_radius - shrink - 1e-9
                assert end @ up - h >= hand.body_radius - shrink - 1e-9
        radius = np.full(25, hand.body_radius)
        radius[0] = hand.tip_radius
        for i in range(len(segs)):  # finger bodies apart from each other (sampled axes)
            for j in range(i + 1, len(segs)):
                a = np.linspace(*segs[i], 25)
                b = np.linspace(*segs[j], 25)
                dist = np.linalg.norm(a[:, None] - b[None], axis=2)
                assert (dist >= radius[:, None] + radius[None, :] - 2 * shrink - 1e-9).all()


@pytest.mark.parametrize("case", CASES)
def test_ranking_sorted_and_specs_reproduce(plans, case):
    _, doc = plans[case]
    grasps = doc["grasps"]
    assert [g["rank"] for g in grasps] == list(range(1, len(grasps) + 1))
    holds = [g["holds"] for g in grasps]
    assert holds == sorted(holds, reverse=True)
    z = [math.inf if g["all_blocked"] else g["min"] for g in grasps if g["holds"]]
    assert all(a >= b * (1 - 1e-6) for a, b in itertools.pairwise(z))
    for g in grasps[:4]:
        parsed = parse_spec(g["spec"])
        again = robustness(parsed.grasp, parsed.directions).to_dict()
        assert again["holds"] == g["holds"]
        assert [p["blocked"] for p in again["profile"]] == [p["blocked"] for p in g["profile"]]
        # the spec's vectors are normalised again on parsing: equal to the LPs' accuracy
        for a, b in zip(again["profile"], g["profile"], strict=True):
            assert (a["value"] is None) == (b["value"] is None)
            if a["value"] is not None:
                assert a["value"] == pytest.approx(b["value"], rel=1e-9)


def test_same_seed_same_bytes_across_jobs(tmp_path):
    outs = []
    for jobs in (1, 2, 1):
        path = tmp_path / f"out{len(outs)}.json"
        args = [
            "plan",
            "box",
            "--samples",
            "6",
            "--seed",
            "5",
            "--jobs",
            str(jobs),
            "-o",
            str(path),
            "--quiet",
        ]
        assert main(args) == 0
        outs.append(path.read_bytes())
    assert outs[0] == outs[1] == outs[2]
    other = tmp_path / "other.json"
    args = ["plan", "box", "--samples", "6", "--seed", "6"]
    assert main([*args, "-o", str(other), "--quiet"]) == 0
    assert other.read_bytes() != outs[0]
    doc = json.loads(outs[0])
    assert doc["schema"] == "cagegrasp.grasps/4"
    assert doc["object"]["source"] == "builtin:box"


def test_paper_square_midpoints_ranking():
    """Three fingers at the square's edge midpoints: Fig. 1(a) first, Fig. 1(b) last (Table 1)."""
    obj = builtin_object("square")
    hand = hand_preset("three").with_overrides(tau_max=40.0, tip_radius=0.01)
    res = plan(
        obj, hand, samples=10, friction=0.3, gravity=[0.0, -9.8], top=10, points=edge_midpoints(obj)
    )
    grasps = res.document()["grasps"]
    assert len(grasps) == 4

    def edges(g):
        names = {(0, -1): "bottom", (-1, 0): "left", (0, 1): "top", (1, 0): "right"}
        return {names[tuple(np.round(c["position_com_m"]).astype(int))] for c in contacts_of(g)}

    assert edges(grasps[0]) == {"bottom", "left", "right"}  # Fig. 1(a)
    assert edges(grasps[-1]) == {"left", "top", "right"}  # Fig. 1(b)
    assert grasps[0]["min"] == pytest.approx(24.23, abs=0.01)
    assert grasps[-1]["min"] == pytest.approx(10.18, abs=0.01)


def test_objects_command(capsys):
    assert main(["objects"]) == 0
    out = capsys.readouterr().out
    for name in ("square", "t", "box", "cylinder", "sphere", "l", "torus", "cup"):
        assert f"\n{name} " in "\n" + out


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    from cagegrasp import fileio

    path = tmp_path / "grasps.json"
    path.write_text('{"old": true}\n')

    def broken_fsync(fd):
        raise KeyboardInterrupt  # as if Ctrl-C arrived while writing

    monkeypatch.setattr(fileio.os, "fsync", broken_fsync)
    with pytest.raises(KeyboardInterrupt):
        fileio.write_json(str(path), {"new": True})
    assert path.read_text() == '{"old": true}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["grasps.json"]


def test_show_writes_png_and_html(tmp_path):
    out = tmp_path / "g.json"
    args = ["plan", "cylinder", "--samples", "8"]
    assert main([*args, "-o", str(out), "--quiet"]) == 0
    assert main(["show", str(out), "--top", "2"]) == 0
    png = (tmp_path / "g.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000
    html = (tmp_path / "g.html").read_text()
    assert "<html" in html.lower() and len(html) > 10000


def test_show_rejects_other_json(tmp_path, capsys):
    p = tmp_path / "x.json"
    p.write_text('{"schema": "something else"}')
    assert main(["show", str(p)]) == 2
    assert "not a cagegrasp.grasps/4 document" in capsys.readouterr().err


def test_hand_file(tmp_path, capsys):
    from cagegrasp.objects.hands import hand_from_file

    p = tmp_path / "hand.json"
    p.write_text('{"preset": "parallel", "compliance": 0.002, "tau_max": null}')
    hand = hand_from_file(str(p))
    assert hand.kind == "gripper" and hand.compliance == 0.002 and hand.tau_max is None
    assert hand.stroke == 0.08  # the franka preset
    p.write_text('{"kind": "gripper", "name": "g", "stroke": 0.05}')
    assert main(["plan", "box", "--hand", str(p), "--quiet"]) == 2
    assert "missing key 'finger_length'" in capsys.readouterr().err
    p.write_text('{"preset": "three", "fingres": 3}')
    assert main(["plan", "box", "--hand", str(p), "--quiet"]) == 2
    assert "unknown key 'fingres'" in capsys.readouterr().err
