"""Simulated execution of planned gripper and URDF-hand grasps (``cagegrasp simulate``): does the
object come along when the grasp is executed?

Protocol ``lift`` (:data:`LIFT`, each setting with its reason), on the scene of
:mod:`~cagegrasp.planner.physics.gripper_scene` (a parallel gripper) or of
:mod:`~cagegrasp.planner.physics.hand_scene` (a URDF hand: the same steps and checks, its
fingers those planned in contact, its set-points the scene's):

1. **start**: the gripper at its pre-grasp, open to the stroke (a URDF hand: its palm at the
   document's pre-grasp, its joints at the pre-shape); a hand part overlapping the
   object or the table by more than ``penetration_m`` is ``penetrating_at_start``;
2. **settle** the object on the table (``settle_s``), the gripper still (without a table the
   object floats, weightless until the fingers have closed: gravity acts from the lift on);
3. **approach** along the approach axis to the grasp (a minimum-jerk motion of
   ``approach_s``); the object pushed by more than ``moved_m`` or turned by more than
   ``turned_rad``, or the hand stopped short of the grasp by more than ``moved_m``, is
   ``collided_on_approach``;
4. **close** under force control at the hand's force limit: the fingers' set-points move
   through the object at ``close_speed_m_s`` to past the fully closed position, each
   finger's force capped at ``tau_max`` (a URDF hand: every joint's set-point from the
   pre-shape through the planned grasp configuration to past it, each force-capped at its
   limit, :meth:`~cagegrasp.planner.physics.hand_scene.HandScene.closing`); then
   ``squeeze_s`` at the limit.  Both fingers (a URDF hand: ``min_fingers_touching`` of those
   planned in contact, two) must touch the object: if not, ``squeezed_out`` when the object
   moved more than ``moved_m``, else ``missed`` (the pads closed beside it);
5. **lift** the gripper ``lift_m`` against gravity (minimum jerk, ``lift_s``), then
6. **hold** it there ``hold_s``.  During both, the object's COM position and orientation in
   the gripper frame are tracked from the end of the close: a finger out of touch with the
   object for ``lost_s`` (a URDF hand: fewer than two of its fingers planned in contact
   touching that long), or the COM moving more than ``slip_limit_m`` in the gripper frame,
   fails the grasp in that phase, as ``rotated_out`` when the object has turned more than
   ``rotated_rad`` in the grip, else ``slipped``.

Success: through the hold, both fingers (a URDF hand: two of those planned in contact) touch
the object, its COM stays within ``slip_limit_m`` in the gripper frame, and it has risen more
than ``rise_fraction`` of the lift.  MuJoCo is deterministic given the model: the same
document gives the same outcome (no randomness in the protocol).

Protocol ``tug`` (:data:`TUG`): the lift, then **pulls** on the held object (the disturbance
tests of the field: GraspDataGen's tug at 1 g x mass, DexGraspBench's forces along +-x, +-y,
+-z). From the state at the end of the hold, once per direction of :data:`PULL_DIRECTIONS`
(world frame: the table's, ``z`` up, when the document has one; gravity still acts), a force on
the object's COM ramped linearly from 0 to ``tug_max_g`` x m g over ``tug_ramp_s``; the pull
**breaks away** as soon as the object moves faster than ``tug_slip_speed_m_s`` or turns faster
than ``tug_turn_speed_rad_s`` in the gripper frame for ``tug_fast_chunks`` chunks in a row (a
slide or a roll has begun: the force is read 2-5 % past its onset), has moved more than
``tug_slip_m`` or turned more than ``tug_turn_rad`` since the pull began, or a finger lost the
object (``lost_s``). Each pull starts again from the same state (the pulls are independent, and
their order does not matter). The continuous outcome: ``disturbance_N``, the smallest
break-away force over the six directions (the largest disturbance survived in every direction;
``tug_max_g`` x m g when none broke away, ``disturbance_capped``), and per direction in
``pulls``. Success: the lift succeeded and every pull held at least ``tug_g`` x m g (else
``tugged_out``, phase ``tug``). A grasp that failed before the pulls has ``disturbance_N`` 0.

Protocol ``shake`` (:data:`SHAKE`): the lift, then the hand **shaken** along world ``x``,
``y``, ``z`` in turn, ``shake_amplitude_m`` at ``shake_hz`` for ``shake_s`` per axis (faded in
over ``shake_fade_s``: a sine that starts at full speed would jerk), with the lift's checks
(slip, rotation, contact); failing them is ``shaken_out`` (phase ``shake``).  ``shake_survived_s``
is how long the object stayed in the grip (``3 shake_s`` when it did throughout).

**Trials under pose and friction error** (``simulate --trials N``, :data:`TRIALS`): besides
the run at the planned pose (unchanged), each grasp is executed ``N`` more times under the
``lift`` protocol with the hand going to its *planned* pose and closing in the world while
the object really is somewhere else: displaced on its table as
:func:`cagegrasp.planner.uncertainty.perturbations` draws it (the model of ``plan
--uncertainty``, :data:`~cagegrasp.planner.uncertainty.UNCERTAINTY`: ``N(0, 2 mm)`` along
each of the table's directions, ``N(0, 2 deg)`` about the vertical through its COM; without
a table a full displacement), and friction ``mu (1 - 0.2 u)`` on the object and the hand.
The draws are the stream :data:`~cagegrasp.planner.uncertainty.TRIAL_SEED_TAG` of the seed
(default the document's plan seed), the grasp's candidate index and the trial's: independent
of the plan's perturbations, the same for every ``--jobs`` and whichever grasps are
simulated.  Per grasp: ``successes`` and ``success_rate`` over the trials, and each trial's
draw and outcome (:func:`trials_summary`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.planner.hands import ParallelGripper, UrdfHand, hand_kind
from cagegrasp.planner.physics.gripper_scene import (
    SCENE,
    check_gripper_document,
    object_geometry,
    task_from_document,
)
from cagegrasp.planner.physics.model import _mujoco
from cagegrasp.planner.uncertainty import UNCERTAINTY

__all__ = [
    "CAUSES",
    "LIFT",
    "PROTOCOLS",
    "PULL_DIRECTIONS",
    "SHAKE",
    "TRIALS",
    "TUG",
    "SimulationOutcome",
    "check_simulatable",
    "check_trials",
    "pull_verdict",
    "simulate_document",
    "simulate_task",
    "simulation_section",
    "trial_tasks",
    "trials_summary",
]

#: Settings of the ``lift`` protocol, each with its reason.
LIFT = {
    # s: the object comes to rest on the table (it starts exactly on it)
    "settle_s": 0.3,
    # s: from the pre-grasp (5 cm back by default) to the grasp, minimum jerk: a robot's
    # careful approach (peak speed 9.4 cm/s), slow enough not to throw a touched object
    "approach_s": 1.0,
    # m/s: the finger set-points' speed while closing (a Franka hand closes at up to 5 cm/s)
    "close_speed_m_s": 0.05,
    # m: how far past the fully closed position the set-points go, so that a finger in
    # contact is pushed at its force limit (its servo saturates 2.3 mm past the contact)
    "close_overshoot_m": 0.01,
    # s: at the force limit after the set-points stopped, for the squeeze to settle
    "squeeze_s": 0.3,
    # m and s: the lift of the issue (20 cm) in 2 s, minimum jerk (peak acceleration
    # 0.29 m/s^2, 3 % of g: the lift adds little to the weight)
    "lift_m": 0.2,
    "lift_s": 2.0,
    # s: held still at the top
    "hold_s": 1.0,
    # m and rad: the object pushed or turned this much before the fingers close is a
    # collision (resting objects move by micrometres)
    "moved_m": 0.002,
    "turned_rad": 0.05,
    # m: the COM moving this much in the gripper frame during lift and hold is a failure
    # (the success criterion of the field's pick-and-lift tests)
    "slip_limit_m": 0.02,
    # s: a finger out of touch this long has lost the object (MuJoCo's contact between a pad
    # and a decomposed object can vanish for a step as it passes from one part to the next)
    "lost_s": 0.05,
    # rad: a failed grasp whose object turned more than this in the grip rotated out
    "rotated_rad": 0.26,
    # success needs the object risen by this fraction of the lift
    "rise_fraction": 0.75,
    # steps between two looks at the state (10 ms at 1 ms per step)
    "chunk_steps": 10,
}

#: Directions of the pulls of ``tug``, world frame (``z`` up, against gravity).
PULL_DIRECTIONS = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}

#: Settings of the ``tug`` protocol: the lift's, then the pulls.
TUG = {
    **LIFT,
    # g x mass: the pull a grasp must hold in every direction to succeed (GraspDataGen's
    # tug test pulls with 1 g x mass)
    "tug_g": 1.0,
    # g x mass: the largest pull, the cap of the continuous outcome (a Franka hand at 70 N
    # and mu 0.5 holds a 0.24 kg box through its COM up to 30 g: past 10 g the disturbance
    # is not one a robot's carry makes)
    "tug_max_g": 10.0,
    # s: from 0 to the largest pull, linear: 2.5 g/s, slow against the servos' and the
    # contacts' time constants (a few ms), so the pull is quasi-static
    "tug_ramp_s": 4.0,
    # m/s and rad/s: the object moving this fast in the gripper frame (over a chunk of 10
    # ms) has broken away: the contacts' elastic give grows with the pull at under 0.1 mm/s;
    # an object sliding away passes 5 mm/s within 20-30 ms of the onset (the 0.24 kg box at
    # 2.5 g/s: read 2-5 % past the break-away force)
    "tug_slip_speed_m_s": 0.005,
    "tug_turn_speed_rad_s": 0.1,
    # chunks in a row that fast: one chunk is a jolt (what is left of the hold's settling),
    # a slide goes on (the force read one chunk, 0.025 g x mass, later)
    "tug_fast_chunks": 2,
    # m and rad: a backstop, the COM moved or the object turned this much in the gripper
    # frame since the pull began (the pads' elastic give is 0.04-0.2 mm)
    "tug_slip_m": 0.002,
    "tug_turn_rad": 0.05,
}

#: Settings of the ``shake`` protocol: the lift's, then the shake.
SHAKE = {
    **LIFT,
    # m and Hz: +-2 cm at 2 Hz, a peak acceleration of 3.2 m/s^2 (a third of g) and speed of
    # 0.25 m/s: a brisk carry (the shake of the project's notes on execution simulation)
    "shake_amplitude_m": 0.02,
    "shake_hz": 2.0,
    # s per axis, x then y then z (4 periods each)
    "shake_s": 2.0,
    # s: the amplitude faded in (minimum jerk) at the start of each axis
    "shake_fade_s": 0.25,
}

#: The protocols ``simulate`` offers.
PROTOCOLS = {"lift": LIFT, "tug": TUG, "shake": SHAKE}

#: Most trials per grasp (``simulate --trials``): 0.3 s of CPU each under ``lift``.
MAX_TRIALS = 1000

#: The trials of ``simulate --trials N`` (module docstring), each setting with its reason.
TRIALS = {
    # executions per grasp under pose and friction error: 0 (the default) leaves simulate as
    # it was, the run at the planned pose only
    "trials": 0,
    # the protocol of the trials: lift (0.15-0.4 s of CPU per grasp; tug costs 1-3.5 s, five
    # times as much, for the disturbance the nominal run already measures)
    "protocol": "lift",
    # the error model: plan --uncertainty's (planner/uncertainty.py UNCERTAINTY: 2 mm, 2
    # deg, friction up to 20 % lower), so that the robust ranking is tested against the
    # errors it assumes
    **{k: UNCERTAINTY[k] for k in ("position_sigma_m", "rotation_sigma_rad", "friction_drop")},
}


#: Failure causes, with the phase each belongs to.
CAUSES = {
    "penetrating_at_start": "start",
    "collided_on_approach": "approach",
    "missed": "close",
    "squeezed_out": "close",
    "slipped": "lift or hold",
    "rotated_out": "lift or hold",
    "tugged_out": "tug",
    "shaken_out": "shake",
}


@dataclass
class SimulationOutcome:
    """The outcome of one simulated grasp.

    Attributes
    ----------
    rank : int
    success : bool
    phase : str or None
        Where it failed: ``start``, ``approach``, ``close``, ``lift``, ``hold``, ``tug`` or
        ``shake``.
    cause : str or None
        One of :data:`CAUSES`.
    reason : str or None
        What happened, in numbers.
    slip_m : float or None
        Largest displacement of the object's COM in the gripper frame during lift and hold
        (and the shake, for ``shake``), m (``None`` when it did not get there).
    rotation_rad : float or None
        Largest rotation of the object relative to the gripper then, rad.
    rise_m : float or None
        How far the object's COM rose from its resting place, m, at the end.
    squeeze_N : list of float or None
        Per finger, the normal force on the object at the end of the close, N.
    geometry : str
        How the object's collision geometry was made.
    sim_time_s : float
        Simulated time, s.
    cpu_time_s : float
        CPU time of the simulation (this process), s.
    disturbance_N : float or None
        ``tug``: the largest pull the grasp held in every direction, N (the smallest
        break-away force of :attr:`pulls`; 0 when the grasp failed before the pulls).
        ``None`` for the other protocols.
    disturbance_capped : bool or None
        ``tug``: no pull broke away up to ``tug_max_g`` x m g (:attr:`disturbance_N` is
        then that cap, a lower bound).
    pulls : list of dict or None
        ``tug``: per direction of :data:`PULL_DIRECTIONS`, ``{"direction": "+x",
        "broke_at_N": float or None}`` (``None``: held up to the cap).
    shake_survived_s : float or None
        ``shake``: how long the object stayed in the grip while shaken, s.
    """

    rank: int
    success: bool
    phase: str | None
    cause: str | None
    reason: str | None
    slip_m: float | None
    rotation_rad: float | None
    rise_m: float | None
    squeeze_N: list | None
    geometry: str
    sim_time_s: float
    cpu_time_s: float
    disturbance_N: float | None = None
    disturbance_capped: bool | None = None
    pulls: list | None = None
    shake_survived_s: float | None = None
    #: ``simulate --trials``: the runs under pose and friction error (:func:`trials_summary`
    #: of them, with timings), not part of :meth:`to_dict` (the document keeps them beside
    #: the outcome).
    trials: dict | None = field(default=None, repr=False, compare=False)

    def to_dict(self, timings: bool = True) -> dict:
        """JSON form; ``timings=False`` leaves out ``cpu_time_s`` (a document holds no
        timings).  Without :attr:`trials` (the run at the planned pose only)."""
        out = asdict(self)
        del out["trials"]
        if not timings:
            del out["cpu_time_s"]
        return out


def _min_jerk(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _angle(rot: np.ndarray) -> float:
    c = 0.5 * (float(np.trace(rot)) - 1.0)
    return math.acos(min(1.0, max(-1.0, c)))


class _Run:
    """One simulation: the scene's data, the hand's set-points and what the protocol reads."""

    def __init__(self, scene, protocol: dict):
        self.mujoco = _mujoco()
        self.scene = scene
        self.p = protocol
        self.m = scene.model
        self.d = self.mujoco.MjData(self.m)
        self.hand_target = np.zeros(3)  # mount set-point, relative to the pre-grasp
        self.closing = scene.closing(protocol)
        self.finger_target = 0.0  # time into the close, s (the closing's set-points)
        self.force = np.zeros(6)
        self.steps = 0  # steps simulated (the pulls of tug start again from one state)
        for adr, value in scene.initial_qpos.items():  # a hand's pre-shape
            self.d.qpos[adr] = value

    # -- stepping -----------------------------------------------------------------------------
    def run(self, seconds: float, setpoints=None, check=None):
        """Step ``seconds``; ``setpoints(t)`` (t from the start of this phase) sets the
        targets before each step; ``check()`` after every chunk may return a failure,
        which ends the phase early.  Returns what ``check`` returned, or ``None``."""
        steps = round(seconds / self.m.opt.timestep)
        chunk = self.p["chunk_steps"]
        dt = self.m.opt.timestep
        for k in range(steps):
            if setpoints is not None:
                setpoints((k + 1) * dt)
            self.d.ctrl[0:3] = self.hand_target
            self.d.ctrl[3:] = self.closing.ctrl(self.finger_target)
            self.mujoco.mj_step(self.m, self.d)
            self.steps += 1
            if check is not None and (k + 1) % chunk == 0:
                failure = check()
                if failure is not None:
                    return failure
        return None

    # -- reading ------------------------------------------------------------------------------
    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        b = self.scene.object_body
        return self.d.xpos[b].copy(), self.d.xmat[b].reshape(3, 3).copy()

    def relative_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's COM and rotation in the gripper frame."""
        p, r = self.object_pose()
        h = self.scene.hand_body
        hp, hr = self.d.xpos[h], self.d.xmat[h].reshape(3, 3)
        return hr.T @ (p - hp), hr.T @ r

    def tcp(self) -> np.ndarray:
        return self.d.xpos[self.scene.hand_body].copy()

    def contacts(self):
        """``(geom a, geom b, dist, normal force)`` of every active contact."""
        out = []
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            self.mujoco.mj_contactForce(self.m, self.d, i, self.force)
            out.append((int(c.geom1), int(c.geom2), float(c.dist), float(self.force[0])))
        return out

    def squeeze(self) -> list[float]:
        """Per finger, the normal force of its contacts with the object, N."""
        obj = self.scene.object_geoms
        forces = [0.0] * len(self.scene.finger_geoms)
        for a, b, _, f in self.contacts():
            for i, geoms in enumerate(self.scene.finger_geoms):
                if (a in geoms and b in obj) or (b in geoms and a in obj):
                    forces[i] += f
        return forces

    def touching(self) -> list[bool]:
        return [f > 0.0 for f in self.squeeze()]

    def lost_fingers(self, touching: list[bool] | None = None) -> list[int]:
        """The fingers out of touch when too few touch to hold (fewer than the scene's
        ``min_touching``: a gripper's both, a hand's two of those planned in contact), else
        none."""
        touching = self.touching() if touching is None else touching
        if sum(touching) >= self.scene.min_touching:
            return []
        return [i for i, t in enumerate(touching) if not t]

    def hand_table_contacts(self) -> list[str]:
        """The hand parts touching the table."""
        return self.hand_object_contacts({self.scene.table_geom})

    def hand_object_contacts(self, other=None) -> list[str]:
        """The hand parts touching the object (or the geoms ``other``)."""
        obj, hand = (self.scene.object_geoms if other is None else other), self.scene.hand_geoms
        seen = []
        for a, b, _, _ in self.contacts():
            for x, y in ((a, b), (b, a)):
                if x in hand and y in obj:
                    label = self.scene.geom_label(x)
                    if label not in seen:
                        seen.append(label)
        return seen


