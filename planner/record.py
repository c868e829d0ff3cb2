"""One grasp of a grasps document as a typed record, written and read back in one place.

:class:`GraspRecord` is a document's entry of ``grasps``: :meth:`GraspRecord.of` makes it of a
planned grasp (a :class:`~cagegrasp.planner.planning.PlannedGrasp`), :meth:`GraspRecord.to_dict`
writes it, :meth:`GraspRecord.from_dict` reads it back, checked, with a one-line
:class:`~cagegrasp.errors.InputError` naming the field.  ``from_dict(to_dict())`` gives the
same entry.

The entry's ``spec`` (the exact ``cagegrasp evaluate`` input, the object's COM frame, SI
units) is the one source of the grasp's contacts: their positions, inward normals, the
fingers' joints and force limits are nowhere else in the document.  The entry adds what the
spec cannot say: the values of the measure, the hand kind's executable fields (a gripper's
pose, opening and pre-grasp; a URDF hand's palm pose and joint configuration) and per finger
the kind's fields (a gripper pad's first touch and patch, the URDF link of each contact).
Positions in the object file's frame and units come from the document's ``object.com_in_file``
and ``object.scale_m_per_unit`` (:class:`FileFrame`, :meth:`GraspRecord.contacts_in_file`).

:class:`GraspView` is the interface a planned grasp and a read-back record share (what the
escape search, the export, the pictures, the simulation and the benchmarks read of a grasp),
:class:`PlanView` the one a plan and a read-back document share.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from cagegrasp.checks import short_repr
from cagegrasp.errors import InputError, SpecError
from cagegrasp.objects.transforms import pose_matrix, quaternion_from_matrix
from cagegrasp.planner.hands import DocumentContacts, HandKind
from cagegrasp.planner.sampler import Candidate
from cagegrasp.quality import Grasp
from cagegrasp.quality.spec import ParsedSpec, grasp_to_spec, parse_spec
from cagegrasp.validate import fail, integer, number, optional_number, required, vector

if TYPE_CHECKING:
    from cagegrasp.objects.meshes import ObjectModel
    from cagegrasp.planner.planning import PlannedGrasp
    from cagegrasp.planner.scene import Scene

__all__ = [
    "STATUS",
    "FileFrame",
    "GraspRecord",
    "GraspView",
    "PlanView",
    "check_values",
    "read_frame",
]

#: The grasp status values a document holds and whether each holds.
STATUS = {"holds": True, "does_not_hold": False, "failed": False}


def _no_values() -> dict[str, Any]:
    """The values of a grasp whose evaluation failed (no measure): a fresh dict (and lists)
    each call, so no two records share them."""
    return {
        "holds": False,
        "min": None,
        "all_blocked": False,
        "sum_finite": None,
        "num_blocked": 0,
        "weakest": None,
        "gaps": [],
        "profile": [],
    }


def _status(g: dict) -> Any:
    """An entry's ``status`` as given, or by default the one its ``holds`` says."""
    return g.get("status", "holds" if g.get("holds") else "does_not_hold")


#: The keys of an entry the record reads itself; the others are the hand kind's executable
#: fields (:attr:`~cagegrasp.planner.hands.HandKind.executable_keys`), any other is refused.
_RECORD_KEYS = frozenset(
    {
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
        "fingers",
        "profile",
        "spec",
        "escape",
        "nominal_rank",
        "robust",
        "simulation",
    }
)

#: The optional sections of an entry, in the order they are written.
_SECTIONS = ("escape", "nominal_rank", "robust", "simulation")


