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

The **safety margin** (``plan --clearance``, :data:`SAFETY_MARGIN_M` by default; not the
shrink above) is the room a real arm's positioning error needs.  Checked after the tests
above, on the hand's real (unshrunk) bodies; a placement that passes those but not this is
rejected as ``"clearance"``:

* the table: no part of the hand (the pads and fingertips too) comes within the margin of
  it, at the grasp, and for the gripper open at the grasp and at the pre-grasp (the approach
  is a straight move, along which heights change linearly: its two ends bound it);
* the object: no part of the hand other than the contact surfaces comes within the margin of
  it, by FCL collision of the bodies grown by the margin: the gripper's palm on every side
  and its fingers on every side but the pad's (along the closing axis the closing itself
  takes up a positioning error; the pads may touch), closed at the grasp and open at every
  step of the approach; a free fingertip's body behind its tip sphere (the capsule from the
  sphere's back; the tip is the contact).  A box grown by ``m`` on each face holds every
  point within ``m`` of the box, and the corners' regions up to ``m sqrt 3``: conservative.

URDF hands apply the same margin while their grasps are made
(:class:`~cagegrasp.planner.hand_grasps.HandPlacer`).  With a margin of 0 nothing of this
runs: the checks are those of before it, exactly.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.checks import is_finite_number, short_repr
from cagegrasp.errors import InputError
from cagegrasp.objects.gripper import GripperModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.sampler import Candidate
from cagegrasp.planner.scene import Table
from cagegrasp.quality.mechanics import cross3

__all__ = [
    "CLEARANCE_FRACTION",
    "GRIPPER_REJECT_REASONS",
    "MAX_SAFETY_MARGIN_M",
    "SAFETY_MARGIN_M",
    "SPREAD_REJECT_REASONS",
    "CollisionChecker",
    "check_safety_margin",
    "gripper_lowest",
    "object_bvh",
    "reject_reasons",
]

#: Shrink of hand bodies, as a fraction of the object's size, so that the intended contact
#: does not count as a collision (1e-3: 0.1 mm on a 10 cm object).
CLEARANCE_FRACTION = 1e-3

#: The default safety margin of a plan (``plan --clearance``), m: the least distance between
#: every part of the hand and the table, and between every part other than the contact
#: surfaces and the object, at the grasp, along the approach and at the pre-grasp (module
#: docstring).  Why a margin: a real arm's positioning error at the hand is a few mm (after
#: hand-eye calibration; the uncertainty model's object pose error,
#: ``UNCERTAINTY["position_sigma_m"]``, is 2 mm), and without one fingertips were planned
#: 0.017 mm above the table.  Why 2 mm and not 3 (measured on the built-ins box, cylinder,
#: sphere, cup, torus, L and the duck with parallel, three, panda and allegro, 100 samples,
#: README "Clearance"): at 2 mm every plan that found holding grasps still finds them, every
#: top 10 that held still holds; at 3 mm the torus with ``three`` loses its only holding
#: grasp (1 at 0, 2 at 2 mm, 0 at 3 mm) and the Allegro draws 2-6 times the placements it
#: draws at 0 (the cylinder: 540 at 0, 2062 at 2 mm, 3355 at 3 mm with only 24 passing in
#: the 120 s sampling budget), its links near the object outside the contact patches.
SAFETY_MARGIN_M = 0.002

#: Largest safety margin accepted, m: beyond it a margin is no longer a tolerance but a
#: different hand (and no grasp of a hand-sized object passes).
MAX_SAFETY_MARGIN_M = 0.05


def check_safety_margin(value, where: str = "--clearance") -> float:
    """The safety margin ``value`` (m; a number, or a string of one from the command line)
    as a float, checked.

    Raises
    ------
    InputError
        Not a number, not finite, negative or above :data:`MAX_SAFETY_MARGIN_M` (one line
        naming ``where``).
    """
    x = value
    if isinstance(value, str):
        try:
            x = float(value)
        except ValueError:
            raise InputError(
                f"{where}: expected a distance in m (0-{MAX_SAFETY_MARGIN_M:g}), got {value!r}"
            ) from None
    if not is_finite_number(x) or not 0 <= x <= MAX_SAFETY_MARGIN_M:
        raise InputError(
            f"{where}: expected a distance in m (0-{MAX_SAFETY_MARGIN_M:g}), got "
            f"{short_repr(value)}"
        )
    return float(x)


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


