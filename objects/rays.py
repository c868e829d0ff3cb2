"""The nearest triangle along one ray: Moller-Trumbore over every face, vectorised
(:func:`ray_hit`), or over the faces of the boxes the ray crosses (:class:`RayCaster`).

A :class:`RayCaster` sorts a mesh's faces along a Morton curve of their centroids into
clusters of :data:`LEAF_FACES` with their bounding boxes; a ray tests the boxes first (slabs,
all at once) and the faces of the boxes it crosses only.  On an 80,000-face mesh a ray costs
a fraction of a millisecond instead of 12 ms.  The answer is the brute force's, ties
included (the smallest face index among equally near hits).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["LEAF_FACES", "RayCaster", "ray_hit"]


def ray_hit(triangles: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> tuple[float, int]:
    """Distance to, and index of, the nearest triangle hit by a ray.

    Parameters
    ----------
    triangles : ndarray, shape (F, 3, 3)
    origin, direction : ndarray, shape (3,)
        ``direction`` need not be unit: the distance is in its units.

    Returns
    -------
    (t, k)
        ``(inf, -1)`` when the ray misses.
    """
    v0 = triangles[:, 0]
    t = _distances(v0, triangles[:, 1] - v0, triangles[:, 2] - v0, origin, direction)
    k = int(np.argmin(t))
    return (math.inf, -1) if math.isinf(t[k]) else (float(t[k]), k)


def _distances(v0, e1, e2, origin, direction) -> np.ndarray:
    """Moller-Trumbore: the distance along the ray to each triangle ``(v0, v0 + e1, v0 + e2)``
    (shapes (F, 3)), ``inf`` where it misses."""
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= -1e-12) & (v >= -1e-12) & (u + v <= 1 + 1e-12) & (t > 0)
    return np.where(hit, t, np.inf)


#: Faces per cluster of a :class:`RayCaster` (a box test per cluster, then its faces).
LEAF_FACES = 64

#: Below this many faces a :class:`RayCaster` tests every face (the boxes would cost more).
BRUTE_FORCE_FACES = 2048


def _morton(q: np.ndarray) -> np.ndarray:
    """Morton codes of integer grid points (shape (N, 3), 0-1023): interleaved bits."""

    def spread(x):
        x = x.astype(np.uint64) & 0x3FF
        x = (x | (x << 16)) & 0x30000FF
        x = (x | (x << 8)) & 0x300F00F
        x = (x | (x << 4)) & 0x30C30C3
        x = (x | (x << 2)) & 0x9249249
        return x

    return spread(q[:, 0]) | (spread(q[:, 1]) << 1) | (spread(q[:, 2]) << 2)


class RayCaster:
    """The nearest hit of rays on one set of triangles (see the module docstring).

    Parameters
    ----------
    triangles : ndarray, shape (F, 3, 3)
    """

    def __init__(self, triangles: np.ndarray):
        tri = np.asarray(triangles, dtype=float)
        self.faces = len(tri)
        if self.faces >= BRUTE_FORCE_FACES:
            c = tri.mean(axis=1)
            lo, hi = c.min(axis=0), c.max(axis=0)
            q = ((c - lo) / np.maximum(hi - lo, 1e-300) * 1023.0).astype(np.int64)
            order = np.argsort(_morton(q), kind="stable")
        else:
            order = np.arange(self.faces)
        self._index = order  # position in the sorted arrays -> face index
        tri = tri[order]
        self._v0 = tri[:, 0]
        self._e1 = tri[:, 1] - tri[:, 0]
        self._e2 = tri[:, 2] - tri[:, 0]
        starts = np.arange(0, self.faces, LEAF_FACES)
        self._starts = starts
        #: Bounds of each leaf's faces (None: few faces, every one tried)
        self._box_lo: np.ndarray | None
        self._box_hi: np.ndarray | None
        if self.faces >= BRUTE_FORCE_FACES:
            lo_f, hi_f = tri.min(axis=1), tri.max(axis=1)
            self._box_lo = np.minimum.reduceat(lo_f, starts, axis=0)
            self._box_hi = np.maximum.reduceat(hi_f, starts, axis=0)
        else:
            self._box_lo = self._box_hi = None

    def _candidates(self, origin: np.ndarray, direction: np.ndarray) -> np.ndarray | None:
        """Sorted positions of the faces in the boxes the ray crosses (None: all faces)."""
        if self._box_lo is None:
            return None
        lo, hi = self._box_lo - origin, self._box_hi - origin
        t_near = np.zeros(len(lo))
        t_far = np.full(len(lo), np.inf)
        ok = np.ones(len(lo), dtype=bool)
        for axis in range(3):
            d = float(direction[axis])
            if d == 0.0:  # parallel to the slab: inside it or not at all
                ok &= (lo[:, axis] <= 0.0) & (hi[:, axis] >= 0.0)
                continue
            a, b = lo[:, axis] / d, hi[:, axis] / d
            t_near = np.maximum(t_near, np.minimum(a, b))
            t_far = np.minimum(t_far, np.maximum(a, b))
        # a margin for the rounding of the box test: a face on a box's face still counts
        slack = 1e-9 * (1.0 + np.abs(t_far[np.isfinite(t_far)]).max(initial=0.0))
        boxes = np.flatnonzero(ok & (t_far >= t_near - slack))
        if boxes.size == 0:
            return np.zeros(0, dtype=int)
        starts = self._starts[boxes]
        ends = np.minimum(starts + LEAF_FACES, self.faces)
        return np.concatenate([np.arange(a, b) for a, b in zip(starts, ends, strict=True)])

    def hit(self, origin: np.ndarray, direction: np.ndarray) -> tuple[float, int]:
        """Distance to, and index of, the nearest triangle hit (as :func:`ray_hit`)."""
        origin = np.asarray(origin, dtype=float)
        direction = np.asarray(direction, dtype=float)
        sel = self._candidates(origin, direction)
        if sel is None:
            v0, e1, e2, index = self._v0, self._e1, self._e2, self._index
        elif sel.size == 0:
            return math.inf, -1
        else:
            v0, e1, e2, index = self._v0[sel], self._e1[sel], self._e2[sel], self._index[sel]
        t = _distances(v0, e1, e2, origin, direction)
        best = float(t.min())
        if math.isinf(best):
            return math.inf, -1
        k = int(index[t == best].min())  # ties: the smallest face index, as ray_hit
        return best, k
