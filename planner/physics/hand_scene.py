"""A MuJoCo scene of a URDF-hand grasp (the ``panda`` and ``allegro`` presets, or a hand
description of one's own), written from the grasps document alone, for ``cagegrasp simulate``.

World frame and **the object**: exactly as for the parallel gripper
(:mod:`~cagegrasp.planner.physics.gripper_scene`: the same collision geometry, mass, inertia,
resting pose, table and friction).

* **The hand**: the planner's own model of it (:class:`~cagegrasp.objects.urdf_hand.
  KinematicHand`, pinocchio on the URDF with the arm's joints locked), written out joint by
  joint, so that MuJoCo's links are where the planner's are at every configuration: one body
  per finger joint, placed as pinocchio places it at ``q = 0`` (MuJoCo's ``qpos = 0``), its
  joint a hinge or a slide along pinocchio's joint axis, limited to the URDF's limits, with the
  mass, COM and inertia pinocchio gives the link (the fixed links below it merged in); the
  collision bodies are the planner's link geometries (boxes, spheres, cylinders and capsules as
  MuJoCo primitives of the same sizes; a mesh link as its vertices, which MuJoCo collides as
  their convex hull).  The palm (its geometries, with the palm link's URDF mass) is carried by
  a mount on three world slide joints, stiff, critically damped position servos at the planned
  palm orientation, as the gripper's; every hand body is gravity-compensated.
* **Joints**: each finger joint is driven by a position servo whose force is capped at the
  hand's force limit for that joint (the planner's ``tau_max``: the URDF effort, or the
  description's), its gain set so that it saturates ``joint_saturation_m`` or
  ``joint_saturation_rad`` past its set-point (force control at the limit once the set-point is
  past the contact) and critically damped (``dampratio`` 1).  A joint the planner holds
  (closing 0) is held at its pre-shape by the same servo.  The URDF's ``<mimic>`` joints are
  equality constraints (``q_f = offset + multiplier q_l``), as the real hand's linkage; both
  joints keep their servos, each capped at its own limit (the Panda's two 70 N jaws).  The
  servos get the armature (reflected motor inertia) that keeps their period at least
  ``servo_period_steps`` time steps: the links of the Allegro weigh 12-65 g, and a 15 N m
  servo on them alone would be unstable at 1 ms (and at 10 steps one rang with the palm's
  mount, :data:`HAND_SCENE`).
* **Contacts**: the hand's geoms collide with the object and the table, not with each other
  (``contype`` 2, ``conaffinity`` 1: the planner refuses grasps whose fingers collide, and
  a finger that misses passes the others instead of jamming); friction ``mu`` from the
  document with torsional friction ``mu * torsion_length_m`` (``condim`` 4) on every hand geom,
  as the gripper's pads.

Lengths in m, angles in rad, masses in kg, forces in N, torques in N m.
"""

from __future__ import annotations

import html
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.planner.physics.gripper_scene import (
    SCENE,
    Closing,
    ObjectGeometry,
    _object_xml,
    _quat,
    object_fields,
    pregrasp_of,
)
from cagegrasp.planner.physics.model import _mujoco, _v

__all__ = [
    "HAND_SCENE",
    "HandScene",
    "HandTask",
    "build_hand_scene",
    "check_hand_document",
    "hand_task_from_document",
]

