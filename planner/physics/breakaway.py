"""The physics check of the measure: each direction's break-away wrench in MuJoCo beside the
measure's ``z_i``.

Protocol per direction (:data:`PROTOCOL`, each value with its reason):

1. settle for 1 s under the known wrench, the fingers at their set-points;
2. ramp the disturbance ``zeta (R^(1/2))^-1 l_i`` at the COM at ``force_scale / 60`` per
   second until the object's contact points have moved ``threshold`` (0.5 % of the grasp's
   size: 1 cm on the paper's 2 m square), keeping a snapshot every 0.5 s;
3. back to the snapshot 1 s before, ramp 10 times slower, and read the load at the
   threshold and at twice it; extrapolate linearly to zero displacement:
   ``zeta_0 = 2 zeta(threshold) - zeta(2 threshold)`` (the finite-motion part of the reading
   grows linearly with the threshold: a turned square presses its fingers along turned
   normals);
4. a direction the measure calls blocked is ramped to ``blocked_factor`` times the grasp's
   largest finite ``z_i`` and must hold.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from cagegrasp.planner.physics.model import SETTINGS, _mujoco, build_model
from cagegrasp.planner.physics.statics import classify_contacts, coulomb_statics
from cagegrasp.quality import parse_directions, robustness
from cagegrasp.quality.directions import direction_label
from cagegrasp.quality.mechanics import disturbance_scaling

__all__ = ["PROTOCOL", "DirectionCheck", "PhysicsCheck", "check_grasp"]

PROTOCOL = {
    # s of settling under the known wrench before the ramp
    "settle_s": 1.0,
    # ramp rate, as a fraction of the grasp's force scale per s (the square: 2 N/s), slow
    # enough to be quasi-static, and 10 times slower for the readings
    "ramp_per_s_fraction": 1.0 / 60.0,
    "refine_factor": 10.0,
    # break-away threshold on the contact points' displacement, fraction of the size: above
    # what compliance alone reaches (3 mm on the square fails), small against the size
    "threshold_fraction": 0.005,
    # blocked directions must hold up to this multiple of the largest finite z_i
    "blocked_factor": 3.0,
    # steps between two looks at the displacement
    "chunk_steps": 10,
    # a relative error above this gets a note naming the principled difference
    "note_tolerance": 0.05,
    # after settling, the contact points may drift at most this fraction of the threshold in
    # a further ``settle_check_s`` under the known wrench alone: otherwise the grasp did not
    # settle (the fingers at their set-points do not balance it) and nothing is read
    "settle_drift_fraction": 0.2,
    "settle_check_s": 0.5,
}


@dataclass
class DirectionCheck:
    """One direction's simulated break-away beside the measure.

    Attributes
    ----------
    index : int
    label : str
    predicted : float or None
        ``z_i``, N (``inf``: blocked; ``None``: the grasp does not hold), on the friction
        cone the check compares with (:attr:`PhysicsCheck.cone_edges`).
    simulated : float or None
        The break-away load extrapolated to zero displacement, N; ``None`` when it held.
    readings : list of float
        The loads at the threshold and at twice it (the slow ramp), N.
    held_to : float or None
        The load it held to when it did not break, N.
    error : float or None
        ``simulated / predicted - 1``.
    measure_mode : str or None
        The displacement mode attaining ``z_i`` (:func:`cagegrasp.quality.mode_string`).
    contact_states : list of str or None
        Per contact, ``stick``, ``slide`` or ``free`` in the simulated break-away.
    coulomb : float or None
        What that contact pattern holds in statics with Coulomb friction and the best force
        distribution, N (:func:`~cagegrasp.planner.physics.statics.coulomb_statics`).
    note : str or None
        The principled difference, when the error is above the tolerance of the check.
    """

    index: int
    label: str
    predicted: float | None
    simulated: float | None = None
    readings: list = field(default_factory=list)
    held_to: float | None = None
    error: float | None = None
    measure_mode: str | None = None
    contact_states: list | None = None
    coulomb: float | None = None
    note: str | None = None


@dataclass
class PhysicsCheck:
    """The physics check of one grasp: every direction, and the summary.

    Attributes
    ----------
    name : str
    dimension : int
    holds : bool
        The measure's verdict on holding (no values when it does not hold).
    directions : list of DirectionCheck
    settled : bool
        Whether the simulated grasp came to rest under the known wrench (every finger at its
        set-point, pushing up to its limit); when not, no direction is read.
    cone_edges : int or None
        Edges of the friction pyramid the measure is evaluated on (3D; MuJoCo's cone is
        circular); ``None`` in 2D.
    wall_s : float
        Wall time of the check, s.
    settings, protocol : dict
        The simulation settings and the break-away protocol used.
    """

    name: str
    dimension: int
    holds: bool
    directions: list[DirectionCheck]
    cone_edges: int | None
    settled: bool
    wall_s: float
    settings: dict
    protocol: dict

    @property
    def errors(self) -> list[float]:
        """Relative errors of the finite directions."""
        return [d.error for d in self.directions if d.error is not None]

    def summary(self) -> dict:
        """Median and largest absolute error; blocked directions and how many held."""
        errs = [abs(e) for e in self.errors]
        blocked = [d for d in self.directions if d.predicted == math.inf]
        finite = [d.predicted for d in self.directions if _finite(d.predicted)]
        weakest = [d.simulated for d in self.directions if d.simulated is not None]
        return {
            "settled": self.settled,
            "directions": len(self.directions),
            "median_abs_error": statistics.median(errs) if errs else None,
            "max_abs_error": max(errs) if errs else None,
            "blocked": len(blocked),
            "blocked_held": sum(1 for d in blocked if d.held_to is not None),
            "predicted_min": min(finite) if finite else None,
            "simulated_min": min(weakest) if weakest else None,
        }

    def to_dict(self) -> dict:
        """JSON form: infinities as ``null`` beside ``"blocked": true``."""
        out = asdict(self)
        for d in out["directions"]:
            d["blocked"] = d["predicted"] == math.inf
            for key in ("predicted", "coulomb", "held_to"):
                if d[key] is not None and not math.isfinite(d[key]):
                    d[key] = None
        out["summary"] = self.summary()
        return out


def _finite(x) -> bool:
    return x is not None and math.isfinite(x)


class _Sim:
    """One grasp model and the readings of its object's displacement."""

    def __init__(self, grasp, settings):
        self.mujoco = _mujoco()
        self.gm = build_model(grasp, settings)
        self.model = self.gm.model
        self.data = self.mujoco.MjData(self.model)
        self.known = self.gm.wrench_to_model(grasp.known_wrench)
        self.scale = disturbance_scaling(grasp.mass, grasp.inertia, grasp.dimension)
        self.fu = self.gm.force_unit
        self.planar = self.gm.planar
        axes, adr = [], []
        for i, f in enumerate(grasp.fingers):
            a = np.asarray(f.jacobians[0, :, 0], dtype=float)
            a = np.append(a, 0.0) if a.size == 2 else a
            joint = self.model.joint(f"j{i}").id
            for _ in f.contacts:
                axes.append(a)
                adr.append(self.model.jnt_qposadr[joint])
        self.finger_axes = np.array(axes)
        self.finger_qpos = np.array(adr, dtype=int)
        self.normals = np.array(
            [np.append(c.normal, 0.0) if c.normal.size == 2 else c.normal for c in grasp.contacts]
        )

    def unit_wrench(self, l_i: np.ndarray) -> np.ndarray:
        """The disturbance of direction ``l_i`` per reference N of ``zeta``."""
        return self.gm.wrench_to_model(self.scale @ l_i) / self.fu

    def reset(self):
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.ctrl[:] = self.gm.setpoint

    def contact_points(self) -> np.ndarray:
        """The object's contact points now, shape (M, 3), reference m."""
        d, b = self.data, self.gm.object_body
        return d.xpos[b] + self.gm.points @ d.xmat[b].reshape(3, 3).T

    def relative_points(self) -> np.ndarray:
        """The contact points minus their fingers' displacements, shape (M, 3), reference m:
        their change is the motion of the object relative to the fingers."""
        q = self.data.qpos[self.finger_qpos]
        return self.contact_points() - q[:, None] * self.finger_axes

    def mark(self) -> None:
        """Take the present pose (the settled one) as the origin of the displacement."""
        self.origin = self.contact_points()

    def displacement(self) -> float:
        """The largest displacement of a contact point from the settled pose, reference m."""
        moved = self.contact_points() - self.origin
        return float(np.max(np.linalg.norm(moved, axis=1)))

    def apply(self, wrench: np.ndarray) -> None:
        f = self.data.xfrc_applied[self.gm.object_body]
        if self.planar:
            f[:] = [wrench[0], wrench[1], 0.0, 0.0, 0.0, wrench[2]]
        else:
            f[:] = wrench

    def snapshot(self):
        copy = self.mujoco.MjData(self.model)
        self.mujoco.mj_copyData(copy, self.model, self.data)
        return copy

    def restore(self, snap) -> None:
        self.mujoco.mj_copyData(self.data, self.model, snap)

    def ramp(self, w, start_zeta, rate, stops, limit, chunk, snap_every=None):
        """Ramp ``zeta`` from ``start_zeta`` at ``rate`` N/s; the loads at which the
        displacement passes each of ``stops`` (None for those not reached before ``limit``),
        and snapshots ``(time, zeta, state)``.  :attr:`stop_points` keeps
        :meth:`relative_points` at each stop reached."""
        t0 = self.data.time
        readings = []
        states = []
        snaps = []
        next_snap = t0
        dt = self.model.opt.timestep * chunk
        while True:
            zeta = start_zeta + rate * (self.data.time - t0)
            if zeta > limit:
                break
            self.apply(self.known + zeta * w)
            if snap_every is not None and self.data.time >= next_snap:
                snaps.append((self.data.time, zeta, self.snapshot()))
                next_snap += snap_every
            self.mujoco.mj_step(self.model, self.data, nstep=chunk)
            disp = self.displacement()
            while len(readings) < len(stops) and disp > stops[len(readings)]:
                readings.append(zeta + rate * dt)
                states.append(self.relative_points())
                self.stop_q = self.data.qpos[self.finger_qpos].copy()
            if len(readings) == len(stops):
                break
        self.stop_points = states
        return readings + [None] * (len(stops) - len(readings)), snaps


