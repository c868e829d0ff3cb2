"""The grasps document: the one contract between ``plan`` and every later command.

This module owns it: the schema and its version, the document written from a
:class:`~cagegrasp.planner.planning.PlanResult` (:func:`plan_document`), writing it
(:func:`write_document`), and reading it back (:func:`load_document`, :class:`GraspsDocument`)
with a one-line error for each thing that is wrong, including rebuilding the object exactly as
it was planned: the same source, the same intake options (units, scale, mass or density,
repair), and a source file whose SHA-256 is still the recorded one.

The format is documented in the README ("Grasps document").  Positions are given twice: in the
file's frame and units (``position``) and in the object's COM frame in metres
(``position_com_m``); normals point into the object.  The document holds no timings or dates:
the same inputs and seed give the same bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, partial
from typing import cast

import numpy as np

from cagegrasp import __version__
from cagegrasp.checks import short_repr
from cagegrasp.errors import InputError, SpecError
from cagegrasp.fileio import read_json_object, write_json
from cagegrasp.objects.hands import hand_from_dict
from cagegrasp.objects.meshes import Intake, ObjectModel
from cagegrasp.objects.transforms import (
    pose_matrix,
    quaternion_from_matrix,
)
from cagegrasp.objects.units import UnitReading
from cagegrasp.planner.hands import DocumentContacts, hand_kind
from cagegrasp.planner.sampler import Candidate
from cagegrasp.planner.scene import Scene
from cagegrasp.quality import Grasp
from cagegrasp.quality.spec import ParsedSpec, grasp_to_spec, parse_spec

# the validators of cagegrasp.validate, by the names this module's readers use
from cagegrasp.validate import fail as _fail
from cagegrasp.validate import integer as _integer
from cagegrasp.validate import number as _number
from cagegrasp.validate import optional_number as _optional_number
from cagegrasp.validate import required as _field
from cagegrasp.validate import unit as _unit
from cagegrasp.validate import vector as _vector

__all__ = [
    "SCHEMA",
    "DocumentGrasp",
    "GraspsDocument",
    "load_document",
    "plan_document",
    "write_document",
]

#: Schema name and version of the grasps document.  Version 2 added ``object.intake``,
#: ``scene`` (the table), ``points``, ``rolls``, ``warnings``, and per grasp ``status``,
#: ``error`` and, for grippers, the pose, approach, closing axis, width and pre-grasp.
#: Version 3 added ``object.units`` (how ``--units`` was decided: ``auto`` reads the hand too,
#: so a document rebuilds its object in the recorded unit) and ``failures``.  ``pruned`` (the
#: count of grasps whose evaluation stopped below the top, issue 23) came within version 3:
#: no reader needs it, and documents without it still read.  So did a grasp's ``simulation``
#: (written by ``simulate -o``, issue 25), and ``clearance_m`` (``plan --clearance``, issue 26:
#: absent in a plan without the margin, as every document before it).
SCHEMA = "cagegrasp.grasps/3"

_GRASP_KEYS = (
    "rank",
    "candidate",
    "status",
    "error",
    "holds",
    "min",
    "all_blocked",
    "sum_finite",
    "num_blocked",
    "weakest",
    "gaps",
    "epsilon",
    "contacts",
    "fingers",
    "profile",
    "spec",
)


# -- writing ----------------------------------------------------------------------------------
def plan_document(result) -> dict:
    """The grasps document of a planning run (JSON-ready dict).

    Parameters
    ----------
    result : cagegrasp.planner.planning.PlanResult
    """
    s = result.settings
    return {
        "schema": SCHEMA,
        "generator": f"cagegrasp {__version__}",
        "object": result.obj.to_dict(),
        "hand": hand_kind(result.hand).hand_out(),
        "scene": result.scene.to_dict(),
        "gravity_m_s2": list(s.gravity),
        "friction": s.friction,
        "directions": s.directions,
        "seed": s.seed,
        "samples": s.samples,
        "points": s.points,
        "rolls": s.rolls,
        "sample_time_s": s.sample_time_s,
        "sampling_stopped": result.sampling_stopped,
        "candidates": result.candidates,
        "rejected": dict(result.rejected),
        "evaluated": len(result.grasps),
        "holding": result.holding,
        "pruned": result.pruned,
        "failed": result.failed,
        "failures": dict(result.failures),
        "epsilon_torque_length_m": result.epsilon_length,
        **({"uncertainty": dict(s.uncertainty)} if s.uncertainty is not None else {}),
        **({"perturbed": result.perturbed} if s.uncertainty is not None else {}),
        **({"normals": s.normals} if s.normals != "facet" else {}),
        **({"clearance_m": s.safety_margin_m} if s.safety_margin_m > 0 else {}),
        "warnings": list(result.warnings),
        "grasps": [grasp_entry(result.obj, result.hand, pg, s.directions) for pg in result.top],
    }


def grasp_entry(obj: ObjectModel, hand, pg, directions: str) -> dict:
    """The document's entry of one planned grasp (a
    :class:`~cagegrasp.planner.planning.PlannedGrasp`)."""
    cand = pg.candidate
    kind = hand_kind(hand)
    res = pg.result
    if res is not None:
        values = res.to_dict()
    else:
        values = {
            "holds": False,
            "min": None,
            "all_blocked": False,
            "sum_finite": None,
            "num_blocked": 0,
            "weakest": None,
            "gaps": [],
            "profile": [],
        }
    entry = {
        "rank": pg.rank,
        "candidate": pg.candidate_index,
        "status": pg.status,
        "error": pg.error,
        "holds": values["holds"],
        "min": values["min"],
        "all_blocked": values["all_blocked"],
        "sum_finite": values["sum_finite"],
        "num_blocked": values["num_blocked"],
        "weakest": values["weakest"],
        "gaps": values["gaps"],
        "epsilon": pg.epsilon,
        **kind.executable(partial(_pose_out, obj), cand),
        "contacts": _contacts_out(obj, cand),
        "fingers": [_finger_out(obj, kind, cand, k, f) for k, f in enumerate(pg.grasp.fingers)],
        "profile": values["profile"],
        "spec": grasp_to_spec(pg.grasp, directions),
    }
    if pg.escape is not None:
        entry["escape"] = pg.escape
    if pg.nominal_rank is not None:  # a plan under uncertainty: every grasp has one
        entry["nominal_rank"] = pg.nominal_rank
    if pg.robust is not None:  # (not a grasp whose evaluation failed)
        entry["robust"] = pg.robust.to_dict()
    return entry


def _pose_out(obj: ObjectModel, rot: np.ndarray, t_com: np.ndarray) -> dict:
    """A pose in the object file's frame and units: position, quaternion, 4x4 matrix."""
    position = np.asarray(_in_file(obj, t_com))
    return {
        "position": position.tolist(),
        "quaternion_xyzw": quaternion_from_matrix(rot).tolist(),
        "matrix": pose_matrix(rot, position).tolist(),
    }


