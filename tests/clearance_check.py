"""An independent check of a grasps document's safety margin (``plan --clearance``): the hand's
parts rebuilt here from the document (the gripper's boxes from its dimensions and the README's
gripper frame, free fingertips from their contacts, URDF links with pinocchio's forward
kinematics straight from the URDF, meshes included), and their FCL distances to a slab below
the table and to the object's mesh.  Nothing of the planner's collision code is used: the
planner grows its bodies and compares corner heights, this measures distances.

:func:`gaps` gives, per kept grasp, the smallest distance of any hand part to the table (at
the grasp and at the pre-grasp; the gripper also open at the grasp) and of any part other than
the contact surfaces to the object (the gripper's palm; a free fingertip's body behind its tip;
a URDF hand's links without a contact), m.
"""

from __future__ import annotations

import os
import warnings

import fcl
import numpy as np

from cagegrasp.objects.transforms import rotation_onto
from cagegrasp.planner.document import GraspsDocument

#: Thickness of the slab standing for the table below its plane, m.
SLAB = 1.0


def _distance(a, b) -> float:
    """FCL distance (<= 0 when the two touch or overlap)."""
    if fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0:
        return -1.0
    return float(fcl.distance(a, b, fcl.DistanceRequest(), fcl.DistanceResult()))


def _slab(table):
    rot = rotation_onto(np.array([0.0, 0.0, 1.0]), np.asarray(table.normal, dtype=float))
    centre = (table.height - 0.5 * SLAB) * np.asarray(table.normal, dtype=float)
    return fcl.CollisionObject(fcl.Box(20.0, 20.0, SLAB), fcl.Transform(rot, centre))


def _mesh_bvh(vertices, faces, transform=None):
    v = np.asarray(vertices, dtype=float)
    if transform is not None:
        v = v @ transform[:3, :3].T + transform[:3, 3]
    bvh = fcl.BVHModel()
    bvh.beginModel(len(v), len(faces))
    bvh.addSubModel(v, np.asarray(faces, dtype=int))
    bvh.endModel()
    return fcl.CollisionObject(bvh, fcl.Transform())