def _check_protocol(protocol: str, settings: dict, scene: dict = SCENE) -> None:
    """A known protocol, and settings that are the scene's (``scene``) or the protocol's."""
    if protocol not in PROTOCOLS:
        raise InputError(f"unknown protocol {protocol!r} (one of {', '.join(PROTOCOLS)})")
    unknown = sorted(set(settings) - set(scene) - set(PROTOCOLS[protocol]))
    if unknown:
        raise InputError(f"unknown simulation settings: {', '.join(unknown)}")


def simulate_task(task, protocol: str = "lift", settings: dict | None = None) -> SimulationOutcome:
    """Simulate one grasp under a protocol (module docstring).

    Parameters
    ----------
    task : GripperTask or HandTask
        A parallel gripper's (:mod:`~cagegrasp.planner.physics.gripper_scene`) or a URDF
        hand's (:mod:`~cagegrasp.planner.physics.hand_scene`).
    protocol : str
        One of :data:`PROTOCOLS`: ``"lift"``, ``"tug"`` or ``"shake"``.
    settings : dict, optional
        Overrides of the task's scene settings (``task.settings``:
        :data:`~cagegrasp.planner.physics.gripper_scene.SCENE` or
        :data:`~cagegrasp.planner.physics.hand_scene.HAND_SCENE`) and of the protocol's.

    Returns
    -------
    SimulationOutcome

    Raises
    ------
    InputError
        An unknown protocol or setting.
    """
    cpu0 = time.process_time()
    settings = settings or {}
    _check_protocol(protocol, settings, task.settings)
    p = {**PROTOCOLS[protocol], **{k: v for k, v in settings.items() if k in PROTOCOLS[protocol]}}
    scene = task.build({k: v for k, v in settings.items() if k in task.settings})
    run = _Run(scene, p)
    mj = run.mujoco
    geometry = task.geometry.note
    result = {"slip_m": None, "rotation_rad": None, "rise_m": None, "squeeze_N": None}
    if protocol == "tug":
        result["disturbance_N"] = 0.0  # until the pulls say otherwise

    def done(phase=None, cause=None, reason=None):
        return SimulationOutcome(
            rank=task.rank,
            success=cause is None,
            phase=phase,
            cause=cause,
            reason=reason,
            geometry=geometry,
            sim_time_s=round(run.steps * run.m.opt.timestep, 6),
            cpu_time_s=time.process_time() - cpu0,
            **result,
        )

    # 1. start
    mj.mj_forward(run.m, run.d)
    depth = settings.get("penetration_m", task.settings["penetration_m"])
    obj, hand = scene.object_geoms, scene.hand_geoms
    for a, b, dist, _ in run.contacts():
        pair = {a, b}
        if dist < -depth and pair & hand and (pair & obj or scene.table_geom in pair):
            names = sorted(scene.geom_label(g) for g in pair)
            return done(
                "start",
                "penetrating_at_start",
                f"at the pre-grasp {names[0]} and {names[1]} overlap by {-dist * 1e3:.1f} mm",
            )
    # 2. settle
    run.run(p["settle_s"])
    p0, r0 = run.object_pose()
    # 3. approach
    grasp_tcp = task.grasp_world[:3, 3]
    travel = grasp_tcp - scene.pregrasp_tcp

    def approach_to(t):
        run.hand_target = travel * _min_jerk(t / p["approach_s"])

    def pushed():
        pos, rot = run.object_pose()
        moved = float(np.linalg.norm(pos - p0))
        turned = _angle(r0.T @ rot)
        if moved > p["moved_m"] or turned > p["turned_rad"]:
            who = run.hand_object_contacts()
            by = f" by the {', '.join(who)}" if who else ""
            return (
                f"the object was pushed {moved * 1e3:.1f} mm and turned "
                f"{math.degrees(turned):.1f} deg{by}"
            )
        return None

    failure = run.run(p["approach_s"], approach_to, pushed)
    if failure is None:
        failure = run.run(0.1, None, pushed)  # the servos catch up
    if failure is None:
        short = float(np.linalg.norm(run.tcp() - grasp_tcp))
        if short > p["moved_m"]:
            who = run.hand_object_contacts()
            on = f": the {', '.join(who)} on the object" if who else ""
            if not who and run.hand_table_contacts():
                on = f": the {', '.join(run.hand_table_contacts())} on the table"
            failure = f"the hand stopped {short * 1e3:.1f} mm short of the grasp{on}"
    if failure is not None:
        return done("approach", "collided_on_approach", failure)
    # 4. close
    ramp = run.closing.ramp_s

    def close_to(t):
        run.finger_target = min(ramp, t)

    run.run(ramp, close_to)
    run.run(p["squeeze_s"])
    squeeze = run.squeeze()
    result["squeeze_N"] = [round(f, 6) for f in squeeze]
    if run.lost_fingers([f > 0.0 for f in squeeze]):
        pos, _ = run.object_pose()
        moved = float(np.linalg.norm(pos - p0))
        state = scene.finger_state(run.d)
        labels = zip(scene.finger_labels, squeeze, strict=True)
        which = " and ".join(n for n, f in labels if f <= 0.0)
        if moved > p["moved_m"]:
            return done(
                "close",
                "squeezed_out",
                f"{which} lost the object while closing: it moved {moved * 1e3:.1f} mm ({state})",
            )
        return done("close", "missed", f"{which} closed without touching the object ({state})")
    # 5-6. lift and hold (without a table the object was weightless until now)
    run.m.body_gravcomp[scene.object_body] = 0.0
    up = -task.gravity / max(float(np.linalg.norm(task.gravity)), 1e-12)
    start = run.hand_target.copy()
    rel_p0, rel_r0 = run.relative_pose()
    worst = {"slip": 0.0, "rot": 0.0, "apart": 0}

    def lift_to(t):
        run.hand_target = start + up * p["lift_m"] * _min_jerk(t / p["lift_s"])

    def slipping():
        rp, rr = run.relative_pose()
        slip = float(np.linalg.norm(rp - rel_p0))
        rot = _angle(rel_r0.T @ rr)
        worst["slip"] = max(worst["slip"], slip)
        worst["rot"] = max(worst["rot"], rot)
        lost = run.lost_fingers()
        worst["apart"] = worst["apart"] + 1 if lost else 0
        if lost and worst["apart"] * p["chunk_steps"] * run.m.opt.timestep < p["lost_s"]:
            lost = []  # a contact point that moved between two convex parts for a moment
        if slip > p["slip_limit_m"] or lost:
            cause = "rotated_out" if rot > p["rotated_rad"] else "slipped"
            what = (
                f"{' and '.join(scene.finger_labels[i] for i in lost)} lost the object"
                if lost
                else f"the COM moved {slip * 1e3:.1f} mm in the gripper frame"
            )
            return cause, f"{what} (slip {slip * 1e3:.1f} mm, turned {math.degrees(rot):.1f} deg)"
        return None

    def finish(phase, failure):
        pos, _ = run.object_pose()
        result["slip_m"] = worst["slip"]
        result["rotation_rad"] = worst["rot"]
        result["rise_m"] = float((pos - p0) @ up)
        if failure is not None:
            return done(phase, failure[0], failure[1])
        return None

    failure = run.run(p["lift_s"], lift_to, slipping)
    if failure is not None:
        return finish("lift", failure)
    failure = run.run(p["hold_s"], None, slipping)
    out = finish("hold", failure)
    if out is not None:
        return out
    if result["rise_m"] < p["rise_fraction"] * p["lift_m"]:
        return done(
            "hold",
            "slipped",
            f"the object rose {result['rise_m'] * 1e3:.0f} mm of the "
            f"{p['lift_m'] * 1e3:.0f} mm lift",
        )
    if protocol == "tug":
        weight = task.mass * float(np.linalg.norm(task.gravity))
        failure = _tug(run, weight, result)
        return done(*failure) if failure is not None else done()
    if protocol == "shake":
        failure = _shake(run, slipping, result)
        pos, _ = run.object_pose()
        result.update(slip_m=worst["slip"], rotation_rad=worst["rot"])
        result["rise_m"] = float((pos - p0) @ up)
        if failure is not None:
            return done("shake", "shaken_out", failure[1])
    return done()


