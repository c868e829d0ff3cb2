"""The hand kinds: one interface (:class:`HandKind`), one module per kind (free fingertips,
the parallel gripper, URDF hands), and the table that picks the implementation of a hand
model (:func:`hand_kind`)."""

from cagegrasp.planner.hands.base import DocumentContacts, HandKind, StreamOptions
from cagegrasp.planner.hands.checker import CollisionChecker
from cagegrasp.planner.hands.fingertips import Fingertips
from cagegrasp.planner.hands.gripper import ParallelGripper
from cagegrasp.planner.hands.table import HAND_KINDS, hand_kind
from cagegrasp.planner.hands.urdf import UrdfHand

__all__ = [
    "HAND_KINDS",
    "CollisionChecker",
    "DocumentContacts",
    "Fingertips",
    "HandKind",
    "ParallelGripper",
    "StreamOptions",
    "UrdfHand",
    "hand_kind",
]
