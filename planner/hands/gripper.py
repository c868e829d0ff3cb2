"""The parallel-jaw gripper (:class:`~cagegrasp.objects.gripper.GripperModel`, ``kind:
"gripper"``): two pads closing along one axis, the palm and the two fingers as boxes.

Placements: :func:`~cagegrasp.planner.hands.gripper_closing.gripper_stream` (antipodal pairs,
rolls about the closing axis, the pads closed onto the surface).  Checks, with every box shrunk
by the scene's clearance: nothing below the table and nothing in the object, closed at the
grasp width ("gripper_hits_object"), and open (at the full stroke) at every step of the
approach from the pre-grasp pose to the grasp ("approach_blocked"), the steps no longer than
the thinnest gripper part.  With a safety margin, on the real boxes: no part (the pads too)
within it of the table closed at the grasp, open there, or open at the pre-grasp (the approach
is a straight move, along which heights change linearly: its two ends bound it); the palm on
every side and the fingers on every side but the pad's (along the closing axis the closing
itself takes up a positioning error; the pads may touch) not within it of the object, closed
at the grasp and open at every step of the approach.  A box grown by ``m`` on each face holds
every point within ``m`` of the box, and the corners' regions up to ``m sqrt 3``:
conservative.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import ClassVar

import numpy as np

from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.objects.transforms import pose_matrix
from cagegrasp.planner.collision import FclScene, box_corners
from cagegrasp.planner.hands.base import (
    DocumentContacts,
    HandKind,
    Recloser,
    StreamOptions,
    read_gripper_pose,
)
from cagegrasp.planner.hands.gripper_closing import (
    GripperCandidate,
    PatchQuality,
    close_after_push,
    gripper_lowest,
    gripper_stream,
    touches_at_edge,
)
from cagegrasp.planner.sampler import Candidate, Closure
from cagegrasp.planner.scene import Table
from cagegrasp.quality import Finger
from cagegrasp.validate import fail, required, unit, vector

__all__ = ["GRIPPER_REJECT_REASONS", "ParallelGripper"]

GRIPPER_REJECT_REASONS = (
    "wider_than_stroke",
    "pad_misses_object",
    "gripper_hits_object",
    "approach_blocked",
    "below_table",
)


def _gripper(cand: Candidate) -> GripperCandidate:
    """A gripper's candidate (every one is a :class:`GripperCandidate`)."""
    assert isinstance(cand, GripperCandidate)
    return cand


def _opening(cand: Candidate) -> float:
    """A gripper candidate's opening, m (every gripper candidate has one)."""
    width = _gripper(cand).width
    assert width is not None
    return width


def _pose(cand: Candidate) -> np.ndarray:
    """A gripper candidate's pose (every gripper candidate has one)."""
    pose = _gripper(cand).pose
    assert pose is not None
    return pose


