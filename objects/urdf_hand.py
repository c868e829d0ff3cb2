"""Robot hands from URDF: the hand description and its presets (no pinocchio here: the
kinematic hand is :mod:`cagegrasp.objects.urdf_kinematics`, the links' collision geometry
:mod:`cagegrasp.objects.urdf_links`).

A **hand description** (JSON, README "URDF hands") names what the URDF alone does not say::

    {"kind": "urdf",
     "name": "three_finger",
     "urdf": "three_finger.urdf",          relative to the description file (or absolute)
     "package_dirs": ["."],                optional: where package:// paths resolve
     "palm": "palm",                       the palm link: its frame is the hand's pose
     "approach": [0, 0, 1],                palm frame: the direction the hand moves to reach
     "centre": [0, 0, 0.06],               palm frame: the point aimed at the object, m
     "fingers": [{"name": "f0",
                  "joints": ["f0_j0", "f0_j1"],   base to tip
                  "closing": [-1, -1]}],         +1 / -1: the joint's closing direction;
                                                 0: held at its pre-shape (position control)
     "preshape": {"f0_j0": 0.3},           optional, rad or m; default: the open limit
     "closed": {"f0_j0": -1.0},            optional; default: the closing limit
     "locked": {"arm_joint": 0.0},         optional: other movable joints' values
     "tau_max": "urdf",                    "urdf" (the URDF effort limits), a number, null
                                           (position control) or {joint: number | null}
     "depth": 0.03, "pregrasp": 0.05, "compliance": 0.001}   m, optional

**Sign convention** (paper eq. 2-3): each finger joint's coordinate is taken along its
closing direction, ``theta_j = closing_j * q_j``.  A contact's Jacobian column for the joint
is the contact point's velocity per unit of closing motion, so the joint force
``tau_j = J_j^T f`` of a pushing contact force is positive when the contact pushes the finger
back open, and the hybrid controller's bound reads ``0 <= tau_j <= tau_max_j``: a joint
pushes in its closing direction only.  Joints with ``closing = 0`` are *held* at the pre-shape:
position-controlled by a motor with the same force limit, ``-tau_max_j <= tau_j <= tau_max_j``
(their Jacobian columns along ``+q``), and they do not move in the measure's kinematic test;
without a limit (``tau_max`` null, or no effort in the URDF) they are rigid.

Frames: the palm frame is the palm link's frame; every placement here is in it (m, rad).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from cagegrasp.checks import is_finite_number, short_repr
from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file
from cagegrasp.objects.units import Graspable
from cagegrasp.validate import check_keys, direction, fail, required, vector

__all__ = [
    "URDF_HAND_PRESETS",
    "FingerChain",
    "UrdfHandModel",
    "urdf_hand_from_dict",
    "urdf_hand_from_file",
    "urdf_hand_preset",
]

#: Largest accepted hand length (depth, pregrasp, compliance, centre), m.
MAX_URDF_HAND_LENGTH_M = 2.0

_DESCRIPTION_KEYS = {
    "kind",
    "name",
    "urdf",
    "package_dirs",
    "palm",
    "approach",
    "centre",
    "fingers",
    "preshape",
    "closed",
    "locked",
    "tau_max",
    "depth",
    "pregrasp",
    "compliance",
    "urdf_sha256",
    "preset",
}
_FINGER_KEYS = {"name", "joints", "closing"}

_ERD = "example-robot-data:"


def _length(value, where: str, low_open: bool = True) -> float:
    if not is_finite_number(value):
        fail(where, f"expected a length in m, got {short_repr(value)}")
    v = float(value)
    if (v <= 0 if low_open else v < 0) or v > MAX_URDF_HAND_LENGTH_M:
        fail(where, f"must be a length of 0-{MAX_URDF_HAND_LENGTH_M:g} m, got {short_repr(value)}")
    return v


def _vec3(
    value, where: str, unit: bool = False, bound: float | None = None
) -> tuple[float, float, float]:
    """Three finite numbers; ``unit``: a direction, returned normalised (overflow-safe: a huge
    approach is still a direction); ``bound``: each component's largest magnitude (m)."""
    v = vector(value, 3, where)
    if bound is not None and np.max(np.abs(v)) > bound:
        fail(where, f"each component must be within {bound:g} m, got {short_repr(value)}")
    if unit:
        v = direction(v, where)
    x, y, z = (float(c) for c in v)
    return x, y, z


