"""The measure under uncertainty with URDF hands (``plan --hand H --uncertainty N``): each
planned grasp's palm moved by the perturbation, the hand's approach from its pre-grasp and the
closing of its fingers again onto the moved object, the measure again.

The known answer: with no perturbation at all (``position_sigma_m``, ``rotation_sigma_rad``
and ``friction_drop`` 0) every re-closing is the planned grasp: the approach, from
``pregrasp`` back from the planned palm pose, ends exactly there (the table, as high below the
palm as planned, does not stop it; a touch of the object a step short of it neither), and the
fingers close to the planned joint values (onto the table raised by the plan's safety margin
as when it was planned), to the last bit; the Panda's centring jaws centre the palm again, to
their tolerance.  So a grasp that holds holds under every perturbation, with its own ``min``,
and one that does not hold under none.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from extras import needs_robots

pytest.importorskip("pinocchio", reason="URDF hands need pinocchio")

from cagegrasp.errors import InputError
from cagegrasp.objects.hands import load_hand
from cagegrasp.objects.loading import load_object
from cagegrasp.planner.cli import main
from cagegrasp.planner.hands import hand_kind
from cagegrasp.planner.planning import plan
from cagegrasp.planner.scene import Scene, table_for
from cagegrasp.planner.uncertainty import (
    UNCERTAINTY,
    check_uncertainty,
    evaluate_perturbed,
)
from cagegrasp.quality import parse_directions

HANDS = os.path.join(os.path.dirname(__file__), "data", "hands")
THREE = os.path.join(HANDS, "three_finger.hand.json")

#: no perturbation: every draw is the planned pose and friction
NONE = {"position_sigma_m": 0.0, "rotation_sigma_rad": 0.0, "friction_drop": 0.0}


def test_urdf_plan_under_uncertainty_same_bytes_for_jobs(tmp_path):
    docs = []
    for jobs in ("1", "2"):
        path = tmp_path / f"u{jobs}.json"
        argv = ["plan", "box", "--hand", THREE, "--samples", "8", "--seed", "2", "--top", "4"]
        assert main([*argv, "--uncertainty", "3", "--jobs", jobs, "--quiet", "-o", str(path)]) == 0
        docs.append(path.read_bytes())
    assert docs[0] == docs[1]
    doc = json.loads(docs[0])
    assert doc["uncertainty"] == {**UNCERTAINTY, "samples": 3}
    assert doc["perturbed"] >= len(doc["grasps"])
    keys = []
    for g in doc["grasps"]:
        r = g["robust"]
        assert r["samples"] == 3 and sum(r["outcomes"].values()) == 3
        assert r["holds"] == (r["p_hold"] >= 0.5)
        assert r["outcomes"]["failed"] == 0  # no re-closing or measure raised
        keys.append((not r["holds"], g["nominal_rank"]))
    assert keys == sorted(keys)  # those that hold robustly first, each group in nominal order


def _known_answer(hand, samples: int, rel: float):
    obj = load_object("box")
    scene = Scene(table_for(obj, "stable"))
    u = {"samples": 3, **NONE}
    res = plan(
        obj, hand, samples=samples, seed=2, top=2, scene=scene, uncertainty=u, exhaustive=True
    )
    assert res.perturbed == len(res.grasps)
    statuses = set()
    for pg in res.grasps:
        st = pg.robust
        assert st is not None and st.samples == 3 and sum(st.outcomes.values()) == 3
        statuses.add(pg.status)
        if pg.status == "holds":
            assert st.outcomes["holds"] == 3 and st.p_hold == 1.0 and st.holds
            assert pg.z is not None
            assert st.min_q_N == pytest.approx(pg.z, rel=rel, abs=1e-9)
        else:
            assert st.outcomes["does_not_hold"] == 3 and st.p_hold == 0.0
    assert statuses == {"holds", "does_not_hold"}  # both answers are checked
    # the robust verdict is the nominal one: the robust ranking is the nominal ranking
    assert [pg.nominal_rank for pg in res.grasps] == list(range(1, len(res.grasps) + 1))


def test_without_perturbation_every_re_closing_is_the_planned_grasp():
    _known_answer(load_hand(THREE), samples=8, rel=1e-9)


@needs_robots
def test_without_perturbation_the_panda_re_closes_to_its_planned_grasp():
    """The Panda's mimic jaws centre the palm between their touches as they close: the
    re-closing centres it again, at the planned pose to a micrometre (the centring's own
    tolerance), and its ``min`` to 1e-5 of the planned one."""
    _known_answer(load_hand("panda"), samples=6, rel=1e-5)


@pytest.mark.parametrize(
    ("name", "seed", "samples"),
    [
        ("box", 2, 3),
        # near the table: the plan's approach stopped within the table margin (the sphere's
        # 6th grasp), or the re-closing's met the object a step short of the planned pose
        # (the torus's), before the re-closing went on to it
        ("sphere", 3, 20),
        ("torus", 1, 20),
    ],
)
def test_the_re_closing_at_the_planned_pose_gives_the_planned_configuration(name, seed, samples):
    obj = load_object(name)
    hand = load_hand(THREE)
    scene = Scene(table_for(obj, "stable"))
    res = plan(obj, hand, samples=samples, seed=seed, scene=scene)  # the default margin
    assert len(res.grasps) >= 3
    reclose = hand_kind(hand).recloser(obj, scene.table, safety_margin=res.settings.safety_margin_m)
    for pg in res.grasps:
        again, push = reclose(pg.candidate.pose, res.settings.friction)
        assert push == 0.0
        assert again.finger_ids == pg.candidate.finger_ids, pg.rank
        np.testing.assert_allclose(again.pose, pg.candidate.pose, rtol=0, atol=1e-8)
        np.testing.assert_allclose(
            again.configuration, pg.candidate.configuration, rtol=0, atol=1e-8
        )
        np.testing.assert_allclose(again.positions, pg.candidate.positions, rtol=0, atol=1e-8)


def test_a_re_closing_that_gives_no_grasp_counts_as_misses_or_rejected():
    """The palm 1 m away: no link touches (``misses_object``: misses); pushed 6 cm along its
    approach, the open hand at its pre-grasp is already in the object (``approach_blocked``:
    rejected)."""
    obj = load_object("box")
    hand = load_hand(THREE)
    res = plan(obj, hand, samples=1, seed=2, top=1, scene=Scene())
    pose = res.grasps[0].candidate.pose
    approach = pose[:3, :3] @ np.asarray(hand.approach, dtype=float)
    s = check_uncertainty({"samples": 2})
    dirs = parse_directions("paper", 3)
    for shift, outcome in ((np.array([1.0, 0.0, 0.0]), "misses"), (0.06 * approach, "rejected")):
        moved = pose.copy()
        moved[:3, 3] += shift
        job = (obj, hand, None, moved, 0.5, res.gravity, dirs, 60.0, 0, 0, s)
        st = evaluate_perturbed(job)
        assert st.outcomes[outcome] == 2 and st.p_hold == 0.0, st.outcomes


def test_uncertainty_with_fingertips_is_still_refused():
    obj = load_object("box")
    with pytest.raises(InputError, match="--uncertainty applies to the parallel gripper and URDF"):
        plan(obj, load_hand("three"), samples=2, uncertainty={"samples": 3})
