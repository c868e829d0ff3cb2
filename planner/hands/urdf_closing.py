"""Grasps with a kinematic (URDF) hand: palm poses around the object, the approach, and the
closing of the fingers in joint space until their links touch.

For each sampled surface point ``p`` (inward normal ``n``) and roll ``psi``:

1. **Palm pose.**  The palm's approach axis is turned onto ``n`` and rolled by ``psi`` about
   it; the hand's ``centre`` is aimed at ``p + d n``, ``d`` the smaller of the hand's
   ``depth`` and half the object's chord along ``n`` (the grasp centre midway through the
   object, as deep as the hand reaches).
2. **Approach.**  The open hand (pre-shape) starts ``pregrasp`` back along ``-n`` and moves
   along ``n`` until it reaches the aimed pose or touches the object or the table (a robot's
   guarded move); a start that already hits the object is ``approach_blocked``, one below
   the table ``below_table``.
3. **Closing.**  Each finger closes on its own: its closing joints move together from the
   pre-shape towards the closed configuration until a link touches the object or the table
   (FCL distance within :data:`TOUCH_FRACTION` of the object's size); the joints from the
   finger's base up to that link stop, and the joints beyond it close on (a finger wraps,
   GraspIt's auto-grasp).  Joint limits bound every motion.

   Both motions are conservative advancement: each step moves no link point farther than
   the link's FCL clearance less the touch tolerance (joint speeds bounded by the links'
   reach from each joint), so no link ever penetrates the object or the table, however thin
   its parts, and no step size needs choosing.
4. **Contacts.**  Every link within the hand's ``compliance`` of the surface touches on a
   patch: its surface samples within that depth, each a point contact at its closest point on
   the object with the inward face normal there, at most :data:`PATCH_POINTS` per link (the
   patch's convex hull, or its extremes along four diagonals).
5. **Checks.**  Fewer than two touching bodies (fingers and the palm) give no grasp; links of
   different fingers must not collide.  A finger stopped by the table touches the table, not
   the object.  Palm contacts are a body without joints (its contacts cannot move: eq. 2
   with ``L = 0``), listed last as finger ``"palm"``.
6. **Safety margin** (``plan --clearance``, ``safety_margin`` m, 0: none and none of this).
   The table counts as raised by the margin: the approach stops :attr:`HandPlacer.table_margin`
   above that and the fingers close onto it, so no link comes within the margin of the real
   table; then ``"clearance"`` rejects a grasp with a link within the margin of the table at
   the grasp or at the pre-grasp (the open hand, backed off ``pregrasp``: the approach between
   them is a straight move, along which heights change linearly), or a link other than the
   contact links (those with a contact of the grasp: the hand's pads) within the margin of the
   object at the grasp, at the pre-grasp, or along the approach in the pre-shape (by
   conservative advancement: each step no longer than the links' distance beyond the margin,
   at least :data:`APPROACH_STEP_FRACTION` of the margin).  Under uncertainty the hand
   re-closes with the table raised as planned but no ``"clearance"`` rejection
   (``HandPlacer(..., margin_rejects=False)``), its approach going to the moved planned palm
   pose unless the object stops it (:meth:`HandPlacer.approach` with ``planned=True``).

Everything is in the object's COM frame (m); the palm pose is a 4x4 matrix of the palm frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.objects.transforms import rotation_about, rotation_onto
from cagegrasp.objects.urdf_hand import UrdfHandModel
from cagegrasp.objects.urdf_kinematics import KinematicHand, kinematic_hand
from cagegrasp.planner.collision import object_bvh
from cagegrasp.planner.sampler import (
    PATCH_POINTS,
    Candidate,
    Closure,
    diagonal_extremes,
    exit_point,
    surface_draws,
)
from cagegrasp.planner.scene import Table

__all__ = [
    "APPROACH_STEP_FRACTION",
    "HAND_REJECT_REASONS",
    "TOUCH_FRACTION",
    "HandCandidate",
    "HandPlacer",
    "closing_direction",
    "hand_stream",
    "palm_pose",
    "palm_poses",
]

#: A link touches when its FCL distance to the object is at most this fraction of the
#: object's size (1e-3: 0.05 mm on a 5 cm object), well below the compliance (1 mm) that
#: defines the patch, and far above FCL's distance accuracy.
TOUCH_FRACTION = 1e-3


def closing_direction(jac: np.ndarray, closing: np.ndarray | None, normal: np.ndarray):
    """A touching finger's joint direction: the unit motion of its first contact as it
    closes, its closing joints at unit rate through that contact's Jacobian ``jac`` (shape
    (3, L); ``closing`` the chain's closing signs, shape (L,)), or the contact's inward
    ``normal`` where it does not move (``closing`` ``None``: the palm, which has no joints; or
    a motion of zero)."""
    v = np.zeros(3) if closing is None else jac @ (closing != 0).astype(float)
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-12 else normal


#: Conservative-advancement steps of one motion at most: each moves the links by their
#: clearance less the touch tolerance, which shrinks the gap geometrically (by about half per
#: step with the joint-speed bounds here), so a motion from 10 cm to the 0.05 mm tolerance
#: takes about 15; the cap only guards against a degenerate bound.
MAX_ADVANCES = 200

#: The shortest step of the approach's safety-margin check, as a fraction of the margin:
#: conservative advancement towards the margin itself would never end where a link runs
#: along the object at the margin, so steps are at least this (between two steps a link's
#: distance can dip below the larger of the two by half a step: 5 % of the margin).
APPROACH_STEP_FRACTION = 0.1

HAND_REJECT_REASONS = (
    "approach_blocked",
    "hand_penetrates_object",
    "misses_object",
    "one_body_touches",
    "fingers_collide",
    "below_table",
)


@dataclass(frozen=True, eq=False)
class HandCandidate(Candidate):
    """A grasp of a URDF hand (COM frame, m).  The :class:`Candidate` fields hold the
    touching fingers only: ``positions`` and ``normals`` per finger the first contact,
    ``joints`` the direction that contact point moves as the finger closes, ``pads`` and
    ``pad_normals`` every contact, ``pose`` the palm frame.

    Attributes
    ----------
    pose : ndarray, shape (4, 4)
        The palm frame in the COM frame.
    configuration : ndarray, shape (nq,)
        Joint values at the grasp (rad or m), in the order of ``KinematicHand.joint_names``.
    preshape : ndarray, shape (nq,)
        The open pre-shape.
    pregrasp_pose : ndarray, shape (4, 4)
        The palm frame backed off ``pregrasp`` along the approach.
    finger_ids : tuple of int
        The hand finger of each touching finger; ``-1`` the palm (last, if it touches).
    contact_links : tuple of tuple of str
        Per touching finger the link of each contact.
    contact_geometries : tuple of tuple of int
        Per touching finger the geometry (index into ``KinematicHand.geometries``) of each
        contact.
    jacobians : tuple of ndarray (K_i, 3, L_i)
        Per touching finger the closing Jacobian of each contact (COM frame; columns the
        finger's joints in its chain order, ``theta = closing * q``).
    """

    pose: np.ndarray | None = None
    configuration: np.ndarray | None = None
    preshape: np.ndarray | None = None
    pregrasp_pose: np.ndarray | None = None
    finger_ids: tuple[int, ...] = ()
    contact_links: tuple[tuple[str, ...], ...] = ()
    contact_geometries: tuple[tuple[int, ...], ...] = ()
    jacobians: tuple[np.ndarray, ...] = ()


def palm_pose(hand: UrdfHandModel, p: np.ndarray, n: np.ndarray, roll: float, depth: float):
    """The palm frame (4x4, COM frame) whose approach is along ``n``, rolled by ``roll``
    (rad), with the hand's centre at ``p + depth n``."""
    a = np.asarray(hand.approach, dtype=float)
    rot = rotation_about(n, roll) @ rotation_onto(a, n)
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = p + depth * n - rot @ np.asarray(hand.centre, dtype=float)
    return pose


def _closest_on_triangles(points: np.ndarray, tris: np.ndarray):
    """Closest points of ``points`` (S, 3) on the triangles ``tris`` (T, 3, 3): per point
    ``(distance, closest point, triangle index)`` (Ericson's regions, vectorised)."""
    from trimesh.triangles import closest_point

    s, t = len(points), len(tris)
    best_d = np.full(s, np.inf)
    best_p = np.zeros((s, 3))
    best_t = np.zeros(s, dtype=int)
    chunk = max(1, 200_000 // max(s, 1))
    for start in range(0, t, chunk):
        sub = tris[start : start + chunk]
        pts = np.repeat(points, len(sub), axis=0)
        cp = closest_point(np.tile(sub, (s, 1, 1)), pts).reshape(s, len(sub), 3)
        d = np.linalg.norm(cp - points[:, None, :], axis=2)
        k = np.argmin(d, axis=1)
        dk = d[np.arange(s), k]
        better = dk < best_d
        best_d[better] = dk[better]
        best_p[better] = cp[np.arange(s), k][better]
        best_t[better] = start + k[better]
    return best_d, best_p, best_t


def _patch_keep(pts: np.ndarray, normal: np.ndarray) -> list[int]:
    """Indices of at most :data:`PATCH_POINTS` points describing a patch: its convex hull in
    the tangent plane of ``normal``, or that hull's extremes along four diagonals."""
    if len(pts) <= 1:
        return list(range(len(pts)))
    from cagegrasp.quality.grasp import default_tangent

    t1 = default_tangent(normal)
    t2 = np.cross(normal, t1)
    centred = pts - pts.mean(axis=0)
    uv = np.column_stack([centred @ t1, centred @ t2])
    cov = uv.T @ uv
    _, vecs = np.linalg.eigh(cov)
    uv = uv @ vecs  # principal axes: a rectangle's sides
    span = float(np.ptp(uv, axis=0).max())
    if span <= 0:
        return [0]
    hull: list[int]
    try:
        from scipy.spatial import ConvexHull, QhullError

        try:
            hull = [int(i) for i in ConvexHull(uv).vertices]
        except QhullError:  # collinear: the two ends
            axis = int(np.argmax(np.ptp(uv, axis=0)))
            hull = [int(np.argmin(uv[:, axis])), int(np.argmax(uv[:, axis]))]
    except ImportError:  # pragma: no cover - scipy is a core dependency
        hull = list(range(len(pts)))
    if len(hull) <= PATCH_POINTS:
        return sorted(set(hull))
    return sorted(hull[k] for k in diagonal_extremes(uv[hull]))


class HandPlacer:
    """The FCL scene of one object and one URDF hand, and the closing of the hand.

    Parameters
    ----------
    obj : ObjectModel
        3D.
    hand : UrdfHandModel
    table : Table, optional
    safety_margin : float, optional
        The safety margin (``plan --clearance``), m; 0 (the default): none (module docstring,
        step 6).
    margin_rejects : bool, optional
        Whether the margin rejects (``"clearance"``) as well as raising the table (the
        default); ``False``: the approach and the closing as with the margin, no rejection by
        it (the re-closing under uncertainty, :meth:`~cagegrasp.planner.hands.UrdfHand.
        recloser`: the perturbation is the positioning error the margin is there to absorb).
    object_fcl : fcl.CollisionObject, optional
        The object's FCL model (:func:`~cagegrasp.planner.collision.object_bvh` of ``obj``,
        at the identity), shared with another scene of it; ``None`` (the default): built
        here.
    """

    def __init__(
        self,
        obj: ObjectModel,
        hand: UrdfHandModel,
        table: Table | None = None,
        safety_margin: float = 0.0,
        margin_rejects: bool = True,
        object_fcl=None,
    ):
        import fcl

        from cagegrasp.errors import InputError
        from cagegrasp.planner.collision import check_safety_margin

        if obj.dimension != 3:
            raise InputError("URDF hands apply to 3D objects (use --hand three for planar ones)")
        self._fcl = fcl
        self.obj = obj
        self.hand = hand
        self.kin: KinematicHand = kinematic_hand(hand)
        self.table = table
        mesh = obj.mesh
        self.object = object_bvh(obj) if object_fcl is None else object_fcl
        tris = np.asarray(mesh.triangles, dtype=float)
        normals = np.asarray(mesh.face_normals, dtype=float)
        if obj.contact_faces is not None:  # links touch the real surface only
            tris, normals = tris[obj.contact_faces], normals[obj.contact_faces]
        self._tris = tris
        self._inward = -normals
        self._tri_lo = tris.min(axis=1)
        self._tri_hi = tris.max(axis=1)
        self.touch = TOUCH_FRACTION * obj.size
        #: the approach stops this far above the table (m), so that a finger the closing
        #: lifts off it is not taken for one the table stops
        self.table_margin = max(hand.compliance, 10 * self.touch)
        #: the safety margin, m (0: none): the table counts as raised by it
        self.safety_margin = check_safety_margin(safety_margin, "safety margin")
        #: whether the margin rejects (``"clearance"``) or only raises the table
        self.margin_rejects = bool(margin_rejects)
        # bounding spheres of the geometries (their own frames) and of the object's AABB,
        # for cheap lower bounds of the clearance
        self._centre_local = [
            0.5 * (g.samples.min(axis=0) + g.samples.max(axis=0)) for g in self.kin.geometries
        ]
        self._radius = [
            float(np.max(np.linalg.norm(np.vstack([g.samples, g.corners]) - c, axis=1))) + g.radius
            for g, c in zip(self.kin.geometries, self._centre_local, strict=True)
        ]
        self._obj_lo = np.asarray(mesh.vertices).min(axis=0)
        self._obj_hi = np.asarray(mesh.vertices).max(axis=0)
        self._poses: list[np.ndarray] = []
        self._bodies = [
            fcl.CollisionObject(g.fcl_geometry, fcl.Transform()) for g in self.kin.geometries
        ]
        self._reach = self._finger_reach()

    # -- FCL ----------------------------------------------------------------------------------
    def _place(self, pose: np.ndarray, q: np.ndarray, which=None) -> list[np.ndarray]:
        """Move the geometries (all, or the indices ``which``) to ``q`` at palm ``pose``;
        their poses in the COM frame."""
        fcl = self._fcl
        poses = [pose @ m for m in self.kin.placements(q)]
        for k in range(len(poses)) if which is None else which:
            m = poses[k]
            self._bodies[k].setTransform(fcl.Transform(m[:3, :3], m[:3, 3]))
        self._poses = poses
        return poses

    def _hits(self, k: int) -> bool:
        fcl = self._fcl
        return (
            fcl.collide(self._bodies[k], self.object, fcl.CollisionRequest(), fcl.CollisionResult())
            > 0
        )

    def _distance(self, k: int, bound: bool = False, floor: float = 0.0) -> float:
        """FCL distance of geometry ``k`` (placed by the last :meth:`_place`) to the object
        (< 0 when they collide), m.  With ``bound``, a lower bound where that is cheaper and
        still above the touch tolerance (and above ``floor``, m): the distance of the
        geometry's bounding sphere from the object's bounding box (conservative advancement
        only needs a lower bound)."""
        fcl = self._fcl
        if bound:
            m = self._poses[k]
            c = m[:3, :3] @ self._centre_local[k] + m[:3, 3]
            gap = np.maximum(np.maximum(self._obj_lo - c, c - self._obj_hi), 0.0)
            lower = float(np.linalg.norm(gap)) - self._radius[k]
            if lower > max(2 * self.touch, floor):
                return lower
        if self._hits(k):
            return -1.0
        return float(
            fcl.distance(self._bodies[k], self.object, fcl.DistanceRequest(), fcl.DistanceResult())
        )

    def _lowest(self, poses, which) -> float:
        """Lowest height above the table of the geometries ``which``, m."""
        low = math.inf
        for k in which:
            g = self.kin.geometries[k]
            pts = g.corners @ poses[k][:3, :3].T + poses[k][:3, 3]
            assert self.table is not None  # called with a table only
            low = min(low, float(self.table.heights(pts).min()) - g.radius)
        return low

    def _finger_reach(self) -> list[np.ndarray]:
        """Per finger and joint a bound on how fast any point of the links beyond the joint
        moves per unit of the joint, valid in every configuration: for a revolute joint the
        largest distance of those points from the joint's origin along the chain (each link's
        own extent from its joint plus the fixed distances between the joint origins), m per
        rad; 1 for a prismatic joint."""
        kin = self.kin
        poses = kin.placements(kin.q_preshape)
        palm_inv = kin.data.oMf[kin.palm_frame].inverse()
        out = []
        for i, chain in enumerate(kin.hand.chains):
            jids = [kin.joint_ids[j] for j in chain.joints]
            origins = [(palm_inv * kin.data.oMi[j]).translation for j in jids]
            own = [0.0] * len(jids)  # per chain joint: farthest point of the links it carries
            for k, g in enumerate(kin.geometries):
                if g.finger == i:
                    pts = np.vstack([g.samples, g.corners]) @ poses[k][:3, :3].T + poses[k][:3, 3]
                    far = float(np.max(np.linalg.norm(pts - origins[g.carrier], axis=1)))
                    own[g.carrier] = max(own[g.carrier], far + g.radius)
            reach = list(own)
            for c in range(len(jids) - 2, -1, -1):  # the links beyond, through the joints
                step = float(np.linalg.norm(origins[c + 1] - origins[c]))
                reach[c] = max(own[c], step + reach[c + 1])
            out.append(np.where(kin.prismatic[i], 1.0, np.array(reach)))
        return out

    def _clearance(self, poses, k: int) -> float:
        """Geometry ``k``'s distance to the object and to the table, the smaller, m (< 0: it
        penetrates)."""
        d = self._distance(k, bound=True)
        if self.table is not None:
            d = min(d, self._lowest(poses, (k,)) - self.safety_margin)
        return d

    def _moved_by(self, finger: int, active: np.ndarray) -> list[int]:
        """The finger's geometries that the active joints move."""
        if not active.any():
            return []
        first = int(np.argmax(active))
        return [
            k
            for k, g in enumerate(self.kin.geometries)
            if g.finger == finger and g.carrier >= first
        ]

    def approach(self, pose: np.ndarray, planned: bool = False) -> np.ndarray | Closure:
        """The guarded approach along the palm pose's approach axis, by conservative
        advancement: from the pre-grasp pose, the open hand moves by its clearance (less the
        touch tolerance) at a time, so that no link ever penetrates, until it reaches
        ``pose``, touches the object, or comes within :attr:`table_margin` of the table (with
        a safety margin: of the table raised by it; a start within it is ``"clearance"``).

        ``planned=True``: ``pose`` is one the approach reached in the plan, moved by a
        perturbation that maps the table onto itself (the re-closing under uncertainty,
        :meth:`~cagegrasp.planner.hands.UrdfHand.recloser`), and the approach, from
        ``pregrasp`` back from it, goes to it unless the object stops it:

        - the table neither stops nor shortens it: ``pose`` is as high above the table as
          planned, the start is checked (``"below_table"``) and heights change linearly
          along the straight approach, so no link comes lower than at its two ends.
          (Stopping within :attr:`table_margin` of it, as the plan did when it started
          ``pregrasp`` back from the aimed pose, could stop anywhere in the band from half
          that margin to all of it: short of the planned pose.)
        - a link coming within the touch tolerance of the object short of ``pose`` does not
          stop it where the rest of the way, ``r``, cannot enter the object: ``r`` less than
          the hand's clearance there plus its clearance at ``pose`` (every link point moves
          by ``r``, straight, so each point of the way is out of the object by one of the
          two).  That is the touch the plan stopped at, which a start from elsewhere meets a
          step before it.

        So an unperturbed re-closing's approach ends exactly at the planned pose."""
        kin, hand = self.kin, self.hand
        a = pose[:3, :3] @ np.asarray(hand.approach, dtype=float)
        every = range(len(kin.geometries))
        margin = self.table_margin
        safety = self.safety_margin
        back = hand.pregrasp
        for it in range(MAX_ADVANCES):
            p = pose.copy()
            p[:3, 3] -= back * a
            poses = self._place(p, kin.q_preshape)
            d_tab = math.inf if self.table is None else self._lowest(poses, every)
            if it == 0 and d_tab < 0:
                return Closure("below_table")
            if it == 0 and d_tab < safety and self.margin_rejects:
                return Closure("clearance")
            d_tab -= safety
            d_obj = min(self._distance(k, bound=True) for k in every)
            if it == 0 and d_obj < 0:
                return Closure("approach_blocked")
            if planned and back > 0 and d_obj <= 2 * self.touch:
                self._place(pose, kin.q_preshape)
                d_end = min(self._distance(k, bound=True) for k in every)
                if d_end >= 0 and back < d_obj + d_end:
                    return pose.copy()  # the rest of the way comes near, never enters
            if back <= 0 or d_obj <= 2 * self.touch or (not planned and d_tab <= margin):
                return p
            step = d_obj - self.touch
            if not planned:
                step = min(step, d_tab - 0.5 * margin)
            back = max(0.0, back - step)
        return p

    def close(self, pose: np.ndarray) -> np.ndarray:
        """Close every finger at palm ``pose`` by conservative advancement (see the module
        docstring): the configuration at which each finger touches the object or the table
        or reaches its closed end, shape (nq,)."""
        kin = self.kin
        q = kin.q_preshape.copy()
        for i in range(len(kin.hand.chains)):
            qi = kin.finger_q[i]
            active = np.array(kin.closing[i] != 0)
            target = kin.q_closed[qi]
            for _ in range(MAX_ADVANCES):
                active &= np.abs(target - q[qi]) > 1e-12
                moving = self._moved_by(i, active)
                if not active.any() or not moving:
                    break
                poses = self._place(pose, q, moving)
                clear = {k: self._clearance(poses, k) for k in moving}
                touched = [k for k, d in clear.items() if d <= 2 * self.touch]
                if touched:  # stop the joints from the base up to each touching link
                    for k in touched:
                        active[: kin.geometries[k].carrier + 1] = False
                    continue
                rest = np.where(active, target - q[qi], 0.0)
                speed = float(np.sum(np.abs(rest) * self._reach[i]))  # m per unit of lam
                lam = min(1.0, (min(clear.values()) - self.touch) / speed) if speed > 0 else 1.0
                q[qi] += lam * rest
                if lam >= 1.0:
                    q[qi] = np.where(active, target, q[qi])
        return q

    def contacts(self, pose: np.ndarray, q: np.ndarray):
        """The contact patches at ``(pose, q)``: per finger, and last for the palm, a list of
        ``(geometry, points (K, 3), inward normals (K, 3))``, COM frame."""
        kin = self.kin
        poses = self._place(pose, q)
        out: list[list] = [[] for _ in range(len(kin.hand.chains) + 1)]
        reach = self.hand.compliance
        for k, g in enumerate(kin.geometries):
            d = self._distance(k, bound=True)
            if d > reach:
                continue
            pts = g.samples @ poses[k][:3, :3].T + poses[k][:3, 3]
            lo, hi = pts.min(axis=0) - reach, pts.max(axis=0) + reach
            near = np.all((self._tri_hi >= lo) & (self._tri_lo <= hi), axis=1)
            if not near.any():
                continue
            idx = np.flatnonzero(near)
            # only samples within reach of those triangles' box can be within reach of them
            box_lo = self._tri_lo[idx].min(axis=0) - reach
            box_hi = self._tri_hi[idx].max(axis=0) + reach
            close = np.all((pts >= box_lo) & (pts <= box_hi), axis=1)
            if not close.any():
                continue
            pts = pts[close]
            dist, cp, tri = _closest_on_triangles(pts, self._tris[idx])
            within = np.flatnonzero(dist <= reach)
            if within.size == 0:
                continue
            first = within[int(np.argmin(dist[within]))]
            normal = self._inward[idx[tri[first]]]
            keep = _patch_keep(cp[within], normal)
            order = sorted(keep, key=lambda j: (dist[within[j]], j))
            sel = within[order]
            out[g.finger].append((k, cp[sel], self._inward[idx[tri[sel]]]))  # palm: out[-1]
        return out

    def grasp(self, pose: np.ndarray, planned: bool = False) -> HandCandidate | Closure:
        """Approach, close, and collect the contacts at a palm pose (COM frame);
        ``planned``: a pose the plan's approach reached (:meth:`approach`)."""
        reached = self.approach(pose, planned)
        if isinstance(reached, Closure):
            return reached
        q = self.close(reached)
        if self.kin.couplings:
            reached, q = self.couple(reached, q)
        return self.at(reached, q)

    def couple(self, pose: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Honour the URDF's mimic joints (:attr:`KinematicHand.couplings`) in a closing made
        finger by finger: the pose and configuration at which each follower is where its leader
        puts it (``q_f = multiplier q_l + offset``), a robot's coupled fingers.

        Each pair closed on its own by ``t_l`` and ``t_f`` (closing travel, rad or m).  Coupled,
        the pair travels together: for two prismatic jaws closing towards each other the palm
        moves along the leader's axis by ``s = (k t_l - t_f) / (1 + k)`` (``k`` the travel
        ratio) so that both touch, as a parallel gripper centres itself between the touches,
        and the fingers close again from there; other couplings stop where the first of the two
        touches (the other one cannot go on without its leader).  Every follower then takes the
        smaller of the two travels, so that neither link goes further than its own closing found
        free."""
        kin = self.kin
        pre = kin.q_preshape
        for cp in kin.couplings:
            lead, fol = self._travels(cp, q)
            k = cp.multiplier * self._sign(cp.follower) * self._sign(cp.leader)
            if not cp.prismatic:
                continue
            axis_l = self._axis(cp.leader_finger, cp.leader, q)
            axis_f = self._axis(cp.follower_finger, cp.follower, q)
            if axis_l is None or axis_f is None or float(axis_l @ axis_f) > -0.99:
                continue  # not two jaws closing towards each other: no centring
            shift = (k * lead - fol) / (1.0 + k)
            pose = pose.copy()
            pose[:3, 3] += pose[:3, :3] @ (shift * axis_l)
        if any(cp.prismatic for cp in kin.couplings):
            q = self.close(pose)  # again from the centred palm
        q = q.copy()
        for cp in kin.couplings:
            lead, fol = self._travels(cp, q)
            k = cp.multiplier * self._sign(cp.follower) * self._sign(cp.leader)
            t = min(lead, fol / k)
            q[cp.leader_q] = pre[cp.leader_q] + self._sign(cp.leader) * t
            q[cp.follower_q] = cp.multiplier * q[cp.leader_q] + cp.offset
        return pose, q

    def _sign(self, joint: str) -> float:
        """A finger joint's closing direction, +-1."""
        for c in self.kin.hand.chains:
            if joint in c.joints:
                return float(c.closing[c.joints.index(joint)])
        raise KeyError(joint)  # pragma: no cover - couplings are between finger joints

    def _travels(self, cp, q: np.ndarray) -> tuple[float, float]:
        """How far leader and follower closed from the pre-shape (>= 0)."""
        pre = self.kin.q_preshape
        lead = self._sign(cp.leader) * (q[cp.leader_q] - pre[cp.leader_q])
        fol = self._sign(cp.follower) * (q[cp.follower_q] - pre[cp.follower_q])
        return max(0.0, float(lead)), max(0.0, float(fol))

    def _axis(self, finger: int, joint: str, q: np.ndarray) -> np.ndarray | None:
        """The palm-frame direction a prismatic joint's link moves as it closes (unit)."""
        kin = self.kin
        chain = kin.hand.chains[finger]
        col = chain.joints.index(joint)
        for k, g in enumerate(kin.geometries):
            if g.finger == finger and g.carrier >= col:
                kin.placements(q)
                v = kin.contact_jacobian(q, k, np.zeros(3))[:, col]
                n = float(np.linalg.norm(v))
                return v / n if n > 1e-12 else None
        return None

    def at(self, pose: np.ndarray, q: np.ndarray) -> HandCandidate | Closure:
        """The grasp of the hand at palm ``pose`` (4x4, COM frame) and configuration ``q``
        (shape (nq,), in the order of ``KinematicHand.joint_names``): its contacts, their
        Jacobians and the checks of step 5, without moving the hand.

        Raises
        ------
        InputError
            ``q`` of the wrong shape or outside the joint limits.
        """
        from cagegrasp.errors import InputError

        kin, hand = self.kin, self.hand
        q = np.asarray(q, dtype=float)
        if q.shape != (kin.model.nq,) or not np.all(np.isfinite(q)):
            raise InputError(f"configuration: expected {kin.model.nq} finite joint values")
        if np.any(q < kin.lower - 1e-9) or np.any(q > kin.upper + 1e-9):
            raise InputError("configuration: outside the URDF's joint limits")
        poses = self._place(pose, q)
        every = range(len(kin.geometries))
        if self.table is not None and self._lowest(poses, every) < 0:
            return Closure("below_table")
        if any(self._hits(k) for k in every):
            return Closure("hand_penetrates_object")
        patches = self.contacts(pose, q)
        fingers = len(kin.hand.chains)
        touching = [i for i in range(fingers) if patches[i]]
        if patches[fingers]:
            touching.append(-1)  # the palm: a rigid contact body without joints
        if not touching or touching == [-1]:
            return Closure("misses_object")
        if len(touching) < 2:
            return Closure("one_body_touches")
        # links of different fingers
        fcl = self._fcl
        for a in every:
            for b in every:
                ga, gb = kin.geometries[a], kin.geometries[b]
                if a < b and ga.finger >= 0 and gb.finger >= 0 and ga.finger != gb.finger:
                    res = fcl.CollisionResult()
                    if (
                        fcl.collide(self._bodies[a], self._bodies[b], fcl.CollisionRequest(), res)
                        > 0
                    ):
                        return Closure("fingers_collide")
        if self.safety_margin > 0 and self.margin_rejects:
            pad_links = {kin.geometries[k].link for i in touching for k, _, _ in patches[i]}
            others = [k for k in every if kin.geometries[k].link not in pad_links]
            if self._within_margin(pose, q, others):
                return Closure("clearance")
            self._place(pose, q)  # the bodies at the grasp again, as before the check
        rot = pose[:3, :3]
        inv = np.linalg.inv(pose)
        kin.placements(q)  # the kinematic data at q, for the Jacobians
        positions, normals, joints, pads, pad_normals = [], [], [], [], []
        links, geoms, jacs = [], [], []
        for i in touching:
            pts = np.vstack([p for _, p, _ in patches[i]])
            nor = np.vstack([n for _, _, n in patches[i]])
            gk = [k for k, p, _ in patches[i] for _ in p]
            if i < 0:  # the palm does not move: no joints, its contacts fixed (eq. 2, L = 0)
                jac = np.zeros((len(pts), 3, 0))
            else:
                rows = []
                for k, p in zip(gk, pts, strict=True):
                    p_palm = inv[:3, :3] @ p + inv[:3, 3]
                    rows.append(rot @ kin.contact_jacobian(q, k, p_palm))
                jac = np.array(rows)
            positions.append(pts[0])
            normals.append(nor[0])
            joints.append(closing_direction(jac[0], None if i < 0 else kin.closing[i], nor[0]))
            pads.append(pts)
            pad_normals.append(nor)
            links.append(tuple(kin.geometries[k].link for k in gk))
            geoms.append(tuple(gk))
            jacs.append(jac)
        pre = pose.copy()
        pre[:3, 3] -= hand.pregrasp * (rot @ np.asarray(hand.approach, dtype=float))
        return HandCandidate(
            positions=np.array(positions),
            normals=np.array(normals),
            joints=np.array(joints),
            pads=tuple(pads),
            pad_normals=tuple(pad_normals),
            pose=pose,
            configuration=q,
            preshape=kin.q_preshape.copy(),
            pregrasp_pose=pre,
            finger_ids=tuple(touching),
            contact_links=tuple(links),
            contact_geometries=tuple(geoms),
            jacobians=tuple(jacs),
        )

    def _within_margin(self, pose: np.ndarray, q: np.ndarray, others: list[int]) -> bool:
        """Whether the hand at palm ``pose`` and configuration ``q`` comes within the safety
        margin (module docstring, step 6): any link of the table at the grasp or at the
        pre-grasp, or any of the geometries ``others`` (not of a contact link) of the object
        at the grasp, or in the pre-shape at the pre-grasp and along the approach to
        ``pose``."""
        kin, hand = self.kin, self.hand
        m = self.safety_margin
        every = range(len(kin.geometries))
        a = pose[:3, :3] @ np.asarray(hand.approach, dtype=float)
        pre = pose.copy()
        pre[:3, 3] -= hand.pregrasp * a
        if self.table is not None:
            for p, qq in ((pose, q), (pre, kin.q_preshape)):
                if self._lowest(self._place(p, qq), every) < m:
                    return True
        if not others:
            return False
        self._place(pose, q, others)
        if min(self._distance(k, True, m) for k in others) < m:
            return True
        # the approach in the pre-shape, from the pre-grasp to the grasp
        step_min = APPROACH_STEP_FRACTION * m
        back = hand.pregrasp
        while True:
            p = pose.copy()
            p[:3, 3] -= back * a
            self._place(p, kin.q_preshape, others)
            d = min(self._distance(k, True, m) for k in others)
            if d < m:
                return True
            if back <= 0:
                return False
            back = max(0.0, back - max(d - m, step_min))

    def bodies(self, cand: HandCandidate, clearance: float = 0.0) -> list:
        """The hand's FCL bodies (every link) at the grasp, COM frame (new objects); the
        primitives shrunk by ``clearance`` (m), meshes as they are."""
        fcl = self._fcl
        assert cand.pose is not None and cand.configuration is not None  # a closed grasp
        poses = [cand.pose @ m for m in self.kin.placements(cand.configuration)]
        out = []
        for g, m in zip(self.kin.geometries, poses, strict=True):
            geom = g.fcl_geometry
            if clearance > 0:
                if g.shape == "box":
                    geom = fcl.Box(*np.maximum(g.size - 2 * clearance, 1e-9))
                elif g.shape == "sphere":
                    geom = fcl.Sphere(max(g.size[0] - clearance, 1e-9))
                elif g.shape in ("cylinder", "capsule"):
                    kind = fcl.Cylinder if g.shape == "cylinder" else fcl.Capsule
                    geom = kind(
                        max(g.size[0] - clearance, 1e-9), max(g.size[1] - 2 * clearance, 1e-9)
                    )
            out.append(fcl.CollisionObject(geom, fcl.Transform(m[:3, :3], m[:3, 3])))
        return out

    def reach(self, cand: HandCandidate) -> float:
        """Largest distance of the hand's link points at the grasp from the COM, m."""
        assert cand.pose is not None and cand.configuration is not None  # a closed grasp
        poses = [cand.pose @ m for m in self.kin.placements(cand.configuration)]
        far = 0.0
        for g, m in zip(self.kin.geometries, poses, strict=True):
            pts = np.vstack([g.samples, g.corners]) @ m[:3, :3].T + m[:3, 3]
            far = max(far, float(np.max(np.linalg.norm(pts, axis=1))) + g.radius)
        return far


def palm_poses(
    obj: ObjectModel, hand: UrdfHandModel, rng: np.random.Generator, rolls: int
) -> Iterator[np.ndarray]:
    """Endless palm poses (4x4, COM frame): ``rolls`` palm rolls per sampled surface point,
    evenly spread from a random first angle, the centre aimed ``min(depth, chord / 2)`` in;
    all randomness from ``rng`` (:func:`~cagegrasp.planner.sampler.surface_draws`,
    :data:`~cagegrasp.planner.sampler.SURFACE_BATCH` points at a time)."""
    for p, n, offset in surface_draws(obj, rng):
        hit = exit_point(obj, p, n)
        chord = float(np.linalg.norm(hit[0] - p)) if hit is not None else 0.0
        depth = min(hand.depth, 0.5 * chord)
        for k in range(rolls):
            yield palm_pose(hand, p, n, offset + 2 * math.pi * k / rolls, depth)


def hand_stream(
    obj: ObjectModel,
    hand: UrdfHandModel,
    rng: np.random.Generator,
    rolls: int,
    table: Table | None = None,
    placer: HandPlacer | None = None,
    jobs: int = 1,
    deadline: float | None = None,
    safety_margin: float = 0.0,
) -> Iterator[HandCandidate | Closure]:
    """Endless grasps of a URDF hand (or the reason a drawn palm pose gives none), one per
    pose of :func:`palm_poses`, in that order.  With ``jobs > 1`` the poses are closed in
    worker processes, in rounds growing to :data:`ROUND_PER_JOB` per worker (the parent draws
    them, so the stream is the same whatever ``jobs``).  With ``jobs > 1`` and a ``deadline``
    (``time.perf_counter()`` seconds) the stream ends before a round that would start past it.
    ``safety_margin``: of the placer made here (m, :class:`HandPlacer`); a given ``placer``
    has its own."""
    placer = placer or HandPlacer(obj, hand, table, safety_margin)
    poses = palm_poses(obj, hand, rng, rolls)
    if jobs <= 1 or not _can_fork():
        for pose in poses:
            yield _close(placer, pose)
        return
    from cagegrasp.planner.workers import map_in_processes

    global _WORKER_PLACER
    per_job = FIRST_ROUND_PER_JOB
    while deadline is None or time.perf_counter() <= deadline:
        batch = [next(poses) for _ in range(per_job * jobs)]
        _WORKER_PLACER = placer  # inherited by the forked workers
        try:
            out = map_in_processes(_close_in_worker, batch, jobs, chunksize=max(1, per_job // 4))
        finally:
            _WORKER_PLACER = None
        yield from out
        per_job = min(2 * per_job, ROUND_PER_JOB)


#: Poses each worker closes per round of a parallel :func:`hand_stream` at most (a round forks
#: the workers anew; 64 poses take about 0.3 s, far more than the fork).
ROUND_PER_JOB = 64

#: Poses per worker in the first round; each round doubles it up to :data:`ROUND_PER_JOB`, so a
#: plan that needs a few grasps does not close a hundred poses first (the poses closed are
#: the same whatever the rounds: the parent draws them in order).
FIRST_ROUND_PER_JOB = 8

_WORKER_PLACER: HandPlacer | None = None


def _can_fork() -> bool:
    import multiprocessing as mp

    return "fork" in mp.get_all_start_methods()


def _close(placer: HandPlacer, pose: np.ndarray) -> HandCandidate | Closure:
    """The grasp at one palm pose, or the failure of its closing (one pose's bug must not end
    the plan)."""
    try:
        return placer.grasp(pose)
    except Exception as exc:
        return Closure.failure(exc)


def _close_in_worker(pose: np.ndarray):
    """Worker: the grasp at one palm pose (the placer comes with the fork)."""
    assert _WORKER_PLACER is not None  # set before the fork
    return _close(_WORKER_PLACER, pose)
