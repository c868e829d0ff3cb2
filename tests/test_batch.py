"""``robustness_batch``: many grasps in one call of the compiled core, shared by threads.

Each grasp's result must be the one :func:`robustness` gives (which the other tests hold to the
literal enumeration), whatever the number of threads, with per-grasp directions, thresholds,
time limits and the HiGHS fallback called from several threads at once.
"""

import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from cagegrasp.errors import InputError, SolverError
from cagegrasp.planner.paper import SQUARE_CASES, square_case, t_case_3d
from cagegrasp.quality import random_grasp, robustness, robustness_batch


def _answer(result) -> dict:
    """A result's JSON form without its timings and counts (the answer, not the work)."""
    d = result.to_dict()
    d.pop("stats", None)
    d.pop("timings", None)
    return d


def _grasps() -> list:
    rng = np.random.default_rng(20261217)
    table1 = [square_case(k).grasp for k in SQUARE_CASES]
    spatial = [random_grasp(rng, 3, int(rng.choice((2, 3)))) for _ in range(12)]
    planar = [random_grasp(rng, 2, int(rng.choice((1, 2, 3, 4)))) for _ in range(20)]
    return table1 + spatial + planar + [t_case_3d(True).grasp]


GRASPS = _grasps()


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_batch_equals_one_by_one(threads):
    single = [robustness(g) for g in GRASPS]
    batch = robustness_batch(GRASPS, threads=threads)
    assert len(batch) == len(GRASPS)
    assert sum(r.holds for r in single) >= 12  # the set has grasps that hold, and some that do not
    assert not all(r.holds for r in single)
    for i, (b, s) in enumerate(zip(batch, single, strict=True)):
        assert _answer(b) == _answer(s), i
        assert b.stats.lp_force == s.stats.lp_force, i  # the same search, step for step


def test_per_grasp_directions_and_thresholds():
    grasps = [square_case(k).grasp for k in SQUARE_CASES]
    dirs = ["paper", "uniform:20:3"] * 3 + ["uniform:8"]
    full = [robustness(g, d) for g, d in zip(grasps, dirs, strict=True)]
    # a threshold just above each holding grasp's z: every such grasp is pruned at its bound
    stops = [None if not r.holds else 1.01 * r.min for r in full]
    batch = robustness_batch(grasps, dirs, stop_below=stops, threads=2)
    for g, b, d, stop in zip(grasps, batch, dirs, stops, strict=True):
        one = robustness(g, d, stop_below=stop)
        assert _answer(b) == _answer(one)
        assert b.pruned == (stop is not None)
        if b.pruned:
            assert b.bound < stop


def test_each_grasp_has_its_own_budget():
    """A batch that takes several budgets in all: no grasp fails, since each budget counts
    from that grasp's own start (a budget of the batch would fail the later grasps)."""
    t_case = t_case_3d(True).grasp
    one = min(robustness(t_case).stats.time_total_s for _ in range(3))
    budget = max(20 * one, 0.05)  # far above one evaluation, on a loaded machine too
    count = int(4 * budget / one) + 1
    t0 = time.perf_counter()
    out = robustness_batch([t_case] * count, time_limit_s=budget, threads=1, errors="return")
    took = time.perf_counter() - t0
    assert not [r for r in out if isinstance(r, SolverError)]
    assert took > budget  # the premise: the batch outlasted one budget


def test_errors_in_place_or_raised():
    t_case = t_case_3d(True).grasp
    out = robustness_batch([t_case, t_case], time_limit_s=1e-9, threads=2, errors="return")
    assert all(isinstance(r, SolverError) for r in out)
    assert "time limit of 1e-09 s per grasp" in str(out[1])
    with pytest.raises(SolverError, match=r"grasps\[0\]: .*time limit of 1e-09 s"):
        robustness_batch([t_case, t_case], time_limit_s=1e-9)


def test_a_ctrl_c_stops_a_batch():
    """SIGINT during a long batch: KeyboardInterrupt within a fraction of a second, not when
    the batch would end (the waiting thread looks for signals while the workers run).  The
    signal is sent 0.5 s after the compiled call starts (building the LPs in Python before
    it takes seconds on a loaded machine, and a signal then is no test of the batch)."""
    script = textwrap.dedent(
        """
        import os, signal, sys, threading, time, traceback
        from cagegrasp.planner.paper import t_case_3d
        from cagegrasp.quality import _core, robustness_batch
        # Python's own Ctrl-C handler, whatever this process inherited (a shell runs a
        # background job with SIGINT ignored, and Python then installs none)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        grasps = [t_case_3d(True).grasp] * 6000  # tens of seconds here
        sent = []
        def interrupt():
            sent.append(time.monotonic())
            os.kill(os.getpid(), signal.SIGINT)
        compiled = _core.measure_batch
        def started(*args, **kwargs):
            threading.Timer(0.5, interrupt).start()
            return compiled(*args, **kwargs)
        _core.measure_batch = started
        try:
            robustness_batch(grasps, threads=2)
        except KeyboardInterrupt as exc:
            frames = traceback.extract_tb(exc.__traceback__)
            where = [f.name for f in frames[-2:]]
            print(f"{time.monotonic() - sent[0]:.2f}", *where)
            sys.exit(0)
        print("finished")
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    seconds, *where = proc.stdout.split()
    assert where == ["robustness_batch", "started"]  # raised by the compiled batch itself
    assert float(seconds) < 3.0  # 50 ms polls: far below the batch's own time


def test_fallback_from_several_threads(monkeypatch):
    """``CAGEGRASP_LP=highs``: every LP goes to HiGHS, from each thread's own fallback under
    the GIL; the answers stay those of the compiled simplex."""
    grasps = GRASPS[:7] + GRASPS[-1:]
    want = [_answer(robustness(g)) for g in grasps]
    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    batch = robustness_batch(grasps, threads=2)
    for b, w in zip(batch, want, strict=True):
        assert b.stats.lp_backend == "highs"
        assert b.stats.lp_fallbacks > 0
        got = _answer(b)
        if w["holds"]:
            assert got["min"] == pytest.approx(w["min"], rel=1e-6)
        assert got["holds"] == w["holds"]


def test_enumerate_and_empty():
    grasps = [square_case(k).grasp for k in list(SQUARE_CASES)[:2]]
    ref = robustness_batch(grasps, method="enumerate")
    fast = robustness_batch(grasps)
    for r, f in zip(ref, fast, strict=True):
        assert r.method == "enumerate"
        assert r.min == pytest.approx(f.min, rel=1e-6)
    assert robustness_batch([]) == []


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"threads": 0}, r"threads: an integer >= 1, got 0"),
        ({"threads": 1.5}, r"threads: an integer >= 1"),
        ({"errors": "ignore"}, r"errors must be 'raise' or 'return'"),
        ({"method": "slow"}, r"method must be one of fast, enumerate"),
        ({"directions": ["paper"]}, r"directions: 1 given, one per grasp needs 2"),
        ({"stop_below": [1.0, -1.0]}, r"stop_below: a number >= 0 N"),
        ({"time_limit_s": 0}, r"time_limit_s must be a positive number"),
    ],
)
def test_bad_arguments(kwargs, match):
    grasps = [square_case(k).grasp for k in list(SQUARE_CASES)[:2]]
    with pytest.raises(InputError, match=match):
        robustness_batch(grasps, **kwargs)


def test_not_a_grasp():
    with pytest.raises(InputError, match=r"grasps\[1\] must be a cagegrasp.quality.Grasp"):
        robustness_batch([square_case("fig1a").grasp, "box"])
