"""Top-K pruning (issue 23, item 4): the measure's ``stop_below``, the rounds of ``plan``, and
the proof that the top grasps do not change (the same bytes as ``--exhaustive``, whatever
``--jobs``)."""

import json
import math
import os
import pickle

import numpy as np
import pytest

from cagegrasp.errors import InputError
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.planner import planning
from cagegrasp.planner.cli import main
from cagegrasp.planner.paper import square_case
from cagegrasp.planner.paper.cases import SQUARE_CASES
from cagegrasp.planner.planning import plan, prune_threshold
from cagegrasp.planner.ranking import TIE_RTOL, rank_order
from cagegrasp.planner.scene import Scene, table_for
from cagegrasp.planner.workers import RoundPool
from cagegrasp.quality import random_grasp, robustness

# -- the measure ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def table1():
    return {
        key: (square_case(key).grasp, robustness(square_case(key).grasp)) for key in SQUARE_CASES
    }


@pytest.mark.parametrize("key", list(SQUARE_CASES))
def test_stop_below_stops_iff_the_min_is_below(table1, key):
    grasp, full = table1[key]
    z = full.min
    assert full.bound is None and not full.pruned and full.evaluated.all()
    for threshold, stops in [
        (z * (1 + 1e-6), True),
        (z * 1.5, True),
        (math.inf, True),
        (z, False),  # strictly below only
        (z * (1 - 1e-6), False),
        (0.0, False),
    ]:
        res = robustness(grasp, stop_below=threshold)
        assert res.pruned == stops, threshold
        assert res.holds
        if not stops:  # as without a threshold, to the bit
            assert res.status == "holds" and res.bound is None
            assert res.to_dict()["profile"] == full.to_dict()["profile"]
            continue
        assert res.status == "pruned"
        assert z <= res.bound < threshold
        assert res.min is None and res.values is None and res.sum_finite is None
        assert res.weakest is None
        reached = res.evaluated
        assert 1 <= reached.sum() <= len(reached)
        for mine, ref, seen in zip(res.profile, full.profile, reached, strict=True):
            if seen:  # the directions evaluated have the full evaluation's values
                assert mine.value == ref.value and mine.mode == ref.mode
            else:
                assert mine.value is None and mine.mode is None and mine.covered_to is None
        stopped = [d for d, seen in zip(res.profile, reached, strict=True) if seen]
        assert sum(d.covered_to is None for d in stopped) == 1  # its gap check did not run
        assert res.bound in [d.value for d in stopped]
        out = res.to_dict()
        assert out["status"] == "pruned" and out["bound"] == res.bound and out["min"] is None
        assert out["num_blocked"] is None and out["gaps"] is None  # only part of them known
        again = pickle.loads(pickle.dumps(res))  # as from a plan's worker
        assert again.bound == res.bound and again.to_dict() == out


def test_stop_below_on_random_3d_grasps_bounds_the_min():
    rng = np.random.default_rng(7)
    seen = 0
    for _ in range(12):
        grasp = random_grasp(rng, dimension=3, num_contacts=3)
        full = robustness(grasp)
        if not full.holds:
            res = robustness(grasp, stop_below=1e9)
            assert res.status == "does_not_hold" and res.bound is None
            continue
        finite = full.values[np.isfinite(full.values)]
        if not len(finite):
            continue
        threshold = float(np.median(finite))
        res = robustness(grasp, stop_below=np.float32(threshold))  # any real number
        assert res.pruned == (full.min < np.float32(threshold))
        if res.pruned:
            seen += 1
            assert full.min <= res.bound < np.float32(threshold)
    assert seen


@pytest.mark.parametrize("bad", [math.nan, -1.0, -math.inf, "1", True, [1.0]])
def test_a_bad_threshold_is_an_input_error(table1, bad):
    grasp, _ = table1["fig1a"]
    with pytest.raises(InputError, match=r"stop_below: a number >= 0 N"):
        robustness(grasp, stop_below=bad)


# -- the rule ---------------------------------------------------------------------------------


def test_prune_threshold():
    assert prune_threshold(math.inf) == math.inf
    assert prune_threshold(0.0) is None
    assert prune_threshold(10.0) == pytest.approx(10.0 * (1 - 2 * TIE_RTOL), rel=1e-15)
    assert prune_threshold(10.0) < 10.0 * (1 - TIE_RTOL)
    assert 0 < prune_threshold(1e-11) < 1e-11


class _Item:
    def __init__(self, i, z, s):
        self.candidate_index, self.z, self.sum_finite, self.rank_status = i, z, s, 0