def _joint_values(value, where: str) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        fail(where, "expected an object {joint: value}")
    out = {}
    for k, v in value.items():
        if not is_finite_number(v):
            fail(f"{where}.{k}", f"expected a number (rad or m), got {short_repr(v)}")
        out[str(k)] = float(v)
    return out


@dataclass(frozen=True)
class FingerChain:
    """One finger of a URDF hand.

    Attributes
    ----------
    name : str
    joints : tuple of str
        Its movable joints, base to tip.
    closing : tuple of int
        Per joint ``+1`` or ``-1`` (the direction of ``q`` that closes the hand) or ``0`` (held
        at its pre-shape value, position-controlled).
    """

    name: str
    joints: tuple[str, ...]
    closing: tuple[int, ...]

    @classmethod
    def from_dict(cls, data, where: str) -> FingerChain:
        check_keys(data, _FINGER_KEYS, where)
        name = data.get("name")
        if not isinstance(name, str) or not name:
            fail(f"{where}.name", "expected a non-empty string")
        joints = data.get("joints")
        if (
            not isinstance(joints, list)
            or not joints
            or not all(isinstance(j, str) for j in joints)
        ):
            fail(f"{where}.joints", "expected a non-empty list of joint names")
        closing = data.get("closing")
        if not isinstance(closing, list) or len(closing) != len(joints):
            fail(f"{where}.closing", f"expected {len(joints)} entries of +1, -1 or 0")
        if any(isinstance(c, bool) or c not in (-1, 0, 1) for c in closing):
            fail(f"{where}.closing", f"entries must be +1, -1 or 0, got {closing!r}")
        if not any(closing):
            fail(f"{where}.closing", "no joint closes this finger (all 0)")
        return cls(name, tuple(joints), tuple(int(c) for c in closing))

    def to_dict(self) -> dict:
        return {"name": self.name, "joints": list(self.joints), "closing": list(self.closing)}


