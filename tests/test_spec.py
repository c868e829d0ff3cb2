"""Validation of the grasp spec: every class of bad input gets a clear error naming the place."""

import copy
import json
import math

import pytest

from cagegrasp import SpecError
from cagegrasp.quality.spec import parse_spec

GOOD = {
    "dimension": 2,
    "mass": 1.0,
    "inertia": 2.0 / 3.0,
    "known_wrench": [0.0, -9.8, 0.0],
    "friction": 0.3,
    "tau_max": 40.0,
    "fingers": [
        {"joint": [0, 1], "contacts": [{"position": [0, -1], "normal": [0, 1]}]},
        {"joint": [1, 0], "contacts": [{"position": [-1, 0], "normal": [1, 0]}]},
        {"joint": [-1, 0], "contacts": [{"position": [1, 0], "normal": [-1, 0]}]},
    ],
}

GOOD_3D = {
    "dimension": 3,
    "mass": 1.0,
    "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
    "known_wrench": [0, 0, -9.8, 0, 0, 0],
    "friction": 0.5,
    "cone_edges": 6,
    "fingers": [
        {
            "joint": [1, 0, 0],
            "tau_max": None,
            "contacts": [{"position": [-1, 0, 0], "normal": [1, 0, 0], "tangent": [0, 1, 0]}],
        },
    ],
}


def _with(base, path, value):
    spec = copy.deepcopy(base)
    node = spec
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return spec


_DELETE = object()

BAD = [
    (("mass",), _DELETE, "missing key 'mass'"),
    (("fingers",), _DELETE, "missing key 'fingers'"),
    (("fingers", 0, "joint"), _DELETE, r"fingers\[0\]: missing key 'joint'"),
    (
        ("fingers", 1, "contacts", 0, "normal"),
        _DELETE,
        r"fingers\[1\]\.contacts\[0\]: missing key 'normal'",
    ),
    (("dimension",), 4, "dimension: must be 2 or 3"),
    (("known_wrench",), [0, -9.8], r"known_wrench: expected 3 numbers, got 2"),
    (
        ("fingers", 0, "contacts", 0, "position"),
        [0, 0, 0],
        r"fingers\[0\]\.contacts\[0\]\.position: expected 2 numbers",
    ),
    (("fingers", 0, "contacts", 0, "position"), [float("nan"), 1], r"position\[0\]: not finite"),
    (("known_wrench",), [0, float("inf"), 0], r"known_wrench\[1\]: not finite"),
    (
        ("fingers", 2, "contacts", 0, "normal"),
        [0, 0],
        r"fingers\[2\]\.contacts\[0\]\.normal: zero vector",
    ),
    (("fingers", 0, "joint"), [0.0, 0.0], r"fingers\[0\]\.joint: zero vector"),
    (("mass",), -1.0, "mass: must be > 0"),
    (("mass",), 0, "mass: must be > 0"),
    (("mass",), "1", "mass: expected a number"),
    (("mass",), True, "mass: expected a number"),
    (("inertia",), 0.0, "inertia: must be > 0"),
    (("friction",), -0.1, "friction: must be >= 0"),
    (("tau_max",), -5, "tau_max: must be >= 0"),
    (("frition",), 0.3, "frition: unknown key 'frition'"),
    (("fingers", 0, "jiont"), [0, 1], r"fingers\[0\]\.jiont: unknown key"),
    (("fingers", 0, "contacts", 0, "tangnet"), [1, 0], r"contacts\[0\]\.tangnet: unknown key"),
    (("fingers",), [], "fingers: expected a non-empty list"),
    (("fingers", 0, "contacts"), [], r"fingers\[0\]\.contacts: expected a non-empty list"),
    (("directions",), "sphere", "directions: expected 'paper'"),
    (("directions",), [[0, 0, 0]], r"directions\[0\]: zero vector"),
    (("directions",), [[1, 0]], "directions: expected a non-empty list of 3-vectors"),
    (("cone_edges",), 8, "cone_edges: applies to 3D only"),
    (("fingers", 0, "contacts", 0, "tangent"), [0, 2], r"tangent: parallel to the normal"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD)
def test_bad_planar_spec(path, value, message):
    with pytest.raises(SpecError, match=message):
        parse_spec(_with(GOOD, path, value))


BAD_3D = [
    (("inertia",), [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "inertia: not positive definite"),
    (("inertia",), [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], "inertia: not symmetric"),
    (("inertia",), 1.0, "inertia: expected a 3x3 matrix"),
    (("inertia",), [[1, 0, 0], [0, 1, 0]], "inertia: expected a 3x3 matrix"),
    (("cone_edges",), 2, "cone_edges: must be an integer >= 3"),
    (("cone_edges",), 4.5, "cone_edges: must be an integer >= 3"),
    (("known_wrench",), [0, 0, -9.8], "known_wrench: expected 6 numbers"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD_3D)
def test_bad_spatial_spec(path, value, message):
    with pytest.raises(SpecError, match=message):
        parse_spec(_with(GOOD_3D, path, value))


def test_missing_tau_max_everywhere():
    spec = _with(GOOD, ("tau_max",), _DELETE)
    with pytest.raises(SpecError, match=r"fingers\[0\]: no tau_max"):
        parse_spec(spec)


def test_not_an_object():
    with pytest.raises(SpecError, match="expected an object"):
        parse_spec([1, 2, 3])


def test_good_specs_parse():
    p = parse_spec(GOOD)
    assert p.grasp.num_contacts == 3 and p.directions.shape == (14, 3)
    q = parse_spec(GOOD_3D)
    assert math.isinf(q.grasp.tau_max[0]) and q.grasp.cone_edges == 6
    assert q.directions.shape == (76, 6)


def test_com_shifts_positions():
    spec = _with(GOOD, ("com",), [10.0, 5.0])
    for f in spec["fingers"]:
        c = f["contacts"][0]
        c["position"] = [c["position"][0] + 10.0, c["position"][1] + 5.0]
    p = parse_spec(spec)
    assert p.grasp.p.tolist() == parse_spec(GOOD).grasp.p.tolist()


def test_json_nan_literal_is_rejected():
    spec = json.loads(json.dumps(GOOD).replace('"mass": 1.0', '"mass": NaN'))
    with pytest.raises(SpecError, match="mass: not finite"):
        parse_spec(spec)
