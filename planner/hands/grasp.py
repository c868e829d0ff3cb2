"""The grasp the measure evaluates for a placement of any hand kind."""

from __future__ import annotations

import numpy as np

from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.hands.table import hand_kind
from cagegrasp.planner.sampler import Candidate
from cagegrasp.quality import Grasp

__all__ = ["grasp_of_candidate"]


def grasp_of_candidate(obj: ObjectModel, hand, cand: Candidate, friction: float, gravity) -> Grasp:
    """The grasp the measure evaluates for a placement: each finger a prismatic joint along
    its axis with the hand's force limit and its point contacts (a pad's patch: several, each
    with the surface normal there), the object's weight as the known wrench.  A URDF hand's
    fingers have their joints: each contact's closing Jacobian (pinocchio, at the contact on
    its link) and a force limit per joint (eq. 2-3): the hand kind's
    :meth:`~cagegrasp.planner.hands.HandKind.fingers`.  Of ``obj`` only ``dimension``,
    ``mass`` (kg) and ``inertia`` (kg m^2, about the COM) are read."""
    fingers = hand_kind(hand).fingers(cand)
    g = np.asarray(gravity, dtype=float)
    torque = np.zeros(1 if obj.dimension == 2 else 3)
    wrench = np.concatenate([obj.mass * g, torque])
    return Grasp(fingers, obj.mass, obj.inertia, wrench, friction)