def check_grasp(
    grasp,
    directions="paper",
    name: str = "grasp",
    settings: dict | None = None,
    protocol: dict | None = None,
    cone_edges: int | None = 64,
    progress=None,
) -> PhysicsCheck:
    """Simulate each direction's break-away of ``grasp`` beside its measure.

    Parameters
    ----------
    grasp : Grasp
    directions : str or array_like
        As for :func:`cagegrasp.quality.robustness`.
    name : str
    settings, protocol : dict, optional
        Overrides of :data:`~cagegrasp.planner.physics.model.SETTINGS` and :data:`PROTOCOL`.
    cone_edges : int or None
        3D: the measure is evaluated on a pyramid of this many edges (64: 0.12 % from the
        circular cone MuJoCo simulates); ``None``: the grasp's own.
    progress : callable, optional
        Called as ``progress(done, total)`` after each direction.

    Returns
    -------
    PhysicsCheck
    """
    t_start = time.perf_counter()
    p = {**PROTOCOL, **(protocol or {})}
    s = {**SETTINGS, **(settings or {})}
    if grasp.dimension == 3 and cone_edges is not None:
        grasp = dataclasses.replace(grasp, cone_edges=int(cone_edges))
    dirs = parse_directions(directions, grasp.dimension)
    result = robustness(grasp, dirs)
    edges = grasp.cone_edges if grasp.dimension == 3 else None
    if not result.holds:
        checks = [
            DirectionCheck(
                i, direction_label(l_i), None, note="the measure: the grasp does not hold"
            )
            for i, l_i in enumerate(dirs)
        ]
        return PhysicsCheck(
            name, grasp.dimension, False, checks, edges, False, time.perf_counter() - t_start, s, p
        )
    sim = _Sim(grasp, s)
    fu = sim.fu
    threshold = p["threshold_fraction"] * sim.gm.size
    rate = p["ramp_per_s_fraction"] * sim.gm.force_scale
    chunk = int(p["chunk_steps"])
    finite = [d.value for d in result.profile if _finite(d.value)]
    top = max(finite) * fu if finite else sim.gm.force_scale
    settle_steps = round(p["settle_s"] / sim.model.opt.timestep)
    sim.reset()
    sim.apply(sim.known)
    sim.mujoco.mj_step(sim.model, sim.data, nstep=settle_steps)
    sim.mark()
    sim.mujoco.mj_step(
        sim.model, sim.data, nstep=round(p["settle_check_s"] / sim.model.opt.timestep)
    )
    drift = sim.displacement()
    settled = drift <= p["settle_drift_fraction"] * threshold
    checks = []
    for i, (l_i, d) in enumerate(zip(dirs, result.profile, strict=True)):
        if settled:
            checks.append(
                _check_direction(
                    grasp, sim, i, l_i, d, p, threshold, rate, chunk, top, settle_steps
                )
            )
        else:
            checks.append(
                DirectionCheck(
                    i,
                    direction_label(l_i),
                    d.value,
                    measure_mode=d.mode,
                    note=(
                        "did not settle: with every finger pushing up to its limit from its "
                        f"set-point the object drifts ({drift / threshold:.2g} thresholds in "
                        f"{p['settle_check_s']:g} s) under the known wrench alone; the "
                        "measure chooses each finger's force within [0, tau_max]"
                    ),
                )
            )
        if progress is not None:
            progress(i + 1, len(dirs))
    return PhysicsCheck(
        name,
        grasp.dimension,
        True,
        checks,
        edges,
        settled,
        time.perf_counter() - t_start,
        s,
        p,
    )


