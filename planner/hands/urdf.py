"""URDF hands (:class:`~cagegrasp.objects.urdf_hand.UrdfHandModel`, ``kind: "urdf"``): a
kinematic hand from its URDF (pinocchio), its fingers' joints and links.

Placements: :func:`~cagegrasp.planner.hands.urdf_closing.hand_stream` (palm poses over the
surface, the approach and the closing of the fingers onto the object by conservative
advancement, the contact patches on the links).  The collision checks (and the safety margin)
are made while a grasp is closed (:class:`~cagegrasp.planner.hands.urdf_closing.HandPlacer`),
so :meth:`UrdfHand.check` passes every grasp it is given.  The document's executable fields
are the palm pose, the joint configuration and the pre-grasp (the pre-shape at the backed-off
palm pose).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import ClassVar

import numpy as np

from cagegrasp.checks import short_repr
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.collision import FclScene
from cagegrasp.planner.hands.base import (
    DocumentContacts,
    HandKind,
    Recloser,
    StreamOptions,
)
from cagegrasp.planner.hands.urdf_closing import (
    HAND_REJECT_REASONS,
    HandCandidate,
    HandPlacer,
    closing_direction,
    hand_stream,
)
from cagegrasp.planner.sampler import Candidate, Closure
from cagegrasp.planner.scene import Table
from cagegrasp.quality import Contact, Finger
from cagegrasp.validate import fail, matrix, required, vector

__all__ = ["UrdfHand"]


def _closed(cand: Candidate) -> HandCandidate:
    """A URDF hand's candidate (every one is a closed :class:`HandCandidate`)."""
    assert isinstance(cand, HandCandidate)
    return cand