def test_pruning_by_the_rule_never_changes_the_top_of_the_ranking():
    """Random z with many near-ties (within TIE_RTOL, where the sum decides) and blocked
    grasps: whatever the top-th best z of a prefix is, removing the grasps below its
    threshold leaves the first `top` of the ranking as they were."""
    rng = np.random.default_rng(3)
    removed = 0
    for trial in range(400):
        n, top = int(rng.integers(3, 40)), int(rng.integers(1, 8))
        base = rng.choice([1.0, 5.0, 1e-12, 3e-13])
        z = base * (1 + TIE_RTOL * rng.integers(-4, 5, size=n) * rng.choice([0.5, 1.0]))
        z[rng.random(n) < 0.1] = math.inf
        items = [_Item(i, float(v), float(rng.random())) for i, v in enumerate(z)]
        full = [it.candidate_index for it in rank_order(items)][:top]
        prefix = sorted((it.z for it in items[: int(rng.integers(1, n + 1))]), reverse=True)
        if len(prefix) < top:
            continue
        threshold = prune_threshold(prefix[top - 1])
        if threshold is None:
            continue
        kept = [it for it in items if not it.z < threshold]
        removed += len(kept) < len(items)
        assert [it.candidate_index for it in rank_order(kept)][:top] == full, trial
    assert removed > 100  # (a threshold of z_top itself fails 56 of these trials)


def _collect(x, context):
    return x, context, os.getpid()


@pytest.mark.parametrize("jobs", [1, 2])
def test_round_pool_gives_each_round_what_the_rounds_before_found(jobs):
    seen, progress = [], []

    def advance(results):
        seen.append([r[0] for r in results])
        return sum(r[0] for r in results)

    with RoundPool(_collect, jobs, 4, advance, chunksize=3) as pool:
        for x in range(10):
            pool.submit(x)
            pool.poll()
        out = pool.results(lambda done, total: progress.append((done, total)))
    assert [r[0] for r in out] == list(range(10))
    assert seen == [[], [0, 1, 2, 3], [4, 5, 6, 7]]
    assert [r[1] for r in out] == [0] * 4 + [6] * 4 + [22] * 2
    assert progress[-1] == (10, 10)
    assert ({r[2] for r in out} == {os.getpid()}) == (jobs == 1)


# -- plans ------------------------------------------------------------------------------------

#: (object, hand, samples, top): small plans, a few seconds each, with rounds of 8 so that
#: most candidates are evaluated under a threshold.
PLANS = [
    ("box", "parallel", 40, 4),
    ("cylinder", "parallel", 40, 4),
    ("torus", "parallel", 32, 3),
    # 64: with the safety margin (2 mm, issue 26) 4 of the first 48 hold, as many as the top,
    # and nothing can be pruned; 8 of 64 hold, 1 pruned (without it 6 of 48, 1 pruned)
    ("torus", "four", 64, 4),
    ("cylinder", "four", 48, 4),
]


@pytest.mark.parametrize(("name", "hand", "samples", "top"), PLANS)
def test_the_top_grasps_are_those_of_the_exhaustive_plan(monkeypatch, name, hand, samples, top):
    monkeypatch.setattr(planning, "PRUNE_ROUND", 8)
    obj = builtin_object(name)
    scene = Scene(table_for(obj))
    runs = {}
    for exhaustive, jobs in [(True, 1), (False, 1), (False, 2)]:
        res = plan(
            obj,
            hand_preset(hand),
            samples=samples,
            seed=2,
            top=top,
            jobs=jobs,
            scene=scene,
            exhaustive=exhaustive,
        )
        runs[(exhaustive, jobs)] = res, json.dumps(res.document())
    full, full_doc = runs[(True, 1)]
    pruned, pruned_doc = runs[(False, 1)]
    assert runs[(False, 2)][1] == pruned_doc  # every byte, whatever --jobs
    assert full.pruned == 0 and 0 < pruned.pruned
    a, b = json.loads(full_doc), json.loads(pruned_doc)
    assert json.dumps(a["grasps"]) == json.dumps(b["grasps"])  # the top, byte for byte
    assert (a.pop("pruned"), b.pop("pruned")) == (0, pruned.pruned)
    assert a == b  # and the counts, the warnings: pruning only adds its count
    # each pruned grasp holds, its bound is at least its true z and below the top-th best z
    z_top = full.top[-1].z
    truth = {g.candidate_index: g for g in full.grasps}
    for g in pruned.grasps:
        ref = truth[g.candidate_index]
        if g.status != "pruned":
            assert g.status == ref.status and g.z == ref.z
            continue
        assert ref.status == "holds" and g.result.holds
        assert ref.z <= g.result.bound < z_top * (1 - TIE_RTOL)
    ranks = [g.rank_status for g in pruned.grasps]
    assert ranks == sorted(ranks)  # the pruned after every grasp that holds in full


def test_plan_exhaustive_on_the_command_line(tmp_path, monkeypatch):
    monkeypatch.setattr(planning, "PRUNE_ROUND", 8)
    docs = {}
    for flag in ([], ["--exhaustive"]):
        path = tmp_path / f"out{len(docs)}.json"
        args = ["plan", "cylinder", "--samples", "40", "--top", "4", "--seed", "2"]
        assert main([*args, *flag, "--jobs", "2", "-o", str(path), "--quiet"]) == 0
        docs[bool(flag)] = json.loads(path.read_text())
    assert docs[True]["pruned"] == 0 < docs[False]["pruned"]
    assert docs[True]["grasps"] == docs[False]["grasps"]
