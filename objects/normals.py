"""Normals of the surface a mesh approximates, not of its facets.

A mesh of a smooth object (a cylinder of 32 sections, a scanned bunny, the convex parts of a
VHACD decomposition) has facet normals that turn in steps: a pad pressed on a cylinder's
facet sees the facet's normal, up to half a section (5.6 deg at 32 sections) off the
surface's, and a coarse part's facets are tens of degrees off.  Where the mesh has a real
edge (a box's), the facet normal is the right one on each side.  So: the normal at a point of
a face is interpolated (barycentric) from its three **corner normals**, each the mean of the
normals of the faces around that corner weighted by their angle there (so that how a quad is
split into triangles does not matter) **of the faces whose normal is within**
:data:`CREASE_RAD` **of this face's** (Phong shading with creases, as renderers do).  A face
whose neighbours are all across a crease keeps its own normal everywhere; on a smooth patch
the normal turns continuously.

Pure numpy; frames as the mesh's (the object's COM frame, m).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CREASE_RAD", "NORMALS", "corner_normals", "interpolate_normals"]

#: The largest angle between two faces' normals across which the surface counts as smooth,
#: rad.  40 deg: a box's 90 deg edge and a 45 deg chamfer stay edges (so do the 45 deg steps
#: of a cylinder of 8 sections); the facets of a cylinder of 10 or more sections (36 deg
#: steps; the built-in one has 32, 11.25 deg), of the built-in torus (24 sections, 15 deg),
#: of the built-in sphere (a few deg) and of smooth scans are smoothed.
CREASE_RAD = math.radians(40.0)

#: The contact normals ``plan --normals`` offers: ``facet`` (each contact the normal of the
#: face it lies on), ``surface`` (:func:`corner_normals` interpolated).
NORMALS = ("facet", "surface")


def corner_normals(vertices, faces, face_normals, crease_rad: float = CREASE_RAD) -> np.ndarray:
    """Per face, the smooth normal at each of its three corners.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        m.
    faces : array_like of int, shape (F, 3)
    face_normals : array_like, shape (F, 3)
        Outward unit normals.
    crease_rad : float
        Faces whose normals differ by more than this are not averaged (rad).

    Returns
    -------
    ndarray, shape (F, 3, 3)
        ``out[f, c]``: the outward unit normal at corner ``c`` of face ``f``.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    n = np.asarray(face_normals, dtype=float)
    tri = v[f]
    # each face's interior angle at each corner: the weights (a quad split into two triangles
    # weighs as much as one, whichever way it is split)
    angle = np.empty((len(f), 3))
    for c in range(3):
        a = tri[:, (c + 1) % 3] - tri[:, c]
        b = tri[:, (c + 2) % 3] - tri[:, c]
        cos = np.einsum("fk,fk->f", a, b) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300
        )
        angle[:, c] = np.arccos(np.clip(cos, -1.0, 1.0))
    # vertex -> incident (face, its angle there), padded with -1 (a CSR list made dense)
    order = np.argsort(f.ravel(), kind="stable")
    vert_of = f.ravel()[order]
    face_of = order // 3
    counts = np.bincount(vert_of, minlength=len(v))
    width = int(counts.max()) if len(counts) else 0
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(len(vert_of)) - starts[vert_of]
    incident = np.full((len(v), max(width, 1)), -1, dtype=np.int64)
    incident[vert_of, slot] = face_of
    weight = np.zeros(incident.shape)
    weight[vert_of, slot] = angle.ravel()[order]
    cos_crease = math.cos(crease_rad)
    out = np.empty((len(f), 3, 3))
    for c in range(3):
        around = incident[f[:, c]]  # (F, W) faces around corner c of each face
        valid = around >= 0
        idx = np.where(valid, around, 0)
        nb = n[idx]  # (F, W, 3)
        smooth = valid & (np.einsum("fwk,fk->fw", nb, n) >= cos_crease)
        acc = np.einsum("fw,fwk->fk", np.where(smooth, weight[f[:, c]], 0.0), nb)
        norm = np.linalg.norm(acc, axis=1)
        ok = norm > 1e-300
        out[:, c] = np.where(ok[:, None], acc / np.where(ok, norm, 1.0)[:, None], n)
    return out


def interpolate_normals(
    corners: np.ndarray, bary: np.ndarray, fallback: np.ndarray | None = None
) -> np.ndarray:
    """Normals at points of faces from their corner normals.

    Parameters
    ----------
    corners : ndarray, shape (K, 3, 3)
        The corner normals of each point's face (:func:`corner_normals`).
    bary : ndarray, shape (K, 3)
        Each point's barycentric coordinates in its face.
    fallback : ndarray, shape (K, 3), optional
        Where the interpolation vanishes (a degenerate face's zero normals), these (the
        facets' normals); without it, such a point's normal is zero.

    Returns
    -------
    ndarray, shape (K, 3)
        Unit normals (outward, as the corners).
    """
    w = np.clip(np.asarray(bary, dtype=float), 0.0, None)
    s = w.sum(axis=1, keepdims=True)
    w = np.where(s > 0, w / np.where(s > 0, s, 1.0), 1.0 / 3.0)
    out = np.einsum("kc,kcj->kj", w, corners)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    ok = norm > 1e-12
    out = np.where(ok, out / np.where(ok, norm, 1.0), 0.0)
    if fallback is not None:
        out = np.where(ok, out, np.asarray(fallback, dtype=float))
    return out
