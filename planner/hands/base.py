"""The interface every hand kind implements: what the planner, the document, the pictures and
the command line do differently for free fingertips, the parallel gripper and URDF hands.

A hand model (``cagegrasp.objects``: a description, no planning) has a ``kind``; the table
:data:`~cagegrasp.planner.hands.HAND_KINDS` gives the class implementing this interface for
it, and :func:`~cagegrasp.planner.hands.hand_kind` an instance bound to the model.  The rest
of the code asks the instance, never which kind it has.  Adding a hand kind is one module of
:mod:`cagegrasp.planner.hands` (a subclass of :class:`HandKind`) and one row of the table.

Everything is in the object's COM frame, SI units (m, N, rad).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.collision import FclScene
from cagegrasp.planner.sampler import Candidate, Closure
from cagegrasp.planner.scene import Table
from cagegrasp.quality import Contact, Finger, Grasp

__all__ = [
    "MIDPOINTS_FINGERTIPS_ONLY",
    "UNCERTAINTY_HANDS_ONLY",
    "DocumentContacts",
    "HandKind",
    "Recloser",
    "StreamOptions",
    "read_gripper_pose",
]

#: The error of ``--midpoints`` with a hand that is not free fingertips.
MIDPOINTS_FINGERTIPS_ONLY = "--midpoints applies to free fingertips (--hand three|four)"


@dataclass(frozen=True)
class StreamOptions:
    """How a plan draws its placements (:meth:`HandKind.stream`).

    Attributes
    ----------
    points : (positions, normals), optional
        Restrict contacts to these points (free fingertips only), shapes (P, d), COM frame.
    rolls : int
        Approach directions (the gripper) or palm rolls (URDF hands) per surface point.
    table : Table, optional
    jobs : int
        Worker processes the stream may close placements in (:attr:`HandKind.closes_in_workers`).
    deadline : float, optional
        ``time.perf_counter()`` seconds after which a stream closing in workers ends.
    normals : str
        The contacts' normals (:data:`~cagegrasp.objects.normals.NORMALS`).
    safety_margin : float
        m (:mod:`cagegrasp.planner.collision`).
    """

    points: tuple[np.ndarray, np.ndarray] | None = None
    rolls: int = 1
    table: Table | None = None
    jobs: int = 1
    deadline: float | None = None
    normals: str = "facet"
    safety_margin: float = 0.0


_Pads = tuple[np.ndarray, ...] | None

#: The error of ``--uncertainty`` with a hand that cannot close again on a moved object.
UNCERTAINTY_HANDS_ONLY = (
    "--uncertainty applies to the parallel gripper and URDF hands in this version (their "
    "fingers close again on the moved object)"
)

#: A hand's re-closing at a perturbed placement (:meth:`HandKind.recloser`): called with the
#: hand's frame (4x4, COM frame of the object where it now lies) and the friction ``mu``, it
#: gives the closing (a placement, not yet checked, or the reason it gives none) and how far
#: the approach pushed the object before the fingers closed (m, 0: not at all).
Recloser = Callable[[np.ndarray, float], tuple[Candidate | Closure, float]]


@dataclass(frozen=True)
class DocumentContacts:
    """A grasp entry's contacts as its spec gives them, checked (COM frame, m): the one
    source of a read-back placement's contacts.

    Attributes
    ----------
    points, point_normals : tuple of ndarray (K_i, d)
        Per finger of the spec every contact and its inward unit normal, as the measure
        evaluated them.
    fingers : tuple of Finger
        The spec's fingers (their Jacobians, force limits and names).
    entries : tuple of dict
        Per finger the entry's ``fingers[k]``: the hand kind's fields beyond the spec
        (:meth:`HandKind.finger_out`; ``{}`` each when the entry has none).
    """

    points: tuple[np.ndarray, ...]
    point_normals: tuple[np.ndarray, ...]
    fingers: tuple[Finger, ...]
    entries: tuple[dict, ...]

    @classmethod
    def of(cls, grasp: Grasp, entries: tuple[dict, ...]) -> DocumentContacts:
        """The contacts of a parsed spec's grasp (:class:`~cagegrasp.quality.Grasp`) and the
        entry's per-finger fields."""
        fingers = tuple(grasp.fingers)
        points = tuple(np.array([c.position for c in f.contacts]) for f in fingers)
        normals = tuple(np.array([c.normal for c in f.contacts]) for f in fingers)
        return cls(points, normals, fingers, entries)

    @property
    def tips(self) -> np.ndarray:
        """Per finger its first contact, shape (N, d)."""
        return np.array([p[0] for p in self.points])

    @property
    def tip_normals(self) -> np.ndarray:
        """Per finger the inward normal at its first contact, shape (N, d)."""
        return np.array([n[0] for n in self.point_normals])

    def axes(self, where: str) -> np.ndarray:
        """Per finger its joint axis, shape (N, d): the one column of its contacts' Jacobian
        (the spec's ``joint``, as the measure normalised it), for a hand of prismatic fingers.

        Raises
        ------
        InputError
            A finger of the spec that is not prismatic (not one joint, the same non-zero
            column at every contact), naming ``{where}.spec.fingers[k]``.
        """
        from cagegrasp.validate import fail

        out = []
        for k, f in enumerate(self.fingers):
            jac = f.jacobians
            if (
                f.num_joints != 1
                or not np.any(jac[0][:, 0])
                or not all(np.array_equal(j, jac[0]) for j in jac[1:])
            ):
                fail(
                    f"{where}.spec.fingers[{k}]",
                    "expected a prismatic finger ('joint') for this hand",
                )
            out.append(jac[0][:, 0])
        return np.array(out)

    def check_count(self, where: str, count: int) -> None:
        """Refuse a spec whose number of fingers is not the hand's ``count``."""
        if len(self.fingers) != count:
            from cagegrasp.validate import fail

            fail(
                f"{where}.spec.fingers",
                f"expected {count} fingers, the hand's, got {len(self.fingers)}",
            )

    def fields(
        self, tips: np.ndarray, normals: np.ndarray, joints: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, _Pads, _Pads]:
        """The :class:`~cagegrasp.planner.sampler.Candidate` fields of these contacts, with
        per finger the point its tip (or pad) first touches, the normal there and its joint
        axis, shapes (N, d): no ``pads`` when every finger has one contact, at its tip."""
        single = all(
            len(x) == 1 and np.array_equal(x[0], t) for x, t in zip(self.points, tips, strict=True)
        )
        if single:
            return tips, normals, joints, None, None
        return tips, normals, joints, self.points, self.point_normals