#: Settings of a URDF hand's scene, each with its reason; those shared with the gripper's
#: scene (time step, solver, contacts, mount, table) are :data:`SCENE`'s, for the same reasons.
HAND_SCENE = {
    **{
        k: SCENE[k]
        for k in (
            "timestep_s",
            "impratio",
            "iterations",
            "tolerance",
            "solref",
            "solimp",
            "multiccd",
            "torsion_length_m",
            "table_friction",
            "hand_kp_N_per_m",
            "penetration_m",
        )
    },
    # kg: the palm's mass when the URDF gives its link none (the Franka hand's 0.73 kg less
    # its fingers is 0.5 kg; the hand is gravity-compensated, this only sets the mount's damping)
    "palm_mass_kg": 0.5,
    # kg and kg m^2: the least mass and principal inertia of a moving link (MuJoCo refuses
    # massless moving bodies; a URDF link without an inertial gets these)
    "link_min_mass_kg": 0.001,
    "link_min_inertia_kg_m2": 1e-8,
    # m: a prismatic joint's servo reaches its force limit this far past its set-point (the
    # gripper's finger servo: 70 N within 2.3 mm)
    "joint_saturation_m": 0.0023,
    # rad: a revolute joint's servo reaches its limit this far past its set-point (3 deg: 2.5-5
    # mm at a contact 5-10 cm from the joint, as the gripper's 2.3 mm)
    "joint_saturation_rad": 0.05,
    # steps: the least period of a joint servo on its link and armature: at 10 steps (the
    # gripper's 0.1 kg fingers on 3e4 N/m) an Allegro hand squeezing a cylinder at its 15 N m
    # limits rang: the palm shook on its mount at 35 mm/s rms through the hold (a 0.06 mm,
    # 90 Hz vibration); at 30 steps 1.7 mm/s, at 60 1.5 mm/s, the other grasps tried (sphere,
    # duck) unchanged at 1-2.5 mm/s
    "servo_period_steps": 30.0,
    # rad/s: a revolute joint's set-point speed while closing (1 rad/s moves a contact 5-10
    # cm from the joint at 5-10 cm/s, the gripper's 5 cm/s); prismatic joints close at the
    # protocol's close_speed_m_s
    "close_speed_rad_s": 1.0,
    # rad: how far past the planned grasp a revolute joint's set-point goes (4 x its
    # saturation, as the gripper's 10 mm past the closed jaws against 2.3 mm); prismatic joints
    # go the protocol's close_overshoot_m past
    "close_overshoot_rad": 0.2,
    # fingers planned in contact that must touch the object after the close and through the
    # lift and hold (at most all of them): two hold an object between them, as the
    # gripper's pads do, and the slip and rotation limits judge the rest; a third or fourth
    # finger lifting off while the object stays in the grip (Allegro on the box: the ring
    # finger, the object moving 2-7 mm) is not a failure.  A large number asks for every
    # finger planned in contact
    "min_fingers_touching": 2,
    # force caps of position-controlled joints (tau_max null): N (prismatic), N m (revolute)
    "position_cap_N": 1000.0,
    "position_cap_N_m": 50.0,
}


def check_hand_document(doc) -> None:
    """Refuse a document that is not of a 3D URDF hand.

    Raises
    ------
    InputError
    """
    from cagegrasp.planner.hands import UrdfHand

    if doc.hand.kind != UrdfHand.kind:
        raise InputError(f"{doc.where}: not a URDF-hand document (its hand is {doc.hand.name!r})")
    if doc.dimension != 3:
        raise InputError(f"{doc.where}: a planar document: simulate needs a 3D object")


@dataclass(frozen=True)
class HandTask:
    """Everything the simulation of one URDF-hand grasp needs, from the document.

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
    hand : cagegrasp.objects.urdf_hand.UrdfHandModel
    friction : float
        Coulomb mu of the object and the hand's links.
    pose : ndarray, shape (4, 4)
        The palm frame at the grasp, in the object's COM frame (m).
    pregrasp_m : float
        Distance of the pre-grasp behind the grasp along the approach, m.
    configuration : ndarray, shape (nq,)
        The planned joint values at the grasp (rad or m), in the order of the hand's
        ``KinematicHand.joint_names``.
    preshape : ndarray, shape (nq,)
        The joint values at the pre-grasp.
    fingers : tuple of int
        The hand fingers (indices of its chains) planned in contact with the object, in the
        order of the document's fingers (the palm left out).
    """

    #: The settings of this task's scene (``simulate`` checks and records them).
    settings: ClassVar[dict] = HAND_SCENE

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
    configuration: np.ndarray
    preshape: np.ndarray
    fingers: tuple

    @property
    def grasp_world(self) -> np.ndarray:
        """The palm frame at the grasp in the world frame, shape (4, 4)."""
        return self.object_pose @ self.pose

    @property
    def approach_world(self) -> np.ndarray:
        """The approach direction in the world frame, unit, shape (3,)."""
        a = np.asarray(self.hand.approach, dtype=float)
        return self.grasp_world[:3, :3] @ (a / np.linalg.norm(a))

    def build(self, settings: dict | None = None) -> HandScene:
        """The scene of this task (:func:`build_hand_scene`)."""
        return build_hand_scene(self, settings)


