"""The kinematic model of a URDF hand (pinocchio): the reduced model of its fingers' joints,
the joints' limits and couplings (``<mimic>``), the links' bodies at a configuration, and the
contact Jacobians; and the URDF file checks made before pinocchio reads a file.

Build one with :func:`kinematic_hand` (cached per description).  The configuration vector
``q`` is of the reduced model: the fingers' joints only.  Sign convention and frames: those of
:mod:`cagegrasp.objects.urdf_hand`.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file
from cagegrasp.objects.urdf_links import LinkGeometry, link_geometry, link_thinnest

if TYPE_CHECKING:
    from cagegrasp.objects.urdf_hand import UrdfHandModel

__all__ = [
    "Coupling",
    "KinematicHand",
    "check_urdf_size",
    "files_sha256",
    "kinematic_hand",
    "urdf_mesh_files",
    "urdf_mimics",
]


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
        full, geom_full = self._read(path, hand.search_dirs())
        self._record_files(path, geom_full)
        finger_joints = self._check_finger_joints(full, path)
        sub = _palm_subtree(full, hand.palm)
        for j in finger_joints:
            if j not in sub:
                raise InputError(f"hand {hand.name}: joint {j} is not below the palm {hand.palm}")
        model, geom = self._reduced(full, geom_full, finger_joints)
        self._set_model(model, geom)
        finger_of_joint = self._set_fingers(model)
        self._set_configurations(path, finger_joints)
        self._set_geometries(model, geom, sub, finger_of_joint)
        self._check_axes(path)

    def _read(self, path: str, dirs: list[str]):
        """The full pinocchio model and collision geometry of the URDF at ``path``, its size
        and files checked first (``dirs``: where ``package://`` paths resolve)."""
        pin, hand = self._pin, self.hand
        check_input_file(path, f"hand {hand.name}: URDF {path}")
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
        return full, geom_full

    def _record_files(self, path: str, geom_full) -> None:
        """:attr:`files` and :attr:`urdf_sha256`; a hand whose recorded hash differs is
        refused."""
        hand = self.hand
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

    def _check_finger_joints(self, full, path: str) -> list[str]:
        """The fingers' joints, each in the URDF with one degree of freedom and limits; the
        pre-shape and closed configurations name finger joints only."""
        hand = self.hand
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
        return finger_joints

    def _reduced(self, full, geom_full, finger_joints: list[str]):
        """The model and geometry with every movable joint but the fingers' locked (at the
        description's ``locked`` values, else 0, within their limits)."""
        pin, hand = self._pin, self.hand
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
        return model, geom

    def _set_model(self, model, geom) -> None:
        """The reduced model, its data and geometry, its joints and limits."""
        pin, hand = self._pin, self.hand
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

    def _set_fingers(self, model) -> dict[int, int]:
        """Per finger its joints' indices, closing signs, kinds and force limits; returns the
        finger of every joint that moves with one (pinocchio joint id -> finger)."""
        hand = self.hand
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
        # joints below a finger joint belong to it too (fixed children were merged): the
        # nearest of a joint's supports (itself, then its parents up to the root) of a finger
        for jid in range(1, model.njoints):
            for k in reversed(list(model.supports[jid])):
                if k > 0 and k in finger_of_joint:
                    finger_of_joint.setdefault(jid, finger_of_joint[k])
                    break
        return finger_of_joint

    def _set_configurations(self, path: str, finger_joints: list[str]) -> None:
        """The pre-shape and closed configurations and the joints' couplings (``<mimic>``),
        each finger joint closing in its closing direction."""
        hand, model = self.hand, self.model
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

    def _set_geometries(self, model, geom, sub: set, finger_of_joint: dict) -> None:
        """The collision bodies of the palm's subtree (:class:`LinkGeometry`) and the
        thinnest of them."""
        hand = self.hand
        self.geometries: list[LinkGeometry] = []
        palm_frames = {
            model.frames[f].name
            for f in range(len(model.frames))
            if model.frames[f].name in sub and model.frames[f].parentJoint not in finger_of_joint
        }
        chain_ids = [[self.joint_ids[j] for j in c.joints] for c in hand.chains]
        for go in geom.geometryObjects:
            lg = link_geometry(go, model, hand, finger_of_joint, palm_frames, chain_ids)
            if lg is not None:
                self.geometries.append(lg)
        self._geom_index = [
            k
            for k, go in enumerate(geom.geometryObjects)
            if any(g.name == go.name for g in self.geometries)
        ]
        if not any(g.finger >= 0 for g in self.geometries):
            raise InputError(f"hand {hand.name}: no finger link has collision geometry")
        self.thinnest = min(link_thinnest(g) for g in self.geometries)

    def _check_axes(self, path: str) -> None:
        """Refuse a finger joint that moves nothing (a zero axis would "hold" any load)."""
        pin, hand, model = self._pin, self.hand, self.model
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


def _palm_subtree(full, palm: str) -> set[str]:
    """The names of the frames at or below the palm's frame (on the full model: a frame's
    parent-frame chain reaches the palm)."""
    palm_id = full.getFrameId(palm)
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
    return sub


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


@lru_cache(maxsize=8)
def _cached(hand: UrdfHandModel) -> KinematicHand:
    return KinematicHand(hand)


def kinematic_hand(hand: UrdfHandModel) -> KinematicHand:
    """The :class:`KinematicHand` of a description (built once per process and
    description)."""
    return _cached(hand)
