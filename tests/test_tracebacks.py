"""Issue 27, item 7: damaged or hostile input is a one-line error (exit code 2) naming the
problem, never a traceback from deep inside a library."""

import json
import os
import shutil

import pytest
from test_hardening import _one_line_error

from cagegrasp.errors import InputError
from cagegrasp.fileio import parse_json_text
from cagegrasp.planner.cli import main

HANDS = os.path.join(os.path.dirname(__file__), "data", "hands")
HUGE = "1" + "0" * 400  # 10**400 written out: Python reads it, no float holds it


# -- 6. numbers JSON cannot hold, in hand files (and every other JSON input) ---------------------
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"a": NaN}', r"x.json: a: not finite \(NaN"),
        ('{"a": [1, {"b": Infinity}]}', r"x.json: a\[1\]\.b: not finite \(Infinity"),
        ('{"a": -Infinity}', r"a: not finite \(-Infinity"),
        ('{"a": 1e999}', r"a: number out of range \(1e999\)"),
        ('{"a": -1e999}', r"a: number out of range \(-1e999\)"),
        ('{"a": {"b": [0, ' + HUGE + "]}}", r"a\.b\[1\]: number out of range \(an integer of 401"),
        ("NaN", r"^x.json: not finite"),
    ],
)
def test_json_refuses_numbers_it_cannot_hold_naming_the_field(text, message):
    with pytest.raises(InputError, match=message):
        parse_json_text(text, "x.json")


def test_json_keeps_the_numbers_it_can_hold():
    data = parse_json_text('{"a": 1e308, "b": -1e308, "c": 123456789012345678901234567890}', "x")
    assert data == {"a": 1e308, "b": -1e308, "c": 123456789012345678901234567890}


@pytest.fixture
def urdf_hand(tmp_path):
    shutil.copy(os.path.join(HANDS, "prismatic_jaw.urdf"), tmp_path)
    with open(os.path.join(HANDS, "prismatic_jaw.hand.json")) as fh:
        return tmp_path, json.load(fh)


@pytest.mark.parametrize(
    ("field", "literal", "message"),
    [
        ("depth", HUGE, "depth: number out of range (an integer of 401 digits)"),
        ("depth", "NaN", "depth: not finite (NaN"),
        ("pregrasp", "Infinity", "pregrasp: not finite (Infinity"),
        ("compliance", "-Infinity", "compliance: not finite (-Infinity"),
        ("depth", "1e999", "depth: number out of range (1e999)"),
        ("tau_max", HUGE, "tau_max: number out of range"),
        ("preshape", '{"slide0": NaN}', "preshape.slide0: not finite"),
        ("centre", "[1e308, 0, 0]", "centre: each component must be within 2 m"),
        ("approach", f"[0, 0, {HUGE}]", "approach[2]: number out of range"),
        ("depth", "1e300", "depth: must be a length of 0-2 m, got 1e+300"),
    ],
)
def test_hand_description_numbers_are_one_line_errors(urdf_hand, capsys, field, literal, message):
    folder, desc = urdf_hand
    desc.pop(field, None)
    text = json.dumps(desc)[:-1] + f', "{field}": {literal}}}'
    path = folder / "h.hand.json"
    path.write_text(text)
    assert main(["plan", "box", "--hand", str(path), "--samples", "2", "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, "h.hand.json", message)


def test_a_huge_direction_is_still_a_direction():
    from cagegrasp.objects.urdf_hand import _vec3

    assert _vec3([1e308, 1e308, 0], "approach", unit=True) == pytest.approx((2**-0.5, 2**-0.5, 0.0))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"preset": "three", "tip_radius": ' + HUGE + "}", "tip_radius: number out of range"),
        ('{"preset": "three", "tau_max": NaN}', "tau_max: not finite"),
        ('{"preset": "parallel", "stroke": ' + HUGE + "}", "stroke: number out of range"),
        ('{"preset": "parallel", "stroke": Infinity}', "stroke: not finite"),
        ('{"preset": "three", "fingers": ' + HUGE + "}", "fingers: number out of range"),
    ],
)
def test_hand_file_numbers_are_one_line_errors(tmp_path, capsys, text, message):
    path = tmp_path / "g.json"
    path.write_text(text)
    assert main(["plan", "box", "--hand", str(path), "--samples", "2", "--quiet"]) == 2
    _one_line_error(capsys.readouterr().err, "g.json", message)


def test_hand_checks_do_not_overflow_on_huge_integers():
    from cagegrasp.objects.hands import hand_from_dict

    for data, message in (
        ({"preset": "three", "tip_radius": 10**400}, "tip_radius must be a length"),
        ({"preset": "parallel", "stroke": 10**400}, "stroke must be a length"),
        ({"preset": "three", "tau_max": 10**400}, "tau_max must be a number"),
    ):
        with pytest.raises(InputError, match=message) as info:
            hand_from_dict(data)
        assert len(str(info.value)) < 120  # the value shortened, not 400 digits
