"""The compiled builder of a grasp's LP matrices (``_core.grasp_lp``, quality/cpp/grasp_lp.hpp)
against the numpy reference (:func:`~cagegrasp.quality.forces.force_lp_matrices`,
:func:`~cagegrasp.quality.forces.one_copy_lp`,
:func:`~cagegrasp.quality.kinematics.kinematic_rows`): the same arrays to rounding, on
seeded random grasps in 2D and 3D (position-controlled, held and multi-joint fingers) and
the paper's grasps."""

from __future__ import annotations

import numpy as np
import pytest

from cagegrasp.planner.paper import SQUARE_CASES, square_case, t_case_3d
from cagegrasp.quality import Finger, Grasp, random_grasp
from cagegrasp.quality.forces import force_lp_matrices, one_copy_lp
from cagegrasp.quality.kinematics import kinematic_rows

_core = pytest.importorskip("cagegrasp.quality._core")


def _compiled(g: Grasp) -> dict:
    return _core.grasp_lp(
        g.p, g.n, g.t, g.friction, g.cone_edges, g.jacobian, g.tau_max, g.tau_min, g.known_wrench
    )


def _close(a, b) -> None:
    """Equal shapes, equal infinities, finite entries equal to rounding."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.array_equal(np.isposinf(a), np.isposinf(b))
    assert np.array_equal(np.isneginf(a), np.isneginf(b))
    ok = np.isfinite(b)
    np.testing.assert_allclose(a[ok], b[ok], rtol=1e-13, atol=1e-14)


def _check(g: Grasp) -> None:
    out = _compiled(g)
    mats = force_lp_matrices(g)
    a1, row_lo, row_hi = one_copy_lp(g, mats)
    full, kin_lo, kin_hi = kinematic_rows(g)
    _close(out["edges"], mats["edges"])
    _close(out["a1"], a1)
    _close(out["row_lo"], row_lo)
    _close(out["row_hi"], row_hi)
    _close(out["tangential"], mats["tangential"])
    _close(out["tau_max"], mats["tau_max"])
    _close(out["tau_min"], mats["tau_min"])
    _close(out["kin_full"], full)
    _close(out["kin_lo"], kin_lo)
    _close(out["kin_hi"], kin_hi)
    # the cap of zeta is a multiple of it: the known wrench and the finite joint limits, N
    finite = g.tau_max[np.isfinite(g.tau_max)]
    scale = max(1.0, float(np.abs(g.known_wrench).max()), float(finite.sum()))
    assert out["force_scale"] == pytest.approx(scale, rel=1e-15)


def _multi_joint(rng, g: Grasp) -> Grasp:
    """The grasp with each finger given two more joints: one held (two-sided limit), one
    position-controlled, on random axes."""
    fingers = []
    for f in g.fingers:
        extra = rng.standard_normal((len(f.contacts), g.dimension, 2))
        jac = np.concatenate([f.jacobians, extra], axis=2)
        held = float(rng.uniform(5.0, 30.0))
        tau = np.array([f.tau_max[0], held, np.inf])
        low = np.array([0.0, -held, 0.0])
        fingers.append(Finger(f.contacts, jac, tau, f.name, tau_min=low))
    return Grasp(fingers, g.mass, g.inertia, g.known_wrench, g.friction, g.cone_edges)


@pytest.mark.parametrize("dimension", [2, 3])
def test_random_grasps_give_the_numpy_matrices(dimension):
    rng = np.random.default_rng(40 + dimension)
    for k in range(40):
        g = random_grasp(rng, dimension, int(rng.integers(1, 9)))
        _check(g)
        if k % 4 == 0:
            _check(_multi_joint(rng, g))


def test_paper_grasps_give_the_numpy_matrices():
    for key in SQUARE_CASES:
        _check(square_case(key).grasp)
    for upright in (False, True):
        _check(t_case_3d(upright).grasp)


def test_bad_shapes_are_refused_with_a_message():
    g = random_grasp(np.random.default_rng(1), 3, 3)
    with pytest.raises(ValueError, match="t has shape"):
        _core.grasp_lp(
            g.p, g.n, g.t[:, :1], g.friction, 8, g.jacobian, g.tau_max, g.tau_min, g.known_wrench
        )
    with pytest.raises(ValueError, match="cone_edges"):
        _core.grasp_lp(
            g.p, g.n, g.t, g.friction, 2, g.jacobian, g.tau_max, g.tau_min, g.known_wrench
        )
