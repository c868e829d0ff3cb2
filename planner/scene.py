"""The scene around the object: what besides the hand the object and the fingers must not
pass through.  Recorded in the grasps document, so that every later command (``escape``,
``show``) sees the scene the grasps were planned in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cagegrasp.errors import InputError

__all__ = ["Scene"]


@dataclass(frozen=True)
class Scene:
    """Obstacles of the scene, in the object's COM frame.

    Attributes
    ----------
    support_plane : float or None
        Height ``z`` (m) of a horizontal support plane with its free side up (3D objects): no
        finger may reach below it, and the escape search treats it as an obstacle.  ``None``:
        no plane.
    """

    support_plane: float | None = None

    def __post_init__(self):
        z = self.support_plane
        if z is not None and (
            isinstance(z, bool) or not isinstance(z, int | float) or not math.isfinite(z)
        ):
            raise InputError(f"--support-plane: expected a finite height in m, got {z!r}")
        if z is not None:
            object.__setattr__(self, "support_plane", float(z))

    def check_dimension(self, dimension: int) -> None:
        """A support plane needs a 3D object (the plane ``z = const`` of a planar problem would
        be the plane of motion itself)."""
        if dimension == 2 and self.support_plane is not None:
            raise InputError("--support-plane applies to 3D objects only")

    def to_dict(self) -> dict:
        """JSON form (the grasps document's ``scene``)."""
        return {"support_plane_z_m": self.support_plane}

    @classmethod
    def from_dict(cls, data, where: str = "scene") -> Scene:
        """The inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected an object")
        unknown = sorted(set(data) - {"support_plane_z_m"})
        if unknown:
            raise InputError(f"{where}.{unknown[0]}: unknown key")
        try:
            return cls(support_plane=data.get("support_plane_z_m"))
        except InputError:
            raise InputError(
                f"{where}.support_plane_z_m: expected a finite number or null"
            ) from None
