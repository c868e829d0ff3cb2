"""The compiled cut store (``_core.WrenchCuts``, quality/cpp/cuts.hpp) against the Python
reference (:class:`~cagegrasp.quality.cuts.PythonWrenchCuts`): the same bounds, to 1e-12
relative, for the same duals, directions and forbidden masks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cagegrasp.errors import InputError
from cagegrasp.quality import random_grasp, robustness
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.cuts import PythonWrenchCuts, WrenchCuts
from cagegrasp.quality.directions import parse_directions
from cagegrasp.quality.modes import FREE, MINUS, PLUS, ZERO

_core = pytest.importorskip("cagegrasp.quality._core")


def _pair(q, tau, nt, capacity, tau_min=None):
    """The compiled and the Python store of the same cuts."""
    return (
        WrenchCuts(q, tau, nt, capacity=capacity, tau_min=tau_min, backend="compiled"),
        WrenchCuts(q, tau, nt, capacity=capacity, tau_min=tau_min, backend="highs"),
    )


def _same(a: float, b: float) -> bool:
    return a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))


def _random_codes(rng, n, p=(0.4, 0.2, 0.2, 0.2)):
    return rng.choice([ZERO, PLUS, MINUS, FREE], size=n, p=p).astype(np.int8)


@pytest.mark.parametrize("nt", [0, 6, 31, 32, 34, 70])
def test_random_duals_give_the_same_bounds_across_overflows(nt):
    """Seeded random duals (with entries at the rounding level, dual-infeasible reduced
    costs, held joints) in batches that overflow the capacity and exceed half of it at
    once; random directions, each asked several times (the ratios cached) and again after
    new duals; random masks, from codes and as raw integers with bits past the last row."""
    rng = np.random.default_rng(100 + nt)
    nw, nb, r = 6, 3, 10
    q, tau = rng.normal(size=nw), rng.uniform(5, 20, size=nb)
    tau_min = -rng.uniform(0, 5, size=nb)
    compiled, python = _pair(q, tau, nt, capacity=16, tau_min=tau_min)
    assert compiled.capacity == python.capacity == 16
    column = rng.normal(size=nw).tolist()
    checked = finite = 0
    for batch in (1, 2, 5, 1, 9, 3, 1, 7, 20, 40, 0, 8, 8, 1):
        for _ in range(batch):
            n = nw + nb + nt
            y = rng.normal(size=n) * rng.choice([0.0, 1e-14, 1.0, 30.0], size=n)
            # a few tangential signs per cut (as at a vertex), so that masks leave some
            y[nw + nb :] *= rng.random(size=nt) < 4.0 / max(nt, 4)
            z = np.abs(rng.normal(size=r)) - rng.choice([0.0, 1e-3, 1e-11], p=[0.8, 0.1, 0.1])
            kept = compiled.add(y.tolist(), z.tolist())
            assert python.add(y.tolist(), z.tolist()) == kept
        if rng.random() < 0.7:
            column = rng.normal(size=nw).tolist()
        for _ in range(6):
            if rng.random() < 0.5:
                forbidden = WrenchCuts.forbidden(_random_codes(rng, nt))
            else:
                # a raw integer: sparse bits anywhere, some past the last row (within
                # int64 where the reference keeps its signs as int64)
                top = 2 * nt + 6 if nt > 31 else min(2 * nt + 6, 63)
                forbidden = sum(1 << int(b) for b in rng.integers(0, top, size=3))
            as_array = rng.random() < 0.3
            got = compiled.bound(np.array(column) if as_array else column, forbidden)
            want = python.bound(column, forbidden)
            assert _same(got, want), (got, want)
            assert len(compiled) == len(python)
            checked += 1
            finite += want < math.inf
    assert len(compiled) <= 16
    assert finite > 10 or nt == 0 or checked < 10
    # everything allowed: the least ratio over the kept cuts; everything forbidden: only
    # the cuts with no tangential sign needed
    for forbidden in (0, (1 << (2 * nt)) - 1):
        assert _same(compiled.bound(column, forbidden), python.bound(column, forbidden))


def test_dual_infeasible_duals_are_rejected_by_both():
    """Reduced costs below ``-LP_FEASIBILITY_TOL`` times the duals' scale: not kept by
    either store; at the tolerance they are."""
    nw, nb, nt, r = 6, 2, 8, 5
    rng = np.random.default_rng(5)
    q, tau = rng.normal(size=nw), rng.uniform(5, 20, size=nb)
    compiled, python = _pair(q, tau, nt, capacity=8)
    y = rng.normal(size=nw + nb + nt) * 10.0
    scale = max(1.0, np.abs(y).max())
    for z_min, kept in ((-2e-9 * scale, False), (-0.5e-9 * scale, True), (-1.0, False)):
        z = [1.0] * (r - 1) + [z_min]
        assert compiled.add(y.tolist(), z) is kept
        assert python.add(y.tolist(), z) is kept
    column = (-np.sign(y[:nw])).tolist()
    assert compiled.bound(column, 0) == pytest.approx(python.bound(column, 0), rel=1e-12)
    assert len(compiled) == len(python) == 1
    assert compiled.add(y.tolist(), []) and python.add(y.tolist(), [])  # no edge columns


@pytest.mark.parametrize("seed", range(3))
def test_duals_of_real_force_lps_give_the_same_bounds(seed, monkeypatch):
    """Duals of the optimal force LPs of random 3D grasps of 3 contacts (held joint limits,
    gravity), kept by both stores: the same bounds at every LP's own direction and codes
    (there, the LP's optimum) and at random directions and modes."""
    import cagegrasp.quality.forces as forces_module

    class Both:
        """Both stores of the model's cuts, fed the same duals."""

        keeping = True

        def __init__(self, *args, **kwargs):
            self.compiled = WrenchCuts(*args, backend="compiled", **kwargs)
            self.python = WrenchCuts(*args, backend="highs", **kwargs)

        def add(self, row_dual, col_dual_k):
            kept = self.compiled.add(row_dual, col_dual_k)
            assert self.python.add(row_dual, col_dual_k) == kept

    rng = np.random.default_rng(seed)
    grasp = random_grasp(rng, 3, 3)
    while not robustness(grasp, "uniform:4").holds:
        grasp = random_grasp(rng, 3, 3)
    dirs = parse_directions("paper", 3)
    monkeypatch.setattr(forces_module, "WrenchCuts", Both)
    model = forces_module.ForceModel(grasp)
    compiled, python = model.cuts.compiled, model.cuts.python
    model.set_zeta_bounds(0.0, 1e6)
    nt = grasp.num_contacts * 2
    own = []
    for _ in range(40):
        codes = rng.choice([ZERO, PLUS, MINUS, FREE], size=nt, p=[0.05, 0.1, 0.1, 0.75])
        codes = codes.astype(np.int8)
        model.set_direction(dirs[rng.integers(len(dirs))])
        model.set_codes(codes)
        res = model.solve(keep_cut=True)
        if res.status == "optimal" and res.value < 5e5:
            own.append((model.direction_list, codes, res.value))
    assert len(own) > 5
    for column, codes, value in own:
        mask = WrenchCuts.forbidden(codes)
        got, want = compiled.bound(column, mask), python.bound(column, mask)
        assert _same(got, want)
        assert got == pytest.approx(value, rel=1e-7)
    for _ in range(200):
        column = rng.normal(size=len(own[0][0])).tolist()
        mask = WrenchCuts.forbidden(_random_codes(rng, nt))
        assert _same(compiled.bound(column, mask), python.bound(column, mask))


def test_forbidden_masks_agree():
    """The compiled ``forbidden`` gives the Python integer of the reference, for any number
    of rows (more than 32 spans several 64-bit words)."""
    rng = np.random.default_rng(2)
    for n in (0, 1, 31, 32, 33, 64, 100):
        codes = _random_codes(rng, n)
        assert _core.WrenchCuts.forbidden(codes) == PythonWrenchCuts.forbidden(codes)
        assert _core.WrenchCuts.forbidden(codes.tolist()) == PythonWrenchCuts.forbidden(codes)


def test_store_follows_the_lp_backend(monkeypatch):
    """``WrenchCuts`` holds the compiled store with the compiled backend and the Python one
    with HiGHS; ``keeping`` is the store's own flag."""
    args = (np.zeros(6), np.ones(2), 4)
    monkeypatch.setenv("CAGEGRASP_LP", "highs")
    assert isinstance(WrenchCuts(*args)._impl, PythonWrenchCuts)
    monkeypatch.setenv("CAGEGRASP_LP", "compiled")
    cuts = WrenchCuts(*args)
    assert isinstance(cuts._impl, _core.WrenchCuts)
    assert cuts.keeping is False
    cuts.keeping = True
    assert cuts._impl.keeping is True
    assert len(cuts) == 0 and cuts.bound([1.0] * 6, 0) == math.inf


@pytest.mark.parametrize("backend", ["compiled", "highs"])
def test_bad_input_raises_a_clear_error(backend):
    """Wrong lengths, capacities below 2, mismatched joint limits, bad masks and codes:
    :class:`~cagegrasp.errors.InputError` naming what is wrong."""
    q, tau = np.zeros(6), np.ones(2)
    with pytest.raises(InputError, match="capacity"):
        WrenchCuts(q, tau, 4, capacity=1, backend=backend)
    with pytest.raises(InputError, match="tau_min"):
        WrenchCuts(q, tau, 4, tau_min=np.zeros(3), backend=backend)
    cuts = WrenchCuts(q, tau, 4, capacity=8, backend=backend)
    with pytest.raises(InputError, match="row_dual must have 12 values"):
        cuts.add([1.0] * 11, [0.0])
    if backend == "compiled":  # the reference takes what numpy takes
        with pytest.raises(InputError, match="finite"):
            cuts.add([math.nan] * 12, [0.0])
        cuts.add([1.0] * 12, [0.0])
        with pytest.raises(InputError, match="column must have 6 values"):
            cuts.bound([1.0] * 5, 0)
        with pytest.raises(InputError, match="mask must be >= 0"):
            cuts.bound([1.0] * 6, -1)
        with pytest.raises(InputError, match="mask must be an int"):
            cuts.bound([1.0] * 6, 0.5)
        with pytest.raises(InputError, match=r"codes are 0\.\.3"):
            _core.WrenchCuts.forbidden([0, 4])
        assert cuts.bound([-1.0] * 6, np.int64(0)) < math.inf  # numpy integers are ints


def test_tolerances_come_from_tolerances_py(monkeypatch):
    """The compiled store takes its tolerances from :mod:`cagegrasp.quality.tolerances`
    (a looser ``LP_FEASIBILITY_TOL`` keeps reduced costs the default rejects)."""
    y, z = [1.0] * 12, [-1e-6]
    assert not WrenchCuts(np.zeros(6), np.ones(2), 4, backend="compiled").add(y, z)
    monkeypatch.setattr(tol, "LP_FEASIBILITY_TOL", 1e-5)
    assert WrenchCuts(np.zeros(6), np.ones(2), 4, backend="compiled").add(y, z)
