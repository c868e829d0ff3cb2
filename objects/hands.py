"""Hand models: point-contact fingertips with a radius, finger bodies for collision checks,
joint force limits, and where each finger's joint pushes.

Every finger is the paper's hybrid-controlled prismatic finger: it pushes along one unit axis
with a joint force ``0 <= tau <= tau_max`` (``tau_max = None``: position-controlled).  Where the
axis points depends on the hand's ``kind``:

* ``parallel``: two opposed fingers on one closing axis (a parallel-jaw gripper);
* ``spread``: ``N`` independent fingers, each pushing along the inward normal at its contact.

The finger body is a capsule of ``body_radius`` behind the tip sphere, ``body_length`` long,
along the joint axis (away from the object).  Lengths in m, forces in N.  A hand with finger
Jacobians from a URDF (pinocchio) will produce the same :class:`cagegrasp.quality.Finger`
objects with general Jacobians; the planner only asks a hand for fingers.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

from cagegrasp.errors import InputError
from cagegrasp.jsonio import read_json_object

__all__ = ["HAND_PRESETS", "HandModel", "hand_from_file", "hand_preset"]


@dataclass(frozen=True)
class HandModel:
    """A hand (see the module docstring).

    Attributes
    ----------
    name : str
    kind : {"parallel", "spread"}
    fingers : int
        Number of fingers (2 for ``parallel``).
    tip_radius : float
        Fingertip sphere radius, m.
    body_radius : float
        Finger body capsule radius, m.
    body_length : float
        Finger body length behind the tip, m.
    tau_max : float or None
        Joint force limit, N; ``None`` for position control.
    pad_radius : float
        Radius of a flat jaw pad, m (0: a point contact).  Where the pad lies on a flat patch
        of the surface the finger touches at 4 points on that circle (2 in the plane), as the
        paper's 3D pinch does; elsewhere at the single point.
    """

    name: str
    kind: str
    fingers: int
    tip_radius: float
    body_radius: float
    body_length: float
    tau_max: float | None
    pad_radius: float = 0.0

    def __post_init__(self):
        if self.kind not in ("parallel", "spread"):
            raise InputError(f"hand {self.name}: kind must be 'parallel' or 'spread'")
        if self.kind == "parallel" and self.fingers != 2:
            raise InputError(f"hand {self.name}: a parallel gripper has 2 fingers")
        if not (isinstance(self.fingers, int) and 1 <= self.fingers <= 8):
            raise InputError(f"hand {self.name}: fingers must be an integer 1-8")
        for key in ("tip_radius", "body_radius", "body_length", "pad_radius"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise InputError(f"hand {self.name}: {key} must be a length >= 0 m, got {v!r}")
        if self.tau_max is not None and not (math.isfinite(self.tau_max) and self.tau_max >= 0):
            raise InputError(f"hand {self.name}: tau_max must be >= 0 N or null")

    def with_overrides(self, **kw) -> HandModel:
        """A copy with the given fields replaced (``None`` values are ignored, except for
        ``tau_max`` given as ``"position"``, which means position control)."""
        clean = {k: v for k, v in kw.items() if v is not None}
        if clean.get("tau_max") == "position":
            clean["tau_max"] = None
        return replace(self, **clean)

    def to_dict(self) -> dict:
        """JSON form (also the hand file format)."""
        return asdict(self)


HAND_PRESETS = {
    "parallel": HandModel("parallel", "parallel", 2, 0.004, 0.004, 0.06, 20.0, 0.008),
    "three": HandModel("three", "spread", 3, 0.006, 0.005, 0.05, 15.0),
    "four": HandModel("four", "spread", 4, 0.006, 0.005, 0.05, 15.0),
}


def hand_preset(name: str) -> HandModel:
    """A preset hand: ``parallel``, ``three`` or ``four``."""
    try:
        return HAND_PRESETS[name]
    except KeyError:
        raise InputError(
            f"unknown hand {name!r}: a preset ({', '.join(HAND_PRESETS)}) or a hand JSON file"
        ) from None


_HAND_KEYS = {
    "name",
    "kind",
    "fingers",
    "tip_radius",
    "body_radius",
    "body_length",
    "tau_max",
    "pad_radius",
    "preset",
}


def hand_from_file(path: str) -> HandModel:
    """A hand from a JSON file: the fields of :class:`HandModel`, optionally starting from
    ``"preset": NAME`` and overriding some of them."""
    data = read_json_object(path)
    unknown = sorted(set(data) - _HAND_KEYS)
    if unknown:
        raise InputError(
            f"{path}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(_HAND_KEYS))})"
        )
    base = hand_preset(data.pop("preset")) if "preset" in data else None
    try:
        if base is not None:
            return replace(base, **data)
        return HandModel(**data)
    except TypeError as exc:
        raise InputError(f"{path}: {exc}") from None