def reject_reasons(hand, safety_margin: float = 0.0) -> tuple[str, ...]:
    """The rejection reasons a hand's placements can have, in a fixed order; with a
    ``safety_margin`` > 0 (m) ``"clearance"`` last (a plan without one has no such key)."""
    if _is_urdf(hand):
        from cagegrasp.planner.hand_grasps import HAND_REJECT_REASONS

        reasons: tuple[str, ...] = HAND_REJECT_REASONS
    elif isinstance(hand, GripperModel):
        reasons = GRIPPER_REJECT_REASONS
    else:
        reasons = SPREAD_REJECT_REASONS
    return (*reasons, "clearance") if safety_margin > 0 else reasons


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
    safety_margin : float, optional
        The safety margin (``plan --clearance``), m, default 0 (none: the checks of before
        it): see the module docstring.  Rejections by it are ``"clearance"``.
    """

    def __init__(
        self,
        obj: ObjectModel,
        hand,
        table: Table | None = None,
        clearance: float | None = None,
        safety_margin: float = 0.0,
    ):
        import fcl

        self._fcl = fcl
        self.obj = obj
        self.hand = hand
        self.table = table
        #: the object's FCL model (BVH of its mesh, COM frame)
        self.object = object_bvh(obj)
        self.clearance = CLEARANCE_FRACTION * obj.size if clearance is None else float(clearance)
        #: the safety margin, m (0: none)
        self.safety_margin = check_safety_margin(safety_margin, "safety margin")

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
        if self.safety_margin > 0 and self._spread_within_margin(segments):
            return "clearance"
        return None

    def _spread_within_margin(self, segments: np.ndarray) -> bool:
        """Whether free fingertips (tip centres and body ends ``segments``, shape (N, 2, 3))
        come within the safety margin: any tip or body of the table, or any body behind its
        tip of the object (the real bodies, not shrunk)."""
        h, m = self.hand, self.safety_margin
        has_body = h.body_length > 0 and h.body_radius > 0
        if self.table is not None:
            tips = self.table.heights(segments[:, 0])
            low = float(tips.min()) - h.tip_radius
            if has_body:
                ends = np.minimum(tips, self.table.heights(segments[:, 1]))
                low = min(low, float(ends.min()) - h.body_radius)
            if low < m:
                return True
        behind = h.body_length - h.tip_radius  # the body from the tip sphere's back
        if not has_body or behind <= 0:
            return False
        fcl = self._fcl
        for centre, end in segments:
            axis = (centre - end) / h.body_length  # from the body's end towards the tip
            start = centre - h.tip_radius * axis
            body = fcl.CollisionObject(
                fcl.Capsule(h.body_radius + m, behind),
                fcl.Transform(rotation_z_to(axis), 0.5 * (start + end)),
            )
            if self._hit(body, self.object):
                return True
        return False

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
        backs = np.linspace(0.0, g.pregrasp, count + 1)
        for back in backs:
            boxes = self.gripper_boxes(cand, g.stroke, back)
            if self._boxes_below_table(boxes):
                return "below_table"
            if any(self._hit(b, self.object) for b, _ in boxes):
                return "approach_blocked"
        if self.safety_margin > 0 and self._gripper_within_margin(cand, backs):
            return "clearance"
        return None

    def grown_gripper_boxes(self, cand: Candidate, width: float, back: float = 0.0) -> list:
        """The gripper's bodies grown by the safety margin, FCL objects: the palm by the
        margin on every side, each finger on every side but its inner (pad) face, at opening
        ``width``, backed off ``back`` (m) along the approach."""
        fcl = self._fcl
        m = self.safety_margin
        pose = cand.pose
        assert pose is not None  # a gripper's candidates have their pose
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

    def _gripper_within_margin(self, cand: Candidate, backs: np.ndarray) -> bool:
        """Whether the gripper comes within the safety margin: any part (the pads too) of the
        table closed at the grasp, open there or open at the pre-grasp; the palm or a finger
        (but for its pad face) of the object closed at the grasp or open at any of the
        approach's steps ``backs`` (m behind the grasp)."""
        g, m = self.hand, self.safety_margin
        width = _opening(cand)
        pose = cand.pose
        assert pose is not None  # a gripper's candidates have their pose
        if self.table is not None:
            for w, back in ((width, 0.0), (g.stroke, 0.0), (g.stroke, g.pregrasp)):
                if gripper_lowest(g, pose, w, self.table, back, pads=True) < m:
                    return True
        if any(self._hit(b, self.object) for b in self.grown_gripper_boxes(cand, width)):
            return True
        for back in backs:
            grown = self.grown_gripper_boxes(cand, g.stroke, back)
            if any(self._hit(b, self.object) for b in grown):
                return True
        return False


def gripper_lowest(
    gripper: GripperModel,
    pose: np.ndarray,
    width: float,
    table: Table,
    back: float = 0.0,
    pads: bool = False,
) -> float:
    """Height of the gripper's lowest point above the table, m: its palm and fingers (and,
    with ``pads``, its pads) at opening ``width``, at ``pose`` (4x4, COM frame) backed off
    ``back`` (m) along the approach."""
    rot, tcp = pose[:3, :3], pose[:3, 3] - back * pose[:3, 2]
    parts = gripper.boxes(width) + (gripper.pad_boxes(width) if pads else [])
    corners = [box_corners(rot, tcp + rot @ c, size) for _, c, size in parts]
    return float(table.heights(np.vstack(corners)).min())