@dataclass(frozen=True, eq=False)
class FileFrame:
    """The object file's frame: where the object's COM is in it, and its unit.

    Every position of a grasps document is in the object's COM frame, m; ``p_file = p_com /
    scale + com_in_file`` gives it in the file's frame and units (the frame the mesh file's
    coordinates are in).  A document gives both numbers (``object.com_in_file``,
    ``object.scale_m_per_unit``).

    Attributes
    ----------
    com_in_file : ndarray, shape (d,)
        The COM in the file's frame, file units.
    scale : float or ndarray, shape (3,)
        Metres per file unit (per axis when the scale is not uniform).
    """

    com_in_file: np.ndarray
    scale: float | np.ndarray = 1.0

    @classmethod
    def of(cls, obj: ObjectModel) -> FileFrame:
        """The file frame of an object (:class:`~cagegrasp.objects.meshes.ObjectModel`)."""
        return cls(np.asarray(obj.com_in_file, dtype=float), obj.scale)

    def point(self, p_com) -> np.ndarray:
        """COM-frame points (m), shape (..., d), in the file's frame and units."""
        return np.asarray(p_com, dtype=float) / self.scale + self.com_in_file

    def pose(self, rot: np.ndarray, t_com: np.ndarray) -> dict:
        """A pose (rotation ``rot``, origin ``t_com`` in the COM frame, m) as a document
        writes it: ``position`` in the file's frame and units, ``quaternion_xyzw`` and the 4x4
        ``matrix`` (pose frame -> file frame, translation in file units)."""
        position = self.point(t_com)
        return {
            "position": position.tolist(),
            "quaternion_xyzw": quaternion_from_matrix(rot).tolist(),
            "matrix": pose_matrix(rot, position).tolist(),
        }


class GraspView(Protocol):
    """What a planned grasp (:class:`~cagegrasp.planner.planning.PlannedGrasp`) and a grasp
    read back from a document (:class:`GraspRecord`) both give.

    Attributes
    ----------
    rank : int
        1 = best.
    candidate_index : int or None
        Its index among the plan's sampled placements.
    status : str
        ``"holds"``, ``"does_not_hold"`` or ``"failed"`` (a plan's pruned grasps, never in a
        document: ``"pruned"``).
    candidate : Candidate
        The placement (COM frame, m): what the escape search and the pictures place the
        hand's bodies by.
    grasp : Grasp
        What the measure evaluated (COM frame, SI).
    holds, all_blocked : bool
    min : float or None
        ``min_i z_i``, N; ``None`` when it does not hold or every direction is blocked.
    z : float or None
        ``min_i z_i``, N, ``inf`` when every direction is blocked, ``None`` when it does not
        hold.
    sum_finite : float or None
        Sum of the finite ``z_i``, N.
    epsilon : float or None
        The Ferrari-Canny epsilon.
    nominal_rank : int or None
        A plan under uncertainty: its rank by the measure at the planned pose.
    escape : dict or None
        The escape search's report, JSON form (``plan --escape``).
    """

    @property
    def rank(self) -> int: ...
    @property
    def candidate_index(self) -> int | None: ...
    @property
    def status(self) -> str: ...
    @property
    def candidate(self) -> Candidate: ...
    @property
    def grasp(self) -> Grasp: ...
    @property
    def holds(self) -> bool: ...
    @property
    def all_blocked(self) -> bool: ...
    @property
    def min(self) -> float | None: ...
    @property
    def z(self) -> float | None: ...
    @property
    def sum_finite(self) -> float | None: ...
    @property
    def epsilon(self) -> float | None: ...
    @property
    def nominal_rank(self) -> int | None: ...
    @property
    def escape(self) -> dict | None: ...


