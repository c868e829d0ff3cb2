"""Hand models and the one loader for hand names and hand files.

:class:`HandModel` is a hand of ``N`` free point-contact fingertips (``kind: "spread"``): each
finger is the paper's hybrid-controlled prismatic finger pushing along the inward normal at
its contact with a joint force ``0 <= tau <= tau_max`` (``tau_max = None``:
position-controlled), a fingertip sphere of ``tip_radius`` and a capsule body of
``body_radius`` behind it, ``body_length`` long, along the joint axis.  The parallel-jaw
gripper is :class:`cagegrasp.objects.gripper.GripperModel` (``kind: "gripper"``).  Lengths in
m, forces in N.
"""

from __future__ import annotations

from dataclasses import dataclass

from cagegrasp.checks import is_finite_number, short_repr
from cagegrasp.errors import InputError
from cagegrasp.fileio import read_json_object
from cagegrasp.objects.handspec import HandSpec, check_tau_max
from cagegrasp.objects.units import Graspable

__all__ = [
    "HAND_PRESETS",
    "HandModel",
    "hand_files",
    "hand_from_file",
    "hand_preset",
    "load_hand",
]


@dataclass(frozen=True)
class HandModel(HandSpec):
    """A hand (see the module docstring).

    Attributes
    ----------
    name : str
    kind : {"spread"}
    fingers : int
        Number of fingers, 1-8.
    tip_radius : float
        Fingertip sphere radius, m.
    body_radius : float
        Finger body capsule radius, m.
    body_length : float
        Finger body length behind the tip, m.
    tau_max : float or None
        Joint force limit, N; ``None`` for position control.
    """

    name: str
    kind: str
    fingers: int
    tip_radius: float
    body_radius: float
    body_length: float
    tau_max: float | None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"hand: name must be a non-empty string, got {self.name!r}")
        if self.kind != "spread":
            raise InputError(
                f"hand {self.name}: kind must be 'spread' (free fingertips) or 'gripper'"
            )
        if isinstance(self.fingers, bool) or not isinstance(self.fingers, int):
            raise InputError(f"hand {self.name}: fingers must be an integer 1-8")
        if not 1 <= self.fingers <= 8:
            raise InputError(f"hand {self.name}: fingers must be an integer 1-8")
        for key in ("tip_radius", "body_radius", "body_length"):
            v = getattr(self, key)
            if not (is_finite_number(v) and 0 <= v <= MAX_HAND_LENGTH_M):
                raise InputError(
                    f"hand {self.name}: {key} must be a length of 0-{MAX_HAND_LENGTH_M:g} m, "
                    f"got {short_repr(v)}"
                )
        check_tau_max(self.name, self.tau_max)

    def graspable(self, friction: float) -> Graspable:
        """What these fingertips can plausibly grasp (``--units auto``, the plan's
        warnings): at least two fingertips across (4 tip radii), at most
        :data:`MAX_SPREAD_OBJECT_M` across its narrowest side (free fingertips have no
        stroke), at most as heavy as the fingers push together (``fingers x tau_max``).
        ``friction`` is not used (the bound counts the normal forces only)."""
        return Graspable(
            what=f"{self.fingers} fingertips of {self.tip_radius * 1e3:.3g} mm radius",
            max_width_m=MAX_SPREAD_OBJECT_M,
            min_size_m=4.0 * self.tip_radius,
            typical_m=TYPICAL_SPREAD_OBJECT_M,
            max_weight_n=None if self.tau_max is None else self.fingers * self.tau_max,
        )

    @staticmethod
    def _preset(name: str):
        return hand_preset(name)


#: Narrowest side of an object free fingertips plausibly grasp, at most, m: a hand's fingers
#: span a few decimetres (a human hand 0.2 m); beyond, the file's units are the likelier error.
MAX_SPREAD_OBJECT_M = 0.3

#: A typical object's size for free fingertips, m (of several unit readings that fit, the
#: nearest to it wins).
TYPICAL_SPREAD_OBJECT_M = 0.1


#: Largest accepted hand length (tip, body, pad), m: beyond it the units are wrong.
MAX_HAND_LENGTH_M = 10.0

HAND_PRESETS = {
    "three": HandModel("three", "spread", 3, 0.006, 0.005, 0.05, 15.0),
    "four": HandModel("four", "spread", 4, 0.006, 0.005, 0.05, 15.0),
}


def hand_preset(name: str):
    """A preset hand: ``three`` or ``four`` (free fingertips), ``parallel`` (= ``franka``),
    ``franka`` or ``wide`` (grippers), ``allegro`` or ``panda`` (URDF hands, the ``robots``
    extra)."""
    from cagegrasp.objects.gripper import GRIPPER_PRESETS, gripper_preset
    from cagegrasp.objects.urdf_hand import URDF_HAND_PRESETS, urdf_hand_preset

    if name in GRIPPER_PRESETS or name == "parallel":
        return gripper_preset(name)
    if name in URDF_HAND_PRESETS:
        return urdf_hand_preset(name)
    try:
        return HAND_PRESETS[name]
    except (KeyError, TypeError):
        names = ", ".join(["parallel", *GRIPPER_PRESETS, *HAND_PRESETS, *URDF_HAND_PRESETS])
        raise InputError(
            f"unknown hand {name!r}: a preset ({names}), a hand JSON file or a URDF"
        ) from None


def hand_from_dict(data, where: str = "hand"):
    """A :class:`HandModel` or a :class:`~cagegrasp.objects.gripper.GripperModel` from its
    JSON form: ``"kind": "gripper"`` (or a gripper ``"preset"``) is a gripper."""
    from cagegrasp.objects.gripper import GRIPPER_PRESETS, GripperModel
    from cagegrasp.objects.urdf_hand import URDF_HAND_PRESETS, urdf_hand_from_dict

    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a JSON object")
    preset = data.get("preset")
    if data.get("kind") == "urdf" or (isinstance(preset, str) and preset in URDF_HAND_PRESETS):
        return urdf_hand_from_dict(data, where)
    gripper_preset_named = isinstance(preset, str) and (
        preset in GRIPPER_PRESETS or preset == "parallel"
    )
    if data.get("kind") == "gripper" or gripper_preset_named:
        return GripperModel.from_dict(data, where)
    return HandModel.from_dict(data, where)


def hand_from_file(path: str):
    """A hand from a JSON file (:func:`hand_from_dict`; a URDF hand's description takes its
    relative paths from the file's directory), or a URDF with its description beside it."""
    from cagegrasp.objects.urdf_hand import urdf_hand_from_file

    if path.lower().endswith(".urdf"):
        return urdf_hand_from_file(path)
    data = read_json_object(path, "hand file")
    if data.get("kind") == "urdf":
        return urdf_hand_from_file(path)
    return hand_from_dict(data, where=path)


def hand_files(hand, given: str | None = None) -> list[str]:
    """The files a hand was read from: the hand file given (a description or a URDF), and for
    a URDF hand its URDF and every mesh it names.  No output may replace one of them."""
    import os

    out = [os.path.abspath(given)] if given and os.path.isfile(given) else []
    if given and given.lower().endswith(".urdf"):  # its description beside it was read too
        desc = given[: -len(".urdf")] + ".hand.json"
        if os.path.isfile(desc):
            out.append(os.path.abspath(desc))
    return out + hand.source_files()


def load_hand(name: str):
    """A hand file (if ``name`` is an existing path: a named pipe or a broken link there is
    refused as such, not taken for a preset's name) or a preset."""
    import os

    return hand_from_file(name) if os.path.lexists(name) else hand_preset(name)