def _finger_out(obj: ObjectModel, kind, cand: Candidate, k: int, finger) -> dict:
    """One finger of a grasp entry.  ``joint``: a prismatic finger's axis, or for a URDF
    hand's finger the direction its first contact point moves as the finger closes; then the
    hand kind's fields (:meth:`~cagegrasp.planner.hands.HandKind.finger_out`)."""
    return {
        "finger": k,
        "position": _in_file(obj, cand.positions[k]),
        "position_com_m": cand.positions[k].tolist(),
        "normal": cand.normals[k].tolist(),
        "joint": cand.joints[k].tolist(),
        **kind.finger_out(cand, k, finger),
    }


def _in_file(obj: ObjectModel, p_com: np.ndarray) -> list[float]:
    """A COM-frame point (m) in the object file's frame and units."""
    return (p_com / obj.scale + np.asarray(obj.com_in_file, dtype=float)).tolist()


def _contacts_out(obj: ObjectModel, cand: Candidate) -> list[dict]:
    links = getattr(cand, "contact_links", ())
    out = []
    for k in range(len(cand.joints)):
        for j, (p, n) in enumerate(
            zip(cand.finger_contacts(k), cand.finger_normals(k), strict=True)
        ):
            entry = {
                "finger": k,
                "position": _in_file(obj, p),
                "normal": n.tolist(),
                "position_com_m": p.tolist(),
            }
            if links:
                entry["link"] = links[k][j]
            out.append(entry)
    return out