def _box(pose, lo, hi):
    """An FCL box spanning ``lo``-``hi`` (gripper frame) at ``pose`` (4x4, COM frame)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    centre = pose[:3, :3] @ (0.5 * (lo + hi)) + pose[:3, 3]
    return fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform(pose[:3, :3], centre))


def gripper_parts(h: dict, pose: np.ndarray, width: float) -> dict:
    """The gripper's parts at opening ``width``: ``{name: FCL box}`` from the hand's
    dimensions (README "Gripper frame": TCP midway between the pad centres, ``z`` the
    approach, ``y`` the closing axis, fingertips at ``z = pad_length / 2``)."""
    tip = 0.5 * h["pad_length"]
    base = tip - h["finger_length"]
    inner = 0.5 * width + h["pad_thickness"]
    fw, pw = 0.5 * h["finger_width"], 0.5 * h["pad_width"]
    t = h["finger_thickness"]
    out = {
        "palm": _box(
            pose,
            [-0.5 * h["palm_width"], -0.5 * h["palm_length"], base - h["palm_depth"]],
            [0.5 * h["palm_width"], 0.5 * h["palm_length"], base],
        ),
        "finger0": _box(pose, [-fw, -inner - t, base], [fw, -inner, tip]),
        "finger1": _box(pose, [-fw, inner, base], [fw, inner + t, tip]),
        "pad0": _box(pose, [-pw, -inner, -tip], [pw, -0.5 * width, tip]),
        "pad1": _box(pose, [-pw, 0.5 * width, -tip], [pw, inner, tip]),
    }
    return out


class UrdfLinks:
    """A URDF hand's collision geometry rebuilt with pinocchio from the URDF (meshes with
    trimesh), placed at a configuration and a palm pose."""

    def __init__(self, hand_doc: dict):
        import pinocchio as pin

        from cagegrasp.objects.urdf_hand import urdf_hand_from_dict
        from cagegrasp.objects.urdf_kinematics import kinematic_hand

        self.pin = pin
        urdf = hand_doc["urdf"]
        if urdf.startswith("example-robot-data:"):
            urdf = kinematic_hand(urdf_hand_from_dict(hand_doc)).hand.urdf_path
        self.model = pin.buildModelFromUrdf(urdf)
        dirs, d = [], os.path.dirname(urdf)
        for _ in range(5):  # package:// paths resolve against the URDF's ancestors
            dirs.append(d)
            d = os.path.dirname(d)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.geom = pin.buildGeomFromUrdf(self.model, urdf, pin.GeometryType.COLLISION, dirs)
        self.palm = self.model.getFrameId(hand_doc["palm"])
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)
        self._meshes: dict = {}

    def _mesh(self, path, scale):
        import trimesh

        key = (path, tuple(np.asarray(scale).tolist()))
        if key not in self._meshes:
            m = trimesh.load(path, force="mesh")
            self._meshes[key] = (np.asarray(m.vertices) * np.asarray(scale), np.asarray(m.faces))
        return self._meshes[key]

    def links(self, names, values, pose_com) -> dict:
        """``{link: [FCL object, ...]}`` at joint values ``values`` and palm ``pose_com``; the
        links of the palm's subtree only (an arm's links are no part of the hand)."""
        pin = self.pin
        q = pin.neutral(self.model)
        for n, v in zip(names, values, strict=True):
            q[self.model.joints[self.model.getJointId(n)].idx_q] = v
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
        to_obj = np.asarray(pose_com) @ self.data.oMf[self.palm].inverse().homogeneous
        out: dict = {}
        for k, go in enumerate(self.geom.geometryObjects):
            f = go.parentFrame
            while f != self.palm and self.model.frames[f].parentFrame != f and f != 0:
                f = self.model.frames[f].parentFrame
            if f != self.palm:
                continue  # not in the palm's subtree (an arm)
            m = to_obj @ self.gdata.oMg[k].homogeneous
            g = go.geometry
            kind = type(g).__name__
            if kind == "Box":
                obj = fcl.CollisionObject(
                    fcl.Box(*(2 * np.asarray(g.halfSide))), fcl.Transform(m[:3, :3], m[:3, 3])
                )
            elif kind == "Sphere":
                obj = fcl.CollisionObject(fcl.Sphere(g.radius), fcl.Transform(m[:3, :3], m[:3, 3]))
            elif kind == "Cylinder":
                obj = fcl.CollisionObject(
                    fcl.Cylinder(g.radius, 2 * g.halfLength), fcl.Transform(m[:3, :3], m[:3, 3])
                )
            elif kind == "Capsule":
                obj = fcl.CollisionObject(
                    fcl.Capsule(g.radius, 2 * g.halfLength), fcl.Transform(m[:3, :3], m[:3, 3])
                )
            else:  # a mesh
                v, f = self._mesh(go.meshPath, go.meshScale)
                obj = _mesh_bvh(v, f, m)
            out.setdefault(self.model.frames[go.parentFrame].name, []).append(obj)
        return out


def gaps(doc: dict) -> list[dict]:
    """Per kept grasp ``{"rank", "table_m", "object_m"}``: the smallest FCL distance of any
    hand part to the table (``None`` without one) at the grasp and at the pre-grasp, and of
    the parts other than the contact surfaces to the object (``None`` when there are none)."""
    gd = GraspsDocument(doc)
    table = gd.scene.table
    slab = None if table is None else _slab(table)
    obj = gd.object
    target = _mesh_bvh(obj.mesh.vertices, obj.mesh.faces)
    h = doc["hand"]
    kind = h.get("kind")
    urdf = UrdfLinks(h) if kind == "urdf" else None
    out = []
    for g in doc["grasps"]:
        at_table: list = []  # every part, every pose
        at_object: list = []  # the parts other than the contact surfaces
        if kind == "gripper":
            pose = np.asarray(g["pose_com_m"], dtype=float)
            pre = pose.copy()
            pre[:3, 3] -= g["pregrasp"]["distance_m"] * pose[:3, 2]
            for p, w in ((pose, g["width_m"]), (pose, h["stroke"]), (pre, h["stroke"])):
                parts = gripper_parts(h, p, w)
                at_table += parts.values()
                at_object.append(parts["palm"])
        elif kind == "urdf":
            pose = np.asarray(g["pose_com_m"], dtype=float)
            pre = pose.copy()
            pre[:3, 3] -= g["pregrasp"]["distance_m"] * (pose[:3, :3] @ np.asarray(h["approach"]))
            contact_links = {link for f in g["fingers"] for link in f["links"]}
            names = g["joint_names"]
            for p, values in ((pose, g["joint_values"]), (pre, g["pregrasp"]["joint_values"])):
                for link, bodies in urdf.links(names, values, p).items():
                    at_table += bodies
                    if link not in contact_links:
                        at_object += bodies
        else:  # free fingertips: a tip sphere on each contact, the body behind it
            r, rb, length = h["tip_radius"], h["body_radius"], h["body_length"]
            for f in g["spec"]["fingers"]:  # one contact each: the fingertip's
                (c,) = f["contacts"]
                p = np.asarray(c["position"], dtype=float)
                n = np.asarray(c["normal"], dtype=float)
                m = np.asarray(f["joint"], dtype=float)
                if len(p) == 2:
                    p, n, m = (np.append(x, 0.0) for x in (p, n, m))
                centre = p - r * n
                at_table.append(fcl.CollisionObject(fcl.Sphere(r), fcl.Transform(centre)))
                if rb > 0 and length > 0:
                    mid = centre - 0.5 * length * m
                    rot = rotation_onto(np.array([0.0, 0.0, 1.0]), m)
                    at_table.append(
                        fcl.CollisionObject(fcl.Capsule(rb, length), fcl.Transform(rot, mid))
                    )
                    if length > r:
                        back = centre - 0.5 * (length + r) * m
                        at_object.append(
                            fcl.CollisionObject(
                                fcl.Capsule(rb, length - r), fcl.Transform(rot, back)
                            )
                        )
        out.append(
            {
                "rank": g["rank"],
                "table_m": None if slab is None else min(_distance(b, slab) for b in at_table),
                "object_m": min((_distance(b, target) for b in at_object), default=None),
            }
        )
    return out