@dataclass(frozen=True)
class UrdfHandModel:
    """A hand described by a URDF and a hand description (see the module docstring).

    Attributes
    ----------
    name : str
    urdf : str
        Absolute path of the URDF, or ``example-robot-data:RELATIVE`` for a preset's.
    palm : str
        The palm link.
    chains : tuple of FingerChain
        The fingers (``"fingers"`` in JSON).
    approach : tuple of 3 floats
        Palm frame, unit: the direction the hand moves to reach the object.
    centre : tuple of 3 floats
        Palm frame, m: the point of the open hand aimed at the object.
    preshape, closed, locked : dict
        Joint values (rad or m): the open pre-shape, the end of the closing motion, and the
        values of movable joints in no finger.  Missing finger joints default to their open
        and closing limits; missing other joints to 0 clipped into their limits.
    tau_max : "urdf", float, None or dict
        Joint force limits (N m revolute, N prismatic): the URDF's ``effort`` limits, one
        number for every joint, ``None`` (position control), or per joint.
    depth : float
        How far past the surface point the centre is aimed at most, m (the sampler aims it
        midway through the object along the approach, at most this deep).
    pregrasp : float
        Back-off of the pre-grasp pose along ``-approach``, m.
    compliance : float
        Depth within which link points count as touching, m (the contact patch).
    package_dirs : tuple of str
        Where ``package://`` paths resolve.
    urdf_sha256 : str or None
        The URDF's SHA-256 as planned (checked when the hand is built from a document).
    preset : str or None
        The preset it came from.
    """

    name: str
    urdf: str
    palm: str
    chains: tuple[FingerChain, ...]
    approach: tuple[float, float, float] = (0.0, 0.0, 1.0)
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    preshape: dict = field(default_factory=dict)
    closed: dict = field(default_factory=dict)
    locked: dict = field(default_factory=dict)
    tau_max: float | str | dict[str, float | str | None] | None = "urdf"
    depth: float = 0.03
    pregrasp: float = 0.05
    compliance: float = 0.001
    package_dirs: tuple[str, ...] = ()
    urdf_sha256: str | None = None
    preset: str | None = None
    kind: str = "urdf"

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other) -> bool:
        return isinstance(other, UrdfHandModel) and self.key == other.key

    @property
    def key(self) -> str:
        """A canonical JSON string of the description (cache key)."""
        return json.dumps(self.to_dict(), sort_keys=True)

    @property
    def fingers(self) -> int:
        """Number of fingers."""
        return len(self.chains)

    @property
    def urdf_path(self) -> str:
        """The URDF file, resolved (a preset's in the installed example-robot-data)."""
        if self.urdf.startswith(_ERD):
            return os.path.join(_erd_share(self.name), self.urdf[len(_ERD) :])
        return self.urdf

    def with_overrides(self, tau_max=None, compliance=None, pregrasp=None, **kw):
        """A copy with ``tau_max`` (``"position"``: position control), ``compliance`` or
        ``pregrasp`` (m) replaced; the other hands' options (``tip_radius`` ...) do not apply
        and are refused."""
        from dataclasses import replace

        clean = {k: v for k, v in kw.items() if v is not None}
        if clean:
            raise InputError(
                f"hand {self.name}: {', '.join(sorted(clean))} do not apply to a URDF hand "
                "(edit its description)"
            )
        out = self
        if tau_max is not None:
            out = replace(out, tau_max=None if tau_max == "position" else float(tau_max))
        if compliance is not None:
            out = replace(out, compliance=_length(compliance, "--compliance"))
        if pregrasp is not None:
            out = replace(out, pregrasp=_length(pregrasp, "--pregrasp"))
        return out

    def search_dirs(self) -> list[str]:
        """Where the URDF's ``package://`` paths resolve, in order: the description's
        ``package_dirs``, example-robot-data's models for a preset's URDF, the URDF's folder."""
        dirs = list(self.package_dirs)
        if self.urdf.startswith(_ERD):
            dirs.append(os.path.dirname(_erd_share(self.name)))
        dirs.append(os.path.dirname(os.path.abspath(self.urdf_path)))
        return dirs

    def source_files(self) -> list[str]:
        """The files the hand is built from: its URDF and every mesh it names (absolute
        paths; loads the kinematic hand, the ``robots`` extra)."""
        from cagegrasp.objects.urdf_kinematics import kinematic_hand

        return list(kinematic_hand(self).files)

    def to_dict(self) -> dict:
        """JSON form (a hand description with the URDF path made absolute)."""
        out = {
            "kind": "urdf",
            "name": self.name,
            "urdf": self.urdf,
            "palm": self.palm,
            "approach": list(self.approach),
            "centre": list(self.centre),
            "fingers": [c.to_dict() for c in self.chains],
            "preshape": dict(self.preshape),
            "closed": dict(self.closed),
            "locked": dict(self.locked),
            "tau_max": self.tau_max,
            "depth": self.depth,
            "pregrasp": self.pregrasp,
            "compliance": self.compliance,
            "package_dirs": list(self.package_dirs),
            "urdf_sha256": self.urdf_sha256,
        }
        if self.preset is not None:
            out["preset"] = self.preset
        return out

    def graspable(self, friction: float) -> Graspable:
        """What this hand can plausibly grasp (``--units auto``, the plan's warnings): an
        object whose narrowest side fits the open hand's span (:meth:`KinematicHand.open_span`),
        at least a tenth of it (or 5 mm) across.  Joint torques give no simple bound on the
        weight: none is set.  ``friction`` is not used."""
        from cagegrasp.objects.urdf_kinematics import kinematic_hand

        span = kinematic_hand(self).open_span()
        return Graspable(
            what=f"the {self.name}'s {span * 1e3:.4g} mm open span",
            max_width_m=span,
            min_size_m=max(0.005, 0.1 * span),
            typical_m=span,
        )

    def joint_force_limit(self, joint: str, effort: float) -> float:
        """The force limit of a closing joint: ``inf`` for position control."""
        t = self.tau_max
        if isinstance(t, dict):
            t = t.get(joint, "urdf")
        if t == "urdf":
            if not (math.isfinite(effort) and effort > 0):
                raise InputError(
                    f"hand {self.name}: joint {joint} has no effort limit in the URDF; give "
                    "tau_max in the hand description"
                )
            return float(effort)
        return math.inf if t is None else float(t)