def hand_task_from_document(doc, rank: int, geometry: ObjectGeometry | None = None) -> HandTask:
    """The simulation task of the grasp of ``rank`` in a URDF-hand document.

    Raises
    ------
    InputError
        Not a 3D URDF-hand document, or no grasp of that rank.
    """
    check_hand_document(doc)
    g = doc.grasp(rank)
    cand = g.candidate
    return HandTask(
        rank=rank,
        **object_fields(doc, geometry),
        hand=doc.hand,
        pose=np.asarray(cand.pose, dtype=float),
        pregrasp_m=pregrasp_of(g),
        configuration=np.asarray(cand.configuration, dtype=float),
        preshape=np.asarray(cand.preshape, dtype=float),
        fingers=tuple(int(i) for i in cand.finger_ids if i >= 0),
    )


@dataclass
class HandScene:
    """A compiled URDF-hand scene and the indices the protocol reads (the fields
    :class:`~cagegrasp.planner.physics.gripper_scene.GripperScene` has, for the protocol).

    Attributes
    ----------
    model : mujoco.MjModel
    task : HandTask
    object_body, hand_body : int
        ``hand_body`` is the palm.
    object_geoms : set of int
    finger_geoms : tuple of set of int
        Per finger planned in contact (``task.fingers``) its links' geoms.
    hand_geoms : set of int
        The palm's and every link's.
    table_geom : int or None
    hand_joints : tuple of int
        The mount's slide joints' qpos addresses (x, y, z).
    pregrasp_tcp : ndarray, shape (3,)
        World position of the palm frame at the pre-grasp, m.
    geom_names : dict
        Geom id -> readable name (the URDF link), for messages.
    initial_qpos : dict
        qpos address -> value at the start (the pre-shape).
    joint_qpos : ndarray of int
        The finger joints' qpos addresses, in the hand's joint order.
    finger_labels : tuple of str
        Per finger planned in contact, its name for messages.
    joint_slide : ndarray of bool, shape (nq,)
        Per joint: prismatic (else revolute).
    joint_closing : ndarray, shape (nq,)
        Per joint its closing direction (+1, -1; 0 held; a mimic follower its leader's).
    revolute_close : tuple (speed, overshoot)
        A revolute joint's set-point speed while closing (rad/s) and how far past the planned
        grasp it goes (rad): ``close_speed_rad_s`` and ``close_overshoot_rad``.
    min_touching : int
        How many of the fingers planned in contact must touch the object
        (``min_fingers_touching``, at most all of them).
    """

    model: object
    task: HandTask
    object_body: int
    hand_body: int
    object_geoms: set
    finger_geoms: tuple
    hand_geoms: set
    table_geom: int | None
    hand_joints: tuple
    pregrasp_tcp: np.ndarray
    geom_names: dict
    initial_qpos: dict
    joint_qpos: np.ndarray
    finger_labels: tuple
    joint_slide: np.ndarray = field(repr=False)
    joint_closing: np.ndarray = field(repr=False)
    revolute_close: tuple = (1.0, 0.2)
    min_touching: int = 2

    def geom_label(self, gid: int) -> str:
        """A readable name of a geom (its link, ``object`` or ``table``)."""
        return self.geom_names.get(gid, f"geom {gid}")

    def closing(self, protocol: dict) -> Closing:
        """The joints' set-points while closing: from the pre-shape to the planned grasp
        configuration (every joint arriving together, the slowest at its speed), then on past
        it, each closing joint in its closing direction, by its overshoot (again together),
        each joint's force capped at its limit.  Prismatic joints move at the protocol's
        ``close_speed_m_s`` and go ``close_overshoot_m`` past, revolute ones at
        :attr:`revolute_close`; held joints stay at their pre-shape."""
        pre = self.task.preshape
        grasp = self.task.configuration
        rad_speed, rad_over = self.revolute_close
        speeds = np.where(self.joint_slide, protocol["close_speed_m_s"], rad_speed)
        over = np.where(self.joint_slide, protocol["close_overshoot_m"], rad_over)
        target = grasp + self.joint_closing * over
        first = float(np.max(np.abs(grasp - pre) / speeds, initial=0.0))
        second = float(np.max(np.abs(target - grasp) / speeds, initial=0.0))

        def ctrl(t: float) -> np.ndarray:
            if t < first:
                return pre + (t / first) * (grasp - pre)
            if second <= 0.0:
                return grasp
            u = min(1.0, (t - first) / second)
            return grasp + u * (target - grasp)

        return Closing(first + second, ctrl)

    def finger_state(self, data) -> str:
        """The closing joint farthest from its planned value and how far, for messages."""
        from cagegrasp.objects.urdf_kinematics import kinematic_hand

        names = kinematic_hand(self.task.hand).joint_names
        q = np.asarray(data.qpos[self.joint_qpos], dtype=float)
        off = (q - self.task.configuration) * self.joint_closing  # > 0: closed past the plan
        k = int(np.argmax(np.abs(off)))
        size, unit = (off[k] * 1e3, "mm") if self.joint_slide[k] else (off[k], "rad")
        where = "past" if off[k] > 0 else "short of"
        return f"{names[k]} {abs(size):.3g} {unit} {where} its planned value"


