"""Candidate placements of free fingertips on an object, and the surface sampling every
hand's sampler uses.

Surface points are drawn area-weighted (3D: triangles; planar: boundary edges, length-weighted)
with the face (edge) normal pointing into the object.  ``N`` spread fingers take ``N`` points
at least a quarter of the object's size apart, each pushing along the inward normal.  The
parallel-jaw gripper's grasps are in :mod:`cagegrasp.planner.gripper_grasps`.  All randomness
comes from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.objects.rays import ray_caster

__all__ = [
    "Candidate",
    "edge_midpoints",
    "exit_point",
    "given_points_stream",
    "spread_stream",
    "surface_points",
]


@dataclass(frozen=True, eq=False)
class Candidate:
    """One placement of a hand's fingers on the object (COM frame, m).

    Attributes
    ----------
    positions : ndarray, shape (N, d)
        Per finger the point its tip (or its pad, first) touches.
    normals : ndarray, shape (N, d)
        Inward unit normals there.
    joints : ndarray, shape (N, d)
        Per finger the unit direction its prismatic joint pushes.
    pads : tuple of ndarray (K_i, d), optional
        Per finger all its point contacts (a pad's patch); default: the one at ``positions``.
    pad_normals : tuple of ndarray (K_i, d), optional
        Their inward normals; default: the finger's normal for each.
    pose : ndarray, shape (4, 4), optional
        The gripper frame in the COM frame (gripper hands), see
        :mod:`cagegrasp.objects.gripper`.
    width : float, optional
        The gripper's opening at the grasp, m.
    patches : tuple of PatchQuality, optional
        Per pad, how it touches (gripper hands).
    """

    positions: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    pads: tuple[np.ndarray, ...] | None = None
    pad_normals: tuple[np.ndarray, ...] | None = None
    pose: np.ndarray | None = None
    width: float | None = None
    patches: tuple | None = None

    def finger_contacts(self, k: int) -> np.ndarray:
        """Contact positions of finger ``k``, shape (K, d)."""
        if self.pads is None:
            return self.positions[k : k + 1]
        return self.pads[k]

    def finger_normals(self, k: int) -> np.ndarray:
        """Inward normals of finger ``k``'s contacts, shape (K, d)."""
        if self.pad_normals is not None:
            return self.pad_normals[k]
        return np.repeat(self.normals[k : k + 1], len(self.finger_contacts(k)), axis=0)


def surface_points(obj: ObjectModel, count: int, rng: np.random.Generator):
    """``count`` surface points and inward normals, shapes (count, d)."""
    if obj.dimension == 2:
        return _boundary_points(obj.polygon, count, rng)
    import trimesh

    weights = None
    if obj.contact_faces is not None:  # only where the real object has a surface
        weights = obj.mesh.area_faces * obj.contact_faces
    pts, face = trimesh.sample.sample_surface(obj.mesh, count, face_weight=weights, seed=rng)
    return np.asarray(pts), -np.asarray(obj.mesh.face_normals[face])


def _edges(poly: np.ndarray):
    a = poly
    b = np.roll(poly, -1, axis=0)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    ccw = np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]) > 0
    inward = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    if not ccw:
        inward = -inward
    return a, d, length, inward


def _boundary_points(poly, count, rng):
    a, d, length, inward = _edges(poly)
    edge = rng.choice(len(a), size=count, p=length / length.sum())
    t = rng.uniform(0.05, 0.95, size=count)
    return a[edge] + t[:, None] * d[edge], inward[edge]


def edge_midpoints(obj: ObjectModel):
    """Midpoints of a planar object's edges with their inward normals, shapes (E, 2)."""
    assert obj.polygon is not None, "a planar object"
    a, d, _, inward = _edges(obj.polygon)
    return a + 0.5 * d, inward


def exit_point(obj: ObjectModel, p: np.ndarray, n: np.ndarray):
    """Where the ray from ``p`` along the inward normal ``n`` leaves the object, with the
    inward normal there; ``None`` if it does not."""
    eps = 1e-6 * obj.size
    if obj.dimension == 2:
        assert obj.polygon is not None  # a planar object has its outline
        a, d, _, inward = _edges(obj.polygon)
        best = None
        for i in range(len(a)):
            mat = np.column_stack([n, -d[i]])
            if abs(np.linalg.det(mat)) < 1e-14:
                continue
            s, u = np.linalg.solve(mat, a[i] - p)
            if s > eps and -1e-12 <= u <= 1 + 1e-12 and (best is None or s < best[0]):
                best = (s, i)
        if best is None:
            return None
        s, i = best
        return p + s * n, inward[i]
    dist, tri = _ray_hits(obj.mesh, p + eps * n, n)
    if tri < 0:
        return None
    return p + (dist + eps) * n, -obj.mesh.face_normals[tri]


def _ray_hits(mesh, origin: np.ndarray, direction: np.ndarray) -> tuple[float, int]:
    """Nearest triangle of ``mesh`` hit by a ray: ``(distance, face)``, ``(inf, -1)``."""
    return ray_caster(mesh).hit(origin, direction)


def given_points_stream(fingers: int, points: tuple[np.ndarray, np.ndarray]) -> Iterator[Candidate]:
    """Every combination of ``fingers`` of the given points (in order), each finger pushing
    along its point's inward normal: a finite stream.

    Parameters
    ----------
    points : (positions, normals)
        Shapes (P, d), COM frame (e.g. :func:`edge_midpoints`).
    """
    pos, nor = (np.asarray(x, dtype=float) for x in points)
    for combo in itertools.combinations(range(len(pos)), fingers):
        idx = list(combo)
        yield Candidate(pos[idx], nor[idx], nor[idx])


#: Surface points drawn at once by the spread sampler.
SPREAD_BATCH = 256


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
