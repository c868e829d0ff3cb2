"""Pure numpy building blocks: friction pyramids, contact wrenches, point velocities, scaling.

Conventions (paper section 2): ``d`` is 2 or 3, the wrench has ``nw = 3`` (2D) or 6 (3D)
components, the object twist ``V`` likewise: 2D ``(vx, vy, omega_z)``, 3D ``(v, omega)``, with
the velocity of the object point at ``p`` equal to ``v + omega x p``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "cross3",
    "disturbance_scaling",
    "friction_edges",
    "point_velocity_matrix",
    "wrench_of_forces",
]


def friction_edges(n: np.ndarray, t: np.ndarray, mu: float, num_edges: int) -> np.ndarray:
    """Unit edge vectors of the polyhedral friction cones (paper eq. 1).

    Parameters
    ----------
    n : ndarray, shape (M, d)
        Inward unit normals.
    t : ndarray, shape (M, d - 1, d)
        Unit tangents (``t1``; and ``t2 = n x t1`` in 3D).
    mu : float
        Friction coefficient, >= 0.
    num_edges : int
        ``E``; must be 2 in 2D.

    Returns
    -------
    c : ndarray, shape (M, E, d)
        2D: ``c_0 = normalize(n + mu t)``, ``c_1 = normalize(n - mu t)``.  3D:
        ``c_m = normalize(n + mu (cos(2 pi m / E) t1 + sin(2 pi m / E) t2))``.
    """
    n = np.asarray(n, dtype=float)
    t = np.asarray(t, dtype=float)
    if n.shape[1] == 2:
        if num_edges != 2:
            raise ValueError("a 2D friction cone has exactly 2 edges")
        signs = np.array([1.0, -1.0])
        c = n[:, None, :] + mu * signs[None, :, None] * t[:, 0, None, :]
    else:
        ang = 2.0 * np.pi * np.arange(num_edges) / num_edges
        dirs = np.cos(ang)[None, :, None] * t[:, 0, None, :]
        dirs = dirs + np.sin(ang)[None, :, None] * t[:, 1, None, :]
        c = n[:, None, :] + mu * dirs
    return c / np.linalg.norm(c, axis=-1, keepdims=True)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors, shape (3,): the same operations as ``numpy.cross``, written
    out (that costs ten times more on one pair of vectors)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def wrench_of_forces(p: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Wrench about the COM of forces ``f`` applied at points ``p``.

    Parameters
    ----------
    p : ndarray, shape (M, d)
        Application points, m, COM frame.
    f : ndarray, shape (M, ..., d)
        Forces, N; any number of middle axes (e.g. the ``E`` cone edges).

    Returns
    -------
    w : ndarray, shape (M, ..., nw)
        2D ``(fx, fy, px fy - py fx)``; 3D ``(f, p x f)``.
    """
    p = np.asarray(p, dtype=float)
    f = np.asarray(f, dtype=float)
    pb = p.reshape(p.shape[:1] + (1,) * (f.ndim - 2) + p.shape[1:])
    if p.shape[1] == 2:
        mz = pb[..., 0] * f[..., 1] - pb[..., 1] * f[..., 0]
        return np.concatenate([f, mz[..., None]], axis=-1)
    out = np.empty((*f.shape[:-1], 6))
    out[..., :3] = f
    # p x f written out: numpy's cross costs several times more on these small arrays
    out[..., 3] = pb[..., 1] * f[..., 2] - pb[..., 2] * f[..., 1]
    out[..., 4] = pb[..., 2] * f[..., 0] - pb[..., 0] * f[..., 2]
    out[..., 5] = pb[..., 0] * f[..., 1] - pb[..., 1] * f[..., 0]
    return out


def point_velocity_matrix(p: np.ndarray) -> np.ndarray:
    """Matrices ``G_l`` with ``G_l V`` the velocity of the object point at ``p_l``.

    Parameters
    ----------
    p : ndarray, shape (M, d)
        Points, m, COM frame.

    Returns
    -------
    G : ndarray, shape (M, d, nw)
        2D ``[[1, 0, -py], [0, 1, px]]``; 3D ``[I, -[p]x]`` (so that ``G V = v + omega x p``).
        ``G_l^T`` maps a force at ``p_l`` to its wrench: the rows of the paper's ``W^T``.
    """
    p = np.asarray(p, dtype=float)
    m = p.shape[0]
    if p.shape[1] == 2:
        g = np.zeros((m, 2, 3))
        g[:, 0, 0] = g[:, 1, 1] = 1.0
        g[:, 0, 2] = -p[:, 1]
        g[:, 1, 2] = p[:, 0]
        return g
    g = np.zeros((m, 3, 6))
    g[:, :, :3] = np.eye(3)
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    # -[p]x = [[0, z, -y], [-z, 0, x], [y, -x, 0]]
    g[:, 0, 4], g[:, 0, 5] = z, -y
    g[:, 1, 3], g[:, 1, 5] = -z, x
    g[:, 2, 3], g[:, 2, 4] = y, -x
    return g


def disturbance_scaling(mass: float, inertia: np.ndarray | float, dimension: int) -> np.ndarray:
    """``(R^(1/2))^-1``: the matrix applied to a direction ``l_i`` to get the disturbance.

    ``R = diag(I, M0 J0^-1)`` (paper 2.3).  The square root is the symmetric (principal) one, so
    that the measure does not depend on how the object's frame is oriented; for the diagonal
    ``R`` of every example in the paper it equals the Cholesky factor the paper names.

    Parameters
    ----------
    mass : float
        ``M0``, kg.
    inertia : float or ndarray, shape (3, 3)
        ``J0`` about the COM, kg m^2 (scalar in 2D).
    dimension : int
        2 or 3.

    Returns
    -------
    s : ndarray, shape (nw, nw)
        2D ``diag(1, 1, sqrt(J0 / M0))``; 3D ``blockdiag(I3, (J0 / M0)^(1/2))``.
    """
    return shared_disturbance_scaling(mass, inertia, dimension).copy()


def shared_disturbance_scaling(
    mass: float, inertia: np.ndarray | float, dimension: int
) -> np.ndarray:
    """:func:`disturbance_scaling`, the cached read-only array itself (not a copy): for the
    compiled measure, which copies what it takes."""
    j = np.asarray(inertia, dtype=float)
    key = (dimension, float(mass), j.tobytes())
    hit = _SCALING_CACHE.get(key)
    if hit is None:
        if dimension == 2:
            hit = np.diag([1.0, 1.0, float(np.sqrt(float(inertia) / mass))])
        else:
            vals, vecs = np.linalg.eigh(j / mass)
            root = (vecs * np.sqrt(vals)) @ vecs.T
            hit = np.eye(6)
            hit[3:, 3:] = root
        hit.setflags(write=False)
        if len(_SCALING_CACHE) >= 64:  # the grasps of one object share it: a few suffice
            _SCALING_CACHE.clear()
        _SCALING_CACHE[key] = hit
    return hit


#: Scalings by (dimension, mass, inertia bytes): a plan evaluates hundreds of grasps of one
#: object.
_SCALING_CACHE: dict[tuple[int, float, bytes], np.ndarray] = {}