def write_document(path: str, document: dict, inputs=()) -> str:
    """Write a grasps document safely (see :mod:`cagegrasp.fileio`); returns ``path``."""
    return write_json(path, document, "-o", inputs)


# -- reading ----------------------------------------------------------------------------------
def load_document(path: str) -> GraspsDocument:
    """Read and check a grasps document.

    Raises
    ------
    InputError
        The file cannot be read, is not a grasps document of this version, or a field is
        missing or of the wrong kind (the message names it, e.g.
        ``grasps[2].contacts[0].normal``).
    """
    return GraspsDocument(read_json_object(path, "grasps document"), where=path)


#: The grasp status values and whether each holds.
_STATUS = {"holds": True, "does_not_hold": False, "failed": False}


def _check_values(g: dict, where: str) -> None:
    """The values of a grasp entry that export and the pictures read: ``status``, ``holds``,
    ``all_blocked`` (booleans that agree), ``min``, ``sum_finite`` (null or a number >= 0),
    ``epsilon`` (null or a number)."""
    status = g.get("status", "holds" if g.get("holds") else "does_not_hold")
    if status not in _STATUS:
        _fail(f"{where}.status", f"one of {', '.join(_STATUS)}, got {short_repr(status)}")
    for key in ("holds", "all_blocked"):
        if key in g and not isinstance(g[key], bool):
            _fail(f"{where}.{key}", f"expected true or false, got {short_repr(g[key])}")
    if "holds" in g and g["holds"] != _STATUS[status]:
        _fail(f"{where}.holds", f"{g['holds']} disagrees with the status {status!r}")
    for key in ("min", "sum_finite"):
        v = _optional_number(g.get(key), f"{where}.{key}")
        if v is not None and v < 0:
            _fail(f"{where}.{key}", f"expected a number >= 0 N, got {v:g}")
    _optional_number(g.get("epsilon"), f"{where}.epsilon")
    if g.get("holds") and not g.get("all_blocked") and g.get("min") is None:
        _fail(f"{where}.min", "a grasp that holds, not all blocked, needs its min")


@dataclass(frozen=True)
class DocumentGrasp:
    """One grasp of a loaded document.

    Attributes
    ----------
    rank : int
    data : dict
        The entry as written (profile, values, spec ...).
    candidate : Candidate
        The placement: per finger the point its tip touches, the normal there and its joint
        axis, and its point contacts (a pad's several), COM frame, m.
    where : str
        Its place in the file, for messages.
    """

    rank: int
    data: dict
    candidate: Candidate
    where: str

    @cached_property
    def parsed(self) -> ParsedSpec:
        """Its ``spec``, parsed (what the measure evaluated)."""
        try:
            return parse_spec(self.data["spec"])
        except SpecError as exc:
            raise InputError(f"{self.where}.spec: {exc}") from None

    @property
    def grasp(self) -> Grasp:
        """The grasp the measure evaluated."""
        return self.parsed.grasp

    @property
    def directions(self) -> np.ndarray:
        """The disturbance directions it was evaluated on, shape (K, nw)."""
        return self.parsed.directions

    @property
    def holds(self) -> bool:
        return bool(self.data.get("holds"))


def _parsed(dg: DocumentGrasp) -> DocumentGrasp:
    """``dg`` with its spec parsed now: a damaged spec is the document's error whatever the
    command (``show`` and ``export`` read no spec, and took a damaged one without a word)."""
    dg.parsed  # noqa: B018 - parsed and cached, or InputError
    return dg