def _tug(run: _Run, weight: float, result: dict):
    """The pulls of ``tug`` (module docstring) from the state the run is in; fills
    ``result``'s ``disturbance_N``, ``disturbance_capped`` and ``pulls``.  Returns
    ``(phase, cause, reason)`` when a pull broke away under ``tug_g`` x m g, else ``None``."""
    mj, p = run.mujoco, run.p
    body = run.scene.object_body
    cap = p["tug_max_g"] * weight
    rate = cap / p["tug_ramp_s"]
    lost_chunks = p["lost_s"] / (p["chunk_steps"] * run.m.opt.timestep)
    start = mj.MjData(run.m)
    mj.mj_copyData(start, run.m, run.d)
    pulls = []
    for name, direction in PULL_DIRECTIONS.items():
        mj.mj_copyData(run.d, run.m, start)
        rel_p0, rel_r0 = run.relative_pose()
        u = np.asarray(direction)
        state = {"force": 0.0, "apart": 0, "fast": 0, "pose": (rel_p0, rel_r0)}
        chunk_s = p["chunk_steps"] * run.m.opt.timestep

        def pull(t, u=u, state=state):
            state["force"] = rate * t
            run.d.xfrc_applied[body, :3] = u * state["force"]

        def broke(rel_p0=rel_p0, rel_r0=rel_r0, state=state, chunk_s=chunk_s):
            rp, rr = run.relative_pose()
            last_p, last_r = state["pose"]
            state["pose"] = (rp, rr)
            lost = bool(run.lost_fingers())
            state["apart"] = state["apart"] + 1 if lost else 0
            fast = (
                float(np.linalg.norm(rp - last_p)) > p["tug_slip_speed_m_s"] * chunk_s
                or _angle(last_r.T @ rr) > p["tug_turn_speed_rad_s"] * chunk_s
            )
            state["fast"] = state["fast"] + 1 if fast else 0
            if (
                state["fast"] >= p["tug_fast_chunks"]
                or float(np.linalg.norm(rp - rel_p0)) > p["tug_slip_m"]
                or _angle(rel_r0.T @ rr) > p["tug_turn_rad"]
                or state["apart"] >= lost_chunks
            ):
                return state["force"]
            return None

        broke_at = run.run(p["tug_ramp_s"], pull, broke)
        run.d.xfrc_applied[body, :] = 0.0
        pulls.append({"direction": name, "broke_at_N": broke_at})
    mj.mj_copyData(run.d, run.m, start)  # the state of the end of the hold
    return pull_verdict(pulls, weight, p, result)


