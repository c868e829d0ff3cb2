"""The hand kinds' interface (planner/hands/): every kind of the table implements it, and a new
kind is a model, one HandKind subclass and one row of the table (DESIGN.md, "Adding a hand
kind"): nothing else of the planner changes."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from cagegrasp.errors import InputError
from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.units import Graspable
from cagegrasp.planner.hands import HAND_KINDS, Fingertips, HandKind, hand_kind, table
from cagegrasp.planner.planning import plan
from cagegrasp.planner.sampler import Candidate

#: The methods a kind must give (the base's raise NotImplementedError).
REQUIRED = (
    "placements",
    "check",
    "fingers",
    "bodies",
    "reach",
    "thinnest",
    "meshes",
    "with_options",
)


@pytest.mark.parametrize("kind", sorted(HAND_KINDS))
def test_every_kind_implements_the_interface(kind):
    cls = HAND_KINDS[kind]
    assert cls.kind == kind and issubclass(cls, HandKind)
    for name in REQUIRED:
        assert getattr(cls, name) is not getattr(HandKind, name), f"{kind}: {name}"
    assert len(set(cls.reasons)) == len(cls.reasons) and "clearance" not in cls.reasons
    assert cls.options <= {"normals", "uncertainty"}


@pytest.mark.parametrize(
    ("name", "kind"),
    [("three", "spread"), ("parallel", "gripper"), ("wide", "gripper")],
)
def test_the_table_picks_the_kind_of_a_model(name, kind):
    hand = hand_preset(name)
    k = hand_kind(hand)
    assert type(k) is HAND_KINDS[kind] and k.hand is hand
    assert k.reject_reasons(0.002) == (*k.reasons, "clearance")
    assert k.reject_reasons(0.0) == k.reasons


def test_a_model_of_no_kind_is_refused_in_one_line():
    @dataclass(frozen=True)
    class Suction:
        name: str = "cup"
        kind: str = "suction"

    with pytest.raises(InputError, match=r"hand 'cup': kind 'suction' is not a hand kind"):
        hand_kind(Suction())
    with pytest.raises(InputError, match=r"kind None is not a hand kind"):
        hand_kind(object())


def test_only_fingertips_take_given_points():
    obj = builtin_object("square")
    points = (np.zeros((3, 2)), np.tile([1.0, 0.0], (3, 1)))
    gripper = hand_kind(hand_preset("parallel"))
    from cagegrasp.planner.hands import StreamOptions

    with pytest.raises(InputError, match="--midpoints applies to free fingertips"):
        gripper.stream(obj, np.random.default_rng(0), StreamOptions(points=points))
    cands = list(hand_kind(hand_preset("three")).stream(obj, None, StreamOptions(points=points)))
    assert len(cands) == 1 and isinstance(cands[0], Candidate)


@dataclass(frozen=True)
class _TripodModel:
    """A new hand model: three free fingertips, with its own kind."""

    name: str = "tripod"
    kind: str = "tripod"
    fingers: int = 3
    tip_radius: float = 0.006
    body_radius: float = 0.0
    body_length: float = 0.0
    tau_max: float | None = 20.0

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "fingers": self.fingers}

    def graspable(self, friction: float) -> Graspable:
        """What three fingertips grasp (the plan's diagnosis asks)."""
        return Graspable("three fingertips", 0.3, 0.024, 0.1, 3 * 20.0)


class _Tripod(Fingertips):
    """A new kind: free fingertips that report their own table column (the span of the
    first two tips)."""

    kind = "tripod"
    table_column = "span"

    def table_cell(self, cand: Candidate) -> str:
        return f"{np.linalg.norm(cand.positions[0] - cand.positions[1]) * 1e3:.0f}mm"


def test_a_new_kind_is_a_model_a_subclass_and_a_row(monkeypatch):
    """Plan, document and table of a hand kind the planner has never heard of: the table's
    row is all it takes."""
    from cagegrasp.planner.cli.formatting import format_plan

    monkeypatch.setitem(table.HAND_KINDS, "tripod", _Tripod)
    obj = builtin_object("cylinder")
    res = plan(obj, _TripodModel(), samples=12, seed=3, top=3, safety_margin_m=0.0)
    assert len(res.grasps) == 12 and list(res.rejected) == list(_Tripod.reasons)
    assert res.holding > 0
    doc = json.loads(json.dumps(res.document()))
    assert doc["hand"] == {"name": "tripod", "kind": "tripod", "fingers": 3}
    for g in doc["grasps"]:
        assert "fingers" not in g and "pose" not in g  # no per-finger fields: the spec's
        assert len(g["spec"]["fingers"]) == 3
        assert all(f["tau_max"] == 20.0 for f in g["spec"]["fingers"])
    lines = format_plan(res).splitlines()
    assert lines[2].split()[-2] == "span"
    assert lines[3].split()[-2].endswith("mm")  # rank 1 holds: its row has every column


def test_a_fingertips_document_with_a_bad_pose_is_refused():
    """A fingertips document has no pose; a hand-edited one that has a malformed one is
    refused on reading (as a gripper pose is checked), not silently read."""
    from cagegrasp.planner.document import GraspsDocument

    res = plan(builtin_object("square"), hand_preset("three"), samples=4, seed=1, top=1)
    doc = json.loads(json.dumps(res.document()))
    GraspsDocument(json.loads(json.dumps(doc)), "ok.json")  # as written: read
    doc["grasps"][0]["pose_com_m"] = "garbage"
    with pytest.raises(InputError, match=r"bad.json: grasps\[0\]\.pose_com_m"):
        GraspsDocument(doc, "bad.json")