class PlanView(Protocol):
    """What a plan (:class:`~cagegrasp.planner.planning.PlanResult`) and a document read back
    (:class:`~cagegrasp.planner.document.GraspsDocument`, its object rebuilt as planned) both
    give: the ``object`` (COM frame), the ``hand`` model, the ``scene`` and ``gravity``
    (m/s^2, the object's axes, shape (d,))."""

    @property
    def object(self) -> ObjectModel: ...
    @property
    def hand(self): ...
    @property
    def scene(self) -> Scene: ...
    @property
    def gravity(self) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class GraspRecord:
    """One grasp of a grasps document (an entry of ``grasps``; the README's "Grasps
    document" names every field).

    Attributes
    ----------
    rank : int
        1 = best.
    candidate_index : int or None
        Its index among the plan's sampled placements (the entry's ``candidate``).
    status : str
        ``"holds"``, ``"does_not_hold"`` or ``"failed"``.
    error : str or None
        Why the evaluation failed.
    holds, all_blocked : bool
    min : float or None
        ``min_i z_i``, N (``None``: it does not hold, or every direction is blocked).
    sum_finite : float or None
        Sum of the finite ``z_i``, N.
    num_blocked : int
    weakest : dict or None
        ``{"index", "label", "direction", "value"}`` of the smallest ``z_i``.
    gaps : list of int
    epsilon : float or None
        The Ferrari-Canny epsilon (torques divided by the document's
        ``epsilon_torque_length_m``).
    executable : dict
        The hand kind's executable fields, JSON form, in the order written (a gripper's
        ``pose``, ``pose_com_m``, ``approach``, ``closing_axis``, ``width_m``, ``pregrasp``; a
        URDF hand's ``pose``, ``pose_com_m``, ``approach``, ``joint_names``, ``joint_values``,
        ``pregrasp``; none for free fingertips).
    fingers : tuple of dict
        Per finger of the spec, in its order, the hand kind's fields beyond the spec, JSON form
        (:meth:`~cagegrasp.planner.hands.HandKind.finger_out`; empty for free fingertips).
    profile : list of dict
        Per direction, as ``evaluate`` gives it.
    spec : dict
        The exact ``evaluate`` input (COM frame, SI): the one source of the contacts.
    candidate : Candidate
        The placement (COM frame, m): the planned one, or the one the hand kind rebuilds from
        the spec and the fields above (:meth:`~cagegrasp.planner.hands.HandKind.read_candidate`).
    frame : FileFrame
        The object file's frame (:meth:`contacts_in_file`).
    escape, robust, simulation : dict or None
        The sections of ``plan --escape``, ``plan --uncertainty`` and ``simulate -o``.
    nominal_rank : int or None
        A plan under uncertainty: its rank by the measure at the planned pose.
    where : str
        Its place in the file, for messages.
    """

    rank: int
    candidate_index: int | None
    status: str
    error: str | None
    holds: bool
    min: float | None
    all_blocked: bool
    sum_finite: float | None
    num_blocked: int
    weakest: dict | None
    gaps: list
    epsilon: float | None
    executable: dict
    fingers: tuple[dict, ...]
    profile: list
    spec: dict
    candidate: Candidate
    frame: FileFrame
    escape: dict | None = None
    nominal_rank: int | None = None
    robust: dict | None = None
    simulation: dict | None = None
    where: str = "grasp"
    _parsed: ParsedSpec | None = field(default=None, repr=False)

    # -- writing --------------------------------------------------------------------------------
    @classmethod
    def of(cls, pg: PlannedGrasp, kind: HandKind, frame: FileFrame, directions: str) -> GraspRecord:
        """The record of a planned grasp.

        Parameters
        ----------
        pg : PlannedGrasp
        kind : HandKind
            The plan's hand kind (:func:`~cagegrasp.planner.hands.hand_kind`).
        frame : FileFrame
            The object's file frame.
        directions : str
            The plan's disturbance directions (the spec's ``directions``).
        """
        values: dict[str, Any] = _no_values() if pg.result is None else pg.result.to_dict()
        cand = pg.candidate
        return cls(
            rank=pg.rank,
            candidate_index=pg.candidate_index,
            status=pg.status,
            error=pg.error,
            holds=values["holds"],
            min=values["min"],
            all_blocked=values["all_blocked"],
            sum_finite=values["sum_finite"],
            num_blocked=values["num_blocked"],
            weakest=values["weakest"],
            gaps=values["gaps"],
            epsilon=pg.epsilon,
            executable=kind.executable(frame.pose, cand),
            fingers=tuple(kind.finger_out(cand, k, f) for k, f in enumerate(pg.grasp.fingers)),
            profile=values["profile"],
            spec=grasp_to_spec(pg.grasp, directions),
            candidate=cand,
            frame=frame,
            escape=pg.escape,
            nominal_rank=pg.nominal_rank,
            robust=None if pg.robust is None else pg.robust.to_dict(),
            where=f"grasp {pg.rank}",
        )

    def to_dict(self) -> dict:
        """The entry, JSON-ready, its keys in the document's order: the identity and the
        values, the executable fields, ``fingers`` (when some finger has a field), ``profile``,
        ``spec``, then the sections present.  A fresh copy each call: changing it in place
        changes neither the record nor another entry."""
        out = {
            "rank": self.rank,
            "candidate": self.candidate_index,
            "status": self.status,
            "error": self.error,
            "holds": self.holds,
            "min": self.min,
            "all_blocked": self.all_blocked,
            "sum_finite": self.sum_finite,
            "num_blocked": self.num_blocked,
            "weakest": copy.deepcopy(self.weakest),
            "gaps": list(self.gaps),
            "epsilon": self.epsilon,
            **copy.deepcopy(self.executable),
        }
        if any(self.fingers):
            out["fingers"] = copy.deepcopy([dict(f) for f in self.fingers])
        out["profile"] = copy.deepcopy(self.profile)
        out["spec"] = copy.deepcopy(self.spec)
        for key in _SECTIONS:
            value = getattr(self, key)
            if value is not None:
                out[key] = copy.deepcopy(value)
        return out

    # -- reading --------------------------------------------------------------------------------
    @classmethod
    def from_dict(
        cls, g, where: str, kind: HandKind, dimension: int, frame: FileFrame
    ) -> GraspRecord:
        """An entry read back and checked: its values (:func:`check_values`), its spec
        (parsed: the measure's grasp), its ``fingers`` (one object per finger of the spec),
        and the hand kind's fields (:meth:`~cagegrasp.planner.hands.HandKind.read_candidate`,
        which rebuilds the placement).

        Parameters
        ----------
        g : dict
            The decoded entry.
        where : str
            Its place in the file (``d.json: grasps[2]``), the prefix of every message.
        kind : HandKind
            The document's hand kind.
        dimension : int
            The document's object's, 2 or 3.
        frame : FileFrame
            The document's object's file frame.

        Raises
        ------
        InputError
            One line naming the field, e.g. ``d.json: grasps[2].spec: fingers[0].contacts[1].
            normal: zero vector``.
        """
        if not isinstance(g, dict):
            fail(where, "expected an object")
        rank = integer(required(g, "rank", where), f"{where}.rank", low=1)
        index = g.get("candidate")
        if index is not None:  # (simulate --trials keys its draws by it)
            index = integer(index, f"{where}.candidate")
        spec = required(g, "spec", where)
        if not isinstance(spec, dict):
            fail(f"{where}.spec", "expected an object (a grasp spec)")
        try:
            parsed = parse_spec(spec)
        except SpecError as exc:
            raise InputError(f"{where}.spec: {exc}") from None
        if parsed.grasp.dimension != dimension:
            fail(f"{where}.spec.dimension", f"expected {dimension}, the object's")
        check_values(g, where)
        profile = g.get("profile", [])
        if not isinstance(profile, list) or not all(isinstance(p, dict) for p in profile):
            fail(f"{where}.profile", "expected a list of objects")
        _check_typed(g, where, len(profile))
        kind_keys = kind.executable_keys
        for key in g:
            if key in _RECORD_KEYS or key in kind_keys:
                continue
            if key == "contacts":
                fail(f"{where}.contacts", "a schema 3 field: plan it again")
            fail(f"{where}.{key}", f"not a field of a grasp of the hand kind {kind.kind!r}")
        count = len(parsed.grasp.fingers)
        fingers = g.get("fingers")
        if fingers is None:
            fingers = [{} for _ in range(count)]
        elif not isinstance(fingers, list) or len(fingers) != count:
            fail(f"{where}.fingers", f"expected a list of {count} objects, one per spec finger")
        for j, f in enumerate(fingers):
            if not isinstance(f, dict):
                fail(f"{where}.fingers[{j}]", "expected an object")
        contacts = DocumentContacts.of(parsed.grasp, tuple(fingers))
        candidate = kind.read_candidate(g, where, contacts)
        status = _status(g)
        nominal = g.get("nominal_rank")
        if nominal is not None:
            nominal = integer(nominal, f"{where}.nominal_rank", low=1)
        return cls(
            rank=rank,
            candidate_index=index,
            status=status,
            error=g.get("error"),
            holds=bool(g.get("holds")),
            min=g.get("min"),
            all_blocked=bool(g.get("all_blocked")),
            sum_finite=g.get("sum_finite"),
            num_blocked=g.get("num_blocked", 0),
            weakest=g.get("weakest"),
            gaps=g.get("gaps", []),
            epsilon=g.get("epsilon"),
            executable={k: v for k, v in g.items() if k in kind_keys},
            fingers=tuple(fingers),
            profile=profile,
            spec=spec,
            candidate=candidate,
            frame=frame,
            escape=g.get("escape"),
            nominal_rank=nominal,
            robust=g.get("robust"),
            simulation=g.get("simulation"),
            where=where,
            _parsed=parsed,
        )

    # -- what the measure evaluated ---------------------------------------------------------------
    @cached_property
    def parsed(self) -> ParsedSpec:
        """Its ``spec``, parsed (what the measure evaluated)."""
        if self._parsed is not None:
            return self._parsed
        try:
            return parse_spec(self.spec)
        except SpecError as exc:  # pragma: no cover - a record of a plan has a valid spec
            raise InputError(f"{self.where}.spec: {exc}") from None

    @property
    def grasp(self) -> Grasp:
        """The grasp the measure evaluated (COM frame, SI)."""
        return self.parsed.grasp

    @property
    def directions(self) -> np.ndarray:
        """The disturbance directions it was evaluated on, shape (K, nw)."""
        return self.parsed.directions

    @property
    def z(self) -> float | None:
        """``min_i z_i``, N: ``inf`` when every direction is blocked, ``None`` when it does not
        hold (as :attr:`~cagegrasp.planner.planning.PlannedGrasp.z`)."""
        if not self.holds:
            return None
        return math.inf if self.all_blocked else self.min

    # -- the contacts ---------------------------------------------------------------------------
    def finger_contacts(self, k: int) -> np.ndarray:
        """The contact positions of finger ``k`` of the spec, COM frame, m, shape (K, d)."""
        return np.array([c.position for c in self.grasp.fingers[k].contacts])

    def finger_normals(self, k: int) -> np.ndarray:
        """The inward unit normals of finger ``k``'s contacts, shape (K, d)."""
        return np.array([c.normal for c in self.grasp.fingers[k].contacts])

    def contacts_in_file(self, k: int) -> np.ndarray:
        """The contact positions of finger ``k`` in the object file's frame and units, shape
        (K, d) (:meth:`FileFrame.point`; the ``contacts[].position`` of schema 3)."""
        return self.frame.point(self.finger_contacts(k))

    # -- the executable fields -------------------------------------------------------------------
    @property
    def width_m(self) -> float | None:
        """A gripper grasp's opening, m (``None`` for other hands)."""
        width = self.executable.get("width_m")
        return None if width is None else float(width)

    @property
    def pregrasp_m(self) -> float | None:
        """How far the pre-grasp backs off along the approach, m (``None``: no pre-grasp)."""
        pre = self.executable.get("pregrasp")
        back = pre.get("distance_m") if isinstance(pre, dict) else None
        return None if back is None else float(back)

    def pose_in_file(self) -> np.ndarray | None:
        """The hand's frame at the grasp (a gripper's, a URDF hand's palm) in the object
        file's frame and units, 4x4 (``None``: free fingertips have none)."""
        pose = self.executable.get("pose")
        return None if pose is None else np.array(pose["matrix"], dtype=float)


