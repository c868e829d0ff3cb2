"""The grasps document: the one contract between ``plan`` and every later command.

This module owns it: the schema and its version, the document written from a
:class:`~cagegrasp.planner.planning.PlanResult` (:func:`plan_document`), writing it
(:func:`write_document`), and reading it back (:func:`load_document`, :class:`GraspsDocument`)
with a one-line error for each thing that is wrong, including rebuilding the object exactly as
it was planned: the same source, the same intake options (units, scale, mass or density,
repair), and a source file whose SHA-256 is still the recorded one.

The format is documented in the README ("Grasps document").  Each grasp is a
:class:`~cagegrasp.planner.record.GraspRecord`, written and read back beside each other in
:mod:`cagegrasp.planner.record`; its ``spec`` (the object's COM frame, m) is the one source of
its contacts, and the document's ``object.com_in_file`` and ``object.scale_m_per_unit`` give
them in the file's frame and units (:class:`~cagegrasp.planner.record.FileFrame`); normals
point into the object.  Poses are given in both frames.  The document holds no timings or
dates: the same inputs and seed give the same bytes.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import cast

from cagegrasp import __version__
from cagegrasp.errors import InputError
from cagegrasp.fileio import read_json_object, write_json
from cagegrasp.objects.hands import hand_from_dict
from cagegrasp.objects.meshes import Intake, ObjectModel
from cagegrasp.objects.units import UnitReading
from cagegrasp.planner.hands import hand_kind
from cagegrasp.planner.record import FileFrame, GraspRecord, read_frame
from cagegrasp.planner.scene import Scene

# the validators of cagegrasp.validate, by the names this module's readers use
from cagegrasp.validate import fail as _fail
from cagegrasp.validate import integer as _integer
from cagegrasp.validate import number as _number
from cagegrasp.validate import required as _field
from cagegrasp.validate import vector as _vector

__all__ = [
    "SCHEMA",
    "DocumentGrasp",
    "GraspRecord",
    "GraspsDocument",
    "grasp_records",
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
#: absent in a plan without the margin, as every document before it).  Version 4 (issue 24)
#: made the grasp's ``spec`` the one source of its contacts: ``contacts`` went, and of
#: ``fingers`` only what the spec does not hold stayed (a gripper pad's first touch and patch,
#: a URDF finger's contact links); the README's "Grasps document" says where each field went.
SCHEMA = "cagegrasp.grasps/4"

#: The former name of :class:`~cagegrasp.planner.record.GraspRecord` (a grasp of a loaded
#: document).
DocumentGrasp = GraspRecord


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
        "grasps": [r.to_dict() for r in grasp_records(result)],
    }


def grasp_records(result) -> list[GraspRecord]:
    """The records of the grasps a plan's document keeps (:attr:`PlanResult.top
    <cagegrasp.planner.planning.PlanResult.top>`), best first."""
    kind = hand_kind(result.hand)
    frame = FileFrame.of(result.obj)
    directions = result.settings.directions
    return [GraspRecord.of(pg, kind, frame, directions) for pg in result.top]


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
        ``grasps[2].spec: fingers[0].contacts[1].normal``).
    """
    return GraspsDocument(read_json_object(path, "grasps document"), where=path)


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
        self.frame: FileFrame = read_frame(o, self.dimension, f"{where}: object")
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
        self._grasps: dict[int, GraspRecord] = {}
        kind = hand_kind(self.hand)
        for i, g in enumerate(grasps):
            entry = GraspRecord.from_dict(g, f"{where}: grasps[{i}]", kind, d, self.frame)
            if entry.rank in self._grasps:
                _fail(f"{where}: grasps[{i}].rank", f"rank {entry.rank} appears twice")
            self._grasps[entry.rank] = entry

    # -- access -------------------------------------------------------------------------------
    @property
    def ranks(self) -> list[int]:
        """Ranks of the grasps in the document, in order."""
        return sorted(self._grasps)

    def grasp(self, rank: int) -> GraspRecord:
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
    def grasps(self) -> list[GraspRecord]:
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
