"""The compiled core's own checks of the arrays it is given (``_core.grasp_lp``,
``_core.measure_grasp`` and ``measure_batch`` share them): a bad value is a clear
``ValueError``, never a NaN LP or a silent position-controlled joint.  The public API checks
the same values earlier (:class:`cagegrasp.quality.Grasp`); these hold the core to them."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from cagegrasp.planner.paper import t_case_3d
from cagegrasp.quality import _core, limits, parse_directions, robustness

# the module (the package's ``robustness`` is the function of that name)
robustness_module = importlib.import_module("cagegrasp.quality.robustness")


@pytest.fixture(scope="module")
def arrays():
    grasp = t_case_3d(True).grasp
    problem, _ = robustness_module._problem(grasp, parse_directions("paper", 3), None)
    return list(problem[:9])


def _with(arrays, index, value):
    out = [np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in arrays]
    out[index] = value
    return out


def test_good_arrays_build_the_lp(arrays):
    lp = _core.grasp_lp(*arrays)
    assert np.isfinite(lp["a1"]).all() and lp["force_scale"] > 0


@pytest.mark.parametrize(
    ("index", "change", "message"),
    [
        (0, lambda a: np.where(np.arange(a.size).reshape(a.shape) == 0, np.nan, a), "finite"),
        (1, lambda a: np.where(np.arange(a.size).reshape(a.shape) == 1, np.inf, a), "finite"),
        (5, lambda a: np.full_like(a, np.nan), "finite"),
        (8, lambda a: np.full_like(a, np.nan), "finite"),
        (3, lambda a: -0.1, "friction must be finite and >= 0"),
        (3, lambda a: float("nan"), "friction must be finite and >= 0"),
        (6, lambda a: np.full_like(a, np.nan), r"tau_max must be >= 0"),
        (6, lambda a: np.full_like(a, -1.0), r"tau_max must be >= 0"),
        (7, lambda a: np.full_like(a, 1.0), "tau_min must be finite and <= 0"),
        (7, lambda a: np.full_like(a, -np.inf), "tau_min must be finite and <= 0"),
        (4, lambda a: limits.MAX_CONE_EDGES + 1, f"3-{limits.MAX_CONE_EDGES} in 3D"),
    ],
)
def test_bad_values_are_refused(arrays, index, change, message):
    bad = _with(arrays, index, change(arrays[index]))
    with pytest.raises(ValueError, match=message):
        _core.grasp_lp(*bad)


def test_the_cone_edges_bound_is_the_grasps(arrays):
    lp = _core.grasp_lp(*_with(arrays, 4, limits.MAX_CONE_EDGES))  # the bound itself is good
    assert lp["edges"].shape[1] == limits.MAX_CONE_EDGES


def test_position_control_is_an_infinite_tau_max(arrays):
    lp = _core.grasp_lp(*_with(arrays, 6, np.full_like(arrays[6], np.inf)))
    assert np.isinf(lp["tau_max"]).all()


def test_a_scaling_of_the_wrong_shape_is_refused(monkeypatch):
    """``measure_grasp`` takes the disturbance scaling as an nw x nw matrix: a flat array of
    the right size is refused (it was accepted by its size alone)."""
    grasp = t_case_3d(True).grasp
    flat = robustness_module.shared_disturbance_scaling(grasp.mass, grasp.inertia, 3).ravel()
    monkeypatch.setattr(robustness_module, "shared_disturbance_scaling", lambda *a: flat)
    with pytest.raises(ValueError, match="scaling nw x nw"):
        robustness(grasp, "paper")


def test_a_bad_problem_in_a_batch_is_named_by_its_index(arrays):
    """``measure_batch``'s errors say which problem: ``problems[i]: ...``."""
    grasp = t_case_3d(True).grasp
    good, _ = robustness_module._problem(grasp, parse_directions("paper", 3), None)
    bad = list(good)
    bad[3] = -1.0  # friction
    from cagegrasp.quality.limits import Deadline
    from cagegrasp.quality.search import compiled_settings

    settings = compiled_settings(Deadline(None))
    settings.update(robustness_module._MEASURE_SETTINGS)
    with pytest.raises(ValueError, match=r"measure_batch: problems\[1\]: .*friction"):
        _core.measure_batch([good, tuple(bad)], settings, 0.0, 1, [None])
    with pytest.raises(ValueError, match=r"problems\[0\]: a problem is 12 items"):
        _core.measure_batch([good[:11]], settings, 0.0, 1, [None])