def _palm_mass(hand, fallback: float) -> float:
    """The palm link's mass in the URDF (kg), else ``fallback``."""
    try:
        root = ET.parse(hand.urdf_path).getroot()
    except (ET.ParseError, OSError):
        return fallback
    for link in root.iter("link"):
        if link.get("name") == hand.palm:
            m = link.find("inertial/mass")
            try:
                value = float(m.get("value")) if m is not None else math.nan
            except (TypeError, ValueError):
                value = math.nan
            return value if math.isfinite(value) and value > 0 else fallback
    return fallback


def _name(kind: str, name: str) -> str:
    """The MuJoCo name of a URDF joint (``kind`` ``"joint"``), its servo (``"servo"``), body
    (``"link"``) or geometry (``"geom"``, ``"mesh"``): prefixed, so that no URDF name meets
    the scene's own (``object``, ``hx``, ``palm``, ``table``)."""
    return f"{kind} {name}"


def _attr(name: str) -> str:
    """A name as an XML attribute value (a URDF name may hold ``"`` or ``&``)."""
    return html.escape(name, quote=True)


def _pose_attrs(m: np.ndarray, mujoco) -> str:
    return f'pos="{_v(m[:3, 3])}" quat="{_v(_quat(m[:3, :3], mujoco))}"'


def _geom_xml(g, name: str, rel: np.ndarray, attrs: str, mujoco, assets: list) -> str:
    """One link geometry as a MuJoCo geom at ``rel`` (in its body's frame)."""
    where = _pose_attrs(rel, mujoco)
    if g.shape == "box":
        shape = f'type="box" size="{_v(0.5 * np.asarray(g.size))}"'
    elif g.shape == "sphere":
        shape = f'type="sphere" size="{float(g.size[0]):.12g}"'
    elif g.shape in ("cylinder", "capsule"):
        shape = f'type="{g.shape}" size="{float(g.size[0]):.12g} {0.5 * float(g.size[1]):.12g}"'
    else:  # a mesh: its (scaled) vertices; MuJoCo collides their convex hull
        mesh = _attr(_name("mesh", name))
        assets.append(f'<mesh name="{mesh}" vertex="{_v(g.vertices)}" inertia="convex"/>')
        shape = f'type="mesh" mesh="{mesh}"'
    return f'<geom name="{_attr(_name("geom", name))}" {shape} {where} {attrs}/>'


def _inertial_xml(inertia, s: dict) -> str:
    """A link's ``<inertial>`` from pinocchio's (mass, COM lever, inertia about the COM in the
    joint frame), kept above MuJoCo's minimum."""
    mass = max(float(inertia.mass), s["link_min_mass_kg"])
    inert = np.asarray(inertia.inertia, dtype=float)
    inert = 0.5 * (inert + inert.T)
    w, v = np.linalg.eigh(inert)
    w = np.maximum(w, s["link_min_inertia_kg_m2"])
    # the triangle inequality of principal moments (rounding can break it)
    for k in range(3):
        others = w[(k + 1) % 3] + w[(k + 2) % 3]
        w[k] = min(w[k], others)
    inert = (v * w) @ v.T
    full = _v([inert[0, 0], inert[1, 1], inert[2, 2], inert[0, 1], inert[0, 2], inert[1, 2]])
    return (
        f'<inertial pos="{_v(np.asarray(inertia.lever, dtype=float))}" mass="{mass:.12g}" '
        f'fullinertia="{full}"/>'
    )