def _check_direction(grasp, sim, i, l_i, d, p, threshold, rate, chunk, top, settle_steps):
    """One direction of :func:`check_grasp` (the protocol of the module docstring)."""
    fu = sim.fu
    w = sim.unit_wrench(l_i)
    sim.reset()
    sim.apply(sim.known)
    sim.mujoco.mj_step(sim.model, sim.data, nstep=settle_steps)
    sim.mark()
    predicted = d.value
    check = DirectionCheck(i, direction_label(l_i), predicted, measure_mode=d.mode)
    blocked = math.isinf(predicted)
    limit = p["blocked_factor"] * top if blocked else 3.0 * predicted * fu + 1.0
    (coarse,), snaps = sim.ramp(w, 0.0, rate, [threshold], limit, chunk, snap_every=0.5)
    if coarse is None:
        check.held_to = limit / fu
        if not blocked:
            check.note = "held to 3 z_i without breaking away"
        return check
    t_cross = snaps[0][0] + (coarse / rate)
    back = [sn for sn in snaps if sn[0] <= t_cross - 1.0] or snaps[:1]
    _, zeta0, state = back[-1]
    sim.restore(state)
    readings, _ = sim.ramp(
        w, zeta0, rate / p["refine_factor"], [threshold, 2 * threshold], limit * 2, chunk
    )
    first, second = readings
    simulated = coarse if first is None else (first if second is None else 2 * first - second)
    check.simulated = simulated / fu
    check.readings = [r / fu for r in readings if r is not None]
    if len(sim.stop_points) == 2:
        motion = sim.stop_points[1] - sim.stop_points[0]
        states, slips = classify_contacts(sim.normals, motion)
        check.contact_states = states
        dim = grasp.dimension
        slips = [None if v is None else v[:dim] / np.linalg.norm(v[:dim]) for v in slips]
        check.coulomb = coulomb_statics(grasp, l_i, states, slips)
        # contacts lost because their finger ran out of travel (reached its set-point)
        check_travel = [
            st == "free" and q >= 0.9 * sim.gm.setpoint
            for st, q in zip(states, sim.stop_q, strict=True)
        ]
    else:
        check_travel = []
    if blocked:
        check.note = (
            "the measure's block needs an unbounded squeeze (position control); "
            "physics breaks at a load set by the preload and the stiffness"
        )
        return check
    check.error = check.simulated / predicted - 1.0
    if abs(check.error) > p["note_tolerance"]:
        check.note = _difference(grasp, l_i, check, check_travel)
    return check