def check_values(g: dict, where: str) -> None:
    """The values of a grasp entry that export and the pictures read: ``status``, ``holds``,
    ``all_blocked`` (booleans that agree), ``min``, ``sum_finite`` (null or a number >= 0),
    ``epsilon`` (null or a number).

    Raises
    ------
    InputError
        One line naming the field.
    """
    status = _status(g)
    if status not in STATUS:
        fail(f"{where}.status", f"one of {', '.join(STATUS)}, got {short_repr(status)}")
    for key in ("holds", "all_blocked"):
        if key in g and not isinstance(g[key], bool):
            fail(f"{where}.{key}", f"expected true or false, got {short_repr(g[key])}")
    if "holds" in g and g["holds"] != STATUS[status]:
        fail(f"{where}.holds", f"{g['holds']} disagrees with the status {status!r}")
    for key in ("min", "sum_finite"):
        v = optional_number(g.get(key), f"{where}.{key}")
        if v is not None and v < 0:
            fail(f"{where}.{key}", f"expected a number >= 0 N, got {v:g}")
    optional_number(g.get("epsilon"), f"{where}.epsilon")
    if g.get("holds") and not g.get("all_blocked") and g.get("min") is None:
        fail(f"{where}.min", "a grasp that holds, not all blocked, needs its min")


