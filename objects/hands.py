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
from dataclasses import MISSING, asdict, dataclass, fields, replace

from cagegrasp.errors import InputError
from cagegrasp.fileio import read_json_object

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
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"hand: name must be a non-empty string, got {self.name!r}")
        if self.kind not in ("parallel", "spread"):
            raise InputError(f"hand {self.name}: kind must be 'parallel' or 'spread'")
        if isinstance(self.fingers, bool) or not isinstance(self.fingers, int):
            raise InputError(f"hand {self.name}: fingers must be an integer 1-8")
        if not 1 <= self.fingers <= 8:
            raise InputError(f"hand {self.name}: fingers must be an integer 1-8")
        if self.kind == "parallel" and self.fingers != 2:
            raise InputError(f"hand {self.name}: a parallel gripper has 2 fingers")
        for key in ("tip_radius", "body_radius", "body_length", "pad_radius"):
            v = getattr(self, key)
            if isinstance(v, bool) or not (
                isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= MAX_HAND_LENGTH_M
            ):
                raise InputError(
                    f"hand {self.name}: {key} must be a length of 0-{MAX_HAND_LENGTH_M:g} m, "
                    f"got {v!r}"
                )
        tau = self.tau_max
        if tau is not None and (
            isinstance(tau, bool)
            or not isinstance(tau, int | float)
            or not (math.isfinite(tau) and tau >= 0)
        ):
            raise InputError(f"hand {self.name}: tau_max must be a number >= 0 N or null")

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

    @classmethod
    def from_dict(cls, data, where: str = "hand") -> HandModel:
        """A hand from its JSON form: the fields of :class:`HandModel`, optionally starting
        from ``"preset": NAME`` and overriding some of them.

        Raises
        ------
        InputError
            Unknown keys, a missing field, a value of the wrong type, naming ``where``.
        """
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected a JSON object")
        data = dict(data)
        unknown = sorted(set(data) - _HAND_KEYS)
        if unknown:
            raise InputError(
                f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(_HAND_KEYS))})"
            )
        base = None
        if "preset" in data:
            preset = data.pop("preset")
            if not isinstance(preset, str):
                raise InputError(f"{where}: preset must be a preset's name, got {preset!r}")
            base = hand_preset(preset)
        if base is not None:
            return replace(base, **data)
        missing = [k for k in _REQUIRED_HAND_KEYS if k not in data]
        if missing:
            raise InputError(f"{where}: missing key {missing[0]!r} (or give a 'preset')")
        return cls(**data)


#: Largest accepted hand length (tip, body, pad), m: beyond it the units are wrong.
MAX_HAND_LENGTH_M = 10.0

HAND_PRESETS = {
    "parallel": HandModel("parallel", "parallel", 2, 0.004, 0.004, 0.06, 20.0, 0.008),
    "three": HandModel("three", "spread", 3, 0.006, 0.005, 0.05, 15.0),
    "four": HandModel("four", "spread", 4, 0.006, 0.005, 0.05, 15.0),
}


def hand_preset(name: str) -> HandModel:
    """A preset hand: ``parallel``, ``three`` or ``four``."""
    try:
        return HAND_PRESETS[name]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown hand {name!r}: a preset ({', '.join(HAND_PRESETS)}) or a hand JSON file"
        ) from None


_HAND_KEYS = {f.name for f in fields(HandModel)} | {"preset"}
_REQUIRED_HAND_KEYS = tuple(f.name for f in fields(HandModel) if f.default is MISSING)


def hand_from_file(path: str) -> HandModel:
    """A hand from a JSON file (the format of :meth:`HandModel.from_dict`)."""
    return HandModel.from_dict(read_json_object(path, "hand file"), where=path)
