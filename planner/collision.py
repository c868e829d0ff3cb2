"""Collision checks of hand placements with FCL (python-fcl), and the hand's bodies at a
grasp for the escape search.

Free fingertips (:class:`~cagegrasp.objects.hands.HandModel`): each finger is a fingertip
sphere touching the object at its contact (centre ``p - tip_radius n``) and a capsule body
behind it along the joint axis.  The parallel-jaw gripper
(:class:`~cagegrasp.objects.gripper.GripperModel`): the palm and the two fingers as boxes,
checked closed at the grasp width, and open (at the full stroke) along the approach from the
pre-grasp pose to the grasp.

URDF hands (:class:`~cagegrasp.objects.urdf_hand.UrdfHandModel`) are checked while their
grasps are made (:mod:`cagegrasp.planner.hand_grasps`); here are their link bodies at a
grasp, for the escape search.

Touching at the contact is the point of a grasp, so every body is shrunk by a stated
clearance (:data:`CLEARANCE_FRACTION` of the object's size) before testing: what still
collides penetrates the object away from the contact.  The table (when the scene has one) is
tested exactly: no point of a body may lie below its plane (a sphere's or capsule's lowest
point, a box's corners).  Planar objects are tested as their prism with the fingers in the
plane ``z = 0``.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.objects.gripper import GripperModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.sampler import Candidate
from cagegrasp.planner.scene import Table
from cagegrasp.quality.mechanics import cross3

__all__ = [
    "CLEARANCE_FRACTION",
    "GRIPPER_REJECT_REASONS",
    "SPREAD_REJECT_REASONS",
    "CollisionChecker",
    "object_bvh",
    "reject_reasons",
]

#: Shrink of hand bodies, as a fraction of the object's size, so that the intended contact
#: does not count as a collision (1e-3: 0.1 mm on a 10 cm object).
CLEARANCE_FRACTION = 1e-3

SPREAD_REJECT_REASONS = ("finger_penetrates_object", "fingers_collide", "below_table")
GRIPPER_REJECT_REASONS = (
    "wider_than_stroke",
    "pad_misses_object",
    "gripper_hits_object",
    "approach_blocked",
    "below_table",
)


def _is_urdf(hand) -> bool:
    return getattr(hand, "kind", None) == "urdf"


def reject_reasons(hand) -> tuple[str, ...]:
    """The rejection reasons a hand's placements can have, in a fixed order."""
    if _is_urdf(hand):
        from cagegrasp.planner.hand_grasps import HAND_REJECT_REASONS

        return HAND_REJECT_REASONS
    return GRIPPER_REJECT_REASONS if isinstance(hand, GripperModel) else SPREAD_REJECT_REASONS


def object_bvh(obj: ObjectModel):
    """The object's FCL collision object: a BVH of its mesh, in the COM frame."""
    import fcl

    mesh = obj.mesh
    bvh = fcl.BVHModel()
    bvh.beginModel(len(mesh.vertices), len(mesh.faces))
    bvh.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=int))
    bvh.endModel()
    return fcl.CollisionObject(bvh, fcl.Transform())


def rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v = cross3(z, axis)
    c = float(z @ axis)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * 0.5