class ParallelGripper(HandKind):
    """The parallel-jaw gripper (see the module docstring)."""

    kind = "gripper"
    reasons = GRIPPER_REJECT_REASONS
    options = frozenset({"normals", "uncertainty"})
    has_rolls = True
    executable_keys = frozenset(
        {"pose", "pose_com_m", "approach", "closing_axis", "width_m", "pregrasp"}
    )
    #: a pad that closes on nothing misses; one that starts inside the moved object (the
    #: opening there is wider than the stroke) does not fit
    closure_outcomes: ClassVar[dict[str, str]] = {
        "pad_misses_object": "misses",
        "wider_than_stroke": "does_not_fit",
    }

    def placements(self, obj, rng, options: StreamOptions) -> Iterator[Candidate | Closure]:
        o = options
        return gripper_stream(obj, self.hand, rng, o.rolls, o.table, o.normals, o.safety_margin)

    def placement(self, cand: Candidate) -> np.ndarray | None:
        return _gripper(cand).pose

    def fingers(self, cand: Candidate) -> list[Finger]:
        return self.prismatic_fingers(cand, self.hand.tau_max)

    def recloser(
        self,
        obj: ObjectModel,
        table: Table | None,
        normals: str = "facet",
        safety_margin: float = 0.0,
        approach_push_m: float = 0.0,
        scene: FclScene | None = None,
    ) -> Recloser:
        """The gripper, open at the given frame, closes again
        (:func:`~cagegrasp.planner.hands.gripper_closing.close_after_push`: the pads where
        they now meet the object, after the approach's push of at most ``approach_push_m``
        where a pad starts inside it).  ``safety_margin``: none of the closing's (the
        gripper's margin is in its checks only); ``scene``: not used (the closing needs no
        FCL model)."""
        hand = self.hand

        def reclose(pose: np.ndarray, friction: float) -> tuple[Candidate | Closure, float]:
            return close_after_push(
                obj, hand, pose[:3, 3], pose[:3, :3], normals, friction, approach_push_m, table
            )

        return reclose

    # -- bodies ----------------------------------------------------------------------------
    def boxes(self, scene: FclScene, cand: Candidate, width: float, back: float = 0.0):
        """The gripper's boxes (palm, fingers) at opening ``width``, backed off ``back`` (m)
        along the approach, shrunk by the scene's clearance: ``(FCL object, corners (8, 3))``
        each."""
        fcl = scene.fcl
        pose = _pose(cand)
        rot, tcp = pose[:3, :3], pose[:3, 3] - back * pose[:3, 2]
        out = []
        for _, centre, size in self.hand.boxes(width):
            c = tcp + rot @ centre
            shrunk = np.maximum(size - 2 * scene.clearance, 1e-9)
            obj = fcl.CollisionObject(fcl.Box(*shrunk), fcl.Transform(rot, c))
            out.append((obj, box_corners(rot, c, shrunk)))
        return out

    def grown_boxes(self, scene: FclScene, cand: Candidate, width: float, back: float = 0.0):
        """The gripper's bodies grown by the safety margin, FCL objects: the palm by the
        margin on every side, each finger on every side but its inner (pad) face, at opening
        ``width``, backed off ``back`` (m) along the approach."""
        fcl = scene.fcl
        m = scene.safety_margin
        pose = _pose(cand)
        rot, tcp = pose[:3, :3], pose[:3, 3] - back * pose[:3, 2]
        out = []
        for name, centre, size in self.hand.boxes(width):
            grow = np.array([2 * m, 2 * m, 2 * m])
            c = centre.copy()
            if name != "palm":  # a finger: not towards its pad, which may touch
                grow[1] = m
                c[1] += 0.5 * m * np.sign(centre[1])  # outwards
            body = fcl.Box(*(size + grow))
            out.append(fcl.CollisionObject(body, fcl.Transform(rot, tcp + rot @ c)))
        return out

    def bodies(self, scene: FclScene, cand: Candidate) -> list:
        return [b for b, _ in self.boxes(scene, cand, _opening(cand))]

    def reach(self, scene: FclScene, cand: Candidate) -> float:
        corners = np.vstack([c for _, c in self.boxes(scene, cand, _opening(cand))])
        return float(np.max(np.linalg.norm(corners, axis=1)))

    def thinnest(self, scene: FclScene) -> float:
        h = self.hand
        return min(h.finger_thickness, h.finger_width, h.palm_depth, h.palm_width)

    def meshes(self, cand: Candidate) -> list:
        import trimesh

        pose = _pose(cand)
        rot, tcp = pose[:3, :3], pose[:3, 3]
        out = []
        for _, centre, size in self.hand.boxes(_opening(cand)):
            box = trimesh.creation.box(size)
            box.apply_transform(pose_matrix(rot, tcp + rot @ centre))
            out.append(box)
        return out

    # -- checks ----------------------------------------------------------------------------
    def _below_table(self, scene: FclScene, cand: Candidate, width: float, back: float = 0.0):
        """Whether the shrunk boxes at opening ``width``, backed off ``back``, are below the
        table."""
        if scene.table is None:
            return False
        shrink = scene.clearance
        low = gripper_lowest(self.hand, _pose(cand), width, scene.table, back, shrink=shrink)
        return scene.below_table(low)

    def check(self, scene: FclScene, cand: Candidate) -> str | None:
        g = self.hand
        if self._below_table(scene, cand, _opening(cand)):
            return "below_table"
        closed = self.boxes(scene, cand, _opening(cand))
        if any(scene.hit(b, scene.object) for b, _ in closed):
            return "gripper_hits_object"
        # open, from the pre-grasp pose to the grasp, at steps no longer than the thinnest
        # gripper part (nothing thicker can pass between two steps unseen)
        step = min(g.finger_thickness, g.finger_width, g.palm_depth)
        count = max(1, int(np.ceil(g.pregrasp / step)))
        backs = np.linspace(0.0, g.pregrasp, count + 1)
        for back in backs:
            if self._below_table(scene, cand, g.stroke, back):
                return "below_table"
            boxes = self.boxes(scene, cand, g.stroke, back)
            if any(scene.hit(b, scene.object) for b, _ in boxes):
                return "approach_blocked"
        if scene.safety_margin > 0 and self._within_margin(scene, cand, backs):
            return "clearance"
        return None

    def _within_margin(self, scene: FclScene, cand: Candidate, backs: np.ndarray) -> bool:
        """Whether the gripper comes within the safety margin: any part (the pads too) of the
        table closed at the grasp, open there or open at the pre-grasp; the palm or a finger
        (but for its pad face) of the object closed at the grasp or open at any of the
        approach's steps ``backs`` (m behind the grasp)."""
        g, m = self.hand, scene.safety_margin
        width = _opening(cand)
        pose = _pose(cand)
        if scene.table is not None:
            for w, back in ((width, 0.0), (g.stroke, 0.0), (g.stroke, g.pregrasp)):
                if gripper_lowest(g, pose, w, scene.table, back, pads=True) < m:
                    return True
        if any(scene.hit(b, scene.object) for b in self.grown_boxes(scene, cand, width)):
            return True
        for back in backs:
            grown = self.grown_boxes(scene, cand, g.stroke, back)
            if any(scene.hit(b, scene.object) for b in grown):
                return True
        return False

    # -- the document ----------------------------------------------------------------------
    def executable(self, to_file, cand: Candidate) -> dict:
        gc = _gripper(cand)
        if gc.pose is None:
            return {}
        rot, tcp = gc.pose[:3, :3], gc.pose[:3, 3]
        back = self.hand.pregrasp
        return {
            "pose": to_file(rot, tcp),
            "pose_com_m": gc.pose.tolist(),
            "approach": rot[:, 2].tolist(),
            "closing_axis": rot[:, 1].tolist(),
            "width_m": gc.width,
            "pregrasp": {**to_file(rot, tcp - back * rot[:, 2]), "distance_m": back},
        }

    def finger_out(self, cand: Candidate, k: int, finger: Finger) -> dict:
        """Where the pad first touched as it closed (``first_touch_com_m``, COM frame, m, and
        the inward ``first_touch_normal`` there: a point of the pad's patch, not one of the
        spec's contacts, which are the patch's extremes), and the pad's patch (how it touches)
        when known."""
        out = {"first_touch_com_m": cand.positions[k].tolist()}
        out["first_touch_normal"] = cand.normals[k].tolist()
        patches = self.patches(cand)
        if patches is not None:
            out["patch"] = patches[k].to_dict()
        return out

    def patches(self, cand: Candidate) -> tuple[PatchQuality, ...] | None:
        return _gripper(cand).patches

    def touches_at_edge(self, cand: Candidate) -> bool:
        return touches_at_edge(_gripper(cand).patches, self.hand)

    def table_cell(self, cand: Candidate) -> str:
        """The opening."""
        width = _gripper(cand).width
        return "-" if width is None else f"{width * 1e3:.1f}mm"

    def export_refusal(self) -> str | None:
        return None

    def read_candidate(self, g: dict, where: str, contacts: DocumentContacts) -> Candidate:
        """The pose (as a rigid ``pose_com_m``, and as ``pose`` and ``pregrasp`` in the file's
        frame), the approach and closing axes, an opening within the stroke, and each pad's
        first touch (``fingers[k].first_touch_com_m`` and ``first_touch_normal``)."""
        contacts.check_count(where, 2)
        tips, normals = [], []
        for k, f in enumerate(contacts.entries):
            fw = f"{where}.fingers[{k}]"
            tips.append(vector(required(f, "first_touch_com_m", fw), 3, f"{fw}.first_touch_com_m"))
            normals.append(
                unit(required(f, "first_touch_normal", fw), 3, f"{fw}.first_touch_normal")
            )
        fields = contacts.fields(np.array(tips), np.array(normals), contacts.axes(where))
        if "pose_com_m" not in g:  # (no executable fields: a placement of no pose)
            given = [k for k in self.executable_keys if k in g]
            if given:
                fail(f"{where}.pose_com_m", f"missing (the grasp has {sorted(given)[0]})")
            return GripperCandidate(*fields)
        pose, width = read_gripper_pose(g, where, self.hand.stroke)
        return GripperCandidate(*fields, pose=pose, width=width)

    # -- diagnosis and the command line ------------------------------------------------------
    def carry(self, friction: float) -> tuple[float, str] | None:
        tau = self.hand.tau_max
        if tau is None:
            return None
        return 2.0 * friction * tau, f"2 x mu {friction:g} x {tau:g} N"

    def pinch_note(self, cands: list[Candidate]) -> str | None:
        if all(all(len(c.finger_contacts(k)) == 1 for k in range(2)) for c in cands):
            return (
                "every pinch touched at one point per pad, and two point contacts cannot "
                "resist a torque about the jaw axis: a larger --compliance (a softer pad)"
            )
        return None

    def with_options(self, tau_max, fingertip: dict, gripper: dict):
        self.refuse_given(fingertip, f"free fingertips, not to the gripper {self.hand.name!r}")
        return self.hand.with_overrides(tau_max=tau_max, **gripper)
