"""The physics check of the measure (MuJoCo, the ``physics`` extra): each direction's
break-away wrench in simulation beside ``z_i``.  MuJoCo is imported only when a check runs."""

from cagegrasp.planner.physics.breakaway import PROTOCOL, DirectionCheck, PhysicsCheck, check_grasp
from cagegrasp.planner.physics.model import REFERENCE, SETTINGS, GraspModel, build_model
from cagegrasp.planner.physics.statics import classify_contacts, coulomb_statics

__all__ = [
    "PROTOCOL",
    "REFERENCE",
    "SETTINGS",
    "DirectionCheck",
    "GraspModel",
    "PhysicsCheck",
    "build_model",
    "check_grasp",
    "classify_contacts",
    "coulomb_statics",
]
