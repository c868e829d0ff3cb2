"""Convex hulls of bounded size, for estimates that need only the object's outline.

A scanned or finely tessellated mesh has a convex hull of tens of thousands of faces: trimesh's
stable-pose estimate copies the mesh once per hull face (an 80,000-face sphere: 110 s), and
an oriented bounding box tests every hull face (5 s).  Both need the outline only, so they
work on the hull of at most :data:`MAX_HULL_POINTS` of its vertices: the support points, the
extreme vertex along each of that many directions spread evenly on the sphere (deterministic).
The hull of the subset lies inside the true hull and touches it in each of those directions:
its support function is exact there, and between them off by at most about
``circumradius * (1 - cos(angle))`` for the lattice's angular spacing (about 0.6 % of the
radius for 1,000 directions).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_HULL_POINTS", "hull_points", "outline_hull", "sphere_directions"]

#: Hull vertices kept at most (see the module docstring for the error this allows).
MAX_HULL_POINTS = 1000


def hull_points(points: np.ndarray, max_points: int = MAX_HULL_POINTS) -> np.ndarray:
    """The vertices of the convex hull of ``points``, at most ``max_points`` of them.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
    max_points : int

    Returns
    -------
    ndarray, shape (K, 3), K <= max_points
        The hull's vertices (all of them when few enough; else the support points of
        ``max_points`` directions, which may coincide: fewer).
        Points that span no volume are returned as they are (deduplicated).
    """
    from scipy.spatial import ConvexHull, QhullError

    p = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(p) <= 4 * max_points:  # few enough for Qhull to be cheap: the exact hull first
        try:
            p = p[ConvexHull(p).vertices]
        except (QhullError, ValueError):
            return p
        if len(p) <= max_points:
            return p
    # support points: the extreme vertex along each of max_points directions spread evenly
    # on the sphere, in blocks (a (N, block) matrix at a time)
    dirs = sphere_directions(max_points)
    keep = set()
    for start in range(0, max_points, 128):
        keep.update(np.argmax(dirs[start : start + 128] @ p.T, axis=1).tolist())
    return p[sorted(keep)]


def sphere_directions(count: int) -> np.ndarray:
    """``count`` unit vectors spread evenly on the sphere (a Fibonacci lattice), shape
    (count, 3)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def outline_hull(mesh, max_points: int = MAX_HULL_POINTS):
    """The convex hull of a trimesh mesh as a trimesh, from at most ``max_points`` of the
    hull's vertices (:func:`hull_points`)."""
    import trimesh

    return trimesh.Trimesh(vertices=hull_points(mesh.vertices, max_points)).convex_hull
