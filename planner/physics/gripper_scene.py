"""A MuJoCo scene of a parallel-gripper grasp, written from the grasps document alone, for
``cagegrasp simulate``.

World frame: the table's (surface ``z = 0``, ``z`` up) when the document has a table, else
the object's COM frame (gravity as the document gives it).

* **The object**: one free body at the document's ``object_pose`` (resting on the table), with
  the document's mass and inertia about its COM.  Its collision geometry
  (:func:`object_geometry`): the built-in ``box`` and ``cylinder`` as primitives; any other
  convex object (the built-in ``sphere``'s icosphere, a convex mesh) as its mesh, one convex
  part (a sphere primitive would roll on the table at the slightest touch, the planned
  polyhedron rests on a facet); a non-convex mesh file made of several convex bodies (a
  VHACD decomposition: each body's volume at least ``CONVEX_PART_RATIO`` of its hull's) as
  those bodies, each one convex part; any other non-convex object (the built-in torus, L and
  cup, a scanned mesh) as its CoACD decomposition
  (:mod:`~cagegrasp.planner.physics.decomposition`, cached by the mesh's SHA-256).  Without
  a table the object floats where it was planned, weightless (gravity-compensated) until
  the fingers have closed on it.
* **The gripper** (:class:`~cagegrasp.objects.gripper.GripperModel`): palm, finger boxes and
  pads as boxes in the gripper frame, opened to the stroke; carried by a mount on three
  world slide joints, each a stiff, critically damped position servo (:data:`SCENE`), its
  bodies gravity-compensated, at the planned orientation.  The two fingers slide along the
  closing axis on one joint each, **coupled** by an equality constraint (``q1 = q0``, as the
  Franka hand's mimic joint): independent fingers let object and fingers float together
  along the closing axis.  Each finger is driven by a position servo whose force is capped at
  the hand's ``tau_max`` (the document's hand): with its set-point moved past the contact,
  the finger pushes with exactly ``tau_max`` (force control at the limit).
* **Contacts**: friction ``mu`` from the document on the object, pads and fingers; torsional
  friction on pad and finger contacts (``condim`` 4) with the coefficient
  ``mu * TORSION_LENGTH_M`` (:data:`SCENE`); the table's friction is its own
  (``table_friction``; MuJoCo takes the larger of two geoms' coefficients, so object-pad
  contacts get the document's ``mu`` whatever the table's).

Lengths in m, masses in kg, forces in N.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.planner.physics.model import _mujoco, _v

__all__ = [
    "SCENE",
    "Closing",
    "GripperScene",
    "GripperTask",
    "ObjectGeometry",
    "build_scene",
    "object_fields",
    "object_geometry",
    "pregrasp_of",
    "task_from_document",
]

#: Scene settings, each with its reason (see the project's notes on execution simulation).
SCENE = {
    # s: at 1 ms the stiff hand servos and the pad contacts are stable with implicitfast
    "timestep_s": 0.001,
    # elliptic cones with impratio 10: static friction without creep on the pads (the
    # default 1 lets a pinched object creep down at well above the Coulomb threshold)
    "impratio": 10.0,
    "iterations": 100,
    "tolerance": 1e-10,
    # contact stiffness (time constant 4 ms, critically damped) and impedance: the object
    # sinks < 0.1 mm into the table, the pads < 0.5 mm at 70 N
    "solref": (0.004, 1.0),
    "solimp": (0.95, 0.99, 0.001),
    # several contact points between convex meshes (MuJoCo's default gives one per pair: a
    # flat pad on a facet would pivot about it)
    "multiccd": True,
    # torsional friction length, m: a contact patch of radius a under uniform pressure
    # resists a twist up to mu N (2/3) a; the pads touch curved surfaces on patches of about
    # 4.5 mm radius within the planner's 1 mm compliance, (2/3) 4.5 mm = 3 mm.  Flat faces
    # touch on the whole pad, which MuJoCo already spreads over several contact points
    "torsion_length_m": 0.003,
    # friction of the table (not in the document): a wooden or plastic table top
    "table_friction": 0.5,
    # hand carrier: stiff position servos (N/m), critically damped for the hand's mass; the
    # 0.24 kg box sags 8 um under it
    "hand_kp_N_per_m": 3e5,
    # masses of the palm and of each finger, kg (the Franka hand: 0.73 kg in all)
    "palm_mass_kg": 0.5,
    "finger_mass_kg": 0.1,
    # finger servo gain, N/m: a finger reaches tau_max 70 N within 2.3 mm of its set-point;
    # critically damped for the finger's mass, plus passive damping (N s/m) that keeps a
    # contact transient from ringing
    "finger_kp_N_per_m": 3e4,
    "finger_damping_N_s_per_m": 20.0,
    # force cap of a position-controlled gripper (tau_max null), N
    "position_cap_N": 1000.0,
    # depth of an overlap that counts as penetration at the start, m (the planner's bodies
    # touch within 0.1 % of the object's size; MuJoCo's contacts start at 0)
    "penetration_m": 0.0005,
}


#: A body of a mesh file counts as a convex part when its volume is at least this fraction
#: of its convex hull's (VHACD's parts are hulls: 1.0 to rounding).
CONVEX_PART_RATIO = 0.98


@dataclass(frozen=True)
class ObjectGeometry:
    """The object's collision geometry in its COM frame.

    Attributes
    ----------
    kind : str
        ``"box"``, ``"cylinder"``, ``"convex mesh"``, ``"convex parts"`` or ``"convex hull"``.
    note : str
        How it was made, for the outcome.
    box_half : ndarray, shape (3,), or None
        Half extents of a box primitive, m.
    cylinder : tuple (radius, half height) or None
        A cylinder primitive along ``z``, m.
    centre : ndarray, shape (3,)
        Where a primitive's centre is, m.
    parts : list of ndarray, shape (V, 3)
        Vertices of the convex parts, m.
    """

    kind: str
    note: str
    box_half: np.ndarray | None = None
    cylinder: tuple | None = None
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))
    parts: list = field(default_factory=list)


def _vhacd_parts(doc, obj) -> list[np.ndarray] | None:
    """The bodies of the document's mesh file, in the COM frame (m), when it has several
    (a VHACD decomposition the intake merged into one solid); ``None`` otherwise."""
    import trimesh

    source = doc.data["object"]["source"]
    if source.startswith("builtin:"):
        return None
    try:
        loaded = trimesh.load(source, force="mesh", process=False)
        bodies = loaded.split(only_watertight=False)
    except Exception:  # an unreadable split falls back to the hull
        return None
    if len(bodies) < 2:
        return None
    for b in bodies:  # each body convex (a decomposition), not an assembly of parts
        try:
            ratio = abs(float(b.volume)) / float(b.convex_hull.volume)
        except Exception:  # a body without a volume: not a decomposition
            return None
        if not ratio >= CONVEX_PART_RATIO:
            return None
    scale = np.asarray(obj.scale, dtype=float)
    com = np.asarray(obj.com_in_file, dtype=float)
    parts = [(np.asarray(b.vertices, dtype=float) - com) * scale for b in bodies]
    # the parts must cover the object the document rebuilds (same frame and units)
    allv = np.vstack(parts)
    if not np.allclose(allv.min(axis=0), obj.mesh.bounds[0], atol=0.02 * obj.size) or not (
        np.allclose(allv.max(axis=0), obj.mesh.bounds[1], atol=0.02 * obj.size)
    ):
        return None
    return parts


def object_geometry(doc) -> ObjectGeometry:
    """The collision geometry of a document's object (module docstring).

    Parameters
    ----------
    doc : cagegrasp.planner.document.GraspsDocument
    """
    from cagegrasp.objects.hulls import hull_points

    obj = doc.object
    mesh = obj.mesh
    source = doc.data["object"]["source"]
    lo, hi = np.asarray(mesh.bounds[0], dtype=float), np.asarray(mesh.bounds[1], dtype=float)
    centre = 0.5 * (lo + hi)
    if source == "builtin:box":
        return ObjectGeometry("box", "box primitive", box_half=0.5 * (hi - lo), centre=centre)
    if source == "builtin:cylinder":
        radius = float(np.max(np.linalg.norm(mesh.vertices[:, :2] - centre[:2], axis=1)))
        return ObjectGeometry(
            "cylinder",
            "cylinder primitive",
            cylinder=(radius, 0.5 * float(hi[2] - lo[2])),
            centre=centre,
        )
    hull = hull_points(mesh.vertices)
    if mesh.is_convex:
        return ObjectGeometry("convex mesh", "its mesh, one convex part", parts=[hull])
    parts = _vhacd_parts(doc, obj)
    if parts is not None:
        return ObjectGeometry(
            "convex parts",
            f"the mesh file's {len(parts)} bodies (a convex decomposition), one convex part each",
            parts=[hull_points(p) for p in parts],
        )
    from cagegrasp.planner.physics.decomposition import COACD, convex_parts

    parts, _ = convex_parts(mesh.vertices, mesh.faces)
    return ObjectGeometry(
        "convex parts",
        f"its CoACD decomposition (threshold {COACD['threshold']:g}): {len(parts)} convex parts",
        parts=[hull_points(p) for p in parts],
    )


@dataclass(frozen=True)
class GripperTask:
    """Everything the simulation of one gripper grasp needs, from the document.

    Attributes
    ----------
    rank : int
    geometry : ObjectGeometry
    mass : float
        kg.
    inertia : ndarray, shape (3, 3)
        About the COM, kg m^2 (COM frame).
    object_pose : ndarray, shape (4, 4)
        COM frame -> world frame (the table's when there is one).
    table : bool
        Whether a table (the plane ``z = 0`` of the world frame) supports the object.
    gravity : ndarray, shape (3,)
        World frame, m/s^2.
    hand : cagegrasp.objects.gripper.GripperModel
    friction : float
        Coulomb mu of the object, pads and fingers.
    pose : ndarray, shape (4, 4)
        The gripper frame at the grasp, in the object's COM frame (m).
    pregrasp_m : float
        Distance of the pre-grasp behind the grasp along the approach, m.
    """

    #: The settings of this task's scene (``simulate`` checks and records them).
    settings: ClassVar[dict] = SCENE

    rank: int
    geometry: ObjectGeometry
    mass: float
    inertia: np.ndarray
    object_pose: np.ndarray
    table: bool
    gravity: np.ndarray
    hand: object
    friction: float
    pose: np.ndarray
    pregrasp_m: float

    @property
    def grasp_world(self) -> np.ndarray:
        """The gripper frame at the grasp in the world frame, shape (4, 4)."""
        return self.object_pose @ self.pose

    def build(self, settings: dict | None = None) -> GripperScene:
        """The scene of this task (:func:`build_scene`)."""
        return build_scene(self, settings)


def object_fields(doc, geometry: ObjectGeometry | None = None) -> dict:
    """What a task takes from the document about the object and the world: ``geometry``
    (:func:`object_geometry` unless given), ``mass`` (kg), ``inertia`` (kg m^2 about the COM),
    ``object_pose`` (COM frame -> world frame: the table's when there is one), ``table``,
    ``gravity`` (world frame, m/s^2) and ``friction`` (the document's mu)."""
    table = doc.scene.table
    object_pose = table.object_pose() if table is not None else np.eye(4)
    return {
        "geometry": geometry if geometry is not None else object_geometry(doc),
        "mass": float(doc.mass),
        "inertia": np.asarray(doc.data["object"]["inertia_kg_m2"], dtype=float),
        "object_pose": np.asarray(object_pose, dtype=float),
        "table": table is not None,
        "gravity": object_pose[:3, :3] @ np.asarray(doc.gravity, dtype=float),
        "friction": float(doc.data["friction"]),
    }


def pregrasp_of(g) -> float:
    """How far a read-back grasp (:class:`~cagegrasp.planner.record.GraspRecord`) backs off
    to its pre-grasp along the approach, m.

    Raises
    ------
    InputError
        The grasp has no pre-grasp.
    """
    back = g.pregrasp_m
    if back is None:
        raise InputError(f"{g.where}.pregrasp.distance_m: missing (the grasp has no pre-grasp)")
    return back


def task_from_document(doc, rank: int, geometry: ObjectGeometry | None = None) -> GripperTask:
    """The simulation task of the grasp of ``rank`` in a parallel-gripper document.

    Raises
    ------
    InputError
        Not a 3D parallel-gripper document, or no grasp of that rank.
    """
    check_gripper_document(doc)
    g = doc.grasp(rank)
    if g.candidate.pose is None:
        raise InputError(f"{g.where}.pose_com_m: missing (the grasp has no gripper pose)")
    return GripperTask(
        rank=rank,
        **object_fields(doc, geometry),
        hand=doc.hand,
        pose=np.asarray(g.candidate.pose, dtype=float),
        pregrasp_m=pregrasp_of(g),
    )


def check_gripper_document(doc) -> None:
    """Refuse a document that is not of a 3D parallel gripper (this scene's hand).

    Raises
    ------
    InputError
    """
    from cagegrasp.planner.hands import ParallelGripper

    if doc.hand.kind != ParallelGripper.kind:
        raise InputError(
            f"{doc.where}: not a parallel-gripper document (its hand {doc.hand.name!r} is "
            f"a {doc.hand.kind} hand)"
        )
    if doc.dimension != 3:
        raise InputError(f"{doc.where}: a planar document: simulate needs a 3D object")


@dataclass(frozen=True)
class Closing:
    """The fingers' set-points while closing.

    Attributes
    ----------
    ramp_s : float
        How long the set-points move, s.
    ctrl : callable(t) -> ndarray
        The finger actuators' set-points ``t`` s into the close (held after ``ramp_s``), in
        the order of the scene's finger actuators (after the mount's three).
    """

    ramp_s: float
    ctrl: Callable


@dataclass
class GripperScene:
    """A compiled scene and the indices the protocol reads.

    Attributes
    ----------
    model : mujoco.MjModel
    task : GripperTask
    open_width : float
        The opening at the pre-grasp (the stroke), m.
    object_body, hand_body : int
    object_geoms : set of int
    finger_geoms : tuple of (set of int, set of int)
        Per finger its box and pad.
    hand_geoms : set of int
        Palm, fingers and pads.
    table_geom : int or None
    hand_joints : tuple of int
        The mount's slide joints' qpos addresses (x, y, z).
    finger_qpos : tuple of int
    pregrasp_tcp : ndarray, shape (3,)
        World position of the TCP at the pre-grasp, m.
    geom_names : dict
        Geom id -> readable name, for messages.
    initial_qpos : dict
        qpos address -> value at the start where it is not the model's (none: the fingers
        start open at ``qpos`` 0).
    """

    model: object
    task: GripperTask
    open_width: float
    object_body: int
    hand_body: int
    object_geoms: set
    finger_geoms: tuple
    hand_geoms: set
    table_geom: int | None
    hand_joints: tuple
    finger_qpos: tuple
    pregrasp_tcp: np.ndarray
    geom_names: dict
    initial_qpos: dict = field(default_factory=dict)

    #: The fingers, for messages.
    finger_labels = ("finger 0", "finger 1")
    #: How many fingers must touch the object to hold it: both.
    min_touching = 2

    def geom_label(self, gid: int) -> str:
        """A readable name of a geom (``palm``, ``finger0``, ``pad1``, ``object``, ``table``)."""
        return self.geom_names.get(gid, f"geom {gid}")

    def closing(self, protocol: dict) -> Closing:
        """The fingers' set-points while closing: from open through the object at the
        protocol's ``close_speed_m_s`` to ``close_overshoot_m`` past the fully closed
        position, both fingers alike (each force-capped at ``tau_max``)."""
        closed = 0.5 * self.open_width + protocol["close_overshoot_m"]
        speed = protocol["close_speed_m_s"]

        def ctrl(t: float) -> np.ndarray:
            x = min(closed, speed * t)
            return np.array([x, x])

        return Closing(closed / speed, ctrl)

    def finger_state(self, data) -> str:
        """The gripper's opening, for messages."""
        width = self.open_width - 2.0 * float(data.qpos[self.finger_qpos[0]])
        return f"opening {width * 1e3:.1f} mm"


def _quat(rot: np.ndarray, mujoco) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return q


def _object_xml(task: GripperTask, mujoco) -> tuple[str, str]:
    """``(assets, body)`` XML of the object."""
    geo = task.geometry
    mu = task.friction
    common = f'friction="{mu} 0 0" condim="3"'
    assets, geoms = [], []
    if geo.kind == "box":
        geoms.append(
            f'<geom name="object0" type="box" size="{_v(geo.box_half)}" '
            f'pos="{_v(geo.centre)}" {common}/>'
        )
    elif geo.kind == "cylinder":
        r, h = geo.cylinder
        geoms.append(
            f'<geom name="object0" type="cylinder" size="{r:.12g} {h:.12g}" '
            f'pos="{_v(geo.centre)}" {common}/>'
        )
    else:
        for k, part in enumerate(geo.parts):
            assets.append(f'<mesh name="part{k}" vertex="{_v(part)}" inertia="convex"/>')
            geoms.append(f'<geom name="object{k}" type="mesh" mesh="part{k}" {common}/>')
    inertia = np.asarray(task.inertia, dtype=float)
    full = _v(
        [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    )
    pose = task.object_pose
    held = "" if task.table else ' gravcomp="1"'  # no table: weightless until grasped
    body = (
        f'<body name="object" pos="{_v(pose[:3, 3])}" '
        f'quat="{_v(_quat(pose[:3, :3], mujoco))}"{held}>'
        f'<freejoint name="object"/><inertial pos="0 0 0" mass="{task.mass:.12g}" '
        f'fullinertia="{full}"/>{"".join(geoms)}</body>'
    )
    return "".join(assets), body


def build_scene(task: GripperTask, settings: dict | None = None) -> GripperScene:
    """The MuJoCo scene of a task (module docstring), the gripper at its pre-grasp, open.

    Raises
    ------
    ExtraMissingError
        MuJoCo is not installed.
    InputError
        MuJoCo refuses the model (the message names what).
    """
    mujoco = _mujoco()
    s = {**SCENE, **(settings or {})}
    hand = task.hand
    mu = task.friction
    tors = mu * s["torsion_length_m"]
    grasp = task.grasp_world
    rot = grasp[:3, :3]
    approach = rot[:, 2]
    pre_tcp = grasp[:3, 3] - task.pregrasp_m * approach
    w0 = float(hand.stroke)
    boxes = {name: (c, sz) for name, c, sz in hand.boxes(w0)}
    hand_mass = s["palm_mass_kg"] + 2 * s["finger_mass_kg"]
    kp = s["hand_kp_N_per_m"]
    kv = 2.0 * math.sqrt(kp * hand_mass)
    fkp = s["finger_kp_N_per_m"]
    fkv = 2.0 * math.sqrt(fkp * s["finger_mass_kg"])
    tau = s["position_cap_N"] if hand.tau_max is None else float(hand.tau_max)
    pad_c = 0.5 * w0 + 0.5 * hand.pad_thickness
    pad_half = (0.5 * hand.pad_width, 0.5 * hand.pad_thickness, 0.5 * hand.pad_length)
    grip = f'friction="{mu} {tors:.12g} 0" condim="4"'
    fingers = []
    for i, sign in ((0, -1.0), (1, 1.0)):
        c, sz = boxes[f"finger{i}"]
        fingers.append(
            f'<body name="finger{i}" gravcomp="1">'
            f'<joint name="f{i}" type="slide" axis="0 {-sign:g} 0" limited="true" '
            f'range="0 {0.5 * w0:.12g}" damping="{s["finger_damping_N_s_per_m"]}"/>'
            f'<geom name="finger{i}" type="box" size="{_v(0.5 * sz)}" pos="{_v(c)}" '
            f'mass="{0.7 * s["finger_mass_kg"]:.12g}" {grip}/>'
            f'<geom name="pad{i}" type="box" size="{_v(pad_half)}" pos="0 {sign * pad_c:.12g} 0" '
            f'mass="{0.3 * s["finger_mass_kg"]:.12g}" {grip}/></body>'
        )
    pc, psz = boxes["palm"]
    hand_xml = (
        f'<body name="mount" pos="{_v(pre_tcp)}" gravcomp="1">'
        '<joint name="hx" type="slide" axis="1 0 0"/>'
        '<joint name="hy" type="slide" axis="0 1 0"/>'
        '<joint name="hz" type="slide" axis="0 0 1"/>'
        '<inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/>'
        f'<body name="hand" quat="{_v(_quat(rot, mujoco))}" gravcomp="1">'
        f'<geom name="palm" type="box" size="{_v(0.5 * psz)}" pos="{_v(pc)}" '
        f'mass="{s["palm_mass_kg"]}" friction="{mu} 0 0" condim="3"/>'
        f"{''.join(fingers)}</body></body>"
    )
    actuators = "".join(
        f'<position name="a{j}" joint="h{j}" kp="{kp:.12g}" kv="{kv:.12g}"/>' for j in "xyz"
    ) + "".join(
        f'<position name="af{i}" joint="f{i}" kp="{fkp:.12g}" kv="{fkv:.12g}" '
        f'forcelimited="true" forcerange="{-tau:.12g} {tau:.12g}"/>'
        for i in (0, 1)
    )
    assets, obj_body = _object_xml(task, mujoco)
    table = (
        f'<geom name="table" type="plane" size="0 0 1" friction="{s["table_friction"]} 0 0"/>'
        if task.table
        else ""
    )
    solref = _v(s["solref"])
    solimp = _v(s["solimp"])
    flags = '<flag multiccd="enable"/>' if s["multiccd"] else ""
    xml = (
        '<mujoco model="cagegrasp simulate"><compiler angle="radian" inertiafromgeom="auto"/>'
        f'<option timestep="{s["timestep_s"]}" impratio="{s["impratio"]}" cone="elliptic" '
        f'integrator="implicitfast" iterations="{s["iterations"]}" '
        f'tolerance="{s["tolerance"]}" gravity="{_v(task.gravity)}">{flags}</option>'
        f'<default><geom solref="{solref}" solimp="{solimp}"/>'
        f'<equality solref="{solref}" solimp="{solimp}"/></default>'
        f"<asset>{assets}</asset>"
        f"<worldbody>{table}{obj_body}{hand_xml}</worldbody>"
        '<contact><exclude body1="finger0" body2="finger1"/></contact>'
        '<equality><joint joint1="f1" joint2="f0" polycoef="0 1 0 0 0"/></equality>'
        f"<actuator>{actuators}</actuator></mujoco>"
    )
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError(f"MuJoCo refused the scene of rank {task.rank}: {exc}") from None
    gid = lambda name: model.geom(name).id  # noqa: E731
    obj_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body("object").id}
    names = {g: "object" for g in obj_geoms}
    fg = []
    for i in (0, 1):
        ids = {gid(f"finger{i}"), gid(f"pad{i}")}
        fg.append(ids)
        names[gid(f"finger{i}")] = f"finger{i}"
        names[gid(f"pad{i}")] = f"pad{i}"
    names[gid("palm")] = "palm"
    table_geom = gid("table") if task.table else None
    if table_geom is not None:
        names[table_geom] = "table"
    return GripperScene(
        model=model,
        task=task,
        open_width=w0,
        object_body=model.body("object").id,
        hand_body=model.body("hand").id,
        object_geoms=obj_geoms,
        finger_geoms=(fg[0], fg[1]),
        hand_geoms=fg[0] | fg[1] | {gid("palm")},
        table_geom=table_geom,
        hand_joints=tuple(int(model.jnt_qposadr[model.joint(f"h{j}").id]) for j in "xyz"),
        finger_qpos=tuple(int(model.jnt_qposadr[model.joint(f"f{i}").id]) for i in (0, 1)),
        pregrasp_tcp=pre_tcp,
        geom_names=names,
    )
