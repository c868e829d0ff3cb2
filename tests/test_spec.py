"""Validation of the grasp spec: every class of bad input gets a clear error naming the place."""

import copy
import json
import math

import numpy as np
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


# -- vectors too short to square, and zero ones (issue 27, item 9) ---------------------------------
TINY = [
    # (spec, path, the vector as given, the same direction at unit scale)
    (GOOD, ("fingers", 0, "contacts", 0, "normal"), [1e-160, 1e-160], [1, 1]),
    (GOOD, ("fingers", 0, "contacts", 0, "normal"), [0.0, 5e-324], [0, 1]),  # subnormal
    (GOOD, ("fingers", 0, "contacts", 0, "tangent"), [-1e-200, 0.0], [-1, 0]),
    (GOOD, ("fingers", 1, "joint"), [1e-160, 1e-170], [1, 1e-10]),
    (GOOD_3D, ("fingers", 0, "contacts", 0, "normal"), [1e-160, 1e-160, 0.0], [1, 1, 0]),
    (GOOD_3D, ("fingers", 0, "contacts", 0, "tangent"), [0.0, 3e-170, 1e-170], [0, 3, 1]),
    (GOOD_3D, ("directions",), [[1e-160, -1e-160, 0, 0, 0, 1e-160]], [[1, -1, 0, 0, 0, 1]]),
]


@pytest.mark.parametrize(("base", "path", "tiny", "unit"), TINY)
def test_a_short_vector_keeps_its_direction(base, path, tiny, unit):
    """1e-160 squared underflows to 0, yet the vector has a direction: the largest component
    is divided out first, exactly, and the spec means what it says at any scale."""
    from cagegrasp.quality import robustness

    short, scaled = parse_spec(_with(base, path, tiny)), parse_spec(_with(base, path, unit))
    a, b = short.grasp.fingers, scaled.grasp.fingers
    for fa, fb in zip(a, b, strict=True):
        np.testing.assert_array_equal(fa.jacobians, fb.jacobians)
        for ca, cb in zip(fa.contacts, fb.contacts, strict=True):
            np.testing.assert_allclose(ca.normal, cb.normal, rtol=0, atol=1e-15)
            np.testing.assert_allclose(ca.tangents, cb.tangents, rtol=0, atol=1e-15)
            assert np.linalg.norm(ca.normal) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(short.directions, scaled.directions, rtol=0, atol=1e-15)
    ra = robustness(short.grasp, short.directions)
    rb = robustness(scaled.grasp, scaled.directions)
    assert ra.holds == rb.holds and (not ra.holds or ra.min == pytest.approx(rb.min, rel=1e-9))


@pytest.mark.parametrize(
    ("base", "path", "zero", "message"),
    [
        (GOOD, ("fingers", 0, "contacts", 0, "normal"), [0.0, -0.0], r"normal: zero vector"),
        (GOOD, ("fingers", 0, "joint"), [0, 0], r"fingers\[0\]\.joint: zero vector"),
        (GOOD_3D, ("fingers", 0, "contacts", 0, "tangent"), [0, 0, 0], r"tangent: zero vector"),
        (GOOD_3D, ("directions",), [[1, 0, 0, 0, 0, 0], [0] * 6], r"^directions\[1\]: zero"),
    ],
)
def test_a_zero_vector_is_still_refused(base, path, zero, message):
    with pytest.raises(SpecError, match=message):
        parse_spec(_with(base, path, zero))


def test_short_normals_outside_specs():
    """A hand description's approach and a table's normal: the same rule."""
    from test_urdf_hands import HANDS, _description

    from cagegrasp import InputError
    from cagegrasp.objects.urdf_hand import urdf_hand_from_dict
    from cagegrasp.planner.scene import Table

    hand = urdf_hand_from_dict(_description(approach=[0, 1e-160, 1e-160]), "hand", HANDS)
    assert hand.approach == pytest.approx((0, math.sqrt(0.5), math.sqrt(0.5)), abs=1e-15)
    with pytest.raises(InputError, match="approach: zero vector"):
        urdf_hand_from_dict(_description(approach=[0, 0, 0]), "hand", HANDS)
    np.testing.assert_array_equal(Table([0, 0, 1e-300], 0.0).normal, [0, 0, 1])
    with pytest.raises(InputError, match="table normal: zero vector"):
        Table([0, 0, 0], 0.0)


@pytest.mark.parametrize(
    "value",
    [
        [0.25, -0.5],
        [1, 2],  # ints: converted at once
        [2**53, -(2**53)],  # the largest ints float64 holds exactly
        [2**53 + 1, 3],  # beyond them: float() of each, rounded as Python rounds it
        [10**30, 0.5],
        [-0.0, 0],  # the sign of a zero kept
    ],
)
def test_numbers_convert_as_float_does(value):
    """The fast conversion of a vector of JSON numbers (:func:`cagegrasp.validate.vector`, and
    :func:`~cagegrasp.validate.floats`, which the spec's contacts go through) gives float() of
    each, bit for bit."""
    from cagegrasp.validate import floats, vector

    got = vector(value, 2, "com")
    assert got.dtype == np.float64
    want = np.array([float(x) for x in value])
    assert got.view(np.uint64).tolist() == want.view(np.uint64).tolist()  # bit for bit
    listed = floats(value, 2, "com")
    assert all(type(x) is float for x in listed)
    assert np.array(listed).view(np.uint64).tolist() == want.view(np.uint64).tolist()


