"""The profile does not depend on the frame: rotate and translate the whole spec."""

import copy

import numpy as np
import pytest

from cagegrasp.planner.paper import square_case, t_case_3d
from cagegrasp.quality import paper_directions, robustness
from cagegrasp.quality.spec import grasp_to_spec, parse_spec


def _rot2(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _rot3(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _transform(spec, rot, shift):
    """Rotate everything by ``rot`` about the COM and move the frame by ``shift``."""
    out = copy.deepcopy(spec)
    d = spec["dimension"]
    com = np.zeros(d)
    out["com"] = (rot @ com + shift).tolist()
    for f in out["fingers"]:
        f["joint"] = (rot @ np.array(f["joint"])).tolist()
        for c in f["contacts"]:
            c["position"] = (rot @ np.array(c["position"]) + shift).tolist()
            c["normal"] = (rot @ np.array(c["normal"])).tolist()
            c["tangent"] = (rot @ np.array(c["tangent"])).tolist()
    w = np.array(spec["known_wrench"])
    dirs = paper_directions(d)
    if d == 2:
        out["known_wrench"] = np.concatenate([rot @ w[:2], w[2:]]).tolist()
        out["directions"] = np.hstack([dirs[:, :2] @ rot.T, dirs[:, 2:]]).tolist()
    else:
        out["known_wrench"] = np.concatenate([rot @ w[:3], rot @ w[3:]]).tolist()
        out["inertia"] = (rot @ np.array(spec["inertia"]) @ rot.T).tolist()
        out["directions"] = np.hstack([dirs[:, :3] @ rot.T, dirs[:, 3:] @ rot.T]).tolist()
    return out


@pytest.mark.parametrize("key", ["fig1a", "fig1b", "fig2e"])
def test_planar_rotation_translation(key):
    spec = grasp_to_spec(square_case(key).grasp)
    base = robustness(parse_spec(spec).grasp)
    for theta, shift in ((0.7, [3.0, -2.0]), (-2.1, [0.0, 10.0])):
        moved = parse_spec(_transform(spec, _rot2(theta), np.array(shift)))
        other = robustness(moved.grasp, moved.directions)
        np.testing.assert_allclose(other.values, base.values, rtol=1e-7)
        assert [d.blocked for d in other.profile] == [d.blocked for d in base.profile]


def test_spatial_rotation_translation_with_full_inertia():
    """A general (non-diagonal) inertia tensor after rotation: the symmetric root of R keeps
    the measure frame-independent."""
    rng = np.random.default_rng(3)
    spec = grasp_to_spec(t_case_3d(upright=True).grasp)
    base = robustness(parse_spec(spec).grasp)
    moved = parse_spec(_transform(spec, _rot3(rng), np.array([0.5, -1.0, 2.0])))
    assert np.abs(moved.grasp.inertia - np.diag(np.diag(moved.grasp.inertia))).max() > 1e-3
    other = robustness(moved.grasp, moved.directions)
    np.testing.assert_allclose(other.values, base.values, rtol=1e-6)


def test_spec_round_trip():
    g = square_case("fig2c").grasp
    again = parse_spec(grasp_to_spec(g)).grasp
    np.testing.assert_allclose(robustness(again).values, robustness(g).values)
