"""The robustness measure of caging grasps (Makita & Makihara), pure numerics: numpy and HiGHS
(scipy for the epsilon metric), with a compiled core.

>>> from cagegrasp.quality import Contact, Finger, Grasp, robustness
>>> bottom = Finger.prismatic([Contact([0, -1], [0, 1])], joint=[0, 1], tau_max=40)
>>> left = Finger.prismatic([Contact([-1, 0], [1, 0])], joint=[1, 0], tau_max=40)
>>> right = Finger.prismatic([Contact([1, 0], [-1, 0])], joint=[-1, 0], tau_max=40)
>>> g = Grasp([bottom, left, right], mass=1, inertia=2 / 3, known_wrench=[0, -9.8, 0],
...           friction=0.3)
>>> round(robustness(g).min, 2)
24.23

This package imports neither :mod:`cagegrasp.objects` nor :mod:`cagegrasp.planner`: it works on
contacts, not meshes.
"""

from cagegrasp.quality.directions import (
    direction_label,
    paper_directions,
    parse_directions,
    uniform_directions,
)
from cagegrasp.quality.epsilon import ferrari_canny_epsilon
from cagegrasp.quality.forces import ForceModel, force_lp_matrices
from cagegrasp.quality.grasp import Contact, Finger, Grasp, default_tangent, wrench_dimension
from cagegrasp.quality.intervals import covered_up_to
from cagegrasp.quality.kinematics import KinematicModel, feasible_modes, is_feasible_literal
from cagegrasp.quality.mechanics import (
    disturbance_scaling,
    friction_edges,
    point_velocity_matrix,
    wrench_of_forces,
)
from cagegrasp.quality.modes import contact_states, mode_codes, mode_string
from cagegrasp.quality.random_grasps import random_grasp
from cagegrasp.quality.reference import robustness_enumerate
from cagegrasp.quality.results import DirectionResult, RobustnessResult, SolveStats
from cagegrasp.quality.robustness import METHODS, robustness, robustness_batch

__all__ = [
    "METHODS",
    "Contact",
    "DirectionResult",
    "Finger",
    "ForceModel",
    "Grasp",
    "KinematicModel",
    "RobustnessResult",
    "SolveStats",
    "contact_states",
    "covered_up_to",
    "default_tangent",
    "direction_label",
    "disturbance_scaling",
    "feasible_modes",
    "ferrari_canny_epsilon",
    "force_lp_matrices",
    "friction_edges",
    "is_feasible_literal",
    "mode_codes",
    "mode_string",
    "paper_directions",
    "parse_directions",
    "point_velocity_matrix",
    "random_grasp",
    "robustness",
    "robustness_batch",
    "robustness_enumerate",
    "uniform_directions",
    "wrench_dimension",
    "wrench_of_forces",
]
