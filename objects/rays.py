"""The nearest triangle along one ray (Moller-Trumbore over every face, vectorised)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ray_hit"]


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
    e1 = triangles[:, 1] - triangles[:, 0]
    e2 = triangles[:, 2] - triangles[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - triangles[:, 0]
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= -1e-12) & (v >= -1e-12) & (u + v <= 1 + 1e-12) & (t > 0)
    if not hit.any():
        return math.inf, -1
    k = int(np.argmin(np.where(hit, t, np.inf)))
    return float(t[k]), k