def _bits(a) -> list:
    return np.ascontiguousarray(a, dtype=float).view(np.uint64).ravel().tolist()


def _random_vector(rng, d: int) -> list:
    """A vector as a spec may give it: floats of any scale, ints, zeros of either sign."""
    kind = rng.integers(4)
    if kind == 0:
        return [int(x) for x in rng.integers(-3, 4, d)]
    v = rng.standard_normal(d) * 10.0 ** rng.uniform(-8, 8)
    if kind == 1:
        v[rng.integers(d)] = -0.0 if rng.random() < 0.5 else 0.0
    return v.tolist()


@pytest.mark.parametrize("dim", [2, 3])
def test_spec_grasp_is_the_constructors_bit_for_bit(dim):
    """The spec's contacts and fingers, normalised on Python floats
    (:func:`~cagegrasp.quality.grasp._contact_values`), are those of the public constructors
    (:class:`Contact`, :meth:`Finger.prismatic`, which normalise with numpy) bit for bit,
    and so are the grasp's stacked arrays."""
    from cagegrasp.quality import Contact, Finger, Grasp

    rng = np.random.default_rng(dim)
    for _ in range(300):
        com = (rng.standard_normal(dim) * 0.05).tolist() if rng.random() < 0.5 else None
        fingers, built = [], []
        for _ in range(int(rng.integers(1, 4))):
            joint = _random_vector(rng, dim)
            if not any(joint):
                joint[0] = 1
            contacts, made = [], []
            for _ in range(int(rng.integers(1, 3))):
                position = (rng.standard_normal(dim) * 0.1).tolist()
                normal = _random_vector(rng, dim)
                if not any(normal):
                    normal[-1] = -2
                entry = {"position": position, "normal": normal}
                tangent = None
                if rng.random() < 0.6:
                    tangent = _random_vector(rng, dim)
                    if abs(np.dot(tangent, normal)) >= 0.99 * np.linalg.norm(
                        tangent
                    ) * np.linalg.norm(normal):
                        tangent = None
                if tangent is not None:
                    entry["tangent"] = tangent
                contacts.append(entry)
                shifted = np.array(position, dtype=float) - np.array(com or [0.0] * dim)
                made.append(Contact(shifted, normal, tangent))
            fingers.append({"joint": joint, "tau_max": 30.0, "contacts": contacts})
            built.append(Finger.prismatic(made, joint, 30.0))
        spec = {
            "dimension": dim,
            "mass": 1.0,
            "inertia": 0.5 if dim == 2 else [[0.1, 0.01, 0], [0.01 + 1e-12, 0.2, 0], [0, 0, 0.1]],
            "known_wrench": [0.0] * (3 if dim == 2 else 6),
            "friction": 0.4,
            "fingers": fingers,
        }
        if com is not None:
            spec["com"] = com
        got = parse_spec(spec).grasp
        want = Grasp(built, 1.0, spec["inertia"], spec["known_wrench"], 0.4)
        for name in ("p", "n", "t", "jacobian", "tau_max", "tau_min", "inertia", "known_wrench"):
            a, b = getattr(got, name), getattr(want, name)
            assert a.shape == b.shape and _bits(a) == _bits(b), name
        assert not got.inertia.flags.writeable and not got.known_wrench.flags.writeable
        for name in ("mass", "friction", "cone_edges", "dimension", "num_contacts"):
            a, b = getattr(got, name), getattr(want, name)
            assert type(a) is type(b) and a == b, name
        for fa, fb in zip(got.fingers, want.fingers, strict=True):
            assert _bits(fa.jacobians) == _bits(fb.jacobians)
            for ca, cb in zip(fa.contacts, fb.contacts, strict=True):
                for name in ("position", "normal", "tangent", "tangents"):
                    a, b = getattr(ca, name), getattr(cb, name)
                    assert a.shape == b.shape and _bits(a) == _bits(b), name
                    assert not a.flags.writeable


@pytest.mark.parametrize(
    ("com", "message"),
    [
        ([True, 0.0], r"com\[0\]: expected a number, got True"),
        ([0.0, 10**400], r"com\[1\]: number out of range"),
        ([0.0, math.inf], r"com\[1\]: not finite: inf"),
        ([0.0, "1"], r"com\[1\]: expected a number, got '1'"),
    ],
)
def test_a_bad_number_in_a_vector_is_named(com, message):
    spec = copy.deepcopy(GOOD)
    spec["com"] = com
    with pytest.raises(SpecError, match=message):
        parse_spec(spec)