class GraspsDocument:
    """A checked grasps document.

    Parameters
    ----------
    data : dict
        The decoded JSON.
    where : str
        The file it came from, for messages.
    obj : ObjectModel, optional
        The object, when the caller has it (the plan that wrote ``data``): :attr:`object`
        is then not rebuilt from its source.

    Raises
    ------
    InputError
        See :func:`load_document`.
    """

    def __init__(self, data: dict, where: str = "document", obj: ObjectModel | None = None):
        self.where = where
        if obj is not None:
            self.__dict__["object"] = obj  # the cached property, filled
        if not isinstance(data, dict):
            _fail(where, "expected a JSON object (a grasps document)")
        schema = data.get("schema")
        if schema != SCHEMA:
            if isinstance(schema, str) and schema.startswith("cagegrasp.grasps/"):
                _fail(
                    where,
                    f"a {schema} document: this cagegrasp reads {SCHEMA}; plan it again",
                )
            _fail(where, f"not a {SCHEMA} document")
        self.data = data
        o = _field(data, "object", where)
        if not isinstance(o, dict):
            _fail(f"{where}: object", "expected an object")
        dimension = o.get("dimension")
        if dimension not in (2, 3) or isinstance(dimension, bool):
            _fail(f"{where}: object.dimension", "expected 2 or 3")
        self.dimension: int = cast("int", dimension)
        source = _field(o, "source", f"{where}: object")
        if not isinstance(source, str) or not source:
            _fail(f"{where}: object.source", "expected a path or builtin:NAME")
        sha = o.get("sha256")
        if sha is not None and not isinstance(sha, str):
            _fail(f"{where}: object.sha256", "expected a string or null")
        if sha is None and not source.startswith("builtin:"):
            _fail(
                f"{where}: object.sha256",
                "a mesh file's document must carry the file's SHA-256 (null only for built-ins)",
            )
        self.intake = Intake.from_dict(
            _field(o, "intake", f"{where}: object"), f"{where}: object.intake"
        )
        self.mass = _number(_field(o, "mass_kg", f"{where}: object"), f"{where}: object.mass_kg")
        scale = o.get("scale_m_per_unit", 1.0)
        scales = scale if isinstance(scale, list) and len(scale) == 3 else [scale]
        for x in scales:
            v = _number(x, f"{where}: object.scale_m_per_unit")
            if not v > 0:
                _fail(f"{where}: object.scale_m_per_unit", f"expected > 0, got {v:g}")
        units = _field(o, "units", f"{where}: object")
        self.units = (
            None if units is None else UnitReading.from_dict(units, f"{where}: object.units")
        )
        if self.units is None and not source.startswith("builtin:"):
            _fail(f"{where}: object.units", "a mesh file's document must say its units")
        self.hand = hand_from_dict(_field(data, "hand", where), f"{where}: hand")
        self.scene = Scene.from_dict(_field(data, "scene", where), f"{where}: scene")
        d = self.dimension
        self.gravity = _vector(_field(data, "gravity_m_s2", where), d, f"{where}: gravity_m_s2")
        if data.get("seed") is not None:  # (simulate --trials seeds its draws with it)
            _integer(data["seed"], f"{where}: seed")
        if "clearance_m" in data:
            from cagegrasp.planner.collision import MAX_SAFETY_MARGIN_M

            margin = _number(data["clearance_m"], f"{where}: clearance_m")
            if not 0 <= margin <= MAX_SAFETY_MARGIN_M:
                _fail(
                    f"{where}: clearance_m", f"expected 0-{MAX_SAFETY_MARGIN_M:g} m, got {margin:g}"
                )
        grasps = _field(data, "grasps", where)
        if not isinstance(grasps, list):
            _fail(f"{where}: grasps", "expected a list")
        self._grasps: dict[int, DocumentGrasp] = {}
        for i, g in enumerate(grasps):
            entry = self._check_grasp(g, f"{where}: grasps[{i}]")
            if entry.rank in self._grasps:
                _fail(f"{where}: grasps[{i}].rank", f"rank {entry.rank} appears twice")
            self._grasps[entry.rank] = entry

    def _check_grasp(self, g, where: str) -> DocumentGrasp:
        d = self.dimension
        if not isinstance(g, dict):
            _fail(where, "expected an object")
        rank = _integer(_field(g, "rank", where), f"{where}.rank", low=1)
        if g.get("candidate") is not None:  # (simulate --trials keys its draws by it)
            _integer(g["candidate"], f"{where}.candidate")
        fingers = _field(g, "fingers", where)
        if not isinstance(fingers, list) or not fingers:
            _fail(f"{where}.fingers", "expected a non-empty list")
        ids, tips, normals, joints = [], [], [], []
        for j, f in enumerate(fingers):
            fw = f"{where}.fingers[{j}]"
            if not isinstance(f, dict):
                _fail(fw, "expected an object")
            ids.append(_integer(_field(f, "finger", fw), f"{fw}.finger"))
            tips.append(_vector(_field(f, "position_com_m", fw), d, f"{fw}.position_com_m"))
            normals.append(_unit(_field(f, "normal", fw), d, f"{fw}.normal"))
            joints.append(_unit(_field(f, "joint", fw), d, f"{fw}.joint"))
        contacts = _field(g, "contacts", where)
        if not isinstance(contacts, list) or not contacts:
            _fail(f"{where}.contacts", "expected a non-empty list")
        per_finger: dict[int, list] = {k: [] for k in ids}
        for j, c in enumerate(contacts):
            cw = f"{where}.contacts[{j}]"
            if not isinstance(c, dict):
                _fail(cw, "expected an object")
            k = _integer(_field(c, "finger", cw), f"{cw}.finger")
            if k not in per_finger:
                _fail(f"{cw}.finger", f"no finger {k} in fingers")
            p = _vector(_field(c, "position_com_m", cw), d, f"{cw}.position_com_m")
            n = _unit(_field(c, "normal", cw), d, f"{cw}.normal")
            per_finger[k].append((p, n))
        for k, pts in per_finger.items():
            if not pts:
                _fail(f"{where}.contacts", f"finger {k} has no contact")
        spec = _field(g, "spec", where)
        if not isinstance(spec, dict):
            _fail(f"{where}.spec", "expected an object (a grasp spec)")
        _check_values(g, where)
        profile = g.get("profile", [])
        if not isinstance(profile, list) or not all(isinstance(p, dict) for p in profile):
            _fail(f"{where}.profile", "expected a list of objects")
        points = tuple(np.array([p for p, _ in per_finger[k]]) for k in ids)
        point_normals = tuple(np.array([n for _, n in per_finger[k]]) for k in ids)
        tips_arr = np.array(tips)
        single = all(
            len(x) == 1 and np.array_equal(x[0], t) for x, t in zip(points, tips_arr, strict=True)
        )
        contacts = DocumentContacts(
            tips_arr, np.array(normals), np.array(joints), points, point_normals, single
        )
        cand = hand_kind(self.hand).read_candidate(g, where, contacts)
        return _parsed(DocumentGrasp(rank, g, cand, where))

    # -- access -------------------------------------------------------------------------------
    @property
    def ranks(self) -> list[int]:
        """Ranks of the grasps in the document, in order."""
        return sorted(self._grasps)

    def grasp(self, rank: int) -> DocumentGrasp:
        """The grasp of ``rank``.

        Raises
        ------
        InputError
            No grasp has that rank.
        """
        if rank not in self._grasps:
            ranks = self.ranks
            have = f"ranks {ranks[0]}-{ranks[-1]}" if ranks else "no grasps"
            raise InputError(f"{self.where}: no grasp of rank {rank} (the document has {have})")
        return self._grasps[rank]

    @property
    def grasps(self) -> list[DocumentGrasp]:
        """Every grasp, best first."""
        return [self._grasps[r] for r in self.ranks]

    @cached_property
    def object(self) -> ObjectModel:
        """The object, rebuilt exactly as planned (same source, intake options and file
        contents) in its COM frame.

        Raises
        ------
        InputError
            The source file is gone or changed, or no longer loads as it did.
        """
        from cagegrasp.objects.loading import object_from_source

        o = self.data["object"]
        obj = object_from_source(o["source"], self.intake, o.get("sha256"), self.units)
        if obj.dimension != self.dimension or not math.isclose(obj.mass, self.mass, rel_tol=1e-9):
            raise InputError(
                f"{self.where}: the object rebuilt from {o['source']} is not the one planned "
                f"({obj.dimension}D, {obj.mass:.6g} kg; the document says {self.dimension}D, "
                f"{self.mass:.6g} kg)"
            )
        return obj

    def input_files(self) -> list[str]:
        """The files this document was made from and is rebuilt from: the object's mesh (not
        for a built-in) and a URDF hand's URDF and meshes.  No output may replace one."""
        from cagegrasp.objects.hands import hand_files

        source = self.data["object"]["source"]
        out = [] if source.startswith("builtin:") else [source]
        return out + hand_files(self.hand)

    @property
    def name(self) -> str:
        return str(self.data["object"].get("name", ""))
