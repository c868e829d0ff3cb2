"""A MuJoCo model of a grasp, written from its spec alone (contacts, normals, friction, finger
joints and force limits, mass and inertia), for the physics check of the measure.

* The object: one body at the origin with the grasp's mass and inertia about its COM, on
  planar joints (slide x, slide y, hinge z) for a planar grasp, a free joint in 3D.  Its
  surface is represented at each contact by a thin plate whose outer face passes through the
  contact point with the contact's normal (the measure is first order: only the local
  surface matters).
* Each finger: a body on one slide joint along the finger's axis, carrying a sphere at each
  of its contacts, touching the plate; driven by a position servo whose force is capped at
  ``[0, tau_max]`` (a position-controlled finger: capped at a force far above the rest), its
  set-point just inside the object.  Fingers have no gravity (compensated).
* Gravity is off; the known wrench and the disturbance are applied at the COM
  (``xfrc_applied``).

The model is written in *reference units*: lengths, masses and forces rescaled so that the
grasp has the size, mass and finger force of the paper's square (:data:`REFERENCE`: contacts
1 m from the COM, 1 kg, 40 N).  The settings (:data:`SETTINGS`) were tuned there, and they
carry over to a 6 cm, 0.24 kg box only in those units: the time constants scale with
``sqrt(m L / F)``, and MuJoCo has dimensional constants of its own (the impedance width of
``solimp`` is 1 mm, the solver tolerances are absolute).  Loads are converted back to N on the
way out.

The settings decide whether the simulation is quasi-static enough to compare with the measure;
each carries its reason (measured, see the project's physics notes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cagegrasp.errors import ExtraMissingError, InputError

__all__ = ["REFERENCE", "SETTINGS", "GraspModel", "build_model"]

#: The reference scale of the simulation (the paper's square, on which :data:`SETTINGS` were
#: tuned): the largest contact distance from the COM, the object's mass, and the largest finite
#: finger force limit (the weight, when every finger is position-controlled).
REFERENCE = {"size_m": 1.0, "mass_kg": 1.0, "force_N": 40.0}

#: Simulation settings, with the reason for each value.
SETTINGS = {
    # <= 1 ms: at 2 ms the stiff finger servos go unstable
    "timestep_s": 0.001,
    # static friction without creep: at the default 1 it creeps (-71 %); with the object's
    # damping below, 100 to 10,000 agree within 0.5 points (benchmarks: sensitivity)
    "impratio": 1000.0,
    # contact time constant: the default 0.02 is too soft (median -19.5 %, worst -70 %)
    "contact_timeconst_s": 0.005,
    # implicit treatment of the servos' damping: explicit Euler cannot take kv / m
    "integrator": "implicitfast",
    # stiff servos: a finger goes from 0 to tau_max within a fraction of the detection
    # threshold (soft servos and pure force control fail)
    "servo_kp_N_per_m": 1e5,
    "servo_kv_N_s_per_m": 400.0,
    # passive damping of the finger joints: a settling preload does not stay in a finger
    "finger_damping_N_s_per_m": 100.0,
    # passive damping of the object's joints, per kg of the object (N s/m, N m s/rad): it
    # stops the slow creep of soft static friction at the edge of the cone, which otherwise
    # makes slower ramps read lower (Fig. 1(b)'s weakest direction: -16 % at a 30x slower
    # ramp without it, +0.5 % with it)
    "object_damping_per_kg": 100.0,
    # finger mass, as a fraction of the object's: heavy enough for a stiff contact
    "finger_mass_fraction": 0.05,
    # fingertip radius and set-point depth, as fractions of the grasp's size (the largest
    # contact distance from the COM): a 2 m square gets 1 cm tips 2 mm deep
    "tip_radius_fraction": 0.007,
    "setpoint_fraction": 0.0014,
    # force cap of a position-controlled finger, as a multiple of the grasp's force scale
    "position_cap_factor": 1e3,
}


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise ExtraMissingError(
            "validate and simulate need MuJoCo: pip install 'cagegrasp[physics]'"
        ) from None
    return mujoco


def _quat_z_to(n: np.ndarray, mujoco) -> np.ndarray:
    """The quaternion (w, x, y, z) of a rotation taking +z to ``n``."""
    z = n / np.linalg.norm(n)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).ravel())
    return q


@dataclass
class GraspModel:
    """A compiled model and what the protocol needs to read it.

    Attributes
    ----------
    model : mujoco.MjModel
    object_body : int
    points : ndarray, shape (M, 3)
        Contact points in the object's frame (the COM frame at rest), m.
    size : float
        The grasp's size (largest contact distance from the COM), reference m.
    force_scale : float
        A force scale of the grasp (the known wrench, the finite finger limits), reference N.
    setpoint : float
        Finger set-point depth, reference m.
    planar : bool
    length_unit, mass_unit, force_unit : float
        Reference units per SI unit: a length of ``x`` m is ``x * length_unit`` in the
        model.
    """

    model: object
    object_body: int
    points: np.ndarray
    size: float
    force_scale: float
    setpoint: float
    planar: bool
    length_unit: float
    mass_unit: float
    force_unit: float

    def wrench_to_model(self, w: np.ndarray) -> np.ndarray:
        """A wrench in N, N m (shape (3,) planar or (6,)) in reference units."""
        w = np.asarray(w, dtype=float).copy()
        d = 2 if self.planar else 3
        w[:d] *= self.force_unit
        w[d:] *= self.force_unit * self.length_unit
        return w


def _lift(v: np.ndarray) -> np.ndarray:
    return np.append(v, 0.0) if v.shape == (2,) else v


def _check_prismatic(grasp) -> None:
    """The model's fingers slide on one joint: refuse any other finger kinematics."""
    for i, f in enumerate(grasp.fingers):
        jac = np.asarray(f.jacobians, dtype=float)
        name = f.name or f"finger {i}"
        if (
            jac.shape[2] != 1
            or not np.allclose(jac, jac[:1], atol=1e-9)
            or abs(float(np.linalg.norm(jac[0, :, 0])) - 1.0) > 1e-9
        ):
            raise InputError(
                f"{name}: the physics check models prismatic fingers only (one joint along "
                f"a unit axis, the same at every contact); this one has {jac.shape[2]} "
                "joint(s) or another Jacobian"
            )