def _difference(grasp, l_i, check: DirectionCheck, travel) -> str:
    """The principled difference behind a large error, from the fingers' travel and the
    statics of the simulated contact pattern (:mod:`cagegrasp.planner.physics.statics`)."""
    sim, pred, coul = check.simulated, check.predicted, check.coulomb
    tol = PROTOCOL["note_tolerance"]
    if any(travel):
        lost = [k for k, t in enumerate(travel) if t]
        return (
            f"finger travel: contacts {lost} lost touch when their fingers reached their "
            "set-points; the measure's finger keeps pushing (within [0, tau_max]) wherever "
            "the object goes"
        )
    if check.error > 0:
        return (
            "physics holds more: static friction at contacts the measure's mode leaves "
            "undisplaced (b = 0 carries no friction in the measure)"
        )
    if coul is not None and math.isfinite(coul):
        if grasp.dimension == 3 and abs(sim / coul - 1.0) <= tol and coul < pred * (1 - tol):
            return (
                f"friction, sign-wise: with Coulomb friction against the simulated slip the "
                f"simulated contact pattern holds {coul:.4g} N; the measure's eq. 7 bounds "
                "friction only by the sign of the slip along each tangent"
            )
        if coul >= pred * (1 - tol):
            text = (
                f"load sharing: the simulated contact pattern holds {coul:.4g} N with the best "
                "force distribution; the simulation's own (set by compliance and the finger "
                "servos) reached the friction cone first"
            )
            if abs(l_i[grasp.dimension :]).max() > 0:
                text += ", or the finite rotation turned the contact normals (second order)"
            return text
        return (
            f"friction and load sharing: the simulated contact pattern holds {coul:.4g} N "
            "with Coulomb friction and the best force distribution"
        )
    if coul is None:
        return (
            "second order or dynamics: the simulated contact pattern has no first-order "
            "equilibrium (a finite rotation turns the normals, or the motion was not "
            "quasi-static)"
        )
    return "unbounded in first-order statics: the simulated contact pattern blocks the load"
