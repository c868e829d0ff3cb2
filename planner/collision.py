"""Collision checks of finger placements with FCL (python-fcl).

Each finger is a fingertip sphere touching the object at its contact (centre
``p - tip_radius n`` for the inward normal ``n``) and a capsule body behind it along the joint
axis.  Touching at the contact is the point of a grasp, so the bodies are shrunk by a stated
clearance (:data:`CLEARANCE_FRACTION` of the object's size) before testing: what still
collides penetrates the object away from the contact.  Planar objects are tested as their
prism with the fingers in the plane ``z = 0``.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.objects.hands import HandModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.sampler import Candidate

__all__ = ["CLEARANCE_FRACTION", "REJECT_REASONS", "CollisionChecker"]

#: Shrink of finger bodies, as a fraction of the object's size, so that the intended contact
#: does not count as a collision (1e-3: 0.1 mm on a 10 cm object).
CLEARANCE_FRACTION = 1e-3

REJECT_REASONS = (
    "finger_penetrates_object",
    "fingers_collide",
    "below_support_plane",
)


def _rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis)
    c = float(z @ axis)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


class CollisionChecker:
    """FCL models of one object (a BVH of its mesh) and the checks of a hand's placements.

    Parameters
    ----------
    obj : ObjectModel
    hand : HandModel
    support_plane : float, optional
        Height ``z`` (m, in the object's COM frame) of a horizontal support plane: no finger
        body may reach below it.
    clearance : float, optional
        Shrink of the finger bodies, m; default :data:`CLEARANCE_FRACTION` of the object's size.
    """

    def __init__(
        self,
        obj: ObjectModel,
        hand: HandModel,
        support_plane: float | None = None,
        clearance: float | None = None,
    ):
        import fcl

        self._fcl = fcl
        self.obj = obj
        self.hand = hand
        self.support_plane = support_plane
        mesh = obj.mesh
        bvh = fcl.BVHModel()
        bvh.beginModel(len(mesh.vertices), len(mesh.faces))
        bvh.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=int))
        bvh.endModel()
        #: the object's FCL model (BVH of its mesh, COM frame)
        self.object = fcl.CollisionObject(bvh, fcl.Transform())
        self.clearance = CLEARANCE_FRACTION * obj.size if clearance is None else float(clearance)

    def finger_bodies(self, cand: Candidate):
        """FCL objects per finger: (tip sphere, body capsule or None), shrunk by the clearance;
        and the segment ``(tip centre, body end)`` of each finger, shape (N, 2, 3)."""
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
                    fcl.Transform(_rotation_z_to(-m), mid - 0.5 * self.clearance * m),
                )
            bodies.append((tip, body))
            segments.append((centre, end))
        return bodies, np.array(segments)

    def _hit(self, a, b) -> bool:
        req = self._fcl.CollisionRequest()
        res = self._fcl.CollisionResult()
        return self._fcl.collide(a, b, req, res) > 0

    def check(self, cand: Candidate) -> str | None:
        """``None`` if the placement is collision-free, else the reason (see REJECT_REASONS)."""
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
        if self.support_plane is not None:
            low = np.minimum(
                segments[:, 0, 2] - self.hand.tip_radius,
                segments[:, 1, 2] - self.hand.body_radius,
            )
            if float(low.min()) < self.support_plane:
                return "below_support_plane"
        return None
