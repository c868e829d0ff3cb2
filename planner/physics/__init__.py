"""Physics in MuJoCo (the ``physics`` extra): the check of the measure (each direction's
break-away wrench in simulation beside ``z_i``, ``validate``) and the simulated execution of
gripper and URDF-hand grasps (``simulate``).  MuJoCo is imported only when a simulation runs."""

from cagegrasp.planner.physics.breakaway import PROTOCOL, DirectionCheck, PhysicsCheck, check_grasp
from cagegrasp.planner.physics.gripper_scene import SCENE, GripperTask, task_from_document
from cagegrasp.planner.physics.hand_scene import HAND_SCENE, HandTask, hand_task_from_document
from cagegrasp.planner.physics.model import REFERENCE, SETTINGS, GraspModel, build_model
from cagegrasp.planner.physics.simulate import (
    LIFT,
    SimulationOutcome,
    simulate_document,
    simulate_task,
)
from cagegrasp.planner.physics.statics import classify_contacts, coulomb_statics

__all__ = [
    "HAND_SCENE",
    "LIFT",
    "PROTOCOL",
    "REFERENCE",
    "SCENE",
    "SETTINGS",
    "DirectionCheck",
    "GraspModel",
    "GripperTask",
    "HandTask",
    "PhysicsCheck",
    "SimulationOutcome",
    "build_model",
    "check_grasp",
    "classify_contacts",
    "coulomb_statics",
    "hand_task_from_document",
    "simulate_document",
    "simulate_task",
    "task_from_document",
]
