"""Candidate finger placements on an object.

Surface points are drawn area-weighted (3D: triangles; planar: boundary edges, length-weighted)
with the face (edge) normal pointing into the object.  A parallel gripper's second contact is
found by casting from the first point along its inward normal to where the ray leaves the
object (antipodal pairs); ``N`` spread fingers take ``N`` points at least a quarter of the
object's size apart.  All randomness comes from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from cagegrasp.objects.hands import HandModel
from cagegrasp.objects.meshes import ObjectModel

__all__ = ["Candidate", "candidates", "edge_midpoints", "surface_points"]


@dataclass(frozen=True)
class Candidate:
    """One placement: per finger a contact position, inward unit normal and joint axis.

    Arrays have shape (N, d) in the object's COM frame (m); ``d`` is 2 for planar objects.
    ``pads`` optionally gives, per finger, all its contact positions (shape (K_i, d), sharing
    the finger's normal): a flat jaw pad touching a flat face at several points.
    """

    positions: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    pads: tuple[np.ndarray, ...] | None = None

    def finger_contacts(self, k: int) -> np.ndarray:
        """Contact positions of finger ``k``, shape (K, d)."""
        if self.pads is None:
            return self.positions[k : k + 1]
        return self.pads[k]


def pad_points(obj: ObjectModel, p: np.ndarray, n: np.ndarray, radius: float):
    """Points of a flat pad of ``radius`` (m) pressed on the surface at ``p`` (inward normal
    ``n``): 2 points along the edge (planar) or 4 on a circle (3D), kept only if they all lie
    on the surface with the same normal (a flat patch); else ``None``."""
    d = len(p)
    if d == 2:
        t = np.array([-n[1], n[0]])
        pts = np.array([p + radius * t, p - radius * t])
        a, dd, _, inward = _edges(obj.polygon)
        for q in pts:
            ok = False
            for i in range(len(a)):
                u = float((q - a[i]) @ dd[i]) / float(dd[i] @ dd[i])
                off = q - (a[i] + u * dd[i])
                if 0 <= u <= 1 and np.linalg.norm(off) < 1e-9 * obj.size and inward[i] @ n > 0.999:
                    ok = True
                    break
            if not ok:
                return None
        return pts
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(n)))] = 1.0
    t1 = np.cross(n, axis)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    pts = np.array([p + radius * (c * t1 + s * t2) for c, s in ((1, 0), (0, 1), (-1, 0), (0, -1))])
    h = 1e-3 * obj.size
    for q in pts:
        dist, tri = _ray_hits(obj.mesh, q - h * n, n)
        if tri < 0 or abs(dist - h) > 1e-6 * obj.size:
            return None
        if float(-obj.mesh.face_normals[tri] @ n) < 0.999:
            return None
    return pts


def surface_points(obj: ObjectModel, count: int, rng: np.random.Generator):
    """``count`` surface points and inward normals, shapes (count, d)."""
    if obj.dimension == 2:
        return _boundary_points(obj.polygon, count, rng)
    import trimesh

    pts, face = trimesh.sample.sample_surface(obj.mesh, count, seed=rng)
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
    a, d, _, inward = _edges(obj.polygon)
    return a + 0.5 * d, inward


def _exit_point(obj: ObjectModel, p: np.ndarray, n: np.ndarray):
    """Where the ray from ``p`` along the inward normal ``n`` leaves the object, with the
    inward normal there; ``None`` if it does not."""
    eps = 1e-6 * obj.size
    if obj.dimension == 2:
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
    """Nearest triangle hit by a ray (Moller-Trumbore over every face, vectorised)."""
    tris = mesh.triangles
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    pvec = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = origin - tris[:, 0]
    u = np.einsum("ij,ij->i", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    v = (qvec @ direction) * inv
    t = np.einsum("ij,ij->i", e2, qvec) * inv
    hit = ok & (u >= -1e-12) & (v >= -1e-12) & (u + v <= 1 + 1e-12) & (t > 0)
    if not hit.any():
        return math.inf, -1
    k = int(np.argmin(np.where(hit, t, np.inf)))
    return float(t[k]), k


def candidates(
    obj: ObjectModel,
    hand: HandModel,
    count: int,
    rng: np.random.Generator,
    points: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[Candidate]:
    """Up to ``count`` candidate placements for ``hand`` on ``obj``.

    Parameters
    ----------
    points : (positions, normals), optional
        Restrict contacts to these points (e.g. :func:`edge_midpoints`); spread hands then take
        every combination of ``N`` of them (at most ``count``), in order.
    """
    if points is not None:
        pos, nor = (np.asarray(x, dtype=float) for x in points)
        out = []
        if hand.kind == "parallel":
            combos = [
                (i, j)
                for i, j in itertools.combinations(range(len(pos)), 2)
                if float(nor[i] @ nor[j]) < -0.5
            ]
        else:
            combos = list(itertools.combinations(range(len(pos)), hand.fingers))
        for combo in combos[:count]:
            idx = list(combo)
            joints = nor[idx]
            if hand.kind == "parallel":
                axis = pos[idx[1]] - pos[idx[0]]
                axis /= np.linalg.norm(axis)
                joints = np.array([axis, -axis])
            out.append(_with_pads(obj, hand.pad_radius, Candidate(pos[idx], nor[idx], joints)))
        return out
    if hand.kind == "parallel":
        return _parallel(obj, count, rng, hand.pad_radius)
    return _spread(obj, hand.fingers, count, rng)


def _parallel(obj, count, rng, pad=0.0):
    pts, nor = surface_points(obj, count, rng)
    out = []
    for p, n in zip(pts, nor, strict=True):
        hit = _exit_point(obj, p, n)
        if hit is None:
            continue
        q, nq = hit
        axis = q - p
        length = float(np.linalg.norm(axis))
        if length <= 1e-9:
            continue
        axis /= length
        out.append(
            _with_pads(
                obj, pad, Candidate(np.array([p, q]), np.array([n, nq]), np.array([axis, -axis]))
            )
        )
    return out


def _with_pads(obj, pad: float, cand: Candidate) -> Candidate:
    if pad <= 0:
        return cand
    pads = []
    for p, n in zip(cand.positions, cand.normals, strict=True):
        pts = pad_points(obj, p, n, pad)
        pads.append(p[None, :] if pts is None else pts)
    return Candidate(cand.positions, cand.normals, cand.joints, tuple(pads))


def _spread(obj, fingers, count, rng):
    pool_size = max(4 * count, 64)
    pts, nor = surface_points(obj, pool_size, rng)
    min_gap = 0.25 * obj.size
    out = []
    tries = 0
    while len(out) < count and tries < 50 * count:
        tries += 1
        idx = rng.choice(pool_size, size=fingers, replace=False)
        p = pts[idx]
        gaps = [np.linalg.norm(p[i] - p[j]) for i, j in itertools.combinations(range(fingers), 2)]
        if gaps and min(gaps) < min_gap:
            continue
        out.append(Candidate(p, nor[idx], nor[idx]))
    return out
