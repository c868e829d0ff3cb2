"""The scene around the object: a table it rests on.

Everything is in the object's COM frame (file axes, metres).  The table is the half-space
below the plane ``{x : normal . x = height}``; the object rests on it (its lowest point at the
plane), gravity points along ``-normal``, and no finger, gripper part or contact may go below
it.  Recorded in the grasps document, so that every later command (``escape``, ``show``) sees
the scene the grasps were planned in.

Poses (``--pose``): ``stable`` (the default: the most probable stable resting pose of the
object's convex hull, trimesh's quasi-static analysis), ``K`` (the K-th most probable, 0 the
first), ``as-is`` (the file's own orientation, ``+z`` up, resting on its lowest point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.validate import (
    array,
    check_keys,
    direction,
    fail,
    nonzero,
    number,
    optional_number,
    required,
)

__all__ = [
    "GRAVITY_M_S2",
    "UP_AXES",
    "Scene",
    "Table",
    "scene_for",
    "table_for",
    "up_vector",
]

#: ``--up``: the file's axis that points up.
UP_AXES = ("x", "y", "z", "-x", "-y", "-z")


def up_vector(name: str) -> np.ndarray:
    """The unit vector of an ``--up`` axis name (``"z"``, ``"-y"``, ...)."""
    if name not in UP_AXES:
        raise InputError(f"--up must be one of {', '.join(UP_AXES)}, got {name!r}")
    v = np.zeros(3)
    v["xyz".index(name[-1])] = -1.0 if name.startswith("-") else 1.0
    return v


#: Standard gravity, m/s^2.
GRAVITY_M_S2 = 9.81


@dataclass(frozen=True, eq=False)
class Table:
    """A horizontal support under the object.

    Attributes
    ----------
    normal : ndarray, shape (3,)
        Up, a unit vector in the object's COM frame.
    height : float
        The plane is ``normal . x = height`` (m, COM frame): minus the COM's height above it.
    pose : str
        How the pose was chosen: ``"stable:K"``, ``"as-is"``.
    probability : float or None
        Of the stable pose (trimesh's estimate), ``None`` for ``as-is``.
    """

    normal: np.ndarray
    height: float
    pose: str = "as-is"
    probability: float | None = None

    def __post_init__(self):
        n = direction(array(self.normal, 3, "table normal"), "table normal")
        h = float(self.height)
        if not math.isfinite(h):
            raise InputError(f"table height: not finite: {self.height!r}")
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "height", h)

    def heights(self, points: np.ndarray) -> np.ndarray:
        """Height of points (shape (..., 3), COM frame) above the table, m."""
        return np.asarray(points, dtype=float) @ self.normal - self.height

    def gravity(self, g: float = GRAVITY_M_S2) -> np.ndarray:
        """Gravity in the COM frame, m/s^2: ``-g normal``."""
        return -g * self.normal + 0.0  # + 0.0: no -0.0

    def object_pose(self) -> np.ndarray:
        """The 4x4 transform taking COM-frame points to the table frame (m): table surface
        ``z = 0``, ``z`` up, the COM above the table's origin."""
        z = self.normal
        axis = np.zeros(3)
        axis[int(np.argmin(np.abs(z)))] = 1.0
        x = np.cross(axis, z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        out = np.eye(4)
        out[:3, :3] = np.stack([x, y, z])  # rows: the table axes in the COM frame
        out[2, 3] = -self.height
        return out

    def to_dict(self) -> dict:
        """JSON form."""
        return {
            "normal": self.normal.tolist(),
            "height_m": self.height,
            "pose": self.pose,
            "probability": self.probability,
            "object_pose": self.object_pose().tolist(),
        }

    @classmethod
    def from_dict(cls, data, where: str = "table") -> Table:
        """The inverse of :meth:`to_dict` (``object_pose`` is derived, not read)."""
        if not isinstance(data, dict):
            fail(where, "expected an object")
        for key in ("normal", "height_m", "pose"):
            required(data, key, where)
        normal = nonzero(array(data["normal"], 3, f"{where}.normal"), f"{where}.normal")
        h = number(data["height_m"], f"{where}.height_m")
        p = optional_number(data.get("probability"), f"{where}.probability")
        if not isinstance(data["pose"], str):
            fail(f"{where}.pose", "expected a string")
        return cls(normal, h, data["pose"], p)


@dataclass(frozen=True)
class Scene:
    """Obstacles around the object.

    Attributes
    ----------
    table : Table or None
        ``None``: the object floats (gravity as given).
    """

    table: Table | None = None

    def check_dimension(self, dimension: int) -> None:
        """A table needs a 3D object (a planar problem's plane is the plane of motion)."""
        if dimension == 2 and self.table is not None:
            raise InputError("a table applies to 3D objects only")

    def to_dict(self) -> dict:
        """JSON form (the grasps document's ``scene``)."""
        return {"table": None if self.table is None else self.table.to_dict()}

    @classmethod
    def from_dict(cls, data, where: str = "scene") -> Scene:
        """The inverse of :meth:`to_dict`."""
        check_keys(data, {"table"}, where, name_key=True)
        t = data.get("table")
        return cls(None if t is None else Table.from_dict(t, f"{where}.table"))


def table_for(obj, pose: str = "stable", up: str = "z") -> Table:
    """The table an object rests on in the given pose.

    Parameters
    ----------
    obj : ObjectModel
        3D.
    pose : str
        ``"stable"`` (the most probable stable pose), a number ``K`` (the K-th most probable,
        0 the first) or ``"as-is"`` (the file's ``up`` axis up).
    up : str
        The file's up axis for ``as-is`` (:data:`UP_AXES`).

    Raises
    ------
    InputError
        A planar object, an unknown pose, or ``K`` beyond the object's stable poses.
    """
    if obj.dimension != 3:
        raise InputError("a table applies to 3D objects only (use --no-table)")
    vertices = np.asarray(obj.mesh.vertices, dtype=float)
    if pose == "as-is":
        u = up_vector(up)
        return Table(u, float((vertices @ u).min()), "as-is", None)
    if pose == "stable":
        k = 0
    else:
        try:
            k = int(pose)
        except (TypeError, ValueError):
            raise InputError(f"--pose: 'stable', 'as-is' or a number K, got {pose!r}") from None
        if k < 0:
            raise InputError(f"--pose: K must be >= 0, got {k}")
    # the quasi-static estimate needs the outline only: a hull of bounded size (a fine mesh's
    # hull of 40,000 faces took 110 s), resting about the object's own COM (the origin)
    from cagegrasp.objects.hulls import outline_hull

    hull = outline_hull(obj.mesh)
    transforms, probs = hull.compute_stable_poses(center_mass=np.zeros(3))
    if k >= len(probs):
        raise InputError(
            f"--pose {k}: the object has {len(probs)} stable poses (0-{len(probs) - 1})"
        )
    u = np.asarray(transforms[k])[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    u = u / np.linalg.norm(u)
    u[np.abs(u) < 1e-12] = 0.0  # exact axes stay exact (no 1e-17)
    u = u + 0.0  # no -0.0
    return Table(u, float((vertices @ u).min()), f"stable:{k}", float(probs[k]))


def scene_for(
    obj, table: bool = True, pose: str = "stable", up: str = "z", gravity=None
) -> tuple[Scene, list[float] | None]:
    """A plan's scene and gravity by the command line's rules (``plan``, the benchmark
    suites): a 3D object rests on a table in ``pose`` (gravity then into the table unless
    given); without one gravity is the one given, else :data:`GRAVITY_M_S2` down the ``up``
    axis; a planar object floats (its gravity the plan's default unless given).

    Parameters
    ----------
    obj : ObjectModel
    table : bool
        Whether a 3D object rests on a table (``--no-table``: ``False``).
    pose, up : str
        The resting pose (``--pose``) and the file's up axis (``--up``).
    gravity : list of float, optional
        m/s^2 in the object's (file) axes, as given.

    Returns
    -------
    (Scene, gravity)
        ``gravity`` as given, the default of a 3D object without a table, or ``None`` (the
        plan's default: into the table, or down).
    """
    if obj.dimension == 3 and table:
        return Scene(table_for(obj, pose, up=up)), gravity
    if obj.dimension == 3 and gravity is None:
        gravity = (-GRAVITY_M_S2 * up_vector(up) + 0.0).tolist()
    return Scene(None), gravity
