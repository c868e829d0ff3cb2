"""Held joints: position-controlled with a torque limit, ``tau_min <= tau <= tau_max`` and
fixed in eq. 9 (issue 22: the Allegro's held abduction joints were rigid, so its lateral
loads came out at tens of kN with 15 N m motors).

The fast path is held equal to the literal enumeration on seeded grasps with held joints, and
every finite ``z_i`` of a force direction is bounded by what the joints can produce."""

import math

import numpy as np
import pytest
from time_budgets import ENUMERATE_TIME_S

from cagegrasp.errors import InputError
from cagegrasp.quality import Contact, Finger, Grasp, paper_directions, random_grasp, robustness
from cagegrasp.quality.spec import grasp_to_spec, parse_spec


def _with_held_joints(rng, grasp: Grasp) -> Grasp:
    """The grasp with each finger given a second, held joint (a random axis, a limit of 5-30
    N, two-sided) beside its prismatic one."""
    fingers = []
    for f in grasp.fingers:
        extra = rng.standard_normal(grasp.dimension)
        jac = np.concatenate([f.jacobians, np.repeat(extra[None, :, None], len(f.contacts), 0)], 2)
        held = float(rng.uniform(5.0, 30.0))
        tau = np.array([f.tau_max[0], held])
        low = np.array([0.0, -held])
        fingers.append(Finger(f.contacts, jac, tau, f.name, tau_min=low))
    return Grasp(
        fingers, grasp.mass, grasp.inertia, grasp.known_wrench, grasp.friction, grasp.cone_edges
    )


def _same(fast, ref):
    assert fast.holds == ref.holds
    if not fast.holds:
        return
    assert np.array_equal(np.isinf(fast.values), np.isinf(ref.values))
    ok = np.isfinite(ref.values)
    np.testing.assert_allclose(fast.values[ok], ref.values[ok], rtol=1e-6, atol=1e-9)
    assert fast.gaps == ref.gaps


@pytest.mark.parametrize("dimension", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_fast_equals_enumerate_with_held_joints(dimension):
    rng = np.random.default_rng(2026 + dimension)
    dirs = paper_directions(dimension)
    if dimension == 3:
        dirs = np.vstack([dirs[:12], dirs[12::16]])
    holding = 0
    for _ in range(12 if dimension == 2 else 8):
        g = _with_held_joints(rng, random_grasp(rng, dimension, int(rng.choice([2, 3]))))
        fast = robustness(g, dirs)
        _same(fast, robustness(g, dirs, method="enumerate", time_limit_s=ENUMERATE_TIME_S))
        holding += fast.holds
    assert holding >= 1  # the comparison covered grasps that hold


def _two_tip_pinch(held: float | None):
    """Two fingertips pinching a 4 cm cube along y.  Each finger has one closing joint (1 N m,
    lifting the tip: a Jacobian column of 4 cm along z) and two joints held at their pre-shape
    (columns of 3 cm along the inward normal y and 2 cm along x), held to ``held`` N m
    (``None``: rigid)."""
    fingers = []
    for side in (-1.0, 1.0):
        contact = [Contact([0.0, side * 0.02, 0.0], [0.0, -side, 0.0])]  # a tip on y = +-2 cm
        columns = [[0.0, 0.0, 0.04], [0.0, -side * 0.03, 0.0], [0.02, 0.0, 0.0]]
        jac = np.array(columns).T[None]  # (1, 3, 3): columns are joints
        h = math.inf if held is None else held
        tau = np.array([1.0, h, h])
        low = np.array([0.0, 0.0, 0.0]) if held is None else np.array([0.0, -h, -h])
        fingers.append(Finger(contact, jac, tau, tau_min=low))
    return Grasp(fingers, 0.05, np.eye(3) * 1.3e-5, [0, 0, -0.49, 0, 0, 0], 0.5)


def _joint_bound(grasp: Grasp) -> float:
    """What the joints can produce at the contacts, N: per single-contact finger whose
    Jacobian has full rank, its joint limits' norm over the Jacobian's least singular value
    (|f| <= |J^T f| / sigma_min), summed, plus the known wrench's force."""
    total = float(np.linalg.norm(grasp.known_wrench[:3]))
    for f in grasp.fingers:
        assert len(f.contacts) == 1
        sigma = np.linalg.svd(f.jacobians[0], compute_uv=False)
        assert len(sigma) == grasp.dimension and sigma.min() > 1e-9
        limit = np.maximum(np.abs(f.tau_min), f.tau_max)
        total += float(np.linalg.norm(limit)) / float(sigma.min())
    return total


def test_a_held_joint_bounds_what_a_rigid_one_does_not():
    held = robustness(_two_tip_pinch(held=0.5))
    rigid = robustness(_two_tip_pinch(held=None))
    assert held.holds and rigid.holds
    # sideways (x): the held abduction joints give way at their limit; rigid ones never do
    assert math.isfinite(held.values[0]) and math.isinf(rigid.values[0])
    bound = _joint_bound(_two_tip_pinch(held=0.5))
    force_dirs = [i for i in range(6)]  # +-x, +-y, +-z: unit force, no torque
    for i in force_dirs:
        if math.isfinite(held.values[i]):
            assert held.values[i] <= bound * (1 + 1e-9), (i, held.values[i], bound)


def test_held_joints_round_trip_through_the_spec():
    g = _two_tip_pinch(held=0.5)
    spec = grasp_to_spec(g)
    assert spec["fingers"][0]["tau_min"] == [0.0, -0.5, -0.5]
    back = parse_spec(spec).grasp
    assert np.array_equal(back.tau_min, g.tau_min) and np.array_equal(back.held, g.held)
    np.testing.assert_allclose(robustness(back).values, robustness(g).values, rtol=1e-12)


@pytest.mark.parametrize(
    ("low", "tau", "match"),
    [
        ([0.0, 0.0, 1.0], [1.0, 1.0, 1.0], "tau_min must be finite and <= 0"),
        ([0.0, -1.0, 0.0], [1.0, math.inf, 1.0], "a held joint .* needs a finite tau_max"),
        ([0.0], [1.0, 1.0, 1.0], "tau_min must have 3 entries"),
    ],
)
def test_bad_held_joints_are_refused(low, tau, match):
    g = _two_tip_pinch(held=0.5)
    f = g.fingers[0]
    with pytest.raises(InputError, match=match):
        Finger(f.contacts, f.jacobians, tau, tau_min=low)
