"""A parallel-jaw gripper: a palm and two fingers as boxes, pads at the fingertips, a stroke
and a finger force limit.

The gripper frame (README, "Gripper frame"):

* origin at the TCP, the point midway between the two pad centres at the grasp;
* ``z`` the approach: from the palm towards the object (the gripper moves along ``+z`` to
  reach the grasp);
* ``y`` the closing axis: finger 0 sits at ``y = -w/2`` and closes along ``+y``, finger 1 at
  ``y = +w/2`` and closes along ``-y`` (``w`` the opening between the pad faces);
* ``x = y cross z``.

Each finger is a box ``finger_width`` (along x) by ``finger_thickness`` (along y) by
``finger_length`` (along z, from the palm face to the fingertip); its pad, ``pad_width`` by
``pad_length``, stands ``pad_thickness`` proud of the finger's inner face at the fingertip and
is centred on the TCP's plane ``z = 0``, so the fingertip is at ``z = pad_length / 2`` and the
finger box's inner face at ``|y| = w/2 + pad_thickness``.  The pad is the compliant contact,
not a collision body.  The palm is a box ``palm_width``
(x) by ``palm_length`` (y) by ``palm_depth`` (z) behind the fingers; the gripper's mounting
point (the flange) is the centre of the palm's back face, ``tcp_depth`` behind the TCP.

Lengths in m, forces in N.  Each finger is the paper's hybrid-controlled prismatic finger
(0 <= tau <= tau_max along its closing direction; ``tau_max = None``: position-controlled).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from cagegrasp.checks import is_finite_number, short_repr
from cagegrasp.errors import InputError
from cagegrasp.objects.handspec import HandSpec, check_tau_max
from cagegrasp.objects.units import Graspable

__all__ = ["GRIPPER_PRESETS", "GripperModel", "gripper_preset"]

#: Largest accepted gripper dimension, m: beyond it the units are wrong.
MAX_GRIPPER_LENGTH_M = 2.0


@dataclass(frozen=True)
class GripperModel(HandSpec):
    """A parallel-jaw gripper (see the module docstring).

    Attributes
    ----------
    name : str
    stroke : float
        Largest opening between the pad faces, m.
    finger_length, finger_width, finger_thickness : float
        Finger box along z, x and y, m.
    palm_depth, palm_width, palm_length : float
        Palm box along z, x and y, m.
    pad_length, pad_width : float
        Pad along z and x, m (at most the finger's).
    pad_thickness : float
        How far the pad stands proud of the finger's inner face, m.
    tau_max : float or None
        Force limit of each finger, N; ``None``: position-controlled.
    compliance : float
        Depth within which points of a pressed pad count as touching, m: a pad on a curved
        surface touches on a patch, modelled by the pad points within this depth of the
        surface (README, "Pads").
    pregrasp : float
        Distance the pre-grasp pose is backed off along ``-z``, m.
    kind : str
        ``"gripper"`` (for hand files).
    """

    name: str
    stroke: float
    finger_length: float
    finger_width: float
    finger_thickness: float
    palm_depth: float
    palm_width: float
    palm_length: float
    pad_length: float
    pad_width: float
    tau_max: float | None
    pad_thickness: float = 0.002
    compliance: float = 0.001
    pregrasp: float = 0.05
    kind: str = "gripper"

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"gripper: name must be a non-empty string, got {self.name!r}")
        if self.kind != "gripper":
            raise InputError(f"gripper {self.name}: kind must be 'gripper'")
        for f in fields(self):
            if f.name in ("name", "tau_max", "kind"):
                continue
            v = getattr(self, f.name)
            if not (is_finite_number(v) and 0 < v <= MAX_GRIPPER_LENGTH_M):
                raise InputError(
                    f"gripper {self.name}: {f.name} must be a length of 0-"
                    f"{MAX_GRIPPER_LENGTH_M:g} m, got {short_repr(v)}"
                )
        check_tau_max(self.name, self.tau_max)
        if self.pad_length > self.finger_length or self.pad_width > self.finger_width:
            raise InputError(f"gripper {self.name}: the pad is larger than the finger")
        need = self.stroke + 2 * (self.finger_thickness + self.pad_thickness)
        if self.palm_length < need:
            raise InputError(
                f"gripper {self.name}: palm_length must hold the fingers fully open "
                f"(>= stroke + 2 (finger_thickness + pad_thickness) = {need:g} m)"
            )

    # -- geometry -----------------------------------------------------------------------------
    @property
    def fingers(self) -> int:
        """2."""
        return 2

    @property
    def tip_z(self) -> float:
        """The fingertips' ``z`` in the gripper frame, m."""
        return 0.5 * self.pad_length

    @property
    def tcp_depth(self) -> float:
        """Distance from the mounting point (the palm's back face) to the TCP, m."""
        return self.palm_depth + self.finger_length - self.tip_z

    def boxes(self, width: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """The palm and the fingers at opening ``width`` (m): ``(name, centre, size)`` each,
        in the gripper frame (axes aligned with it), m."""
        t, L = self.finger_thickness, self.finger_length
        z_mid = self.tip_z - 0.5 * L
        palm_z = self.tip_z - L - 0.5 * self.palm_depth
        inner = 0.5 * width + self.pad_thickness
        return [
            (
                "palm",
                np.array([0.0, 0.0, palm_z]),
                np.array([self.palm_width, self.palm_length, self.palm_depth]),
            ),
            (
                "finger0",
                np.array([0.0, -inner - 0.5 * t, z_mid]),
                np.array([self.finger_width, t, L]),
            ),
            (
                "finger1",
                np.array([0.0, inner + 0.5 * t, z_mid]),
                np.array([self.finger_width, t, L]),
            ),
        ]

    def pad_boxes(self, width: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """The two pads at opening ``width`` (m) as boxes, ``(name, centre, size)`` each, in
        the gripper frame, m: ``pad_width`` (x) by ``pad_thickness`` (y) by ``pad_length``
        (z), on the fingers' inner faces, centred on ``z = 0``.  Not collision bodies (the
        pads are the contact); the table's safety margin (``plan --clearance``) reads their
        corners."""
        y = 0.5 * width + 0.5 * self.pad_thickness
        size = np.array([self.pad_width, self.pad_thickness, self.pad_length])
        return [
            ("pad0", np.array([0.0, -y, 0.0]), size),
            ("pad1", np.array([0.0, y, 0.0]), size.copy()),
        ]

    def pad_grid(self, count: int = 7) -> np.ndarray:
        """Points of a pad face in its own ``(x, z)`` coordinates (m, centred on the pad),
        a ``count`` by ``count`` grid with the corners, shape (count^2, 2)."""
        xs = np.linspace(-0.5 * self.pad_width, 0.5 * self.pad_width, count)
        zs = np.linspace(-0.5 * self.pad_length, 0.5 * self.pad_length, count)
        gx, gz = np.meshgrid(xs, zs, indexing="ij")
        return np.column_stack([gx.ravel(), gz.ravel()])

    @property
    def size(self) -> float:
        """Largest extent of the open gripper, m (for scale-dependent tolerances)."""
        return max(self.palm_length, self.palm_width, self.tcp_depth + self.tip_z)

    def graspable(self, friction: float) -> Graspable:
        """What this gripper can plausibly grasp (``--units auto``, the plan's warnings): an
        object whose narrowest side fits the stroke, at least half a pad (or 5 mm) across,
        at most as heavy as the pinch carries by friction (``2 mu tau_max``)."""
        return Graspable(
            what=f"the {self.name}'s {self.stroke * 1e3:.3g} mm stroke",
            max_width_m=self.stroke,
            min_size_m=max(0.005, 0.5 * self.pad_width),
            typical_m=self.stroke,
            max_weight_n=None if self.tau_max is None else 2.0 * friction * self.tau_max,
        )

    @staticmethod
    def _preset(name: str) -> GripperModel:
        return gripper_preset(name)


#: Presets, dimensions approximate from the makers' public data sheets.
GRIPPER_PRESETS = {
    # Franka Emika Hand (the Panda's gripper): 80 mm stroke, 70 N continuous grip force;
    # flange to TCP 0.1034 m; fingers about 20 mm wide with pads of about 18 x 17 mm.
    "franka": GripperModel(
        "franka",
        stroke=0.08,
        finger_length=0.046,
        finger_width=0.02,
        finger_thickness=0.012,
        palm_depth=0.066,
        palm_width=0.06,
        palm_length=0.2,
        pad_length=0.0172,
        pad_width=0.018,
        tau_max=70.0,
    ),
    # Robotiq 2F-140-like: 140 mm stroke, grip force up to 125 N, fingers of about
    # 27 mm with pads of about 27 x 40 mm.
    "wide": GripperModel(
        "wide",
        stroke=0.14,
        finger_length=0.065,
        finger_width=0.027,
        finger_thickness=0.01,
        palm_depth=0.1,
        palm_width=0.075,
        palm_length=0.17,
        pad_length=0.04,
        pad_width=0.027,
        tau_max=125.0,
    ),
}


def gripper_preset(name: str) -> GripperModel:
    """A preset gripper: ``franka`` (also ``parallel``) or ``wide``."""
    if name == "parallel":
        name = "franka"
    try:
        return GRIPPER_PRESETS[name]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown gripper {name!r}: a preset ({', '.join(GRIPPER_PRESETS)}) or a hand file"
        ) from None
