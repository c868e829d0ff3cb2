"""The collision checks of one hand's placements on one object: a
:class:`~cagegrasp.planner.collision.FclScene` and the hand's kind."""

from __future__ import annotations

from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.collision import FclScene
from cagegrasp.planner.hands.table import hand_kind
from cagegrasp.planner.sampler import Candidate
from cagegrasp.planner.scene import Table

__all__ = ["CollisionChecker"]


class CollisionChecker:
    """FCL models of one object (a BVH of its mesh) and the checks of a hand's placements
    (each hand kind's, :mod:`cagegrasp.planner.hands`).

    Parameters
    ----------
    obj : ObjectModel
    hand : HandModel, GripperModel or UrdfHandModel
    table : Table, optional
    clearance : float, optional
        Shrink of the hand's bodies, m; default
        :data:`~cagegrasp.planner.collision.CLEARANCE_FRACTION` of the object's size.
    safety_margin : float, optional
        The safety margin (``plan --clearance``), m, default 0 (none: the checks of before
        it; :mod:`cagegrasp.planner.collision`).  Rejections by it are ``"clearance"``.
    """

    def __init__(
        self,
        obj: ObjectModel,
        hand,
        table: Table | None = None,
        clearance: float | None = None,
        safety_margin: float = 0.0,
    ):
        self.obj = obj
        self.hand = hand
        self.table = table
        #: the hand's kind (:func:`~cagegrasp.planner.hands.hand_kind`)
        self.kind = hand_kind(hand)
        #: what the checks share: the object's FCL model, the table, shrink and margin
        self.scene = FclScene(obj, table, clearance, safety_margin)
        self.clearance = self.scene.clearance
        self.safety_margin = self.scene.safety_margin

    def check(self, cand: Candidate) -> str | None:
        """``None`` if the placement is collision-free, else the reason (one of
        ``self.kind.reject_reasons(safety_margin)``)."""
        return self.kind.check(self.scene, cand)

    def bodies(self, cand: Candidate) -> list:
        """The hand's FCL bodies at the grasp (shrunk by the clearance; a URDF hand's mesh
        links as they are)."""
        return self.kind.bodies(self.scene, cand)

    def reach(self, cand: Candidate) -> float:
        """Largest distance of the hand's bodies at the grasp from the COM, m."""
        return self.kind.reach(self.scene, cand)

    def thinnest(self) -> float:
        """The thinnest feature of the hand's bodies, m (the escape search's resolution)."""
        return self.kind.thinnest(self.scene)