def pull_verdict(pulls: list[dict], weight: float, protocol: dict, result: dict):
    """The outcome of the pulls of ``tug``: fills ``result``'s ``pulls``, ``disturbance_N``
    (the smallest break-away force, or the cap ``tug_max_g`` x ``weight`` when none broke
    away) and ``disturbance_capped``; returns ``(phase, cause, reason)`` when the weakest pull
    broke away under ``tug_g`` x ``weight``, else ``None``.

    Parameters
    ----------
    pulls : list of dict
        Per direction ``{"direction": str, "broke_at_N": float or None}``.
    weight : float
        m g, N.
    protocol : dict
        The protocol's settings (:data:`TUG`).
    result : dict
    """
    cap = protocol["tug_max_g"] * weight
    broken = [x for x in pulls if x["broke_at_N"] is not None]
    weakest = min(broken, key=lambda x: x["broke_at_N"], default=None)
    result["pulls"] = pulls
    result["disturbance_N"] = cap if weakest is None else weakest["broke_at_N"]
    result["disturbance_capped"] = weakest is None
    if weakest is not None and weakest["broke_at_N"] < protocol["tug_g"] * weight:
        f = weakest["broke_at_N"]
        return (
            "tug",
            "tugged_out",
            f"the pull along {weakest['direction']} broke the grip at {f:.2f} N "
            f"({f / weight:.2f} g x mass; the protocol asks {protocol['tug_g']:g})",
        )
    return None


