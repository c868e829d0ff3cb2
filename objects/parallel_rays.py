"""Where lines parallel to one direction cross a triangle mesh (pure numpy).

A gripper's pads close along one axis: every point of a pad travels along the same line
direction.  Projecting the mesh's triangles once onto the plane across that direction turns
each ray cast into a 2D point-in-triangle test on the few triangles under the pad.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ContactSurface", "ProjectedMesh", "contact_surface"]

#: Barycentric slack of the point-in-triangle test: a line through an edge or a vertex counts
#: for the triangles that share it (the first hit is a minimum, so a double count is harmless).
BARY_EPS = 1e-12


class ProjectedMesh:
    """A mesh's triangles seen along ``direction``, restricted to a window.

    Parameters
    ----------
    triangles : ndarray, shape (F, 3, 3)
        Vertices, m.
    normals : ndarray, shape (F, 3)
        Outward unit face normals.
    direction : ndarray, shape (3,)
        Unit direction of the lines.
    u, v : ndarray, shape (3,)
        Unit axes across it (``u``, ``v``, ``direction`` orthonormal).
    window : (u_min, u_max, v_min, v_max)
        Only lines through this rectangle will be asked for; other triangles are dropped.
    """

    def __init__(self, triangles, normals, direction, u, v, window, corners=None):
        basis = np.stack([u, v, direction], axis=1)  # (3, 3): columns u, v, d
        proj = triangles @ basis  # (F, 3, 3): (u, v, depth) per vertex
        lo = proj[:, :, :2].min(axis=1)
        hi = proj[:, :, :2].max(axis=1)
        u0, u1, v0, v1 = window
        keep = (hi[:, 0] >= u0) & (lo[:, 0] <= u1) & (hi[:, 1] >= v0) & (lo[:, 1] <= v1)
        self.proj = proj[keep]
        self.normal_along = normals[keep] @ direction  # outward normal . direction
        self.normals = normals[keep]
        self.corners = None if corners is None else corners[keep]

    def surface_normals(self, points_uv: np.ndarray, index: np.ndarray) -> np.ndarray:
        """Outward normals of the smooth surface where the lines through ``points_uv``
        (shape (K, 2)) cross triangles ``index`` (shape (K,), as :meth:`first_hits` gives
        them): the corner normals (:func:`~cagegrasp.objects.normals.corner_normals`)
        interpolated at the crossing.  Needs ``corners``."""
        from cagegrasp.objects.normals import interpolate_normals

        p = self.proj[index]  # (K, 3, 3)
        a = p[:, 0, :2]
        e1 = p[:, 1, :2] - a
        e2 = p[:, 2, :2] - a
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        det = np.where(np.abs(det) > 1e-300, det, 1.0)
        w = points_uv - a
        b1 = (w[:, 0] * e2[:, 1] - w[:, 1] * e2[:, 0]) / det
        b2 = (e1[:, 0] * w[:, 1] - e1[:, 1] * w[:, 0]) / det
        bary = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
        return interpolate_normals(self.corners[index], bary, self.normals[index])

    def crossings(self, points_uv: np.ndarray):
        """Depths (along ``direction``) where the lines through ``points_uv`` (shape (R, 2))
        cross the triangles: ``depth`` shape (R, F'), ``nan`` where a line misses."""
        p = self.proj
        if len(p) == 0:
            return np.full((len(points_uv), 0), np.nan)
        a = p[:, 0, :2]
        e1 = p[:, 1, :2] - a
        e2 = p[:, 2, :2] - a
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]  # (F',)
        ok = np.abs(det) > 1e-300  # a triangle seen edge-on is crossed by no line
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        w = points_uv[:, None, :] - a[None]  # (R, F', 2)
        b1 = (w[..., 0] * e2[:, 1] - w[..., 1] * e2[:, 0]) * inv
        b2 = (e1[:, 0] * w[..., 1] - e1[:, 1] * w[..., 0]) * inv
        b0 = 1.0 - b1 - b2
        inside = ok & (b0 >= -BARY_EPS) & (b1 >= -BARY_EPS) & (b2 >= -BARY_EPS)
        depth = b0 * p[:, 0, 2] + b1 * p[:, 1, 2] + b2 * p[:, 2, 2]
        return np.where(inside, depth, np.nan)

    def first_hits(self, points_uv: np.ndarray, start, sign: float):
        """The first crossing of rays starting at depth ``start`` (a float, or one per ray:
        shape (R,)) and going along ``sign * direction``.

        Returns
        -------
        travel : ndarray, shape (R,)
            Distance to the first crossing, m (``inf``: none).
        index : ndarray of int, shape (R,)
            The crossed triangle (among the kept ones), -1 where none.
        entering : ndarray of bool, shape (R,)
            Whether the ray enters the object there (it started outside).
        """
        depth = self.crossings(points_uv)
        if np.ndim(start):
            start = np.reshape(np.asarray(start, dtype=float), -1)
            if len(start) != len(points_uv):
                raise ValueError(f"{len(start)} starts for {len(points_uv)} rays")
            start = start[:, None]
        travel = sign * (depth - start)
        travel = np.where(np.isnan(travel) | (travel <= 0), np.inf, travel)
        if travel.shape[1] == 0:
            r = len(points_uv)
            return np.full(r, np.inf), np.full(r, -1), np.zeros(r, dtype=bool)
        idx = np.argmin(travel, axis=1)
        t = travel[np.arange(len(points_uv)), idx]
        hit = np.isfinite(t)
        entering = hit & (sign * self.normal_along[idx] < 0)
        return t, np.where(hit, idx, -1), entering


