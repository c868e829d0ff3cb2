"""Free fingertips (:class:`~cagegrasp.objects.hands.HandModel`, ``kind: "spread"``): the
paper's hand of ``N`` prismatic fingers, each a fingertip sphere touching the object at its
contact (centre ``p - tip_radius n``) and a capsule body behind it along the joint axis.

Placements: ``N`` surface points at least a quarter of the object's size apart, each finger
pushing along the inward normal there (or every combination of given points, e.g. the edge
midpoints).  Checks: no tip or body penetrates the object (shrunk by the scene's clearance),
no two fingers collide, nothing below the table; with a safety margin no tip or body within it
of the table, and no body behind its tip (the capsule from the sphere's back; the tip is the
contact) within it of the object.  No executable pose: the document's fingers are the grasp.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.objects.transforms import pose_matrix, rotation_z_to
from cagegrasp.planner.collision import FclScene
from cagegrasp.planner.hands.base import DocumentContacts, HandKind, StreamOptions
from cagegrasp.planner.sampler import Candidate, surface_points
from cagegrasp.quality import Finger

__all__ = [
    "SPREAD_BATCH",
    "SPREAD_REJECT_REASONS",
    "Fingertips",
    "given_points_stream",
    "spread_stream",
]

SPREAD_REJECT_REASONS = ("finger_penetrates_object", "fingers_collide", "below_table")

#: Surface points drawn at once by the spread sampler.
SPREAD_BATCH = 256


def given_points_stream(fingers: int, points: tuple[np.ndarray, np.ndarray]) -> Iterator[Candidate]:
    """Every combination of ``fingers`` of the given points (in order), each finger pushing
    along its point's inward normal: a finite stream.

    Parameters
    ----------
    points : (positions, normals)
        Shapes (P, d), COM frame (e.g. :func:`~cagegrasp.planner.sampler.edge_midpoints`).
    """
    pos, nor = (np.asarray(x, dtype=float) for x in points)
    for combo in itertools.combinations(range(len(pos)), fingers):
        idx = list(combo)
        yield Candidate(pos[idx], nor[idx], nor[idx])


def spread_stream(obj: ObjectModel, fingers: int, rng: np.random.Generator) -> Iterator[Candidate]:
    """Endless placements of ``fingers`` free fingertips at least a quarter of the object's
    size apart, each pushing along the inward normal."""
    min_gap = 0.25 * obj.size
    while True:
        pts, nor = surface_points(obj, SPREAD_BATCH, rng)
        for _ in range(SPREAD_BATCH // fingers):
            idx = rng.choice(SPREAD_BATCH, size=fingers, replace=False)
            p = pts[idx]
            gaps = [
                np.linalg.norm(p[i] - p[j]) for i, j in itertools.combinations(range(fingers), 2)
            ]
            if gaps and min(gaps) < min_gap:
                continue
            yield Candidate(p, nor[idx], nor[idx])


class Fingertips(HandKind):
    """Free fingertips (see the module docstring)."""

    kind = "spread"
    reasons = SPREAD_REJECT_REASONS
    takes_points = True

    def placements(self, obj, rng, options: StreamOptions) -> Iterator[Candidate]:
        if options.points is not None:
            return given_points_stream(self.hand.fingers, options.points)
        return spread_stream(obj, self.hand.fingers, rng)

    def read_candidate(self, g: dict, where: str, contacts: DocumentContacts) -> Candidate:
        """The contacts, one finger of the spec per finger of the hand, each prismatic.  (A
        fingertips entry has no executable fields: the record refuses a pose, hand-edited.)"""
        contacts.check_count(where, self.hand.fingers)
        return super().read_candidate(g, where, contacts)

    def fingers(self, cand: Candidate) -> list[Finger]:
        return self.prismatic_fingers(cand, self.hand.tau_max)

    # -- bodies ----------------------------------------------------------------------------
    def finger_bodies(self, scene: FclScene, cand: Candidate):
        """FCL objects per finger, (tip sphere, body capsule or None), shrunk by the scene's
        clearance; and the segment ``(tip centre, body end)`` of each, shape (N, 2, 3)."""
        fcl = scene.fcl
        h = self.hand
        shrink = scene.clearance
        pos, nor, joints = cand.positions, cand.normals, cand.joints
        if pos.shape[1] == 2:
            pos, nor, joints = (np.column_stack([x, np.zeros(len(x))]) for x in (pos, nor, joints))
        bodies = []
        segments = []
        for p, n, m in zip(pos, nor, joints, strict=True):
            centre = p - h.tip_radius * n
            tip = fcl.CollisionObject(
                fcl.Sphere(max(h.tip_radius - shrink, 1e-9)), fcl.Transform(centre)
            )
            end = centre - h.body_length * m
            body = None
            if h.body_length > 0 and h.body_radius > 0:
                mid = 0.5 * (centre + end)
                # start the body a clearance behind the tip centre, so it does not touch either
                length = max(h.body_length - shrink, 1e-9)
                body = fcl.CollisionObject(
                    fcl.Capsule(max(h.body_radius - shrink, 1e-9), length),
                    fcl.Transform(rotation_z_to(-m), mid - 0.5 * shrink * m),
                )
            bodies.append((tip, body))
            segments.append((centre, end))
        return bodies, np.array(segments)

    def bodies(self, scene: FclScene, cand: Candidate) -> list:
        pairs, _ = self.finger_bodies(scene, cand)
        return [b for pair in pairs for b in pair if b is not None]

    def reach(self, scene: FclScene, cand: Candidate) -> float:
        _, segments = self.finger_bodies(scene, cand)
        return max(
            float(np.max(np.linalg.norm(segments[:, 0], axis=1))) + self.hand.tip_radius,
            float(np.max(np.linalg.norm(segments[:, 1], axis=1))) + self.hand.body_radius,
        )

    def thinnest(self, scene: FclScene) -> float:
        h = self.hand
        return min(h.tip_radius, h.body_radius or h.tip_radius)

    def meshes(self, cand: Candidate) -> list:
        import trimesh

        hand = self.hand
        out = []
        for p, n, m in zip(cand.positions, cand.normals, cand.joints, strict=True):
            if p.shape == (2,):
                p, n, m = (np.append(x, 0.0) for x in (p, n, m))
            centre = p - hand.tip_radius * n
            tip = trimesh.creation.icosphere(2, max(hand.tip_radius, 1e-4))
            tip.apply_translation(centre)
            out.append(tip)
            if hand.body_length > 0 and hand.body_radius > 0:
                cap = trimesh.creation.capsule(height=hand.body_length, radius=hand.body_radius)
                t = pose_matrix(rotation_z_to(-m), centre - 0.5 * hand.body_length * m)
                cap.apply_transform(t)
                out.append(cap)
        return out

    # -- checks ----------------------------------------------------------------------------
    def check(self, scene: FclScene, cand: Candidate) -> str | None:
        bodies, segments = self.finger_bodies(scene, cand)
        for tip, body in bodies:
            if scene.hit(tip, scene.object) or (body is not None and scene.hit(body, scene.object)):
                return "finger_penetrates_object"
        for i in range(len(bodies)):
            for j in range(i + 1, len(bodies)):
                for a in bodies[i]:
                    for b in bodies[j]:
                        if a is not None and b is not None and scene.hit(a, b):
                            return "fingers_collide"
        if scene.table is not None:
            h, shrink = self.hand, scene.clearance
            low = min(
                float(scene.table.heights(segments[:, 0]).min()) - (h.tip_radius - shrink),
                float(scene.table.heights(segments[:, 1]).min()) - (h.body_radius - shrink),
            )
            if scene.below_table(low):
                return "below_table"
        if scene.safety_margin > 0 and self._within_margin(scene, segments):
            return "clearance"
        return None

    def _within_margin(self, scene: FclScene, segments: np.ndarray) -> bool:
        """Whether the fingertips (tip centres and body ends ``segments``, shape (N, 2, 3))
        come within the safety margin: any tip or body of the table, or any body behind its
        tip of the object (the real bodies, not shrunk)."""
        h, m = self.hand, scene.safety_margin
        has_body = h.body_length > 0 and h.body_radius > 0
        if scene.table is not None:
            tips = scene.table.heights(segments[:, 0])
            low = float(tips.min()) - h.tip_radius
            if has_body:
                ends = np.minimum(tips, scene.table.heights(segments[:, 1]))
                low = min(low, float(ends.min()) - h.body_radius)
            if low < m:
                return True
        behind = h.body_length - h.tip_radius  # the body from the tip sphere's back
        if not has_body or behind <= 0:
            return False
        fcl = scene.fcl
        for centre, end in segments:
            axis = (centre - end) / h.body_length  # from the body's end towards the tip
            start = centre - h.tip_radius * axis
            body = fcl.CollisionObject(
                fcl.Capsule(h.body_radius + m, behind),
                fcl.Transform(rotation_z_to(axis), 0.5 * (start + end)),
            )
            if scene.hit(body, scene.object):
                return True
        return False

    # -- diagnosis and the command line ------------------------------------------------------
    def carry(self, friction: float) -> tuple[float, str] | None:
        tau = self.hand.tau_max
        if tau is None:
            return None
        return self.hand.fingers * tau, f"{self.hand.fingers} fingers x {tau:g} N"

    def with_options(self, tau_max, fingertip: dict, gripper: dict):
        self.refuse_given(gripper, f"the gripper, not to the hand {self.hand.name!r}")
        return self.hand.with_overrides(tau_max=tau_max, **fingertip)