def box_corners(rot: np.ndarray, centre: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The 8 corners of a box (axes ``rot``'s columns), shape (8, 3)."""
    return centre + (_CORNERS * size) @ rot.T


def _opening(cand: Candidate) -> float:
    """A gripper candidate's opening, m (every gripper candidate has one)."""
    assert cand.width is not None
    return cand.width


class CollisionChecker:
    """FCL models of one object (a BVH of its mesh) and the checks of a hand's placements.

    Parameters
    ----------
    obj : ObjectModel
    hand : HandModel or GripperModel
    table : Table, optional
    clearance : float, optional
        Shrink of the hand's bodies, m; default :data:`CLEARANCE_FRACTION` of the object's
        size.
    """

    def __init__(
        self,
        obj: ObjectModel,
        hand,
        table: Table | None = None,
        clearance: float | None = None,
    ):
        import fcl

        self._fcl = fcl
        self.obj = obj
        self.hand = hand
        self.table = table
        #: the object's FCL model (BVH of its mesh, COM frame)
        self.object = object_bvh(obj)
        self.clearance = CLEARANCE_FRACTION * obj.size if clearance is None else float(clearance)

    # -- bodies -------------------------------------------------------------------------------
    def _hit(self, a, b) -> bool:
        return (
            self._fcl.collide(a, b, self._fcl.CollisionRequest(), self._fcl.CollisionResult()) > 0
        )

    def _below_table(self, lowest: float) -> bool:
        return self.table is not None and lowest < -1e-12

    def finger_bodies(self, cand: Candidate):
        """Free fingertips: FCL objects per finger, (tip sphere, body capsule or None), shrunk
        by the clearance; and the segment ``(tip centre, body end)`` of each, shape (N, 2, 3)."""
        fcl = self._fcl
        h = self.hand
        pos, nor, joints = cand.positions, cand.normals, cand.joints
        if pos.shape[1] == 2:
            pos, nor, joints = (np.column_stack([x, np.zeros(len(x))]) for x in (pos, nor, joints))
        bodies = []
        segments = []
        for p, n, m in zip(pos, nor, joints, strict=True):
            centre = p - h.tip_radius * n
            tip = fcl.CollisionObject(
                fcl.Sphere(max(h.tip_radius - self.clearance, 1e-9)), fcl.Transform(centre)
            )
            end = centre - h.body_length * m
            body = None
            if h.body_length > 0 and h.body_radius > 0:
                mid = 0.5 * (centre + end)
                # start the body a clearance behind the tip centre, so it does not touch either
                length = max(h.body_length - self.clearance, 1e-9)
                body = fcl.CollisionObject(
                    fcl.Capsule(max(h.body_radius - self.clearance, 1e-9), length),
                    fcl.Transform(rotation_z_to(-m), mid - 0.5 * self.clearance * m),
                )
            bodies.append((tip, body))
            segments.append((centre, end))
        return bodies, np.array(segments)

    def gripper_boxes(self, cand: Candidate, width: float, back: float = 0.0):
        """The gripper's boxes (palm, fingers) at opening ``width``, backed off ``back`` (m)
        along the approach, shrunk by the clearance: ``(FCL object, corners (8, 3))`` each."""
        fcl = self._fcl
        pose = cand.pose
        assert pose is not None  # a gripper's candidates have their pose
        rot, tcp = pose[:3, :3], pose[:3, 3] - back * pose[:3, 2]
        out = []
        for _, centre, size in self.hand.boxes(width):
            c = tcp + rot @ centre
            shrunk = np.maximum(size - 2 * self.clearance, 1e-9)
            obj = fcl.CollisionObject(fcl.Box(*shrunk), fcl.Transform(rot, c))
            out.append((obj, box_corners(rot, c, shrunk)))
        return out

    def _placer(self):
        from cagegrasp.planner.hand_grasps import HandPlacer

        if getattr(self, "_hand_placer", None) is None:
            self._hand_placer = HandPlacer(self.obj, self.hand, self.table)
        return self._hand_placer

    def bodies(self, cand: Candidate) -> list:
        """The hand's FCL bodies at the grasp (shrunk by the clearance; a URDF hand's mesh
        links as they are)."""
        if _is_urdf(self.hand):
            return self._placer().bodies(cand, self.clearance)
        if isinstance(self.hand, GripperModel):
            return [b for b, _ in self.gripper_boxes(cand, _opening(cand))]
        pairs, _ = self.finger_bodies(cand)
        return [b for pair in pairs for b in pair if b is not None]

    def reach(self, cand: Candidate) -> float:
        """Largest distance of the hand's bodies at the grasp from the COM, m."""
        if _is_urdf(self.hand):
            return self._placer().reach(cand)
        if isinstance(self.hand, GripperModel):
            corners = np.vstack([c for _, c in self.gripper_boxes(cand, _opening(cand))])
            return float(np.max(np.linalg.norm(corners, axis=1)))
        _, segments = self.finger_bodies(cand)
        return max(
            float(np.max(np.linalg.norm(segments[:, 0], axis=1))) + self.hand.tip_radius,
            float(np.max(np.linalg.norm(segments[:, 1], axis=1))) + self.hand.body_radius,
        )

    def thinnest(self) -> float:
        """The thinnest feature of the hand's bodies, m (the escape search's resolution)."""
        h = self.hand
        if _is_urdf(h):
            return self._placer().kin.thinnest
        if isinstance(h, GripperModel):
            return min(h.finger_thickness, h.finger_width, h.palm_depth, h.palm_width)
        return min(h.tip_radius, h.body_radius or h.tip_radius)

    # -- checks -------------------------------------------------------------------------------
    def check(self, cand: Candidate) -> str | None:
        """``None`` if the placement is collision-free, else the reason (see
        :func:`reject_reasons`)."""
        if _is_urdf(self.hand):
            return None  # checked while the grasp was made (planner.hand_grasps)
        if isinstance(self.hand, GripperModel):
            return self._check_gripper(cand)
        return self._check_spread(cand)

    def _check_spread(self, cand: Candidate) -> str | None:
        bodies, segments = self.finger_bodies(cand)
        for tip, body in bodies:
            if self._hit(tip, self.object) or (body is not None and self._hit(body, self.object)):
                return "finger_penetrates_object"
        for i in range(len(bodies)):
            for j in range(i + 1, len(bodies)):
                for a in bodies[i]:
                    for b in bodies[j]:
                        if a is not None and b is not None and self._hit(a, b):
                            return "fingers_collide"
        if self.table is not None:
            h = self.hand
            low = min(
                float(self.table.heights(segments[:, 0]).min()) - (h.tip_radius - self.clearance),
                float(self.table.heights(segments[:, 1]).min()) - (h.body_radius - self.clearance),
            )
            if self._below_table(low):
                return "below_table"
        return None

    def _boxes_below_table(self, boxes) -> bool:
        if self.table is None:
            return False
        return self._below_table(min(float(self.table.heights(c).min()) for _, c in boxes))

    def _check_gripper(self, cand: Candidate) -> str | None:
        g = self.hand
        closed = self.gripper_boxes(cand, _opening(cand))
        if self._boxes_below_table(closed):
            return "below_table"
        if any(self._hit(b, self.object) for b, _ in closed):
            return "gripper_hits_object"
        # open, from the pre-grasp pose to the grasp, at steps no longer than the thinnest
        # gripper part (nothing thicker can pass between two steps unseen)
        step = min(g.finger_thickness, g.finger_width, g.palm_depth)
        count = max(1, int(np.ceil(g.pregrasp / step)))
        for back in np.linspace(0.0, g.pregrasp, count + 1):
            boxes = self.gripper_boxes(cand, g.stroke, back)
            if self._boxes_below_table(boxes):
                return "below_table"
            if any(self._hit(b, self.object) for b, _ in boxes):
                return "approach_blocked"
        return None
