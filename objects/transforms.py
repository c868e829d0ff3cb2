"""Rotations and rigid poses: quaternions (``[x, y, z, w]`` order), 4x4 matrices, and the
rotations the hands are placed by (scipy's ``Rotation`` where it has them)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cagegrasp.quality.grasp import default_tangent
from cagegrasp.validate import fail, matrix, required, vector

__all__ = [
    "check_pose",
    "check_rigid",
    "matrix_from_quaternion",
    "pose_matrix",
    "quaternion_from_matrix",
    "rotation_about",
    "rotation_onto",
    "rotation_z_to",
    "skew",
]


def quaternion_from_matrix(rot: np.ndarray) -> np.ndarray:
    """The unit quaternion ``[x, y, z, w]`` of a rotation matrix (``w >= 0``).

    Shepperd's method, not scipy's ``Rotation.as_quat(canonical=True)``: at ``w = 0`` (a half
    turn) the two pick opposite signs, and the documents' quaternions are these.

    Parameters
    ----------
    rot : ndarray, shape (3, 3)
        A rotation (orthonormal, determinant +1).
    """
    m = np.asarray(rot, dtype=float)
    tr = float(np.trace(m))
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array(
            [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
        )
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q /= np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    return q + 0.0


def matrix_from_quaternion(q) -> np.ndarray:
    """The rotation matrix of a quaternion ``[x, y, z, w]`` (normalised first), shape (3, 3)."""
    from scipy.spatial.transform import Rotation  # (scipy.spatial: 0.3 s, on first use only)

    return Rotation.from_quat(np.asarray(q, dtype=float)).as_matrix()


def pose_matrix(rot: ArrayLike, translation: ArrayLike) -> np.ndarray:
    """The 4x4 homogeneous matrix of a rotation and a translation."""
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = translation
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[v]x`` of a 3-vector (``skew(v) @ u == v x u``)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_onto(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking the unit vector ``a`` to the unit vector ``b`` (a half
    turn about an axis across ``a`` when they are opposite), shape (3, 3)."""
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = default_tangent(np.asarray(a, dtype=float))  # a half turn about an axis across a
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = skew(v)
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking ``+z`` to the unit vector ``axis`` (:func:`rotation_onto`; for
    ``-z`` the half turn about ``x``, ``diag(1, -1, -1)``)."""
    if np.linalg.norm(np.cross(_Z, axis)) < 1e-12 and float(axis[2]) <= 0:
        return np.diag([1.0, -1.0, -1.0])
    return rotation_onto(_Z, axis)


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the unit ``axis`` (Rodrigues), shape (3, 3).

    Not scipy's ``Rotation.from_rotvec``: its matrix differs in the last bits (1e-15), and on
    symmetric objects (a box's faces) that moves which placements pass the exact-contact
    checks and so which grasps a seed plans; this is the formula the documents were made
    with."""
    k = skew(axis)
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


_Z = np.array([0.0, 0.0, 1.0])


def check_rigid(value, where: str) -> np.ndarray:
    """A 4x4 rigid transform read from JSON (``where`` names it in the one-line error): finite,
    a rotation (orthonormal, determinant 1, to 1e-6) and a last row of (0, 0, 0, 1).

    Raises
    ------
    InputError
    """
    m = matrix(value, 4, where)
    rot = m[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        fail(where, "not a rigid transform (its 3x3 block is no rotation)")
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=1e-12):
        fail(where, "not a rigid transform (its last row must be 0, 0, 0, 1)")
    return m


def check_pose(value, where: str) -> None:
    """A pose as the grasps document writes it: a rigid ``matrix``, its translation as
    ``position``, its rotation as the unit ``quaternion_xyzw`` (each, where present, agreeing
    with the matrix: a robot reads one of them).

    Raises
    ------
    InputError
        One line naming the field (``where``).
    """
    if not isinstance(value, dict):
        fail(where, "expected an object (position, quaternion_xyzw, matrix)")
    m = check_rigid(required(value, "matrix", where), f"{where}.matrix")
    if "position" in value:
        p = vector(value["position"], 3, f"{where}.position")
        if not np.allclose(p, m[:3, 3], rtol=1e-9, atol=1e-12):
            fail(f"{where}.position", "disagrees with the matrix's translation")
    if "quaternion_xyzw" in value:
        q = vector(value["quaternion_xyzw"], 4, f"{where}.quaternion_xyzw")
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            fail(f"{where}.quaternion_xyzw", "not a unit quaternion")
        if not np.allclose(matrix_from_quaternion(q), m[:3, :3], atol=1e-6):
            fail(f"{where}.quaternion_xyzw", "disagrees with the matrix's rotation")