class ContactSurface:
    """The triangles a pad may touch, with what a window test needs, kept per object.

    Parameters
    ----------
    triangles : ndarray, shape (F, 3, 3)
        Vertices, m.
    normals : ndarray, shape (F, 3)
        Outward unit face normals.
    """

    def __init__(self, triangles: np.ndarray, normals: np.ndarray, corner_source=None):
        self.triangles = np.ascontiguousarray(triangles)
        self.normals = np.ascontiguousarray(normals)
        self._corner_source = corner_source  # () -> (F, 3, 3) corner normals, on first use
        self._corners: np.ndarray | None = None
        self.centroids = self.triangles.mean(axis=1)  # (F, 3)
        # distance from the centroid to the farthest vertex, m: a projection onto a unit
        # axis moves a vertex from its centroid's projection by at most this
        self.radii = np.linalg.norm(self.triangles - self.centroids[:, None], axis=2).max(axis=1)

    @property
    def corners(self) -> np.ndarray:
        """The smooth surface's corner normals of these triangles, shape (F, 3, 3)
        (:func:`~cagegrasp.objects.normals.corner_normals` of the whole mesh, so that the
        faces beyond the contact faces count as neighbours), computed on first use."""
        if self._corners is None:
            if self._corner_source is None:
                raise ValueError("this contact surface was made without its mesh's corners")
            self._corners = np.asarray(self._corner_source(), dtype=float)
        return self._corners

    def projected(self, direction, u, v, window, smooth: bool = False) -> ProjectedMesh:
        """:class:`ProjectedMesh` of these triangles: the same triangles in the same order
        as from all of them, after a cheap test that drops, from the centroids' projections
        alone, triangles that lie wholly outside the window (a conservative test: the exact
        one follows).  ``smooth``: with the corner normals (for
        :meth:`ProjectedMesh.surface_normals`)."""
        u0, u1, v0, v1 = window
        cu = self.centroids @ u
        cv = self.centroids @ v
        r = self.radii
        near = np.flatnonzero((cu + r >= u0) & (cu - r <= u1) & (cv + r >= v0) & (cv - r <= v1))
        corners = self.corners[near] if smooth else None
        return ProjectedMesh(
            self.triangles[near], self.normals[near], direction, u, v, window, corners
        )


def contact_surface(mesh, contact_faces: np.ndarray | None = None) -> ContactSurface:
    """The :class:`ContactSurface` of a mesh (its ``contact_faces`` only when given: the
    faces pads may touch).  An object keeps its own
    (:attr:`~cagegrasp.objects.meshes.ObjectModel.contact_surface`)."""
    tris, normals = mesh.triangles, mesh.face_normals
    # the corner normals' source keeps the arrays it needs, not the mesh
    verts, all_faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    all_normals = np.asarray(normals)

    def corners():
        from cagegrasp.objects.normals import corner_normals

        out = corner_normals(verts, all_faces, all_normals)
        return out if contact_faces is None else out[contact_faces]

    if contact_faces is not None:  # pads touch the real surface only
        tris, normals = tris[contact_faces], normals[contact_faces]
    return ContactSurface(tris, normals, corners)