class HandKind:
    """One hand kind, bound to one hand model (:attr:`hand`).

    Class attributes
    ----------------
    kind : str
        The hand models' ``kind`` this class implements (the key of the table).
    reasons : tuple of str
        Why a placement of this hand is rejected, in a fixed order (the document's
        ``rejected`` keys; ``"clearance"`` is added by :meth:`reject_reasons`).
    options : frozenset of str
        The plan options that model this hand only (``"normals"``: ``--normals surface``;
        ``"uncertainty"``: ``--uncertainty``).
    has_rolls : bool
        Whether ``--rolls`` means something for it (the document records ``rolls``).
    closes_in_workers : bool
        Whether its candidate stream closes placements in worker processes itself with
        ``jobs > 1`` (then the plan evaluates after sampling, so no fork meets a live pool,
        and the stream ends itself at the sampling deadline, between rounds).
    table_column : str
        The header of the per-grasp column of the plan's table (:meth:`table_cell`).
    takes_points : bool
        Whether its placements can be restricted to given points (``--midpoints``).
    executable_keys : frozenset of str
        The keys of a grasp entry :meth:`executable` writes: a document's entry with any
        other key the record does not read is refused.
    closure_outcomes : dict of str to str
        Under uncertainty, the outcome
        (:attr:`~cagegrasp.planner.uncertainty.RobustStats.outcomes`) a re-closing that gave
        no grasp counts as, by its :class:`~cagegrasp.planner.sampler.Closure` reason (a
        reason not listed: ``"failed"``).
    """

    kind: ClassVar[str] = ""
    reasons: ClassVar[tuple[str, ...]] = ()
    options: ClassVar[frozenset[str]] = frozenset()
    has_rolls: ClassVar[bool] = False
    closes_in_workers: ClassVar[bool] = False
    table_column: ClassVar[str] = "width"
    takes_points: ClassVar[bool] = False
    executable_keys: ClassVar[frozenset[str]] = frozenset()
    closure_outcomes: ClassVar[dict[str, str]] = {}

    def __init__(self, hand):
        self.hand = hand

    # -- planning -----------------------------------------------------------------------------
    def reject_reasons(self, safety_margin: float = 0.0) -> tuple[str, ...]:
        """The rejection reasons of this hand's placements, in a fixed order; with a
        ``safety_margin`` > 0 (m) ``"clearance"`` last (a plan without one has no such key)."""
        return (*self.reasons, "clearance") if safety_margin > 0 else self.reasons

    def stream(
        self, obj: ObjectModel, rng: np.random.Generator, options: StreamOptions
    ) -> Iterator[Candidate | Closure]:
        """Candidate placements on ``obj`` (or the reason a drawn one gives none), in a fixed
        order given ``rng``: every random choice comes from it.

        Raises
        ------
        InputError
            ``options.points`` given to a hand that is not free fingertips.
        """
        if options.points is not None and not self.takes_points:
            raise InputError(MIDPOINTS_FINGERTIPS_ONLY)
        return self.placements(obj, rng, options)

    def placements(
        self, obj: ObjectModel, rng: np.random.Generator, options: StreamOptions
    ) -> Iterator[Candidate | Closure]:
        """The kind's candidate stream (:meth:`stream`, its options checked)."""
        raise NotImplementedError

    def check(self, scene: FclScene, cand: Candidate) -> str | None:
        """``None`` if the placement passes the collision checks in ``scene``, else the
        reason (one of :meth:`reject_reasons`)."""
        raise NotImplementedError

    def fingers(self, cand: Candidate) -> list[Finger]:
        """The measure's fingers of a placement (:class:`~cagegrasp.quality.Finger`: its
        contacts, closing Jacobian and force limits)."""
        raise NotImplementedError

    def placement(self, cand: Candidate) -> np.ndarray | None:
        """The hand's frame at the grasp (4x4, COM frame: the gripper frame, the palm frame),
        or ``None`` for hands without one (free fingertips)."""
        return None

    def recloser(
        self,
        obj: ObjectModel,
        table: Table | None,
        normals: str = "facet",
        safety_margin: float = 0.0,
        approach_push_m: float = 0.0,
        scene: FclScene | None = None,
    ) -> Recloser:
        """The re-closing of this hand at perturbed placements on ``obj`` (``plan
        --uncertainty``, :mod:`cagegrasp.planner.uncertainty`): the hand, open at its
        pre-grasp, approaches and closes again onto the object where it now lies, as when it
        was planned.  Built once per planned grasp (what it costs to build, a URDF hand's
        scene, is shared by its perturbations); the plan's collision checks
        (:class:`~cagegrasp.planner.hands.CollisionChecker`) are the caller's.

        Parameters
        ----------
        obj : ObjectModel
        table : Table or None
            The table, which the perturbations map onto itself.
        normals : str
            The contacts' normals (:data:`~cagegrasp.objects.normals.NORMALS`).
        safety_margin : float
            The plan's safety margin (``plan --clearance``), m, where it shapes the motion
            (a URDF hand's approach and closing keep off the table by it), never a rejection:
            the checks, and their margin, are the caller's.
        approach_push_m : float
            How far a finger coming down on a sloped flank may push the object aside, m
            (:data:`~cagegrasp.planner.uncertainty.UNCERTAINTY`; the gripper's).
        scene : FclScene, optional
            The caller's scene of ``obj`` (its checker's), whose FCL model of the object the
            re-closing may share rather than build its own (a URDF hand's).

        Returns
        -------
        Recloser

        Raises
        ------
        InputError
            A hand that cannot close again (free fingertips).
        """
        raise InputError(UNCERTAINTY_HANDS_ONLY)

    # -- the hand's bodies at a grasp (escape search, pictures) ------------------------------
    def bodies(self, scene: FclScene, cand: Candidate) -> list:
        """The hand's FCL bodies at the grasp, shrunk by ``scene.clearance``."""
        raise NotImplementedError

    def reach(self, scene: FclScene, cand: Candidate) -> float:
        """Largest distance of the hand's bodies at the grasp from the COM, m."""
        raise NotImplementedError

    def thinnest(self, scene: FclScene) -> float:
        """The thinnest feature of the hand's bodies, m (the escape search's resolution)."""
        raise NotImplementedError

    def meshes(self, cand: Candidate) -> list:
        """The hand's parts at a grasp as trimesh meshes (COM frame, 3D)."""
        raise NotImplementedError

    # -- the document ---------------------------------------------------------------------------
    def hand_out(self) -> dict:
        """The document's ``hand``: the hand's JSON form (and what pins its input files)."""
        return self.hand.to_dict()

    def executable(self, to_file, cand: Candidate) -> dict:
        """The executable fields of a grasp entry (pose, opening or joint values, pre-grasp);
        ``to_file(rot, t_com)`` gives a pose's ``position``/``quaternion_xyzw``/``matrix``
        in the object file's frame and units
        (:meth:`~cagegrasp.planner.record.FileFrame.pose`)."""
        return {}

    def read_candidate(self, g: dict, where: str, contacts: DocumentContacts) -> Candidate:
        """The placement of a grasp entry read back: its contacts from the spec
        (``contacts``, checked by the record), the kind's executable fields of ``g`` and its
        per-finger fields (``contacts.entries``) checked here, one-line :class:`InputError`
        naming ``where``.  By default each finger's tip is its first contact and its joint
        the spec's axis (a prismatic finger's)."""
        joints = contacts.axes(where)
        return Candidate(*contacts.fields(contacts.tips, contacts.tip_normals, joints))

    def finger_out(self, cand: Candidate, k: int, finger: Finger) -> dict:
        """The per-kind fields of finger ``k`` of a grasp entry that its spec does not hold
        (a pad's first touch and patch, a URDF finger's contact links); none by default.
        Its contacts, joint axis or Jacobians, force limits and name are the spec's."""
        return {}

    def table_cell(self, cand: Candidate) -> str:
        """The plan table's :attr:`table_column` entry of a grasp."""
        return "-"

    def patches(self, cand: Candidate) -> tuple | None:
        """Per finger how its pad touches (:class:`~cagegrasp.planner.hands.gripper_closing.
        PatchQuality`), for the hands with pads, else ``None``."""
        return None

    def touches_at_edge(self, cand: Candidate) -> bool:
        """Whether a pad touches only at its edge or at its tip (the robust ranking puts such
        a grasp after the others that hold robustly), for the hands with pads; else
        ``False``."""
        return False

    def export_refusal(self) -> str | None:
        """Why parallel-jaw exports (graspnet, acronym) cannot take this hand's grasps, or
        ``None`` when they can."""
        return f"export needs a gripper's grasps (the hand is {self.hand.name!r})"

    # -- diagnosis and the command line ---------------------------------------------------------
    def carry(self, friction: float) -> tuple[float, str] | None:
        """The largest weight the grip can carry by its force limits (N, and how it is
        reckoned), or ``None`` when no simple bound applies."""
        return None

    def pinch_note(self, cands: list[Candidate]) -> str | None:
        """Why none of these placements can hold, when the hand itself says (else ``None``)."""
        return None

    def with_options(self, tau_max, fingertip: dict, gripper: dict):
        """The hand with the command line's overrides (``None``: not given): ``tau_max`` (N or
        ``"position"``), ``fingertip`` (``tip_radius``, ``body_length``, ``body_radius``) and
        ``gripper`` (``compliance``, ``pregrasp``).

        Raises
        ------
        InputError
            An option given that does not apply to this hand.
        """
        raise NotImplementedError

    # helpers for the subclasses
    @staticmethod
    def refuse_given(options: dict, what: str) -> None:
        """Refuse the first option of ``options`` that was given: it applies to ``what``."""
        given = [k for k, v in options.items() if v is not None]
        if given:
            raise InputError(f"--{given[0].replace('_', '-')}: applies to {what}")

    @staticmethod
    def prismatic_fingers(cand: Candidate, tau_max: float | None) -> list[Finger]:
        """Each finger a prismatic joint along its axis with the force limit ``tau_max`` (N)
        and its point contacts (a pad's patch: several, each with the normal there)."""
        fingers = []
        for k, m in enumerate(cand.joints):
            contacts = [
                Contact(p, n)
                for p, n in zip(cand.finger_contacts(k), cand.finger_normals(k), strict=True)
            ]
            fingers.append(Finger.prismatic(contacts, joint=m, tau_max=tau_max, name=f"f{k}"))
        return fingers


