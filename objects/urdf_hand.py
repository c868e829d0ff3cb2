"""Robot hands from URDF: a hand description, the kinematic model (pinocchio) and the links'
collision geometry (python-fcl).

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

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cagegrasp.checks import is_finite_number, short_repr
from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file
from cagegrasp.objects.hulls import sphere_directions
from cagegrasp.objects.units import Graspable
from cagegrasp.validate import check_keys, direction, fail, required, vector

__all__ = [
    "URDF_HAND_PRESETS",
    "FingerChain",
    "KinematicHand",
    "LinkGeometry",
    "UrdfHandModel",
    "kinematic_hand",
    "urdf_hand_from_dict",
    "urdf_hand_from_file",
    "urdf_hand_preset",
]

#: Largest accepted hand length (depth, pregrasp, compliance, centre), m.
MAX_URDF_HAND_LENGTH_M = 2.0

#: Points sampled on each side of a box face (and per ring of other primitives) for the
#: contact patches: a 7 x 7 grid finds the corners of a flat contact and resolves a curved one
#: to a seventh of the link's size.
SURFACE_GRID = 7

#: Points sampled on a sphere or on a mesh link (a fixed low-discrepancy set, so that the same
#: hand always gives the same contacts).
SURFACE_POINTS = 400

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


# -- the kinematic model ----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LinkGeometry:
    """One collision body of a link.

    Attributes
    ----------
    name : str
        The URDF geometry's name (``LINK_k``).
    link : str
        Its link.
    finger : int
        The finger moving it, ``-1`` for the palm.
    joint : int
        pinocchio joint id of its parent joint (0: fixed to the palm).
    carrier : int
        Index, in its finger's chain, of the last chain joint it moves with (the chain joint
        at or above ``joint``); ``-1`` for the palm.
    shape : str
        ``box``, ``sphere``, ``cylinder``, ``capsule`` or ``mesh``.
    size : ndarray
        Box: full sizes (3,); sphere: (radius,); cylinder, capsule: (radius, length); mesh:
        (scale x, y, z).
    samples : ndarray, shape (S, 3)
        Surface points in the geometry's own frame, m.
    corners : ndarray, shape (C, 3)
        Points bounding it from below in any direction (box corners, mesh vertices, ...);
        with ``radius`` the table test.
    radius : float
        Added to ``corners`` (sphere, capsule), m.
    fcl_geometry : object
        The python-fcl geometry.
    vertices, faces : ndarray or None
        A mesh's, for drawing.
    """

    name: str
    link: str
    finger: int
    joint: int
    carrier: int
    shape: str
    size: np.ndarray
    samples: np.ndarray
    corners: np.ndarray
    radius: float
    fcl_geometry: object
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


def _box_samples(size: np.ndarray) -> np.ndarray:
    g = np.linspace(-0.5, 0.5, SURFACE_GRID)
    grid_a, grid_b = np.meshgrid(g, g, indexing="ij")
    a, b = grid_a.ravel(), grid_b.ravel()
    pts = []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        for side in (-0.5, 0.5):
            p = np.zeros((len(a), 3))
            p[:, axis] = side
            p[:, u], p[:, v] = a, b
            pts.append(p)
    return np.unique(np.vstack(pts), axis=0) * size


def _round_samples(radius: float, length: float, caps: str) -> np.ndarray:
    """A cylinder's (flat caps) or a capsule's (round caps) surface points, axis z."""
    rings = max(SURFACE_GRID, math.ceil(length / max(radius, 1e-9) * 3))
    ang = np.linspace(0, 2 * math.pi, 4 * SURFACE_GRID, endpoint=False)
    zs = np.linspace(-0.5 * length, 0.5 * length, rings)
    side = np.array([[radius * math.cos(a), radius * math.sin(a), z] for z in zs for a in ang])
    if caps == "round":
        s = sphere_directions(SURFACE_POINTS // 2) * radius
        ends = np.vstack(
            [s[s[:, 2] >= 0] + [0, 0, 0.5 * length], s[s[:, 2] < 0] - [0, 0, 0.5 * length]]
        )
    else:
        rr = np.linspace(0, radius, SURFACE_GRID)
        disc = np.array([[r * math.cos(a), r * math.sin(a)] for r in rr for a in ang])
        ends = np.vstack(
            [np.column_stack([disc, np.full(len(disc), z)]) for z in (-0.5 * length, 0.5 * length)]
        )
    return np.vstack([side, ends])


def _geometry(
    go, model, hand: UrdfHandModel, finger_of_joint: dict, palm_frames: set, chain_ids: list
):
    """A :class:`LinkGeometry` of a pinocchio GeometryObject, or ``None`` if it is not part
    of the hand (a link outside the palm's subtree)."""
    import fcl

    frame = model.frames[go.parentFrame]
    if go.parentJoint not in finger_of_joint and frame.name not in palm_frames:
        return None
    finger = finger_of_joint.get(go.parentJoint, -1)
    g = go.geometry
    kind = type(g).__name__
    verts = faces = None
    radius = 0.0
    dims = {
        "Box": lambda: 2.0 * np.asarray(g.halfSide, dtype=float),
        "Sphere": lambda: np.array([g.radius], dtype=float),
        "Cylinder": lambda: np.array([g.radius, 2.0 * g.halfLength], dtype=float),
        "Capsule": lambda: np.array([g.radius, 2.0 * g.halfLength], dtype=float),
    }.get(kind)
    if dims is not None:
        d = dims()
        if not (np.all(np.isfinite(d)) and np.all(d > 0)):
            raise InputError(
                f"hand {hand.name}: link {frame.name}: {kind.lower()} of sizes "
                f"{np.round(d, 6).tolist()}: every size must be a positive finite length"
            )
    if kind == "Box":
        size = 2.0 * np.asarray(g.halfSide, dtype=float)
        samples = _box_samples(size)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = 0.5 * signs * size
        geom = fcl.Box(*size)
        shape = "box"
    elif kind == "Sphere":
        radius = float(g.radius)
        size = np.array([radius])
        samples = sphere_directions(SURFACE_POINTS) * radius
        corners = np.zeros((1, 3))
        geom = fcl.Sphere(radius)
        shape = "sphere"
    elif kind in ("Cylinder", "Capsule"):
        r, length = float(g.radius), 2.0 * float(g.halfLength)
        size = np.array([r, length])
        if kind == "Cylinder":
            samples = _round_samples(r, length, "flat")
            ang = np.linspace(0, 2 * math.pi, 16, endpoint=False)
            corners = np.array(
                [
                    [r * math.cos(a), r * math.sin(a), z]
                    for z in (-0.5 * length, 0.5 * length)
                    for a in ang
                ]
            ) / math.cos(math.pi / 16)
            geom = fcl.Cylinder(r, length)
            shape = "cylinder"
        else:
            samples = _round_samples(r, length, "round")
            corners = np.array([[0, 0, -0.5 * length], [0, 0, 0.5 * length]])
            radius = r
            geom = fcl.Capsule(r, length)
            shape = "capsule"
    elif kind in ("BVHModelOBBRSS", "BVHModelOBB", "Convex", "ConvexBase") or go.meshPath:
        import trimesh

        path = go.meshPath
        if not path:
            raise InputError(f"hand {hand.name}: link {frame.name}: mesh {path!r} not found")
        check_input_file(path, f"hand {hand.name}: link {frame.name}: mesh {path}")
        mesh = trimesh.load(path, force="mesh")
        scale = np.asarray(go.meshScale, dtype=float)
        verts = np.asarray(mesh.vertices, dtype=float) * scale
        faces = np.asarray(mesh.faces, dtype=np.int64)
        size = scale
        rng = np.random.default_rng(0)
        m = trimesh.Trimesh(verts, faces, process=False)
        pts, _ = trimesh.sample.sample_surface(m, SURFACE_POINTS, seed=rng)
        samples = np.vstack([verts, pts]) if len(verts) <= SURFACE_POINTS else pts
        corners = verts
        bvh = fcl.BVHModel()
        bvh.beginModel(len(verts), len(faces))
        bvh.addSubModel(verts, faces)
        bvh.endModel()
        geom = bvh
        shape = "mesh"
    else:
        raise InputError(
            f"hand {hand.name}: link {frame.name}: collision geometry {kind} is not supported "
            "(box, sphere, cylinder, capsule, mesh)"
        )
    carrier = -1
    if finger >= 0:
        owner = int(go.parentJoint)
        while owner > 0 and owner not in chain_ids[finger]:
            owner = model.parents[owner]
        carrier = chain_ids[finger].index(owner)
    return LinkGeometry(
        name=go.name,
        link=frame.name,
        finger=finger,
        joint=int(go.parentJoint),
        carrier=carrier,
        shape=shape,
        size=size,
        samples=np.asarray(samples, dtype=float),
        corners=np.asarray(corners, dtype=float),
        radius=radius,
        fcl_geometry=geom,
        vertices=verts,
        faces=faces,
    )


class KinematicHand:
    """A URDF hand's kinematics (pinocchio) and collision geometry (python-fcl).

    Build one with :func:`kinematic_hand` (cached per description).  The configuration
    vector ``q`` (shape (nq,)) is of the reduced model: the fingers' joints only, in the order
    of :attr:`joint_names`.

    Parameters
    ----------
    hand : UrdfHandModel

    Raises
    ------
    InputError
        Unreadable URDF, unknown links or joints, unsupported joints or geometry, a changed
        URDF file.
    """

    def __init__(self, hand: UrdfHandModel):
        try:
            import pinocchio as pin
        except ImportError:  # pragma: no cover - pin is a core dependency
            raise InputError("URDF hands need pinocchio: pip install pin") from None
        self._pin = pin
        self.hand = hand
        path = hand.urdf_path
        check_input_file(path, f"hand {hand.name}: URDF {path}")
        dirs = list(hand.package_dirs)
        if hand.urdf.startswith(_ERD):
            dirs.append(os.path.dirname(_erd_share(hand.name)))
        dirs.append(os.path.dirname(os.path.abspath(path)))
        check_urdf_size(path, dirs, hand.name)  # before pinocchio builds anything
        for name, mesh in urdf_mesh_files(path, dirs):  # before pinocchio (assimp) opens them
            where = name if name == mesh else f"{name} ({mesh})"
            check_input_file(mesh, f"hand {hand.name}: {path}: mesh {where}")
        import warnings

        native: list[str] = []
        try:
            with warnings.catch_warnings(), _native_output(native):
                warnings.simplefilter("ignore")
                full = pin.buildModelFromUrdf(path)
                geom_full = pin.buildGeomFromUrdf(full, path, pin.GeometryType.COLLISION, dirs)
        except (RuntimeError, ValueError, TypeError) as exc:
            # urdfdom and pinocchio say what is wrong on stderr; the exception often does not
            said = _first_line("".join(native))
            first = said or _first_line(str(exc)) or type(exc).__name__
            raise InputError(f"hand {hand.name}: cannot read {path}: {first}") from None
        said = "".join(native)
        if "Error:" in said:  # urdfdom skipped a part it could not parse (a link's collision
            # element with a size of "nan", say) and went on: refused, not planned without it
            err = said[said.index("Error:") :]
            raise InputError(f"hand {hand.name}: cannot read {path}: {_first_line(err)}")
        if not full.existFrame(hand.palm):
            raise InputError(f"hand {hand.name}: no link {hand.palm!r} in {path}")
        #: every file the hand was read from: the URDF and the meshes it names
        meshes = {  # pinocchio names primitives too ("BOX"): files only
            os.path.abspath(go.meshPath)
            for go in geom_full.geometryObjects
            if go.meshPath and os.path.isfile(go.meshPath)
        }
        self.files = [os.path.abspath(path), *sorted(meshes)]
        #: the hand's recorded hash: of the URDF alone when it names no mesh, else of the URDF
        #: and every mesh it names (a mesh changed since is a hand changed since)
        self.urdf_sha256 = files_sha256(self.files)
        if hand.urdf_sha256 is not None and hand.urdf_sha256 != self.urdf_sha256:
            raise InputError(
                f"hand {hand.name}: {path} or a mesh it names changed since the grasps were "
                "planned (SHA-256 differs); plan again"
            )
        finger_joints = [j for c in hand.chains for j in c.joints]
        for j in finger_joints:
            if not full.existJointName(j):
                raise InputError(f"hand {hand.name}: no joint {j!r} in {path}")
            jm = full.joints[full.getJointId(j)]
            if "RUB" in jm.shortname():
                raise InputError(
                    f"hand {hand.name}: joint {j} is continuous (no limits): a finger joint needs "
                    "limits (URDF type revolute with <limit lower upper>)"
                )
            if jm.nq != 1 or jm.nv != 1:
                raise InputError(
                    f"hand {hand.name}: joint {j} is not revolute or prismatic "
                    f"({jm.shortname()}); finger joints must have one degree of freedom"
                )
        for key, values in (("preshape", hand.preshape), ("closed", hand.closed)):
            for j in values:
                if j not in finger_joints:
                    raise InputError(f"hand {hand.name}: {key}: {j!r} is not a finger joint")
        # the palm's subtree (frames), on the full model
        palm_id = full.getFrameId(hand.palm)
        sub = set()
        for fid, fr in enumerate(full.frames):
            k = fid
            while True:
                if k == palm_id:
                    sub.add(fr.name)
                    break
                parent = full.frames[k].parentFrame
                if parent == k or k == 0:
                    break
                k = parent
        for j in finger_joints:
            if j not in sub:
                raise InputError(f"hand {hand.name}: joint {j} is not below the palm {hand.palm}")
        # lock every other movable joint
        q_ref = pin.neutral(full)
        lock = []
        for jid in range(1, full.njoints):
            name = full.names[jid]
            if name in finger_joints:
                continue
            jm = full.joints[jid]
            if jm.nq == 1:
                lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
                v = hand.locked.get(name, 0.0)
                q_ref[jm.idx_q] = float(np.clip(v, lo, hi)) if lo <= hi else v
            lock.append(jid)
        unknown = sorted(set(hand.locked) - {full.names[j] for j in lock})
        if unknown:
            raise InputError(f"hand {hand.name}: locked: {unknown[0]!r} is not a movable joint")
        if lock:
            model, geom = pin.buildReducedModel(full, geom_full, lock, q_ref)
        else:
            model, geom = full, geom_full
        self.model = model
        self.data = model.createData()
        self.geom_model = geom
        self.geom_data = pin.GeometryData(geom)
        self.palm_frame = model.getFrameId(hand.palm)
        # joints, in the reduced model's q order
        self.joint_names = tuple(model.names[j] for j in range(1, model.njoints))
        self.joint_ids = {n: model.getJointId(n) for n in self.joint_names}
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        effort = np.array(model.effortLimit, dtype=float)
        # fingers
        self.finger_q: list[np.ndarray] = []  # q indices per finger
        self.finger_v: list[np.ndarray] = []  # v indices per finger
        self.closing: list[np.ndarray] = []
        self.prismatic: list[np.ndarray] = []  # per finger joint: prismatic (else revolute)
        self.tau_max: list[np.ndarray] = []
        self.tau_min: list[np.ndarray] = []  # -tau_max for held joints, else 0
        self.column_sign: list[np.ndarray] = []  # of the Jacobian columns: closing, or +1 held
        finger_of_joint: dict[int, int] = {}
        for i, c in enumerate(hand.chains):
            ids = [self.joint_ids[j] for j in c.joints]
            self.finger_q.append(np.array([model.joints[j].idx_q for j in ids]))
            self.finger_v.append(np.array([model.joints[j].idx_v for j in ids]))
            self.closing.append(np.array(c.closing, dtype=float))
            self.prismatic.append(np.array([_is_prismatic(model.joints[j]) for j in ids]))
            taus = []
            for j, s in zip(c.joints, c.closing, strict=True):
                v = model.joints[self.joint_ids[j]].idx_v
                try:
                    taus.append(hand.joint_force_limit(j, float(effort[v])))
                except InputError:
                    if s != 0:  # a closing joint needs its limit
                        raise
                    taus.append(math.inf)  # a held joint without one: rigid
            tau_arr = np.array(taus)
            held = (np.array(c.closing) == 0) & np.isfinite(tau_arr)
            self.tau_max.append(tau_arr)
            self.tau_min.append(np.where(held, -tau_arr, 0.0))
            self.column_sign.append(np.where(np.array(c.closing) == 0, 1.0, c.closing))
            for jid in ids:
                finger_of_joint[jid] = i
        # joints below a finger joint belong to it too (fixed children were merged)
        for jid in range(1, model.njoints):
            k = jid
            while k > 0 and k not in finger_of_joint:
                k = model.parents[k]
            if k > 0:
                finger_of_joint.setdefault(jid, finger_of_joint[k])
        self.q_preshape = self._config(hand.preshape, "open")
        self.q_closed = self._config(hand.closed, "close")
        self.couplings = self._couplings(path, finger_joints)
        for cp in self.couplings:  # a follower is where its leader puts it, open and closed
            for q in (self.q_preshape, self.q_closed):
                q[cp.follower_q] = cp.multiplier * q[cp.leader_q] + cp.offset
                lo, hi = self.lower[cp.follower_q], self.upper[cp.follower_q]
                if not lo - 1e-9 <= q[cp.follower_q] <= hi + 1e-9:
                    raise InputError(
                        f"hand {hand.name}: the mimic joint {cp.follower} would be at "
                        f"{q[cp.follower_q]:g}, outside its limits [{lo:g}, {hi:g}]"
                    )
        for c in hand.chains:
            for j, s in zip(c.joints, c.closing, strict=True):
                k = model.joints[self.joint_ids[j]].idx_q
                if s == 0:
                    self.q_closed[k] = self.q_preshape[k]
                elif s * (self.q_closed[k] - self.q_preshape[k]) <= 0:
                    raise InputError(
                        f"hand {hand.name}: finger {c.name}: joint {j} does not close from "
                        f"{self.q_preshape[k]:g} to {self.q_closed[k]:g} in its closing direction "
                        f"{s:+d}"
                    )
        self.geometries: list[LinkGeometry] = []
        palm_frames = {
            model.frames[f].name
            for f in range(len(model.frames))
            if model.frames[f].name in sub and model.frames[f].parentJoint not in finger_of_joint
        }
        chain_ids = [[self.joint_ids[j] for j in c.joints] for c in hand.chains]
        for go in geom.geometryObjects:
            lg = _geometry(go, model, hand, finger_of_joint, palm_frames, chain_ids)
            if lg is not None:
                self.geometries.append(lg)
        self._geom_index = [
            k
            for k, go in enumerate(geom.geometryObjects)
            if any(g.name == go.name for g in self.geometries)
        ]
        if not any(g.finger >= 0 for g in self.geometries):
            raise InputError(f"hand {hand.name}: no finger link has collision geometry")
        self.thinnest = min(_thinnest(g) for g in self.geometries)
        # a joint that moves nothing (a zero axis) would "hold" any load: refused
        pin.computeJointJacobians(model, self.data, self.q_preshape)
        jac = np.asarray(self.data.J)
        for c, vs in zip(hand.chains, self.finger_v, strict=True):
            for j, v in zip(c.joints, vs, strict=True):
                if not np.all(np.isfinite(jac[:, v])) or np.linalg.norm(jac[:, v]) < 1e-9:
                    raise InputError(
                        f"hand {hand.name}: joint {j} does not move (a zero or invalid axis in "
                        f"{os.path.basename(path)})"
                    )

    def _couplings(self, path: str, finger_joints: list[str]) -> list[Coupling]:
        """The URDF's ``<mimic>`` joints among the fingers' joints: a follower moves as
        ``q_f = multiplier * q_l + offset`` of its leader, a joint of another finger, both
        closing together."""
        hand = self.hand
        out = []
        chain_of = {j: i for i, c in enumerate(hand.chains) for j in c.joints}
        closing = {j: s for c in hand.chains for j, s in zip(c.joints, c.closing, strict=True)}
        mimics = urdf_mimics(path)
        for follower, (leader, mult, offset) in mimics.items():
            if follower not in chain_of:
                continue  # a joint outside the fingers (locked with the arm)
            where = f"hand {hand.name}: joint {follower} mimics {leader}"
            if leader not in chain_of:
                raise InputError(f"{where}, which is not a finger joint (list it in a finger)")
            if chain_of[leader] == chain_of[follower]:
                raise InputError(f"{where} of the same finger: not supported")
            if leader in mimics:
                raise InputError(f"{where}, itself a mimic joint: not supported")
            if closing[leader] * closing[follower] * mult <= 0:
                raise InputError(
                    f"{where} (multiplier {mult:g}): the two must close together (give both "
                    "a closing direction that the multiplier maps one onto the other)"
                )
            jl, jf = self.joint_ids[leader], self.joint_ids[follower]
            out.append(
                Coupling(
                    follower=follower,
                    leader=leader,
                    multiplier=float(mult),
                    offset=float(offset),
                    follower_q=int(self.model.joints[jf].idx_q),
                    leader_q=int(self.model.joints[jl].idx_q),
                    follower_finger=chain_of[follower],
                    leader_finger=chain_of[leader],
                    prismatic=bool(
                        _is_prismatic(self.model.joints[jf])
                        and _is_prismatic(self.model.joints[jl])
                    ),
                )
            )
        return out

    def _config(self, values: dict, end: str) -> np.ndarray:
        """A configuration: given values (clipped into the limits, which must hold them),
        else each finger joint's open (``end="open"``) or closing limit."""
        q = np.zeros(self.model.nq)
        for c in self.hand.chains:
            for j, s in zip(c.joints, c.closing, strict=True):
                k = self.model.joints[self.joint_ids[j]].idx_q
                lo, hi = self.lower[k], self.upper[k]
                if j in values:
                    v = values[j]
                    if not lo - 1e-9 <= v <= hi + 1e-9:
                        raise InputError(
                            f"hand {self.hand.name}: {j} = {v:g} is outside its limits "
                            f"[{lo:g}, {hi:g}]"
                        )
                    q[k] = min(max(v, lo), hi)
                elif s == 0:
                    q[k] = min(max(0.0, lo), hi)
                else:
                    opening = -s if end == "open" else s
                    q[k] = hi if opening > 0 else lo
        return q

    def open_span(self) -> float:
        """How wide the open hand is, m: the largest distance, across the approach (on the
        plane normal to it), between the distal links of two fingers at the pre-shape (each
        finger's geometry moved by its last chain joint and reaching farthest along the
        approach; the centroid of its surface samples).  A one-finger hand: 0."""
        a = np.asarray(self.hand.approach, dtype=float)
        a = a / np.linalg.norm(a)
        across = np.eye(3) - np.outer(a, a)
        tips: dict[int, tuple] = {}
        for g, m in zip(self.geometries, self.placements(self.q_preshape), strict=True):
            if g.finger < 0:
                continue
            p = g.samples @ m[:3, :3].T + m[:3, 3]
            key = (g.carrier, float((p @ a).max()))
            if g.finger not in tips or key > tips[g.finger][0]:
                tips[g.finger] = (key, (p @ across).mean(axis=0))
        c = [v[1] for v in tips.values()]
        return max(
            (float(np.linalg.norm(x - y)) for k, x in enumerate(c) for y in c[k + 1 :]),
            default=0.0,
        )

    # -- kinematics ---------------------------------------------------------------------------
    def placements(self, q: np.ndarray) -> list[np.ndarray]:
        """Each geometry's pose in the palm frame at ``q``: 4x4 matrices, m."""
        pin = self._pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)
        palm_inv = self.data.oMf[self.palm_frame].inverse()
        return [(palm_inv * self.geom_data.oMg[k]).homogeneous for k in self._geom_index]

    def contact_jacobian(self, q: np.ndarray, geometry: int, p_palm: np.ndarray) -> np.ndarray:
        """The closing Jacobian of a point on a finger geometry: the point's velocity (palm
        frame, m/s) per unit of each of its finger's joint coordinates ``theta = closing * q``
        (rad/s or m/s), shape (3, L_i).  Columns of joints not moving the point are zero.

        Parameters
        ----------
        q : ndarray, shape (nq,)
            The configuration (:meth:`placements` must have been called with it).
        geometry : int
            Index into :attr:`geometries`.
        p_palm : ndarray, shape (3,)
            The point, palm frame, m.
        """
        pin = self._pin
        g = self.geometries[geometry]
        pin.computeJointJacobians(self.model, self.data, q)
        jac = pin.getJointJacobian(
            self.model, self.data, g.joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        palm = self.data.oMf[self.palm_frame]
        origin_w = self.data.oMi[g.joint].translation
        p_w = palm.rotation @ p_palm + palm.translation
        r = p_w - origin_w
        lin = jac[:3] + np.cross(jac[3:].T, r).T  # v_p = v_o + w x (p - o), per column
        lin_palm = palm.rotation.T @ lin
        cols = self.finger_v[g.finger]
        return lin_palm[:, cols] * self.column_sign[g.finger][None, :]


@dataclass(frozen=True)
class Coupling:
    """A finger joint that mimics another finger's (URDF ``<mimic>``).

    Attributes
    ----------
    follower, leader : str
        Joint names: ``q_follower = multiplier * q_leader + offset``.
    multiplier, offset : float
    follower_q, leader_q : int
        Their indices in ``q``.
    follower_finger, leader_finger : int
        Their fingers.
    prismatic : bool
        Both joints prismatic (a parallel gripper's jaws): the closing centres the palm
        between the touches, as a parallel gripper does.
    """

    follower: str
    leader: str
    multiplier: float
    offset: float
    follower_q: int
    leader_q: int
    follower_finger: int
    leader_finger: int
    prismatic: bool


def check_urdf_size(path: str, package_dirs: list[str], name: str = "hand") -> None:
    """Refuse a URDF too large to build before pinocchio reads it: its bytes, its links and
    joints, and the faces of the collision meshes it names (counted from their headers).

    Raises
    ------
    InputError
        Past :data:`~cagegrasp.limits.MAX_URDF_BYTES`, :data:`~cagegrasp.limits.MAX_URDF_LINKS`,
        :data:`~cagegrasp.limits.MAX_URDF_JOINTS`, :data:`~cagegrasp.limits.MAX_LINK_FACES`
        faces in one link's mesh or :data:`~cagegrasp.limits.MAX_HAND_FACES` in all.
    """
    import xml.etree.ElementTree as ET

    from cagegrasp.limits import (
        MAX_HAND_FACES,
        MAX_LINK_FACES,
        MAX_URDF_BYTES,
        MAX_URDF_JOINTS,
        MAX_URDF_LINKS,
    )
    from cagegrasp.objects.preflight import check_mesh_file

    where = f"hand {name}: {path}"
    size = os.path.getsize(path)
    if size > MAX_URDF_BYTES:
        raise InputError(f"{where}: {size} bytes, more than the {MAX_URDF_BYTES} a URDF may have")
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return  # pinocchio reads it next and says what is wrong
    links, joints = len(root.findall("link")), len(root.findall("joint"))
    if links > MAX_URDF_LINKS or joints > MAX_URDF_JOINTS:
        raise InputError(
            f"{where}: {links} links and {joints} joints, more than the {MAX_URDF_LINKS} and "
            f"{MAX_URDF_JOINTS} a hand may have"
        )
    total, seen = 0, set()
    for _, found in urdf_mesh_files(path, package_dirs, collision_only=True):
        if not os.path.isfile(found) or found in seen:
            continue  # pinocchio says what is missing; a mesh used twice is loaded once
        seen.add(found)
        try:
            faces = check_mesh_file(found, MAX_LINK_FACES)
        except InputError as exc:
            raise InputError(f"hand {name}: collision mesh {exc}") from None
        total += faces or 0
        if total > MAX_HAND_FACES:
            raise InputError(
                f"{where}: its collision meshes have over {MAX_HAND_FACES} faces in all "
                "(a hand needs a few thousand per link: simplify them)"
            )


def files_sha256(paths: list[str]) -> str:
    """SHA-256 of one file's bytes, or of several files: of their names (base names, so a
    copied folder keeps its hash) and their own SHA-256s, in order."""
    digests = []
    for p in paths:
        with open(p, "rb") as fh:
            digests.append(hashlib.sha256(fh.read()).hexdigest())
    if len(paths) == 1:
        return digests[0]
    joint = hashlib.sha256()
    for p, d in zip(paths, digests, strict=True):
        joint.update(f"{os.path.basename(p)}\0{d}\n".encode())
    return joint.hexdigest()


def urdf_mesh_files(
    path: str, package_dirs: list[str], collision_only: bool = False
) -> list[tuple[str, str]]:
    """The mesh files a URDF's links name, ``(filename as written, path)``, resolved as
    pinocchio resolves them: relative to the URDF's folder, ``file://`` stripped,
    ``package://P/rest`` in the first of ``package_dirs`` holding ``P/rest`` (one found in none
    is left to pinocchio, which names it).  Unreadable XML gives none: pinocchio says why.
    ``collision_only``: the meshes of ``<collision>`` elements (what pinocchio builds)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return []
    base = os.path.dirname(os.path.abspath(path))
    out = []
    meshes = root.iterfind("link/collision/geometry/mesh") if collision_only else root.iter("mesh")
    for mesh in meshes:
        name = mesh.get("filename")
        if not name:
            continue
        if name.startswith("package://"):
            rest = name[len("package://") :]
            found = [os.path.join(d, rest) for d in package_dirs]
            found = [f for f in found if os.path.lexists(f)]
            if found:
                out.append((name, found[0]))
            continue
        local = name[len("file://") :] if name.startswith("file://") else name
        out.append((name, os.path.join(base, local)))
    return out


def urdf_mimics(path: str) -> dict[str, tuple[str, float, float]]:
    """The ``<mimic>`` elements of a URDF: follower joint -> (leader, multiplier, offset).

    Raises
    ------
    InputError
        An XML the reader refuses (pinocchio read it first, so this is rare).
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError(f"cannot read the <mimic> joints of {path}: {exc}") from None
    out: dict[str, tuple[str, float, float]] = {}
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        name = joint.get("name")
        leader = None if mimic is None else mimic.get("joint")
        if mimic is None or name is None or leader is None:
            continue
        try:
            mult = float(mimic.get("multiplier", "1"))
            offset = float(mimic.get("offset", "0"))
        except ValueError:
            raise InputError(
                f"{path}: joint {joint.get('name')}: <mimic> multiplier and offset must be numbers"
            ) from None
        if not (math.isfinite(mult) and math.isfinite(offset)):
            raise InputError(f"{path}: joint {joint.get('name')}: <mimic> values not finite")
        out[name] = (leader, mult, offset)
    return out


def _is_prismatic(joint_model) -> bool:
    """Whether a one-degree-of-freedom pinocchio joint is prismatic (else revolute)."""
    kind = joint_model.shortname()
    return "Prismatic" in kind or kind in ("JointModelPX", "JointModelPY", "JointModelPZ")


class _native_output:
    """Capture what native code (urdfdom, pinocchio) writes to file descriptors 1 and 2
    while the block runs, into ``out`` (one string, appended on exit): library code does not
    print, and the text names the problem better than the exception does."""

    def __init__(self, out: list[str]):
        self.out = out

    def __enter__(self):
        import sys
        import tempfile

        sys.stdout.flush()
        sys.stderr.flush()
        self._tmp = tempfile.TemporaryFile()
        self._saved = [os.dup(1), os.dup(2)]
        os.dup2(self._tmp.fileno(), 1)
        os.dup2(self._tmp.fileno(), 2)
        return self

    def __exit__(self, *exc):
        for fd, saved in zip((1, 2), self._saved, strict=True):
            os.dup2(saved, fd)
            os.close(saved)
        self._tmp.seek(0)
        self.out.append(self._tmp.read().decode("utf-8", errors="replace"))
        self._tmp.close()
        return False


def _first_line(text: str) -> str:
    """The first non-empty line of a native message, without its ``Error:`` or ``Caught:``
    prefix and with its whitespace collapsed."""
    for line in text.splitlines():
        line = " ".join(line.split())
        for prefix in ("Caught:", "Error:"):
            line = line.removeprefix(prefix).strip()
        if line:
            return line
    return ""


def _thinnest(g: LinkGeometry) -> float:
    if g.shape == "box":
        return float(g.size.min())
    if g.shape in ("sphere", "cylinder", "capsule"):
        return 2.0 * float(g.size[0])
    assert g.vertices is not None, g.shape  # a mesh link: the one shape without a size
    ext = g.vertices.max(axis=0) - g.vertices.min(axis=0)
    return float(ext.min())


@lru_cache(maxsize=8)
def _cached(hand: UrdfHandModel) -> KinematicHand:
    return KinematicHand(hand)


def kinematic_hand(hand: UrdfHandModel) -> KinematicHand:
    """The :class:`KinematicHand` of a description (built once per process and
    description)."""
    return _cached(hand)
