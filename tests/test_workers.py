"""The ordered worker pool behind ``plan --jobs``, the compact pickles of results that travel
back from it, and the on-demand epsilon of planned grasps."""

import os
import pickle
import sys

import numpy as np
import pytest
from proc_utils import alive, children

from cagegrasp.errors import InputError
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.planner.planning import plan
from cagegrasp.planner.workers import OrderedPool, map_in_processes
from cagegrasp.quality import ferrari_canny_epsilon, random_grasp, robustness


def _square_or_fail(x):
    if x == 13:
        raise InputError("thirteen")
    return x * x, os.getpid()


@pytest.mark.parametrize("jobs", [1, 2, 3])
@pytest.mark.parametrize("chunksize", [1, 4, 7])
def test_results_come_in_the_order_given(jobs, chunksize):
    seen = []
    with OrderedPool(_square_or_fail, jobs, chunksize) as pool:
        for x in range(12):
            pool.submit(x)
        out = pool.results(lambda done, total: seen.append((done, total)))
    assert [v for v, _ in out] == [x * x for x in range(12)]
    assert seen[0] == (0, 12) and seen[-1] == (12, 12)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
    pids = {p for _, p in out}
    assert (pids == {os.getpid()}) == (jobs == 1)


def test_a_worker_error_reaches_the_caller_and_the_workers_end():
    linux = sys.platform.startswith("linux")
    before = set(children(os.getpid())) if linux else set()
    with pytest.raises(InputError, match="thirteen"):
        with OrderedPool(_square_or_fail, 2, 2) as pool:
            for x in range(20):
                pool.submit(x)
            workers = set(children(os.getpid())) - before if linux else set()
            pool.results()
    assert not linux or len(workers) == 2
    assert not any(alive(p) for p in workers)
    assert map_in_processes(_square_or_fail, [3], 4)[0][0] == 9  # one item: no pool


def test_results_pickle_compactly_and_back_the_same():
    rng = np.random.default_rng(4)
    results = [robustness(random_grasp(rng, 3, 3), "paper") for _ in range(6)]
    results.append(robustness(random_grasp(rng, 2, 3), "paper", method="enumerate"))
    assert any(r.holds for r in results) and any(not r.holds for r in results)
    for r in results:
        data = pickle.dumps(r)
        back = pickle.loads(data)
        assert back.to_dict() == r.to_dict()
        assert back.stats == r.stats and back.method == r.method
        assert (back.raw_values is None) == (r.raw_values is None)
        for p, q in zip(back.profile, r.profile, strict=True):
            assert np.array_equal(p.direction, q.direction)
        # one direction array, not one per profile entry
        assert len(data) < 0.6 * len(pickle.dumps(r.__dict__))


def test_epsilon_is_computed_on_demand_and_is_the_plain_function():
    obj = builtin_object("box")
    res = plan(obj, hand_preset("three"), samples=8, seed=2, top=3)
    assert all(pg._epsilon is None for pg in res.grasps)  # planning never needs it
    assert res.document()["grasps"][0]["epsilon"] == res.top[0].epsilon
    for pg in res.grasps:
        if pg.result is None:
            assert pg.epsilon is None
            continue
        assert pg.epsilon == ferrari_canny_epsilon(pg.grasp, obj.circumradius)


def test_a_result_whose_profile_is_not_its_directions_pickles_as_is():
    from cagegrasp.quality.results import DirectionResult, RobustnessResult

    dirs = np.eye(3)
    profile = (DirectionResult(np.array([0.0, 1.0, 0.0]), 2.0, mode=". .", covered_to=2.0),)
    r = RobustnessResult(True, 2, dirs, profile, "fast")
    back = pickle.loads(pickle.dumps(r))
    assert back.to_dict() == r.to_dict()
    assert np.array_equal(back.profile[0].direction, [0.0, 1.0, 0.0])