class UrdfHand(HandKind):
    """A URDF hand (see the module docstring)."""

    kind = "urdf"
    reasons = HAND_REJECT_REASONS
    options = frozenset({"uncertainty"})
    has_rolls = True
    closes_in_workers = True
    table_column = "touching"
    executable_keys = frozenset(
        {"pose", "pose_com_m", "approach", "joint_names", "joint_values", "pregrasp"}
    )
    #: under uncertainty: no link touches the moved object, or only one body (a finger or
    #: the palm) does, the others closing on nothing: it misses; a start in the object (the
    #: pre-shape at the pre-grasp), a link in it or below the table, fingers colliding: the
    #: plan's checks, made while closing, reject it.  No ``"clearance"``: the re-closing's
    #: placer never rejects by the margin (``margin_rejects=False``, :meth:`recloser`), so
    #: that reason would be a bug, counted as ``"failed"``
    closure_outcomes: ClassVar[dict[str, str]] = {
        "misses_object": "misses",
        "one_body_touches": "misses",
        "approach_blocked": "rejected",
        "hand_penetrates_object": "rejected",
        "fingers_collide": "rejected",
        "below_table": "rejected",
    }

    @property
    def kin(self):
        """The kinematic hand (pinocchio, the ``robots`` extra; built once per hand model)."""
        from cagegrasp.objects.urdf_kinematics import kinematic_hand

        return kinematic_hand(self.hand)

    def placements(self, obj, rng, options: StreamOptions) -> Iterator[HandCandidate | Closure]:
        o = options
        return hand_stream(
            obj,
            self.hand,
            rng,
            o.rolls,
            o.table,
            jobs=o.jobs,
            deadline=o.deadline,
            safety_margin=o.safety_margin,
        )

    def placement(self, cand: Candidate) -> np.ndarray | None:
        return _closed(cand).pose

    def check(self, scene: FclScene, cand: Candidate) -> str | None:
        return None  # checked while the grasp was closed (HandPlacer)

    def fingers(self, cand: Candidate) -> list[Finger]:
        """Each touching finger with its joints: each contact's closing Jacobian (pinocchio, at
        the contact on its link) and a force limit per joint (eq. 2-3); the palm, if it
        touches, a body whose contacts cannot move (no joint forces)."""
        hc = _closed(cand)
        kin = self.kin
        fingers = []
        for k, i in enumerate(hc.finger_ids):
            contacts = [
                Contact(p, n)
                for p, n in zip(hc.finger_contacts(k), hc.finger_normals(k), strict=True)
            ]
            if i < 0:  # the palm: contacts that cannot move, no joint forces
                fingers.append(Finger(contacts, hc.jacobians[k], np.zeros(0), name="palm"))
                continue
            name = self.hand.chains[i].name
            fingers.append(
                Finger(contacts, hc.jacobians[k], kin.tau_max[i], name=name, tau_min=kin.tau_min[i])
            )
        return fingers

    def recloser(
        self,
        obj: ObjectModel,
        table: Table | None,
        normals: str = "facet",
        safety_margin: float = 0.0,
        approach_push_m: float = 0.0,
        scene: FclScene | None = None,
    ) -> Recloser:
        """The hand, in its pre-shape at the pre-grasp (``pregrasp`` back from the given palm
        frame along the approach), approaches the object where it now lies by the guarded
        move towards that frame and closes its fingers onto it
        (:meth:`~cagegrasp.planner.hands.urdf_closing.HandPlacer.grasp` with ``planned=True``,
        the checks made while closing).  The given frame is the planned palm pose (the one the
        plan's approach reached) moved by the perturbation: the approach goes to it unless a
        link touches the moved object first, and the table, whose relation to the palm the
        perturbation keeps, does not stop it
        (:meth:`~cagegrasp.planner.hands.urdf_closing.HandPlacer.approach`).  The
        ``safety_margin`` (m) raises the table for the fingers' closing as in the plan and
        rejects nothing (``margin_rejects=False``: the perturbation is the positioning error
        it is there to absorb).  So at the planned pose itself (no perturbation) the
        re-closing is the planned grasp: the same palm pose, joint values and contacts, to
        the last bit, except for mimic jaws that centre the palm between their touches (the
        Panda's), which centre it again from the planned pose, to their centring's tolerance
        (a micrometre on the box, tens of micrometres on the sphere).  One
        :class:`~cagegrasp.planner.hands.urdf_closing.HandPlacer` serves every call.  The
        approach stops where a link touches, so it pushes nothing (the push is 0;
        ``approach_push_m`` is the gripper's); the contacts' normals are the faces'
        (``normals`` is the gripper's).  The placer shares ``scene``'s FCL model of the
        object, if given (the same BVH, never moved)."""
        shared = None if scene is None else scene.object
        placer = HandPlacer(
            obj, self.hand, table, safety_margin, margin_rejects=False, object_fcl=shared
        )

        def reclose(pose: np.ndarray, friction: float) -> tuple[Candidate | Closure, float]:
            return placer.grasp(pose, planned=True), 0.0

        return reclose

    # -- bodies ----------------------------------------------------------------------------
    def _placer(self, scene: FclScene) -> HandPlacer:
        return scene.cached("urdf placer", lambda: HandPlacer(scene.obj, self.hand, scene.table))

    def bodies(self, scene: FclScene, cand: Candidate) -> list:
        """Every link at the grasp; the primitives shrunk by the scene's clearance, meshes as
        they are."""
        return self._placer(scene).bodies(_closed(cand), scene.clearance)

    def reach(self, scene: FclScene, cand: Candidate) -> float:
        return self._placer(scene).reach(_closed(cand))

    def thinnest(self, scene: FclScene) -> float:
        return self.kin.thinnest

    def meshes(self, cand: Candidate) -> list:
        """Each link's geometry at the grasp's joint configuration (placed by pinocchio's
        forward kinematics)."""
        import trimesh

        hc = _closed(cand)
        assert hc.pose is not None and hc.configuration is not None  # a closed grasp
        out = []
        for g, m in zip(self.kin.geometries, self.kin.placements(hc.configuration), strict=True):
            if g.shape == "box":
                part = trimesh.creation.box(g.size)
            elif g.shape == "sphere":
                part = trimesh.creation.icosphere(2, float(g.size[0]))
            elif g.shape == "cylinder":
                part = trimesh.creation.cylinder(float(g.size[0]), float(g.size[1]))
            elif g.shape == "capsule":
                part = trimesh.creation.capsule(height=float(g.size[1]), radius=float(g.size[0]))
            else:
                part = trimesh.Trimesh(g.vertices, g.faces, process=False)
            part.apply_transform(hc.pose @ m)
            out.append(part)
        return out

    # -- the document ----------------------------------------------------------------------
    def hand_out(self) -> dict:
        """The hand's JSON form with the SHA-256 of the URDF it was planned with."""
        out = self.hand.to_dict()
        out["urdf_sha256"] = self.kin.urdf_sha256
        return out

    def executable(self, to_file, cand: Candidate) -> dict:
        """The palm pose, the joint configuration and the pre-grasp (the pre-shape at the
        backed-off palm pose)."""
        hc = _closed(cand)
        assert hc.pose is not None and hc.configuration is not None  # a closed grasp
        assert hc.pregrasp_pose is not None and hc.preshape is not None
        rot, origin = hc.pose[:3, :3], hc.pose[:3, 3]
        approach = rot @ np.asarray(self.hand.approach, dtype=float)
        pre = hc.pregrasp_pose
        return {
            "pose": to_file(rot, origin),
            "pose_com_m": hc.pose.tolist(),
            "approach": approach.tolist(),
            "joint_names": list(self.kin.joint_names),
            "joint_values": hc.configuration.tolist(),
            "pregrasp": {
                **to_file(pre[:3, :3], pre[:3, 3]),
                "distance_m": self.hand.pregrasp,
                "joint_values": hc.preshape.tolist(),
            },
        }

    def read_candidate(self, g: dict, where: str, contacts: DocumentContacts) -> Candidate:
        """The palm pose, the joint configuration (the hand's joints, within the URDF's
        limits) and pre-shape, each touching finger by its spec name (a finger of the hand or
        ``"palm"``) and the link of each of its contacts (``fingers[k].links``).  A finger's
        joint direction is the motion of its first contact as it closes (its closing joints at
        unit rate, through the spec's Jacobian; the palm's: its normal), as when planned."""
        kin = self.kin
        pose = matrix(required(g, "pose_com_m", where), 4, f"{where}.pose_com_m")
        names = required(g, "joint_names", where)
        if names != list(kin.joint_names):
            fail(f"{where}.joint_names", f"expected the hand's joints {list(kin.joint_names)}")
        n = len(names)
        q = vector(required(g, "joint_values", where), n, f"{where}.joint_values")
        pre = required(g, "pregrasp", where)
        if not isinstance(pre, dict):
            fail(f"{where}.pregrasp", "expected an object")
        q0 = vector(required(pre, "joint_values", f"{where}.pregrasp"), n, f"{where}.pregrasp")
        if np.any(q < kin.lower - 1e-9) or np.any(q > kin.upper + 1e-9):
            fail(f"{where}.joint_values", "outside the URDF's joint limits")
        chains = [c.name for c in self.hand.chains]
        ids, links, joints = [], [], []
        for k, finger in enumerate(contacts.fingers):
            name = finger.name
            if name != "palm" and name not in chains:
                fail(
                    f"{where}.spec.fingers[{k}].name",
                    f"expected a finger name of the hand or 'palm', got {short_repr(name)}",
                )
            i = -1 if name == "palm" else chains.index(name)
            width = 0 if i < 0 else len(self.hand.chains[i].joints)
            if finger.num_joints != width:
                fail(
                    f"{where}.spec.fingers[{k}].jacobians",
                    f"expected {width} columns, the joints of {name!r}",
                )
            fw = f"{where}.fingers[{k}]"
            have = required(contacts.entries[k], "links", fw)
            count = len(contacts.points[k])
            if not (
                isinstance(have, list)
                and len(have) == count
                and all(isinstance(x, str) and x for x in have)
            ):
                fail(f"{fw}.links", f"expected {count} link names, one per contact of the spec")
            ids.append(i)
            links.append(tuple(have))
            closing = None if i < 0 else kin.closing[i]
            normal = contacts.point_normals[k][0]
            joints.append(closing_direction(finger.jacobians[0], closing, normal))
        a = pose[:3, :3] @ np.asarray(self.hand.approach, dtype=float)
        pre_pose = pose.copy()
        pre_pose[:3, 3] -= self.hand.pregrasp * a
        return HandCandidate(
            contacts.tips,
            contacts.tip_normals,
            np.array(joints),
            contacts.points,
            contacts.point_normals,
            pose,
            configuration=q,
            preshape=q0,
            pregrasp_pose=pre_pose,
            finger_ids=tuple(ids),
            contact_links=tuple(links),
        )

    def finger_out(self, cand: Candidate, k: int, finger: Finger) -> dict:
        """The link each of the finger's contacts is on (its name, joints, force limits and
        Jacobians are the spec's)."""
        return {"links": list(_closed(cand).contact_links[k])}

    def table_cell(self, cand: Candidate) -> str:
        """The touching fingers (``+P``: and the palm)."""
        ids = _closed(cand).finger_ids
        return f"{sum(i >= 0 for i in ids)}" + ("+P" if -1 in ids else "")

    def export_refusal(self) -> str | None:
        return (
            "graspnet and acronym are parallel-jaw formats; a URDF hand's grasps are executable "
            "from the document itself (pose, joint_names, joint_values, pregrasp)"
        )

    # -- the command line ----------------------------------------------------------------------
    def with_options(self, tau_max, fingertip: dict, gripper: dict):
        self.refuse_given(
            fingertip,
            f"free fingertips, not to the URDF hand {self.hand.name!r} (its links come from "
            "the URDF)",
        )
        return self.hand.with_overrides(tau_max=tau_max, **gripper)