def _shake(run: _Run, check, result: dict):
    """The shake of ``shake`` (module docstring): the hand along world ``x``, ``y``, ``z``
    in turn, with ``check`` (the lift's) after every chunk; fills ``result``'s
    ``shake_survived_s``.  Returns what ``check`` returned on a failure, else ``None``."""
    p = run.p
    base = run.hand_target.copy()
    amp, omega, span, fade = (
        p["shake_amplitude_m"],
        2.0 * math.pi * p["shake_hz"],
        p["shake_s"],
        p["shake_fade_s"],
    )
    clock = {"t": 0.0}
    for axis in range(3):

        def shake_to(t, axis=axis):
            clock["t"] = axis * span + t
            envelope = _min_jerk(t / fade) * _min_jerk((span - t) / fade)
            offset = np.zeros(3)
            offset[axis] = amp * envelope * math.sin(omega * t)
            run.hand_target = base + offset

        failure = run.run(span, shake_to, check)
        if failure is not None:
            result["shake_survived_s"] = round(clock["t"], 6)
            axis_name = "xyz"[axis]
            return failure[0], f"shaken along {axis_name}: {failure[1]}"
    run.hand_target = base
    result["shake_survived_s"] = round(3 * span, 6)
    return None


def _document_int(data: dict, key: str, where: str) -> int | None:
    """A document's integer ``key`` (``>= 0``; absent or null: ``None``, a seed of 0)."""
    value = data.get(key)
    if value is None:
        return 0 if key == "seed" else None
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{where}: {key} must be an integer >= 0, got {value!r}")
    return value