def _check_tau(value, where: str):
    def one(v, w):
        if v is None or v == "urdf":
            return v
        if not (is_finite_number(v) and v >= 0):
            fail(w, f'expected "urdf", a number >= 0 (N m or N) or null, got {short_repr(v)}')
        return float(v)

    if isinstance(value, dict):
        return {str(k): one(v, f"{where}.{k}") for k, v in value.items()}
    return one(value, where)


def urdf_hand_from_dict(data, where: str = "hand", base_dir: str | None = None) -> UrdfHandModel:
    """A :class:`UrdfHandModel` from its JSON form (a hand description).

    Parameters
    ----------
    data : dict
    where : str
        For messages.
    base_dir : str, optional
        Directory relative ``urdf`` and ``package_dirs`` paths are taken from (the
        description's); default the working directory.

    Raises
    ------
    InputError
    """
    if not isinstance(data, dict):
        fail(where, "expected a JSON object")
    check_keys(data, _DESCRIPTION_KEYS, where)
    data = dict(data)
    if "preset" in data:
        preset = data.pop("preset")
        base = urdf_hand_preset(preset).to_dict()
        base.pop("preset", None)
        base.update(data)
        hand = urdf_hand_from_dict(base, where, base_dir)
        from dataclasses import replace

        return replace(hand, preset=preset)
    if data.get("kind", "urdf") != "urdf":
        fail(f"{where}.kind", "expected 'urdf'")
    for key in ("name", "urdf", "palm", "fingers"):
        required(data, key, where)
    name = data["name"]
    if not isinstance(name, str) or not name:
        fail(f"{where}.name", "expected a non-empty string")
    base_dir = base_dir or os.getcwd()
    urdf = data["urdf"]
    if not isinstance(urdf, str) or not urdf:
        fail(f"{where}.urdf", "expected a path")
    if not urdf.startswith(_ERD):
        urdf = os.path.abspath(os.path.join(base_dir, urdf))
        check_input_file(urdf, f"{where}.urdf: {urdf}")
    dirs = data.get("package_dirs", [])
    if not isinstance(dirs, list) or not all(isinstance(p, str) for p in dirs):
        fail(f"{where}.package_dirs", "expected a list of directories")
    dirs = tuple(os.path.abspath(os.path.join(base_dir, p)) for p in dirs)
    palm = data["palm"]
    if not isinstance(palm, str) or not palm:
        fail(f"{where}.palm", "expected a link name")
    fingers = data["fingers"]
    if not isinstance(fingers, list) or not fingers:
        fail(f"{where}.fingers", "expected a non-empty list of fingers")
    chains = tuple(FingerChain.from_dict(f, f"{where}.fingers[{i}]") for i, f in enumerate(fingers))
    names = [j for c in chains for j in c.joints]
    dup = sorted({j for j in names if names.count(j) > 1})
    if dup:
        fail(f"{where}.fingers", f"joint {dup[0]!r} is in more than one finger")
    sha = data.get("urdf_sha256")
    if sha is not None and not isinstance(sha, str):
        fail(f"{where}.urdf_sha256", "expected a string or null")
    return UrdfHandModel(
        name=name,
        urdf=urdf,
        palm=palm,
        chains=chains,
        approach=_vec3(data.get("approach", [0, 0, 1]), f"{where}.approach", unit=True),
        centre=_vec3(
            data.get("centre", [0, 0, 0]), f"{where}.centre", bound=MAX_URDF_HAND_LENGTH_M
        ),
        preshape=_joint_values(data.get("preshape"), f"{where}.preshape"),
        closed=_joint_values(data.get("closed"), f"{where}.closed"),
        locked=_joint_values(data.get("locked"), f"{where}.locked"),
        tau_max=_check_tau(data.get("tau_max", "urdf"), f"{where}.tau_max"),
        depth=_length(data.get("depth", 0.03), f"{where}.depth", low_open=False),
        pregrasp=_length(data.get("pregrasp", 0.05), f"{where}.pregrasp"),
        compliance=_length(data.get("compliance", 0.001), f"{where}.compliance"),
        package_dirs=dirs,
        urdf_sha256=sha,
    )


