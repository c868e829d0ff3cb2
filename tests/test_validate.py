"""The validators every reader uses (cagegrasp.validate): their one-line messages name the
field, in the reader's class of error."""

import doctest
import math

import numpy as np
import pytest

import cagegrasp.validate
from cagegrasp.errors import InputError, SpecError
from cagegrasp.validate import (
    array,
    check_keys,
    direction,
    fail,
    integer,
    matrix,
    nonzero,
    number,
    optional_number,
    required,
    unit,
    unit_vector,
    vector,
)


def _message(call) -> tuple[type, str]:
    with pytest.raises(InputError) as info:
        call()
    return type(info.value), str(info.value)


def test_the_docstring_examples_hold():
    assert doctest.testmod(cagegrasp.validate).failed == 0


def test_fail_names_the_place_in_the_readers_class():
    assert _message(lambda: fail("hand.depth", "too deep")) == (InputError, "hand.depth: too deep")
    assert _message(lambda: fail("", "empty file")) == (InputError, "empty file")
    kind, text = _message(lambda: fail("fingers[1]", "no contacts", SpecError))
    assert (kind, text) == (SpecError, "fingers[1]: no contacts")
    with pytest.raises(SpecError) as info:
        fail("", "missing key 'mass'", SpecError)
    assert info.value.where is None and info.value.message == "missing key 'mass'"


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("1", "mass: expected a number, got '1'"),
        (True, "mass: expected a number, got True"),
        (None, "mass: expected a number, got None"),
        (10**400, "mass: number out of range"),
        (math.nan, "mass: not finite: nan"),
        (-math.inf, "mass: not finite: -inf"),
        ("x" * 100, "mass: expected a number, got '" + "x" * 36 + "..."),
    ],
)
def test_number_refuses_what_is_no_finite_number(value, message):
    assert _message(lambda: number(value, "mass")) == (InputError, message)


def test_number_converts():
    assert number(3, "x") == 3.0 and type(number(3, "x")) is float
    assert optional_number(None, "x") is None and optional_number(2, "x") == 2.0


@pytest.mark.parametrize(
    ("value", "low", "high", "message"),
    [
        (-1, 0, None, "seed: expected an integer >= 0, got -1"),
        (1.0, 0, None, "seed: expected an integer >= 0, got 1.0"),
        (False, 0, None, "seed: expected an integer >= 0, got False"),
        (0, 1, 10, "seed: expected an integer 1-10, got 0"),
        (11, 1, 10, "seed: expected an integer 1-10, got 11"),
    ],
)
def test_integer_bounds(value, low, high, message):
    assert _message(lambda: integer(value, "seed", low, high)) == (InputError, message)
    assert integer(5, "seed", 1, 10) == 5


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("abc", "g: expected a list of 3 numbers, got 'abc'"),
        ({"x": 1}, "g: expected a list of 3 numbers, got {'x': 1}"),
        ([1, 2], "g: expected 3 numbers, got 2"),
        ([1, "2", 3], "g[1]: expected a number, got '2'"),
        ([1, 2, math.inf], "g[2]: not finite: inf"),
        ([1, 2, 10**400], "g[2]: number out of range"),
        ([1, True, 3], "g[1]: expected a number, got True"),
    ],
)
def test_vector_names_the_bad_number(value, message):
    assert _message(lambda: vector(value, 3, "g")) == (InputError, message)


@pytest.mark.parametrize("value", [[1, 2.5, -0.0], (1, 2, 3), [2**53 + 1, 1e308, -(2**60)]])
def test_vector_converts_as_float_does(value):
    got = vector(value, 3, "g")
    want = np.array([float(x) for x in value])
    assert got.dtype == np.float64
    assert got.view(np.uint64).tolist() == want.view(np.uint64).tolist()


def test_matrix_checks_its_rows():
    assert matrix([[1, 0], [0, 1]], 2, "m").tolist() == [[1.0, 0.0], [0.0, 1.0]]
    assert _message(lambda: matrix([[1, 0]], 2, "m"))[1] == "m: expected a 2x2 matrix, got [[1, 0]]"
    assert _message(lambda: matrix([[1, 0], [0]], 2, "m"))[1] == "m[1]: expected 2 numbers, got 1"


def test_array_takes_array_likes():
    assert array(np.arange(3), 3, "p").tolist() == [0.0, 1.0, 2.0]
    assert _message(lambda: array([1, 2], 3, "p"))[1] == "p: expected 3 numbers, got shape (2,)"
    assert (
        _message(lambda: array(["a", 1, 2], 3, "p"))[1] == "p: expected 3 numbers, got ['a', 1, 2]"
    )
    assert _message(lambda: array([1, np.nan, 2], 3, "p"))[1] == "p: not finite: [1.0, nan, 2.0]"


def test_directions():
    assert unit([0, 3, 4], 3, "n").tolist() == [0.0, 0.6, 0.8]
    assert unit([1e308, 1e308], 2, "n") == pytest.approx([math.sqrt(0.5)] * 2)  # no overflow
    assert unit([1e-160, 1e-160], 2, "n") == pytest.approx([math.sqrt(0.5)] * 2)  # no underflow
    assert unit_vector(np.zeros(3)) is None
    for call in (
        lambda: unit([0, 0, -0.0], 3, "n"),
        lambda: direction(np.zeros(2), "n"),
        lambda: nonzero(np.zeros(2), "n"),
    ):
        assert _message(call) == (InputError, "n: zero vector")
    v = np.array([0.0, 2.0])
    assert nonzero(v, "n") is v  # as given: the reader normalises it, or not


def test_keys():
    assert required({"a": 1}, "a", "x") == 1
    assert _message(lambda: required({}, "a", "x")) == (InputError, "x: missing key 'a'")
    check_keys({"a": 1}, {"a", "b"}, "x")
    assert _message(lambda: check_keys([1], {"a"}, "x"))[1] == "x: expected an object, got [1]"
    allowed = {"b", "a"}
    assert _message(lambda: check_keys({"c": 1, "d": 2}, allowed, "x"))[1] == (
        "x: unknown key 'c' (allowed: a, b)"
    )
    kind, text = _message(lambda: check_keys({"c": 1}, allowed, "x", SpecError, name_key=True))
    assert (kind, text) == (SpecError, "x.c: unknown key 'c' (allowed: a, b)")
    assert _message(lambda: check_keys({"c": 1}, allowed, "", name_key=True))[1] == (
        "c: unknown key 'c' (allowed: a, b)"
    )