def build_model(grasp, settings: dict | None = None) -> GraspModel:
    """The MuJoCo model of a :class:`~cagegrasp.quality.Grasp` (module docstring).

    Raises
    ------
    InputError
        A finger is not prismatic (one joint, the same axis at every contact).
    ExtraMissingError
        MuJoCo is not installed.
    """
    _check_prismatic(grasp)
    mujoco = _mujoco()
    s = {**SETTINGS, **(settings or {})}
    planar = grasp.dimension == 2
    pts_si = np.array([_lift(c.position) for c in grasp.contacts])
    size_si = max(float(np.max(np.linalg.norm(pts_si, axis=1))), 1e-6)
    finite = grasp.tau_max[np.isfinite(grasp.tau_max)]
    d = grasp.dimension
    force_si = (
        float(finite.max())
        if finite.size
        else max(float(np.abs(grasp.known_wrench[:d]).max()), 9.81 * grasp.mass)
    )
    lu = REFERENCE["size_m"] / size_si
    mass_u = REFERENCE["mass_kg"] / grasp.mass
    fu = REFERENCE["force_N"] / force_si
    pts = pts_si * lu
    size = size_si * lu
    tip = s["tip_radius_fraction"] * size
    finite = finite * fu
    known = np.abs(grasp.known_wrench[:d]).max() * fu if grasp.known_wrench.size else 0.0
    force_scale = max(1.0, float(known), float(finite.sum()))
    plates = []
    half = 0.15 * size  # wide enough for the slips before break-away
    thick = 0.01 * size
    for k, c in enumerate(grasp.contacts):
        p, n = _lift(c.position) * lu, _lift(c.normal)
        centre = p + 0.5 * thick * n
        q = _quat_z_to(n, mujoco)
        plates.append(
            f'<geom name="plate{k}" type="box" size="{half} {half} {0.5 * thick}" '
            f'pos="{_v(centre)}" quat="{_v(q)}" mass="0"/>'
        )
    m0 = grasp.mass * mass_u
    if planar:
        j0 = float(grasp.inertia) * mass_u * lu**2
        joints = (
            '<joint name="ox" type="slide" axis="1 0 0"/>'
            '<joint name="oy" type="slide" axis="0 1 0"/>'
            '<joint name="oz" type="hinge" axis="0 0 1"/>'
        )
        inertial = f'<inertial pos="0 0 0" mass="{m0}" diaginertia="{j0} {j0} {j0}"/>'
    else:
        joints = '<freejoint name="obj"/>'
        inertia = np.asarray(grasp.inertia) * mass_u * lu**2
        full = (
            f"{inertia[0, 0]} {inertia[1, 1]} {inertia[2, 2]} "
            f"{inertia[0, 1]} {inertia[0, 2]} {inertia[1, 2]}"
        )
        inertial = f'<inertial pos="0 0 0" mass="{m0}" fullinertia="{full}"/>'
    fingers, actuators = [], []
    fm = s["finger_mass_fraction"] * m0
    for i, f in enumerate(grasp.fingers):
        axis = _lift(f.jacobians[0, :, 0])
        spheres = []
        for c in f.contacts:
            centre = _lift(c.position) * lu - tip * _lift(c.normal)
            spheres.append(
                f'<geom type="sphere" size="{tip}" pos="{_v(centre)}" '
                f'mass="{fm / len(f.contacts)}"/>'
            )
        fingers.append(
            f'<body name="finger{i}"><joint name="j{i}" type="slide" axis="{_v(axis)}" '
            f'damping="{s["finger_damping_N_s_per_m"]}"/>{"".join(spheres)}</body>'
        )
        tau = float(f.tau_max[0]) * fu
        cap = tau if np.isfinite(tau) else s["position_cap_factor"] * force_scale
        actuators.append(
            f'<position joint="j{i}" kp="{s["servo_kp_N_per_m"]}" '
            f'kv="{s["servo_kv_N_s_per_m"]}" forcerange="0 {cap}" forcelimited="true" '
            f'ctrlrange="{-size} {size}" ctrllimited="true"/>'
        )
    xml = (
        f'<mujoco><option timestep="{s["timestep_s"]}" impratio="{s["impratio"]}" '
        f'cone="elliptic" gravity="0 0 0" integrator="{s["integrator"]}"/>'
        f'<default><geom solref="{s["contact_timeconst_s"]} 1" condim="3" '
        f'friction="{grasp.friction} 0 0"/></default>'
        f'<worldbody><body name="object">{joints}{inertial}{"".join(plates)}</body>'
        f"{''.join(fingers)}</worldbody><actuator>{''.join(actuators)}</actuator></mujoco>"
    )
    model = mujoco.MjModel.from_xml_string(xml)
    body = model.body("object").id
    start, count = model.body_dofadr[body], model.body_dofnum[body]
    model.dof_damping[start : start + count] = s["object_damping_per_kg"] * m0
    return GraspModel(
        model=model,
        object_body=model.body("object").id,
        points=pts,
        size=size,
        force_scale=force_scale,
        setpoint=s["setpoint_fraction"] * size,
        planar=planar,
        length_unit=lu,
        mass_unit=mass_u,
        force_unit=fu,
    )


def _v(a) -> str:
    """Numbers as MJCF writes them (any shape, flattened)."""
    return " ".join(f"{float(x):.12g}" for x in np.ravel(a))
