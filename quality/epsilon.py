"""The Ferrari-Canny epsilon quality, reported beside the robustness measure for comparison.

L1 grasp wrench space: the convex hull of the wrenches of every friction-pyramid edge (unit
force) of every contact; torques are divided by a stated length ``rho`` (m) so that the
wrench space is homogeneous.  ``epsilon`` is the radius of the largest ball about the origin
inside the hull (0 when the origin is not strictly inside: no force closure).  It ignores
gravity, joint limits and the displacement modes; unlike the robustness measure it only says
how well the contact forces can span wrench space.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.mechanics import friction_edges, wrench_of_forces

__all__ = ["ferrari_canny_epsilon"]


def ferrari_canny_epsilon(grasp: Grasp, rho: float) -> float:
    """Ferrari-Canny epsilon (L1) of a grasp.

    Parameters
    ----------
    grasp : Grasp
        Contacts, normals and friction (mass, joints and known wrench are not used).
    rho : float
        Length dividing the torques, m (e.g. the object's largest distance from its COM).

    Returns
    -------
    float
        Dimensionless (a unit contact force scale); 0 without force closure.
    """
    from scipy.spatial import ConvexHull, QhullError

    edges = friction_edges(grasp.n, grasp.t, grasp.friction, grasp.cone_edges)
    w = wrench_of_forces(grasp.p, edges).reshape(-1, grasp.wrench_dimension)
    d = grasp.dimension
    w[:, d:] = w[:, d:] / rho
    nw = w.shape[1]
    if w.shape[0] <= nw or np.linalg.matrix_rank(w - w.mean(axis=0)) < nw:
        return 0.0
    try:
        hull = ConvexHull(np.vstack([w, np.zeros((1, nw))]))
    except QhullError:
        return 0.0
    # facets: normal . x + offset <= 0 inside, unit normals; origin depth = -offset
    depth = -hull.equations[:, -1]
    eps = float(depth.min())
    return eps if eps > 1e-12 else 0.0
