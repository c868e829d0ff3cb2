"""What every hand kind's sampler shares: the placement types (:class:`Candidate`, a
placement of the fingers; :class:`Closure`, a drawn placement that gave none, and why) and
the surface sampling.

Surface points are drawn area-weighted (3D: triangles; planar: boundary edges, length-weighted)
with the face (edge) normal pointing into the object.  Each hand kind's candidate stream is in
its module of :mod:`cagegrasp.planner.hands`.  All randomness comes from the
``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from cagegrasp.objects.meshes import ObjectModel

__all__ = [
    "PATCH_POINTS",
    "SURFACE_BATCH",
    "Candidate",
    "Closure",
    "diagonal_extremes",
    "edge_midpoints",
    "exit_point",
    "surface_draws",
    "surface_points",
]

#: Surface points drawn at once by the samplers of :func:`surface_draws`.
SURFACE_BATCH = 64

#: Contacts a patch (a gripper pad's, a URDF link's) keeps at most: its extreme points along
#: four diagonals (:func:`diagonal_extremes`).  More points describe the patch no better for
#: the measure (its force set depends on the hull) and cost LP columns.
PATCH_POINTS = 4


@dataclass(frozen=True, eq=False)
class Candidate:
    """One placement of a hand's fingers on the object (COM frame, m): free fingertips' as it
    is; each other hand kind's a subclass with what it adds (the gripper's
    :class:`~cagegrasp.planner.hands.gripper_closing.GripperCandidate`, a URDF hand's
    :class:`~cagegrasp.planner.hands.urdf_closing.HandCandidate`).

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
    """

    positions: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    pads: tuple[np.ndarray, ...] | None = None
    pad_normals: tuple[np.ndarray, ...] | None = None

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


@dataclass(frozen=True)
class Closure:
    """A closing that did not give a grasp: why.

    Attributes
    ----------
    reason : str
        A rejection reason (:meth:`~cagegrasp.planner.hands.HandKind.reject_reasons`), or
        ``"failed"`` when closing raised (``error`` says what: one line of
        :func:`~cagegrasp.errors.one_line_error`).
    error : str or None
    """

    reason: str
    error: str | None = None

    @classmethod
    def failure(cls, exc: BaseException) -> Closure:
        """The closing of one candidate raised ``exc``: a failed candidate, not a lost plan."""
        from cagegrasp.errors import one_line_error

        return cls("failed", one_line_error(exc))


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
    """Midpoints of a planar object's edges with their inward normals, shapes (E, 2).

    Raises
    ------
    InputError
        A 3D object (``--midpoints`` is for polygons).
    """
    if obj.dimension != 2 or obj.polygon is None:
        from cagegrasp.errors import InputError

        raise InputError("--midpoints applies to planar objects only")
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
    dist, tri = obj.ray_caster.hit(p + eps * n, n)
    if tri < 0:
        return None
    return p + (dist + eps) * n, -obj.mesh.face_normals[tri]


def surface_draws(obj: ObjectModel, rng: np.random.Generator) -> Iterator[tuple]:
    """Endless ``(point, inward normal, angle)``: surface points (:func:`surface_points`)
    drawn :data:`SURFACE_BATCH` at a time, each with a uniform angle in ``[0, 2 pi)`` (the
    first roll about it); per batch the points are drawn first, then the angles."""
    while True:
        pts, nor = surface_points(obj, SURFACE_BATCH, rng)
        offsets = rng.uniform(0.0, 2 * math.pi, size=SURFACE_BATCH)
        yield from zip(pts, nor, offsets, strict=True)


def diagonal_extremes(uv: np.ndarray) -> list[int]:
    """Indices of the extreme points of a planar set along the four diagonals ``(1, 1), (1,
    -1), (-1, -1), (-1, 1)``, in that order, each once (a rectangle's corners: at most
    :data:`PATCH_POINTS`).

    Parameters
    ----------
    uv : ndarray, shape (n, 2)
        The points in a frame of the plane (e.g. a pad's axes), n >= 1.
    """
    keep: list[int] = []
    for du, dv in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
        k = int(np.argmax(du * uv[:, 0] + dv * uv[:, 1]))
        if k not in keep:
            keep.append(k)
    return keep
