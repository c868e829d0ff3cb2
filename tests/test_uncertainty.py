"""The measure under uncertainty (``plan --uncertainty N``): seeded perturbations of the
object's pose and of friction, the pads closed again, the measure again; the robust ranking.

The known answer: a wedge pinched across its two faces inclined at ``alpha`` to the closing
axis holds while ``alpha < atan(mu)`` (26.6 deg at mu 0.5).  At 24 deg it holds at the planned
pose, and a 2 deg turn or a friction 10 % lower takes one face out of the cone: most
perturbations do not hold.  At 10 deg every perturbation holds.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from cagegrasp.errors import InputError
from cagegrasp.objects.hands import load_hand
from cagegrasp.objects.loading import load_object
from cagegrasp.objects.meshes import Intake
from cagegrasp.planner.cli import main
from cagegrasp.planner.hands.gripper_closing import (
    PATCH_TIP_SHARE,
    PatchQuality,
    close_gripper,
    touches_at_edge,
)
from cagegrasp.planner.planning import grasp_of_candidate, plan
from cagegrasp.planner.scene import Scene, table_for
from cagegrasp.planner.uncertainty import (
    UNCERTAINTY,
    check_uncertainty,
    evaluate_perturbed,
    perturbations,
    robust_stats,
)
from cagegrasp.quality import parse_directions, robustness


def test_perturbations_on_a_table_stay_on_it_and_are_seeded():
    s = check_uncertainty({"samples": 50})
    up = np.array([0.0, 0.6, 0.8])
    a = perturbations(3, 7, s, up)
    assert len(a) == 50
    b = perturbations(3, 7, s, up)
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(a, b, strict=True))
    other = perturbations(3, 8, s, up)  # another candidate: other draws
    assert not np.array_equal(a[0][0], other[0][0])
    shifts, angles = [], []
    for change, factor in a:
        rot, t = change[:3, :3], change[:3, 3]
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(rot @ up, up, atol=1e-12)  # turned about the table normal
        assert abs(t @ up) < 1e-12  # moved along the table
        assert 1.0 - s["friction_drop"] <= factor <= 1.0
        shifts.append(np.linalg.norm(t))
        angles.append(math.acos(min(1.0, (np.trace(rot) - 1) / 2)))
    # 2 mm in each of the plane's two directions: the RMS distance is 2.8 mm
    assert 0.002 < math.sqrt(np.mean(np.square(shifts))) < 0.0036
    assert 0.02 < math.sqrt(np.mean(np.square(angles))) < 0.05  # about 2 deg
    free = perturbations(3, 7, s, None)  # no table: full displacements
    assert any(abs(c[:3, 3] @ up) > 1e-4 for c, _ in free)


def test_the_quantile_is_the_inverted_empirical_cdf():
    values = [3.0, 0.0, 5.0, 1.0, 2.0, 4.0, 9.0, 8.0, 7.0, 6.0]
    outcomes = {"holds": 9, "does_not_hold": 1}
    st = robust_stats(values, outcomes, 0.1)
    assert st.min_q_N == 0.0 and st.p_hold == 0.9  # the worst of 10
    assert st.holds  # it holds robustly: in 9 of 10 (at least half)
    assert robust_stats([1.0] * 5 + [0.0] * 5, {"holds": 5, "does_not_hold": 5}, 0.1).holds
    assert not robust_stats([1.0] * 4 + [0.0] * 6, {"holds": 4, "misses": 6}, 0.1).holds
    st = robust_stats(values + [10.0] * 10, {"holds": 19, "does_not_hold": 1}, 0.1)
    assert st.min_q_N == 1.0  # the second of 20
    assert robust_stats([math.inf] * 10, {"holds": 10}, 0.1).to_dict()["all_blocked_q"]


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"samples": 0}, "perturbations 1-1000"),
        ({"position_sigma_m": -1.0}, "position_sigma_m"),
        ({"friction_drop": 1.0}, r"friction_drop: a number in \[0, 1\)"),
        ({"sigma": 1.0}, "unknown uncertainty setting 'sigma'"),
    ],
)
def test_bad_uncertainty_settings(settings, message):
    with pytest.raises(InputError, match=message):
        check_uncertainty(settings)


def _wedge(tmp_path, alpha_deg: float):
    """A prism whose two side faces are inclined at +-alpha to the y axis, on a table."""
    a, w0, h = 0.03, 0.025, 0.02
    t = math.tan(math.radians(alpha_deg))
    pts = [(x, s * (w0 - x * t), z) for x in (-a, a) for s in (-1, 1) for z in (-h, h)]
    path = tmp_path / f"wedge{alpha_deg}.stl"
    trimesh.convex.convex_hull(np.array(pts)).export(path)
    return load_object(str(path), Intake(units="m"))


@pytest.mark.parametrize(("alpha", "robust"), [(24.0, False), (10.0, True)])
def test_a_grasp_just_inside_the_cone_is_fragile(tmp_path, alpha, robust):
    obj = _wedge(tmp_path, alpha)
    hand = load_hand("parallel")
    table = table_for(obj, "stable")
    rot = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # from above, across y
    cand = close_gripper(obj, hand, np.zeros(3), rot)
    for n in cand.normals:  # the pads touch the inclined faces
        assert math.degrees(math.acos(abs(n[1]))) == pytest.approx(alpha, abs=1e-4)
    dirs = parse_directions("paper", 3)
    g = grasp_of_candidate(obj, hand, cand, 0.5, table.gravity())
    assert robustness(g, dirs).holds  # at the planned pose it holds
    s = check_uncertainty({"samples": 20})
    job = (obj, hand, table, cand.pose, 0.5, table.gravity(), dirs, 60.0, 0, 0, s)
    st = evaluate_perturbed(job)
    assert st.samples == 20 and sum(st.outcomes.values()) == 20
    if robust:
        assert st.p_hold == 1.0 and st.min_q_N > 0 and st.holds
    else:
        assert st.p_hold < 0.5 and st.min_q_N == 0.0 and not st.holds
        assert st.outcomes["does_not_hold"] >= 10


def test_plan_under_uncertainty_ranks_by_the_robust_value_and_same_bytes_for_jobs(tmp_path):
    docs = []
    for jobs in ("1", "2"):
        path = tmp_path / f"u{jobs}.json"
        argv = ["plan", "torus", "--samples", "8", "--top", "8", "--uncertainty", "4"]
        assert main([*argv, "--jobs", jobs, "--quiet", "-o", str(path)]) == 0
        docs.append(path.read_bytes())
    assert docs[0] == docs[1]
    doc = json.loads(docs[0])
    assert doc["uncertainty"] == {**UNCERTAINTY, "samples": 4}
    keys = []
    tip = PATCH_TIP_SHARE * 0.5 * load_hand("parallel").pad_length
    for g in doc["grasps"]:
        r = g["robust"]
        assert r["samples"] == 4 and sum(r["outcomes"].values()) == 4
        assert r["holds"] == (r["p_hold"] >= 0.5)
        pads = [f["patch"] for f in g["fingers"]]
        at_edge = any(p["edge_only"] or abs(p["offset_m"][1]) > tip for p in pads)
        keys.append((not r["holds"], at_edge, g["nominal_rank"]))
    # those that hold robustly first, the pads touching well first in each group, each
    # in nominal order
    assert keys == sorted(keys)
    assert any(k[0] for k in keys) and not all(k[0] for k in keys)  # the rule sorted some
    assert sorted(g["nominal_rank"] for g in doc["grasps"]) == list(range(1, 9))


def test_uncertainty_without_it_leaves_the_document_as_it_was(tmp_path):
    obj = load_object("box", Intake())
    hand = load_hand("parallel")
    scene = Scene(table_for(obj, "stable"))
    plain = plan(obj, hand, samples=4, top=4, scene=scene).document()
    assert "uncertainty" not in plain
    assert all("robust" not in g and "nominal_rank" not in g for g in plain["grasps"])


def test_uncertainty_with_fingertips_is_refused(capsys):
    assert main(["plan", "box", "--hand", "three", "--samples", "2", "--uncertainty", "3"]) == 2
    err = capsys.readouterr().err
    assert "--uncertainty applies to the parallel gripper" in err
    assert len(err.strip().splitlines()) == 1


def test_perturbing_as_many_as_the_top_needs_gives_the_top_of_perturbing_all(tmp_path):
    """The robust ranking orders each group by the nominal one, so its top ``k`` are the
    first ``k`` that hold robustly in nominal order: perturbing candidates in that order until
    ``k`` do gives the top of perturbing every one (``--exhaustive``), for less work."""
    docs = {}
    for extra in ([], ["--exhaustive"]):
        path = tmp_path / f"u{len(extra)}.json"
        argv = ["plan", "torus", "--samples", "12", "--top", "3", "--uncertainty", "4"]
        assert main([*argv, *extra, "--quiet", "--jobs", "2", "-o", str(path)]) == 0
        docs[bool(extra)] = json.loads(path.read_text())
    lazy, every = docs[False], docs[True]
    assert 3 <= lazy["perturbed"] < every["perturbed"] <= every["evaluated"]
    assert all(g["robust"]["holds"] for g in lazy["grasps"])
    assert lazy.pop("perturbed") and every.pop("perturbed")
    assert lazy == every  # the same grasps, ranks, robust values: the same document


def test_a_bench_result_ranked_by_another_robust_rule_is_not_the_tasks(monkeypatch):
    """The robust verdict and ranking changed (min_q_N > 0 -> p_hold >= 0.5): a bench task
    planned under uncertainty hashes the rule's version, so a result of the old rule is not
    reused; a task without uncertainty keeps its key."""
    from cagegrasp.planner import uncertainty
    from cagegrasp.planner.bench.suite import task_key

    robust = {"object": "box", "hand": "parallel", "settings": {"uncertainty": 10}}
    nominal = {"object": "box", "hand": "parallel", "settings": {"uncertainty": 0}}
    before = task_key(robust), task_key(nominal)
    monkeypatch.setattr(uncertainty, "ROBUST_RULE", uncertainty.ROBUST_RULE - 1)
    assert task_key(robust) != before[0]
    assert task_key(nominal) == before[1]


def test_the_rounds_perturb_in_nominal_order_until_the_top_holds_robustly(monkeypatch):
    """Rounds past the first (the lazy path's other branch): with every third candidate
    holding robustly (a stub for the perturbations), the rounds go on in nominal order until
    ``top`` hold, each of at least ``ROBUST_ROUND``, and give the top of perturbing all."""
    from cagegrasp.planner import planning
    from cagegrasp.planner.uncertainty import RobustStats

    calls: list[int] = []

    def stub(job):
        index = job[9]
        calls.append(index)
        held = 4 if index % 3 == 0 else 1
        return RobustStats(4, held / 4, 1.0 if held == 4 else 0.0, {"holds": held})

    monkeypatch.setattr(planning, "evaluate_perturbed", stub)
    obj = load_object("torus")
    hand = load_hand("parallel")
    runs = {}
    for exhaustive in (False, True):
        calls.clear()
        res = plan(
            obj,
            hand,
            samples=16,
            top=3,
            seed=2,
            jobs=1,
            uncertainty={"samples": 4},
            exhaustive=exhaustive,
        )
        runs[exhaustive] = (list(calls), res)
    (lazy_calls, lazy), (all_calls, every) = runs[False], runs[True]
    order = [pg.candidate_index for pg in sorted(lazy.grasps, key=lambda pg: pg.nominal_rank)]
    evaluated = [i for i in order if i in set(all_calls)]
    assert all_calls == evaluated  # perturbing all: every evaluated one, in nominal order
    assert lazy_calls == evaluated[: len(lazy_calls)]  # the rounds: a prefix of that order
    assert planning.ROBUST_ROUND < len(lazy_calls) < len(all_calls)  # more than one round
    assert sum(i % 3 == 0 for i in lazy_calls) >= 3 and lazy.perturbed == len(lazy_calls)
    top = [(pg.candidate_index, pg.rank, pg.robust) for pg in lazy.top]
    assert top == [(pg.candidate_index, pg.rank, pg.robust) for pg in every.top]
    assert all(pg.robust is not None and pg.robust.holds for pg in lazy.top)


def test_a_pad_touching_at_its_tip_or_edge_ranks_after_those_touching_well(monkeypatch):
    """The patch rule: a pad whose patch's centroid is in the outer quarter of the pad along
    the approach, or that touches on its edge only, puts its grasp after those that hold
    robustly and touch well, whatever its nominal rank; the lazy rounds look for ``top``
    that touch well."""
    from cagegrasp.planner import planning
    from cagegrasp.planner.uncertainty import RobustStats

    hand = load_hand("parallel")
    half = 0.5 * hand.pad_length
    well = PatchQuality(20, 1e-4, (0.0, 0.5 * half), False)
    at_tip = PatchQuality(6, 3e-5, (0.0, -0.8 * half), False)
    on_edge = PatchQuality(1, 5e-6, (0.009, 0.0), True)
    assert not touches_at_edge((well, well), hand)
    assert touches_at_edge((well, at_tip), hand) and touches_at_edge((on_edge, well), hand)
    assert not touches_at_edge(None, hand)

    from cagegrasp.planner.hands import ParallelGripper

    # every candidate holds robustly (a stub for the perturbations), and the nominal first
    # two are taken to touch at an edge
    monkeypatch.setattr(
        planning, "evaluate_perturbed", lambda job: RobustStats(4, 1.0, 1.0, {"holds": 4})
    )
    obj = load_object("torus")
    nominal = plan(obj, hand, samples=12, top=12, seed=2, jobs=1)
    marked = [pg.candidate.positions.copy() for pg in nominal.grasps[:2]]

    def flagged(self, cand) -> bool:
        return any(np.array_equal(cand.positions, m) for m in marked)

    monkeypatch.setattr(ParallelGripper, "touches_at_edge", flagged)
    runs = {}
    for exhaustive in (False, True):
        res = plan(
            obj,
            hand,
            samples=12,
            top=3,
            seed=2,
            jobs=1,
            uncertainty={"samples": 4},
            exhaustive=exhaustive,
        )
        runs[exhaustive] = res
        assert [pg.nominal_rank for pg in res.top] == [3, 4, 5]
    assert runs[False].perturbed == 8 < runs[True].perturbed  # two rounds of 4