def urdf_hand_from_file(path: str) -> UrdfHandModel:
    """A hand from a description file (``X.json``), or from a URDF with its description
    beside it (``X.urdf`` and ``X.hand.json``)."""
    from cagegrasp.fileio import read_json_object

    if path.lower().endswith(".urdf"):
        desc = path[: -len(".urdf")] + ".hand.json"
        if not os.path.lexists(desc):
            raise InputError(
                f"{path}: a URDF hand needs its description beside it ({os.path.basename(desc)}: "
                "palm, fingers, closing directions; README 'URDF hands')"
            )
        data = read_json_object(desc, "hand description")
        data.setdefault("urdf", os.path.basename(path))
        return urdf_hand_from_dict(data, desc, os.path.dirname(os.path.abspath(desc)))
    data = read_json_object(path, "hand description")
    return urdf_hand_from_dict(data, path, os.path.dirname(os.path.abspath(path)))


# -- presets (the robots extra) ---------------------------------------------------------------


def _erd_share(hand: str) -> str:
    """The installed example-robot-data's ``share/example-robot-data`` directory."""
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        raise InputError(
            f"hand {hand} needs the robots extra: pip install 'cagegrasp[robots]'"
        ) from None
    share = dist.locate_file("cmeel.prefix/share/example-robot-data")
    if not os.path.isdir(str(share)):
        raise InputError(f"hand {hand}: example-robot-data is installed without its robots")
    return str(share)


#: Preset hands whose URDFs come from the ``example-robot-data`` package (``pip install
#: 'cagegrasp[robots]'``).  The descriptions are ours; the URDFs are read from the package.
URDF_HAND_PRESETS = {
    # Wonik Allegro hand (right): 4 fingers, 16 revolute joints, effort 15 (URDF).  The palm's
    # inner face looks along +x; the fingers flex about their y axes (+q closes) and their
    # abduction joints (0, 4, 8) are held straight; the thumb is held in opposition by its
    # joints 12 and 13 and closes with 14 and 15, from half bent (straight, it would reach
    # 13 cm past the palm and dig into the table).  The centre is in front of the palm
    # between the fingers and the thumb; pre-shape and centre were chosen on the box and the
    # cylinder on a table, where they hold in about 55 % and 90 % of the grasps found.
    "allegro": {
        "kind": "urdf",
        "name": "allegro",
        "urdf": _ERD + "robots/allegro_hand_description/urdf/allegro_right_hand.urdf",
        "palm": "palm_link",
        "approach": [1, 0, 0],
        "centre": [0.09, 0.02, 0.02],
        "fingers": [
            {
                "name": name,
                "joints": [f"joint_{4 * i + j}.0" for j in range(4)],
                "closing": [0, 0, 1, 1] if name == "thumb" else [0, 1, 1, 1],
            }
            for i, name in enumerate(("index", "middle", "ring", "thumb"))
        ],
        "preshape": {
            **{f"joint_{k}.0": 0.0 for k in range(12)},
            "joint_12.0": 1.3,
            "joint_13.0": 0.3,
            "joint_14.0": 0.4,
            "joint_15.0": 0.0,
        },
        "depth": 0.06,
        "pregrasp": 0.06,
        "compliance": 0.001,
        "package_dirs": [],
    },
    # Franka Emika Panda hand: 2 prismatic fingers (0-0.04 m each, effort 100 N in the URDF,
    # the maker's continuous grip force is 70 N) on the arm's URDF; the arm's joints are
    # locked and only the hand's links are geometry.
    "panda": {
        "kind": "urdf",
        "name": "panda",
        "urdf": _ERD + "robots/panda_description/urdf/panda.urdf",
        "palm": "panda_hand",
        "approach": [0, 0, 1],
        "centre": [0.0, 0.0, 0.1034],
        "fingers": [
            {"name": "left", "joints": ["panda_finger_joint1"], "closing": [-1]},
            {"name": "right", "joints": ["panda_finger_joint2"], "closing": [-1]},
        ],
        "preshape": {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04},
        "closed": {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
        "tau_max": 70.0,
        "depth": 0.02,
        "pregrasp": 0.05,
        "compliance": 0.001,
        "package_dirs": [],
    },
}


def urdf_hand_preset(name: str) -> UrdfHandModel:
    """A preset URDF hand: ``allegro`` or ``panda`` (needs the ``robots`` extra to build)."""
    try:
        data = URDF_HAND_PRESETS[name]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown URDF hand preset {name!r} (presets: {', '.join(URDF_HAND_PRESETS)})"
        ) from None
    from dataclasses import replace

    return replace(urdf_hand_from_dict(data, f"hand {name}"), preset=name)
