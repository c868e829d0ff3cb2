"""``cagegrasp simulate`` on URDF-hand documents (the ``panda`` and ``allegro`` presets of the
``robots`` extra): the planner's links in MuJoCo, and known answers.

The known answer: the Panda hand pinching the built-in box (0.24 kg) through its COM across
its 6 cm side with its two 70 N jaws lifts it when ``2 mu tau_max > m g`` and drops it when
not; the threshold ``mu* = m g / (2 tau_max) = 0.0168`` is bracketed within 20 % (it drops
at 0.3 mu* and 0.8 mu*, lifts at 1.25 mu* and at mu 0.5), as the gripper's.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from extras import needs_robots

from cagegrasp.errors import InputError

mujoco = pytest.importorskip("mujoco")


pytestmark = needs_robots

from cagegrasp.objects.urdf_kinematics import kinematic_hand  # noqa: E402
from cagegrasp.planner.cli import main  # noqa: E402
from cagegrasp.planner.document import load_document  # noqa: E402
from cagegrasp.planner.physics.hand_scene import (  # noqa: E402
    HAND_SCENE,
    hand_task_from_document,
)
from cagegrasp.planner.physics.simulate import (  # noqa: E402
    CAUSES,
    simulate_document,
    simulate_task,
)

G = 9.81


def _plan(tmp_path_factory, obj: str, hand: str, samples: str, top: str):
    path = tmp_path_factory.mktemp("simhand") / f"{hand}_{obj}.json"
    argv = ["plan", obj, "--hand", hand, "--samples", samples, "--seed", "2", "--top", top]
    assert main([*argv, "--jobs", "1", "--quiet", "-o", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def panda_box(tmp_path_factory):
    """A small Panda plan of the built-in box on its table (3 grasps; the top 2 hold)."""
    return _plan(tmp_path_factory, "box", "panda", "6", "3")


@pytest.fixture(scope="module")
def allegro_box(tmp_path_factory):
    """A small Allegro plan of the built-in box (2 grasps)."""
    return _plan(tmp_path_factory, "box", "allegro", "10", "2")


def _links_in_mujoco(path, rank: int):
    """The MuJoCo scene of a grasp with the palm and joints set at the planned grasp, and the
    planner's placements of the hand's geometries there (world frame)."""
    doc = load_document(str(path))
    task = hand_task_from_document(doc, rank)
    scene = task.build()
    m = scene.model
    d = mujoco.MjData(m)
    d.qpos[scene.joint_qpos] = task.configuration
    d.qpos[list(scene.hand_joints)] = task.grasp_world[:3, 3] - scene.pregrasp_tcp
    mujoco.mj_forward(m, d)
    kin = kinematic_hand(task.hand)
    placed = [task.grasp_world @ p for p in kin.placements(task.configuration)]
    return scene, m, d, kin, placed


@pytest.mark.parametrize("which", ["panda_box", "allegro_box"])
def test_links_are_where_the_planner_puts_them(which, request):
    """At the planned configuration, every MuJoCo geom of the hand is where pinocchio (the
    planner's model) places the link geometry: primitives by pose, a mesh by its vertices."""
    scene, m, d, kin, placed = _links_in_mujoco(request.getfixturevalue(which), 1)
    ids = sorted(scene.hand_geoms)
    assert len(ids) == len(kin.geometries)
    for gid, g, p in zip(ids, kin.geometries, placed, strict=True):
        assert scene.geom_label(gid) == g.link
        if g.shape == "mesh":  # MuJoCo moves a mesh's frame to its inertial frame
            adr, n = m.mesh_vertadr[m.geom_dataid[gid]], m.mesh_vertnum[m.geom_dataid[gid]]
            ours = m.mesh_vert[adr : adr + n] @ d.geom_xmat[gid].reshape(3, 3).T
            ours = ours + d.geom_xpos[gid]
            theirs = g.vertices @ p[:3, :3].T + p[:3, 3]
            assert np.allclose(ours.min(axis=0), theirs.min(axis=0), atol=1e-6)
            assert np.allclose(ours.max(axis=0), theirs.max(axis=0), atol=1e-6)
        else:
            assert np.allclose(d.geom_xpos[gid], p[:3, 3], atol=1e-9)
            assert np.allclose(d.geom_xmat[gid].reshape(3, 3), p[:3, :3], atol=1e-9)
    # joint limits and force caps are the planner's
    for k, name in enumerate(kin.joint_names):
        jid = m.joint(f"joint {name}").id
        assert tuple(m.jnt_range[jid]) == pytest.approx((kin.lower[k], kin.upper[k]))
        cap = m.actuator(f"servo {name}").forcerange[1]
        finger = next(i for i, c in enumerate(kin.hand.chains) if name in c.joints)
        tau = kin.tau_max[finger][kin.hand.chains[finger].joints.index(name)]
        assert cap == pytest.approx(tau)
    assert m.neq == len(kin.couplings)  # the URDF's <mimic> joints


def test_panda_box_top_grasp_lifts(panda_box):
    doc = load_document(str(panda_box))
    (out,) = simulate_document(doc, [1])
    assert out.success, out.reason
    assert out.cause is None and out.phase is None
    assert out.rise_m == pytest.approx(0.2, abs=0.005)
    assert out.slip_m < 0.01
    assert out.squeeze_N == pytest.approx([70.0, 70.0], rel=0.03)  # each jaw at tau_max
    assert out.geometry == "box primitive"
    assert out.cpu_time_s < 5.0


def _panda_pinch(doc, mu: float):
    """The box pinched by the Panda across its 6 cm side through its COM, approaching from
    above, at friction ``mu``: the hand's centre (between the rubber tips) at the COM, the
    jaws 0.02 mm inside y = +-q (test_urdf_hands' cross-check with the built-in gripper)."""
    task = hand_task_from_document(doc, 1)
    assert np.allclose(doc.scene.table.normal, [0, 0, 1])
    rot = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # z approach, y closing
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = -rot @ np.asarray(doc.hand.centre, dtype=float)
    return dataclasses.replace(
        task,
        pose=pose,
        configuration=np.full(2, 0.03002),
        preshape=np.full(2, 0.04),
        fingers=(0, 1),
        friction=mu,
    )


def test_panda_pinch_through_com_drops_below_threshold_and_lifts_at_mu_half(panda_box):
    doc = load_document(str(panda_box))
    threshold = doc.mass * G / (2 * 70.0)
    assert threshold == pytest.approx(0.0168, abs=1e-4)
    for mu in (0.3 * threshold, 0.8 * threshold):
        low = simulate_task(_panda_pinch(doc, mu))
        assert not low.success
        assert (low.phase, low.cause) == ("lift", "slipped")
        assert low.slip_m > 0.02 and low.rotation_rad < 0.01
        assert low.squeeze_N == pytest.approx([70.0, 70.0], rel=0.01)
    for mu in (1.25 * threshold, 0.5):
        high = simulate_task(_panda_pinch(doc, mu))
        assert high.success, high.reason
        assert high.rise_m > 0.19 and high.slip_m < 0.002
        assert high.squeeze_N == pytest.approx([70.0, 70.0], rel=0.01)


def test_allegro_outcome_is_valid_and_deterministic(allegro_box):
    doc = load_document(str(allegro_box))
    one = simulate_document(doc, [1, 2], jobs=1)
    two = simulate_document(doc, [1, 2], jobs=2)
    for a, b in zip(one, two, strict=True):
        assert a.to_dict(timings=False) == b.to_dict(timings=False)
        assert a.success or a.cause in CAUSES
        assert a.success == (a.cause is None)
        assert a.squeeze_N is None or len(a.squeeze_N) == len(
            [f for f in doc.grasp(a.rank).grasp.fingers if f.name != "palm"]
        )
        assert a.cpu_time_s < 5.0
    # every finger planned in contact touching is the stricter rule: what passes it passes
    # the default (two of them)
    strict = simulate_document(doc, [1, 2], jobs=1, settings={"min_fingers_touching": 99})
    for a, b in zip(strict, one, strict=True):
        assert b.success or not a.success


@pytest.mark.slow
def test_allegro_cylinder_top_grasps_lift(tmp_path_factory):
    """The Allegro's top-5 cylinder grasps (fingers around it) lift and hold, but for at most
    one: which one fails depends on the closing's servo settings (at a servo period of 10
    steps rank 2 is squeezed out, at 30 rank 1 rotates out of the grip during the hold), the
    count does not."""
    path = _plan(tmp_path_factory, "cylinder", "allegro", "10", "5")
    outs = simulate_document(load_document(str(path)), [1, 2, 3, 4, 5])
    lifted = [o for o in outs if o.success]
    assert len(lifted) >= 4, [o.reason for o in outs]
    assert all(o.rise_m > 0.19 for o in lifted)
    assert all(o.cause in CAUSES for o in outs if not o.success)


def test_cli_on_a_panda_document(panda_box, tmp_path, capsys):
    out_path = tmp_path / "sim.json"
    argv = ["simulate", str(panda_box), "--top", "1", "--json", "--jobs", "1", "-o", str(out_path)]
    assert main(argv) == 0
    line = json.loads(capsys.readouterr().out.splitlines()[0])
    assert line["rank"] == 1 and line["success"]
    saved = json.loads(out_path.read_text())
    sim = saved["grasps"][0]["simulation"]
    assert sim["settings"]["scene"] == json.loads(json.dumps(HAND_SCENE))
    assert sim["mujoco"] == mujoco.__version__ and sim["outcome"]["success"]
    load_document(str(out_path))  # still a grasps document


def test_settings_of_the_other_scene_are_refused(panda_box):
    doc = load_document(str(panda_box))
    with pytest.raises(InputError, match="unknown simulation settings: finger_kp_N_per_m"):
        simulate_document(doc, [1], settings={"finger_kp_N_per_m": 1e4})


def test_a_hand_description_whose_names_meet_the_scenes(tmp_path):
    """A URDF hand of one's own (the test mimic jaw) whose joints are named ``hx`` (the
    mount's name) and ``a&"b`` (XML to escape): planned, simulated, lifted."""
    import os

    hands = os.path.join(os.path.dirname(__file__), "data", "hands")
    text = open(os.path.join(hands, "mimic_jaw.urdf")).read()
    text = text.replace('"slide0"', '"hx"').replace('"slide1"', '"a&amp;&quot;b"')
    (tmp_path / "jaw.urdf").write_text(text)
    data = json.load(open(os.path.join(hands, "mimic_jaw.hand.json")))
    data["urdf"] = "jaw.urdf"
    data["fingers"][0]["joints"] = ["hx"]
    data["fingers"][1]["joints"] = ['a&"b']
    (tmp_path / "jaw.hand.json").write_text(json.dumps(data))
    path = tmp_path / "g.json"
    argv = ["plan", "box", "--hand", str(tmp_path / "jaw.hand.json"), "--samples", "8"]
    assert (
        main([*argv, "--seed", "2", "--top", "1", "--jobs", "1", "--quiet", "-o", str(path)]) == 0
    )
    doc = load_document(str(path))
    assert doc.grasp(1).status == "holds"
    (out,) = simulate_document(doc, [1])
    assert out.success, out.reason
    assert out.squeeze_N == pytest.approx([70.0, 70.0], rel=0.03)
