"""One failing candidate never loses the rest (issue 22): an exception while closing, checking
or evaluating one candidate, in a worker process or not, is that candidate's failure, with its
one-line reason, and the document counts failures by reason even when none is in the top."""

import numpy as np
import pytest

from cagegrasp.errors import one_line_error
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.planner import planning
from cagegrasp.planner.hands import gripper_closing
from cagegrasp.planner.planning import plan
from cagegrasp.planner.scene import Scene, table_for


def _plan(obj, hand, jobs, top=3, samples=8):
    return plan(obj, hand, samples=samples, seed=5, top=top, jobs=jobs, scene=Scene())


@pytest.fixture(scope="module")
def clean():
    obj = builtin_object("box")
    hand = hand_preset("three")
    return obj, hand, _plan(obj, hand, jobs=1, top=8)


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_evaluation_is_that_candidates_failure(clean, monkeypatch, jobs):
    obj, hand, ref = clean
    victim = ref.grasps[-1]  # the last ranked: the failure is not in the top 3
    target = victim.grasp.p[0].copy()
    measure = planning.measure

    def flaky(grasp, *args, **kwargs):
        if np.array_equal(grasp.p[0], target):
            raise KeyError((True, (0, 0)))  # as the bunny's witness did
        return measure(grasp, *args, **kwargs)

    monkeypatch.setattr(planning, "measure", flaky)  # forked workers inherit it
    res = _plan(obj, hand, jobs=jobs)
    assert len(res.grasps) == len(ref.grasps)
    failed = [g for g in res.grasps if g.status == "failed"]
    assert [g.candidate_index for g in failed] == [victim.candidate_index]
    assert failed[0].rank == len(res.grasps)  # ranked last
    assert failed[0].error.startswith("internal error KeyError: (True, (0, 0)) at ")
    assert "\n" not in failed[0].error
    doc = res.document()
    assert doc["failed"] == 1 and doc["failures"] == {"evaluation: KeyError": 1}
    assert all(g["status"] != "failed" for g in doc["grasps"])  # not in the top, still counted
    assert any("1 candidates failed" in w and "report" in w for w in doc["warnings"])
    # the others are what they were without the failure
    same = {g.candidate_index: g.result.min for g in ref.grasps if g is not victim}
    assert {g.candidate_index: g.result.min for g in res.grasps if g.result} == same


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_grasp_build_is_counted(clean, monkeypatch, jobs):
    obj, hand, ref = clean
    target = ref.grasps[0].candidate.positions[0].copy()
    build = planning.grasp_of_candidate

    def flaky(obj_, hand_, cand, *args):
        if np.array_equal(cand.positions[0], target):
            raise ValueError("a degenerate contact frame")
        return build(obj_, hand_, cand, *args)

    monkeypatch.setattr(planning, "grasp_of_candidate", flaky)
    res = _plan(obj, hand, jobs=jobs)
    assert len(res.grasps) == len(ref.grasps) - 1
    assert res.failures == {"grasp: ValueError": 1}


def test_a_failing_closing_is_counted_and_the_plan_goes_on(monkeypatch):
    obj = builtin_object("box")
    hand = hand_preset("parallel")
    calls = {"n": 0}
    close = gripper_closing.lifted_closure

    def flaky(*args):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("FCL said no")
        return close(*args)

    monkeypatch.setattr(gripper_closing, "lifted_closure", flaky)
    res = plan(obj, hand, samples=3, seed=1, scene=Scene(table_for(obj)), jobs=1)
    assert res.failures == {"closing: RuntimeError": 1}
    assert len(res.grasps) == 3


def test_one_line_error_names_the_place_of_a_bug():
    try:
        {}["x"]
    except KeyError as exc:
        line = one_line_error(exc)
    assert line.startswith("internal error KeyError: 'x' at tests/test_failures.py:")
    assert line.endswith("(please report it)")


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_urdf_closing_in_a_worker_is_counted(monkeypatch, jobs):
    import pathlib

    from cagegrasp.objects import urdf_hand_from_file
    from cagegrasp.planner.hands import urdf_closing

    hand = urdf_hand_from_file(
        str(pathlib.Path(__file__).parent / "data" / "hands" / "three_finger.hand.json")
    )
    obj = builtin_object("box")
    scene = Scene(table_for(obj))
    poses = []
    grasp = urdf_closing.HandPlacer.grasp

    def record(self, pose):
        poses.append(pose.copy())
        return grasp(self, pose)

    monkeypatch.setattr(urdf_closing.HandPlacer, "grasp", record)
    ref = plan(obj, hand, samples=3, seed=2, scene=scene, jobs=1)
    target = poses[1]

    def flaky(self, pose):
        if np.array_equal(pose, target):
            raise FloatingPointError("a singular Jacobian")
        return grasp(self, pose)

    monkeypatch.setattr(urdf_closing.HandPlacer, "grasp", flaky)  # forked workers inherit it
    res = plan(obj, hand, samples=3, seed=2, scene=scene, jobs=jobs)
    assert res.failures == {"closing: FloatingPointError": 1}
    assert res.candidates >= ref.candidates
    assert len(res.grasps) == len(ref.grasps)