def _check_typed(g: dict, where: str, directions: int) -> None:
    """The typed fields of an entry beyond :func:`check_values`: ``error`` (null or a
    string), ``num_blocked`` (an integer 0-``directions``), ``gaps`` (indices of the
    ``directions`` of ``profile``), ``weakest`` (null or an object whose ``index`` is one of
    them and whose ``value`` is a number), ``escape``, ``robust`` and ``simulation`` (null or
    objects).

    Raises
    ------
    InputError
        One line naming the field.
    """
    error = g.get("error")
    if error is not None and not isinstance(error, str):
        fail(f"{where}.error", f"expected null or a string, got {short_repr(error)}")
    integer(g.get("num_blocked", 0), f"{where}.num_blocked", high=directions)
    gaps = g.get("gaps", [])
    if not isinstance(gaps, list):
        fail(f"{where}.gaps", f"expected a list of direction indices, got {short_repr(gaps)}")
    if gaps and directions == 0:
        fail(f"{where}.gaps", "expected []: the grasp has no profile")
    for j, i in enumerate(gaps):
        integer(i, f"{where}.gaps[{j}]", high=directions - 1)
    weak = g.get("weakest")
    if weak is not None:
        if not isinstance(weak, dict):
            fail(f"{where}.weakest", f"expected null or an object, got {short_repr(weak)}")
        if directions == 0:
            fail(f"{where}.weakest", "expected null: the grasp has no profile")
        integer(
            required(weak, "index", f"{where}.weakest"),
            f"{where}.weakest.index",
            high=directions - 1,
        )
        optional_number(weak.get("value"), f"{where}.weakest.value")
    for key in _SECTIONS:
        value = g.get(key)
        if key != "nominal_rank" and value is not None and not isinstance(value, dict):
            fail(f"{where}.{key}", f"expected null or an object, got {short_repr(value)}")


