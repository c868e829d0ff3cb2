"""FCL (python-fcl) for every hand kind: the object's collision model, the scene a
placement is checked in, the safety margin, and small geometry helpers.

The checks themselves are each hand kind's (:mod:`cagegrasp.planner.hands`: free fingertips,
the parallel gripper, URDF hands), made through :class:`FclScene`, which holds what they share.
Touching at the contact is the point of a grasp, so every body is shrunk by a stated
clearance (:data:`CLEARANCE_FRACTION` of the object's size) before testing: what still
collides penetrates the object away from the contact.  The table (when the scene has one) is
tested exactly: no point of a body may lie below its plane.  Planar objects are tested as
their prism with the fingers in the plane ``z = 0``.

The **safety margin** (``plan --clearance``, :data:`SAFETY_MARGIN_M` by default; not the
shrink above) is the room a real arm's positioning error needs: no part of the hand within it
of the table, no part other than the contact surfaces within it of the object, at the grasp,
along the approach and at the pre-grasp.  Each hand kind checks it on its real (unshrunk)
bodies after its other checks; a placement that passes those but not this is rejected as
``"clearance"``.  With a margin of 0 nothing of it runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from cagegrasp.checks import is_finite_number, short_repr
from cagegrasp.errors import InputError
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.scene import Table

__all__ = [
    "CLEARANCE_FRACTION",
    "MAX_SAFETY_MARGIN_M",
    "SAFETY_MARGIN_M",
    "FclScene",
    "box_corners",
    "check_safety_margin",
    "object_bvh",
]

#: Shrink of hand bodies, as a fraction of the object's size, so that the intended contact
#: does not count as a collision (1e-3: 0.1 mm on a 10 cm object).
CLEARANCE_FRACTION = 1e-3

#: The default safety margin of a plan (``plan --clearance``), m: the least distance between
#: every part of the hand and the table, and between every part other than the contact
#: surfaces and the object, at the grasp, along the approach and at the pre-grasp (module
#: docstring).  Why a margin: a real arm's positioning error at the hand is a few mm (after
#: hand-eye calibration; the uncertainty model's object pose error,
#: ``UNCERTAINTY["position_sigma_m"]``, is 2 mm), and without one fingertips were planned
#: 0.017 mm above the table.  Why 2 mm and not 3 (measured on the built-ins box, cylinder,
#: sphere, cup, torus, L and the duck with parallel, three, panda and allegro, 100 samples,
#: README "Clearance"): at 2 mm every plan that found holding grasps still finds them, every
#: top 10 that held still holds; at 3 mm the torus with ``three`` loses its only holding
#: grasp (1 at 0, 2 at 2 mm, 0 at 3 mm) and the Allegro draws 2-6 times the placements it
#: draws at 0 (the cylinder: 540 at 0, 2062 at 2 mm, 3355 at 3 mm with only 24 passing in
#: the 120 s sampling budget), its links near the object outside the contact patches.
SAFETY_MARGIN_M = 0.002

#: Largest safety margin accepted, m: beyond it a margin is no longer a tolerance but a
#: different hand (and no grasp of a hand-sized object passes).
MAX_SAFETY_MARGIN_M = 0.05


def check_safety_margin(value, where: str = "--clearance") -> float:
    """The safety margin ``value`` (m; a number, or a string of one from the command line)
    as a float, checked.

    Raises
    ------
    InputError
        Not a number, not finite, negative or above :data:`MAX_SAFETY_MARGIN_M` (one line
        naming ``where``).
    """
    x = value
    if isinstance(value, str):
        try:
            x = float(value)
        except ValueError:
            raise InputError(
                f"{where}: expected a distance in m (0-{MAX_SAFETY_MARGIN_M:g}), got {value!r}"
            ) from None
    if not is_finite_number(x) or not 0 <= x <= MAX_SAFETY_MARGIN_M:
        raise InputError(
            f"{where}: expected a distance in m (0-{MAX_SAFETY_MARGIN_M:g}), got "
            f"{short_repr(value)}"
        )
    return float(x)


def object_bvh(obj: ObjectModel):
    """The object's FCL collision object: a BVH of its mesh, in the COM frame."""
    import fcl

    mesh = obj.mesh
    bvh = fcl.BVHModel()
    bvh.beginModel(len(mesh.vertices), len(mesh.faces))
    bvh.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=int))
    bvh.endModel()
    return fcl.CollisionObject(bvh, fcl.Transform())


_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * 0.5


def box_corners(rot: np.ndarray, centre: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The 8 corners of a box (axes ``rot``'s columns), shape (8, 3)."""
    return centre + (_CORNERS * size) @ rot.T


class FclScene:
    """What a hand kind's collision checks share: the object's FCL model (a BVH of its mesh,
    COM frame), the table, the shrink of the hand's bodies and the safety margin.

    Parameters
    ----------
    obj : ObjectModel
    table : Table, optional
    clearance : float, optional
        Shrink of the hand's bodies, m; default :data:`CLEARANCE_FRACTION` of the object's
        size.
    safety_margin : float, optional
        The safety margin (``plan --clearance``), m, default 0 (none): see the module
        docstring.
    """

    def __init__(
        self,
        obj: ObjectModel,
        table: Table | None = None,
        clearance: float | None = None,
        safety_margin: float = 0.0,
    ):
        import fcl

        self.fcl = fcl
        self.obj = obj
        self.table = table
        #: the object's FCL model (BVH of its mesh, COM frame)
        self.object = object_bvh(obj)
        self.clearance = CLEARANCE_FRACTION * obj.size if clearance is None else float(clearance)
        #: the safety margin, m (0: none)
        self.safety_margin = check_safety_margin(safety_margin, "safety margin")
        self._cache: dict[str, Any] = {}

    def hit(self, a, b) -> bool:
        """Whether two FCL objects collide."""
        return self.fcl.collide(a, b, self.fcl.CollisionRequest(), self.fcl.CollisionResult()) > 0

    def below_table(self, lowest: float) -> bool:
        """Whether a body whose lowest point is ``lowest`` m above the table is below it (no
        table: never)."""
        return self.table is not None and lowest < -1e-12

    def cached(self, key: str, make: Callable[[], Any]) -> Any:
        """A value a hand kind builds once per scene (e.g. a URDF hand's placer)."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]