def check_trials(trials, seed=None) -> None:
    """Refuse a number of trials or a trial seed out of range (one line).

    Raises
    ------
    InputError
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or not 0 <= trials <= MAX_TRIALS:
        raise InputError(f"--trials: an integer 0-{MAX_TRIALS}, got {trials!r}")
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63
    ):
        raise InputError(f"--trial-seed: an integer 0 to 2^63 - 1, got {seed!r}")


def _signed_turn(rot: np.ndarray, axis: np.ndarray | None) -> float:
    """The angle of a rotation, signed about ``axis`` (unsigned without one), rad."""
    angle = _angle(rot)
    if axis is None:
        return angle
    vee = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    return angle if float(vee @ axis) >= 0.0 else -angle


def trial_tasks(task, seed: int, index: int, trials: int) -> list[tuple[object, dict]]:
    """The tasks of the trials of one grasp (module docstring): ``(task, draw)`` per trial,
    the task with the object at its displaced pose (its COM frame moved in the world), the
    hand's pose in the object's frame changed so that it is the planned one in the world, and
    friction lowered; ``draw`` what was drawn: ``trial`` (its index), ``offset_m`` (the
    COM's displacement, world frame, m), ``turn_rad`` (about the table's normal, signed;
    without a table the angle about the drawn axis) and ``friction`` (mu of the trial).

    Parameters
    ----------
    task : GripperTask or HandTask
        The grasp at its planned pose.
    seed, index : int
        The seed of the draws and the grasp's candidate index.
    trials : int
    """
    from cagegrasp.planner.uncertainty import TRIAL_SEED_TAG, displacement, perturbations

    model = {k: TRIALS[k] for k in ("position_sigma_m", "rotation_sigma_rad", "friction_drop")}
    rot = np.asarray(task.object_pose, dtype=float)[:3, :3]
    world_up = np.array([0.0, 0.0, 1.0])  # the table's normal, world frame
    up = rot.T @ world_up if task.table else None
    out = []
    draws = perturbations(seed, index, {**model, "samples": trials}, up, TRIAL_SEED_TAG)
    for j, (change, factor) in enumerate(draws):
        moved = displacement(change)
        new = replace(
            task,
            object_pose=task.object_pose @ moved,
            pose=change @ task.pose,
            friction=task.friction * factor,
        )
        draw = {
            "trial": j,
            "offset_m": [float(v) for v in rot @ moved[:3, 3]],
            "turn_rad": _signed_turn(rot @ moved[:3, :3] @ rot.T, world_up if task.table else None),
            "friction": task.friction * factor,
        }
        out.append((new, draw))
    return out


#: The fields of a trial's outcome the document keeps (the rest is the run's at the
#: planned pose: geometry, the protocol's).
_TRIAL_FIELDS = ("success", "phase", "cause", "reason", "slip_m", "rotation_rad", "rise_m")


def trials_summary(draws: list[dict], outcomes: list[dict], seed: int, timings: bool) -> dict:
    """The ``trials`` of a grasp's ``simulation`` section: ``count``, ``protocol``, ``seed``,
    ``model`` (the error model's settings), ``successes``, ``success_rate`` (``successes /
    count``), ``runs`` (per trial its draw, :func:`trial_tasks`, and its outcome: ``success``,
    ``phase``, ``cause``, ``reason``, ``slip_m``, ``rotation_rad``, ``rise_m``), and with
    ``timings`` ``cpu_time_s`` (of all the trials, s)."""
    runs = [{**d, **{k: o[k] for k in _TRIAL_FIELDS}} for d, o in zip(draws, outcomes, strict=True)]
    ok = sum(1 for r in runs if r["success"])
    out = {
        "count": len(runs),
        "protocol": TRIALS["protocol"],
        "seed": seed,
        "model": {
            k: TRIALS[k] for k in ("position_sigma_m", "rotation_sigma_rad", "friction_drop")
        },
        "successes": ok,
        "success_rate": ok / len(runs) if runs else 0.0,
        "runs": runs,
    }
    if timings:
        out["cpu_time_s"] = sum(o["cpu_time_s"] for o in outcomes)
    return out


def _simulate_item(item) -> dict:
    """A worker's unit: ``(task, protocol, settings)`` -> the outcome's dict (with timings)."""
    task, protocol, settings = item
    return simulate_task(task, protocol, settings).to_dict()


def _hand_scene():
    from cagegrasp.planner.physics.hand_scene import (
        HAND_SCENE,
        check_hand_document,
        hand_task_from_document,
    )

    return check_hand_document, hand_task_from_document, HAND_SCENE


def _gripper_scene():
    return check_gripper_document, task_from_document, SCENE


#: The hand kinds ``simulate`` models (:data:`~cagegrasp.planner.hands.HAND_KINDS`' keys),
#: each with its scene: ``() -> (check of a document, task of a grasp, scene settings)``.
SIMULATED_KINDS = {ParallelGripper.kind: _gripper_scene, UrdfHand.kind: _hand_scene}


def _task_builder(doc):
    """How ``simulate`` models a document's hand, ``(task_from_document, scene settings)``:
    its kind's row of :data:`SIMULATED_KINDS` (the tasks and scenes do the rest).

    Raises
    ------
    InputError
        A hand it does not model (free fingertips), or a planar document.
    """
    kind = hand_kind(doc.hand).kind
    scene = SIMULATED_KINDS.get(kind)
    if scene is None:
        raise InputError(
            f"{doc.where}: not a gripper or URDF-hand document (its hand {doc.hand.name!r} is a "
            f"{kind} hand): simulate models parallel-jaw grippers and URDF hands"
        )
    check, task_of, settings = scene()
    check(doc)
    return task_of, settings


def check_simulatable(doc) -> None:
    """Refuse, with a one-line :class:`InputError`, a document whose hand ``simulate`` does
    not model (free fingertips) or a planar one.

    Raises
    ------
    InputError
    """
    _task_builder(doc)


def simulate_document(
    doc,
    ranks,
    protocol: str = "lift",
    jobs: int = 1,
    progress=None,
    settings: dict | None = None,
    geometry=None,
    trials: int = 0,
    trial_seed: int | None = None,
) -> list[SimulationOutcome]:
    """Simulate the grasps of ``ranks`` of a parallel-gripper or URDF-hand document, in
    ``jobs`` processes (they end with this one; the outcomes do not depend on ``jobs``).
    With ``trials``, each grasp also ``trials`` times under pose and friction error (module
    docstring; the outcome's :attr:`~SimulationOutcome.trials`).

    Parameters
    ----------
    doc : cagegrasp.planner.document.GraspsDocument
    ranks : sequence of int
    protocol : str
    jobs : int
    progress : callable(done, total), optional
    settings : dict, optional
        Overrides of the scene's and the protocol's settings.
    geometry : ObjectGeometry, optional
        The object's collision geometry when the caller has made it
        (:func:`~cagegrasp.planner.physics.gripper_scene.object_geometry`: a convex
        decomposition takes seconds).
    trials : int
        Executions per grasp under pose and friction error (0: none).
    trial_seed : int, optional
        The seed of their draws (default: the document's plan seed).

    Raises
    ------
    InputError
        Not a gripper or URDF-hand document, an unknown protocol or setting, a rank it
        does not have, or trials or a trial seed out of range.
    ExtraMissingError
        MuJoCo is not installed.
    """
    from cagegrasp.planner.workers import map_in_processes

    task_of, scene_settings = _task_builder(doc)
    _check_protocol(protocol, settings or {}, scene_settings)
    check_trials(trials, trial_seed)
    _mujoco()  # the extra, before any work
    for r in ranks:
        doc.grasp(r)
    geometry = object_geometry(doc) if geometry is None else geometry
    tasks = [task_of(doc, r, geometry) for r in ranks]
    items = [(t, protocol, settings) for t in tasks]
    draws: list[list[dict]] = []
    if trials:
        seed = _document_int(doc.data, "seed", "the document") if trial_seed is None else trial_seed
        trial_settings = {k: v for k, v in (settings or {}).items() if k not in PROTOCOLS[protocol]}
        trial_settings.update(
            {k: v for k, v in (settings or {}).items() if k in PROTOCOLS[TRIALS["protocol"]]}
        )
        for r, t in zip(ranks, tasks, strict=True):
            candidate = doc.grasp(r).candidate_index  # an integer >= 0 or None (the record's)
            index = r if candidate is None else candidate
            mine = trial_tasks(t, seed, index, trials)
            items += [(task, TRIALS["protocol"], trial_settings) for task, _ in mine]
            draws.append([d for _, d in mine])
    outs = map_in_processes(_simulate_item, items, jobs, progress, chunksize=1)
    result = [SimulationOutcome(**o) for o in outs[: len(ranks)]]
    for k, (outcome, mine) in enumerate(zip(result, draws, strict=False)):
        start = len(ranks) + k * trials
        outcome.trials = trials_summary(mine, outs[start : start + trials], seed, timings=True)
    return result


def simulation_section(
    outcome: SimulationOutcome, protocol: str = "lift", settings=None, doc=None
) -> dict:
    """The ``simulation`` section of a grasp in the document: protocol, settings (the scene's
    of ``doc``'s hand, a parallel gripper's without it), MuJoCo's version and the outcome
    (without CPU time: a document holds no timings)."""
    mujoco = _mujoco()
    settings = settings or {}
    scene = SCENE if doc is None else _task_builder(doc)[1]
    return {
        "protocol": protocol,
        "settings": {
            "scene": {**scene, **{k: v for k, v in settings.items() if k in scene}},
            "protocol": {
                **PROTOCOLS[protocol],
                **{k: v for k, v in settings.items() if k in PROTOCOLS[protocol]},
            },
        },
        "mujoco": mujoco.__version__,
        "outcome": outcome.to_dict(timings=False),
        **({"trials": _untimed(outcome.trials)} if outcome.trials is not None else {}),
    }


def _untimed(trials: dict) -> dict:
    return {k: v for k, v in trials.items() if k != "cpu_time_s"}