def read_frame(o: dict, dimension: int, where: str) -> FileFrame:
    """The file frame of a document's ``object`` (``com_in_file``, ``scale_m_per_unit``).

    Raises
    ------
    InputError
        One line naming the field.
    """
    com = vector(required(o, "com_in_file", where), dimension, f"{where}.com_in_file")
    scale = o.get("scale_m_per_unit", 1.0)
    if dimension == 2 and isinstance(scale, list):
        fail(f"{where}.scale_m_per_unit", "expected one number for a planar object")
    values = scale if isinstance(scale, list) and len(scale) == 3 else [scale]
    for x in values:
        v = number(x, f"{where}.scale_m_per_unit")
        if not v > 0:
            fail(f"{where}.scale_m_per_unit", f"expected > 0, got {v:g}")
    return FileFrame(com, np.asarray(scale, dtype=float) if isinstance(scale, list) else scale)


if TYPE_CHECKING:  # the type checker holds both kinds of plan and grasp to their interface
    from cagegrasp.planner.document import GraspsDocument
    from cagegrasp.planner.planning import PlanResult

    def _interfaces(
        pg: PlannedGrasp, record: GraspRecord, plan: PlanResult, doc: GraspsDocument
    ) -> None:
        _grasps: list[GraspView] = [pg, record]
        _plans: list[PlanView] = [plan, doc]