def build_hand_scene(task: HandTask, settings: dict | None = None) -> HandScene:
    """The MuJoCo scene of a URDF-hand task (module docstring), the hand at its pre-grasp in
    its pre-shape.

    Raises
    ------
    ExtraMissingError
        MuJoCo is not installed.
    InputError
        MuJoCo refuses the model (the message names what).
    """
    import pinocchio as pin

    from cagegrasp.objects.urdf_kinematics import kinematic_hand

    mujoco = _mujoco()
    s = {**HAND_SCENE, **(settings or {})}
    hand = task.hand
    kin = kinematic_hand(hand)
    model, data = kin.model, kin.data
    mu = task.friction
    tors = mu * s["torsion_length_m"]
    dt = s["timestep_s"]
    grasp = task.grasp_world
    rot = grasp[:3, :3]
    pre_tcp = grasp[:3, 3] - task.pregrasp_m * task.approach_world

    # pinocchio's placements at q = 0 (MuJoCo's qpos = 0), in the palm frame
    q0 = np.zeros(model.nq)
    geo_palm = kin.placements(q0)  # also runs the forward kinematics at q0
    palm_inv = data.oMf[kin.palm_frame].inverse()
    joint_palm = [np.eye(4)] + [
        (palm_inv * data.oMi[j]).homogeneous for j in range(1, model.njoints)
    ]
    pin.computeJointJacobians(model, data, q0)

    # the joints: kind, axis (own frame), limits, servo
    joint_of = {}  # joint id -> (name, slide?, axis)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        col = np.asarray(pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL))[
            :, jm.idx_v
        ]
        slide = float(np.linalg.norm(col[3:])) < 1e-9
        axis = col[:3] if slide else col[3:]
        joint_of[j] = (model.names[j], slide, axis / np.linalg.norm(axis))
    closing_of, tau_of = {}, {}
    for i, c in enumerate(hand.chains):
        for k, (j, sign) in enumerate(zip(c.joints, c.closing, strict=True)):
            closing_of[j] = sign
            tau_of[j] = float(kin.tau_max[i][k])
    for cp in kin.couplings:  # a follower closes with its leader
        closing_of[cp.follower] = closing_of[cp.follower] or closing_of[cp.leader]

    assets: list[str] = []
    grip = f'friction="{mu} {tors:.12g} 0" condim="4" contype="2" conaffinity="1"'
    geoms_of: dict[int, list[str]] = {j: [] for j in range(model.njoints)}
    palm_geoms = [g for g in kin.geometries if g.finger < 0]
    palm_mass = _palm_mass(hand, s["palm_mass_kg"])
    gnames = []
    for k, (g, placed) in enumerate(zip(kin.geometries, geo_palm, strict=True)):
        name = f"{g.name}#{k}"
        gnames.append(name)
        rel = np.linalg.inv(joint_palm[g.joint]) @ placed
        mass = f' mass="{palm_mass / len(palm_geoms):.12g}"' if g.finger < 0 else ""
        geoms_of[g.joint].append(_geom_xml(g, name, rel, grip + mass, mujoco, assets))

    actuators, armature_of, slides = [], {}, []
    period = s["servo_period_steps"] * dt / (2.0 * math.pi)
    for name in kin.joint_names:
        j = kin.joint_ids[name]
        _, slide, _ = joint_of[j]
        slides.append(slide)
        tau = tau_of[name]
        if not math.isfinite(tau):
            tau = s["position_cap_N"] if slide else s["position_cap_N_m"]
        kp = tau / (s["joint_saturation_m"] if slide else s["joint_saturation_rad"])
        armature_of[j] = kp * period * period
        actuators.append(
            f'<position name="{_attr(_name("servo", name))}" joint="{_attr(_name("joint", name))}" '
            f'kp="{kp:.12g}" dampratio="1" '
            f'forcelimited="true" forcerange="{-tau:.12g} {tau:.12g}"/>'
        )

    def body_xml(j: int) -> str:
        name, slide, axis = joint_of[j]
        rel = np.linalg.inv(joint_palm[model.parents[j]]) @ joint_palm[j]
        q_i = kin.joint_names.index(name)
        lo, hi = kin.lower[q_i], kin.upper[q_i]
        kids = "".join(body_xml(c) for c in range(1, model.njoints) if model.parents[c] == j)
        return (
            f'<body name="{_attr(_name("link", name))}" {_pose_attrs(rel, mujoco)} gravcomp="1">'
            f'<joint name="{_attr(_name("joint", name))}" type="{"slide" if slide else "hinge"}" '
            f'axis="{_v(axis)}" '
            f'limited="true" range="{lo:.12g} {hi:.12g}" armature="{armature_of[j]:.12g}"/>'
            f"{_inertial_xml(model.inertias[j], s)}{''.join(geoms_of[j])}{kids}</body>"
        )

    fingers_xml = "".join(body_xml(j) for j in range(1, model.njoints) if model.parents[j] == 0)
    link_mass = sum(max(float(model.inertias[j].mass), s["link_min_mass_kg"]) for j in joint_of)
    kp = s["hand_kp_N_per_m"]
    kv = 2.0 * math.sqrt(kp * (palm_mass + link_mass))
    hand_xml = (
        f'<body name="mount" pos="{_v(pre_tcp)}" gravcomp="1">'
        '<joint name="hx" type="slide" axis="1 0 0"/>'
        '<joint name="hy" type="slide" axis="0 1 0"/>'
        '<joint name="hz" type="slide" axis="0 0 1"/>'
        '<inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/>'
        f'<body name="palm" quat="{_v(_quat(rot, mujoco))}" gravcomp="1">'
        f"{''.join(geoms_of[0])}{fingers_xml}</body></body>"
    )
    mount = "".join(
        f'<position name="a{j}" joint="h{j}" kp="{kp:.12g}" kv="{kv:.12g}"/>' for j in "xyz"
    )
    equality = "".join(
        f'<joint joint1="{_attr(_name("joint", cp.follower))}" '
        f'joint2="{_attr(_name("joint", cp.leader))}" '
        f'polycoef="{cp.offset:.12g} {cp.multiplier:.12g} 0 0 0"/>'
        for cp in kin.couplings
    )
    obj_assets, obj_body = _object_xml(task, mujoco)
    table = (
        f'<geom name="table" type="plane" size="0 0 1" friction="{s["table_friction"]} 0 0"/>'
        if task.table
        else ""
    )
    solref, solimp = _v(s["solref"]), _v(s["solimp"])
    flags = '<flag multiccd="enable"/>' if s["multiccd"] else ""
    xml = (
        '<mujoco model="cagegrasp simulate hand"><compiler angle="radian" '
        'inertiafromgeom="auto"/>'
        f'<option timestep="{dt}" impratio="{s["impratio"]}" cone="elliptic" '
        f'integrator="implicitfast" iterations="{s["iterations"]}" '
        f'tolerance="{s["tolerance"]}" gravity="{_v(task.gravity)}">{flags}</option>'
        f'<default><geom solref="{solref}" solimp="{solimp}"/>'
        f'<equality solref="{solref}" solimp="{solimp}"/></default>'
        f"<asset>{obj_assets}{''.join(assets)}</asset>"
        f"<worldbody>{table}{obj_body}{hand_xml}</worldbody>"
        f"{f'<equality>{equality}</equality>' if equality else ''}"
        f"<actuator>{mount}{''.join(actuators)}</actuator></mujoco>"
    )
    try:
        mj = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError(f"MuJoCo refused the scene of rank {task.rank}: {exc}") from None
    obj_id = mj.body("object").id
    obj_geoms = {g for g in range(mj.ngeom) if mj.geom_bodyid[g] == obj_id}
    names = {g: "object" for g in obj_geoms}
    ids = [mj.geom(_name("geom", n)).id for n in gnames]
    for g, gid in zip(kin.geometries, ids, strict=True):
        names[gid] = g.link
    finger_geoms = tuple(
        {gid for g, gid in zip(kin.geometries, ids, strict=True) if g.finger == i}
        for i in task.fingers
    )
    table_geom = mj.geom("table").id if task.table else None
    if table_geom is not None:
        names[table_geom] = "table"
    joint_qpos = np.array(
        [int(mj.jnt_qposadr[mj.joint(_name("joint", n)).id]) for n in kin.joint_names], dtype=int
    )
    return HandScene(
        model=mj,
        task=task,
        object_body=obj_id,
        hand_body=mj.body("palm").id,
        object_geoms=obj_geoms,
        finger_geoms=finger_geoms,
        hand_geoms=set(ids),
        table_geom=table_geom,
        hand_joints=tuple(int(mj.jnt_qposadr[mj.joint(f"h{j}").id]) for j in "xyz"),
        pregrasp_tcp=pre_tcp,
        geom_names=names,
        initial_qpos={int(a): float(v) for a, v in zip(joint_qpos, task.preshape, strict=True)},
        joint_qpos=joint_qpos,
        finger_labels=tuple(f"finger {hand.chains[i].name}" for i in task.fingers),
        joint_slide=np.array(slides, dtype=bool),
        joint_closing=np.array([closing_of[n] for n in kin.joint_names], dtype=float),
        revolute_close=(float(s["close_speed_rad_s"]), float(s["close_overshoot_rad"])),
        min_touching=max(1, min(int(s["min_fingers_touching"]), len(task.fingers))),
    )