def read_gripper_pose(g: dict, where: str, stroke: float | None) -> tuple[np.ndarray, float]:
    """A grasp entry's gripper pose read back, checked: the rigid ``pose_com_m`` (returned,
    4x4, COM frame), ``pose`` and ``pregrasp`` (as the document writes poses, the pre-grasp
    0-1 m back), the unit ``approach`` and ``closing_axis``, and the opening ``width_m``
    (returned, m; within ``stroke`` when given).

    Raises
    ------
    InputError
        One line naming the field.
    """
    from cagegrasp.objects.transforms import check_pose, check_rigid
    from cagegrasp.validate import fail, number, required, unit

    pose = check_rigid(g["pose_com_m"], f"{where}.pose_com_m")
    check_pose(required(g, "pose", where), f"{where}.pose")
    pre = required(g, "pregrasp", where)
    check_pose(pre, f"{where}.pregrasp")
    back = number(required(pre, "distance_m", f"{where}.pregrasp"), f"{where}.pregrasp")
    if not 0.0 <= back <= 1.0:
        fail(f"{where}.pregrasp.distance_m", f"expected 0-1 m, got {back:g}")
    for key in ("approach", "closing_axis"):
        if key in g:
            unit(g[key], 3, f"{where}.{key}")
    width = number(required(g, "width_m", where), f"{where}.width_m")
    if not (0.0 <= width and (stroke is None or width <= stroke * (1 + 1e-6))):
        fail(f"{where}.width_m", f"{width:g} m is not an opening of the hand (0-{stroke} m)")
    return pose, width
