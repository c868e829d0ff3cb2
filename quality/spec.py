"""The grasp spec: the JSON input of ``cagegrasp evaluate`` (documented in the README).

::

    {"dimension": 2 | 3,
     "mass": 1.0,                      kg, > 0
     "inertia": 0.6667 | [[..], ..],   kg m^2 about the COM: a number (2D) or 3x3 (3D)
     "com": [..],                      optional, default the origin; positions share its frame
     "known_wrench": [..],             N, N m, about the COM: 3 (2D) or 6 (3D) numbers
     "friction": 0.3,                  Coulomb mu >= 0
     "cone_edges": 8,                  optional, 3D only: friction pyramid edges (>= 3)
     "tau_max": 40.0 | null,           optional default for fingers; null: position-controlled
     "fingers": [{"joint": [..],       unit direction the finger's prismatic joint pushes
                  "tau_max": 40.0 | null,   optional, overrides the default
                  "name": "...",            optional
                  "contacts": [{"position": [..], "normal": [.. inward ..],
                                "tangent": [..]}]}],   tangent optional
     -- or, for a finger of L joints (eq. 2), instead of "joint":
                 {"jacobians": [[[..L..] x d] per contact],  J_k: contact velocity per
                                                         unit joint motion (closing positive)
                  "tau_max": [.. L ..] | 40.0 | null,   per joint (null: position-controlled)
                                   (L = 0, rows [], tau_max []: a body that cannot move, a palm)
                  "tau_min": [.. L ..],     optional, <= 0 (default 0); < 0: a held joint,
                                            position-controlled within [tau_min, tau_max]
                  "joint_names": [.. L ..], ...}        optional labels
     "directions": "paper" | "uniform:N" | "uniform:N:SEED" | [[..], ..],   optional
     "name": "..."}                    optional label

Every problem raises :class:`cagegrasp.SpecError` naming the place, e.g.
``fingers[1].contacts[0].normal``.
Unknown keys are errors (a typo must not silently fall back to a default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cagegrasp.checks import is_integer, short_repr
from cagegrasp.errors import InputError, SpecError
from cagegrasp.quality.directions import parse_directions
from cagegrasp.quality.grasp import Contact, Finger, Grasp, _contact_values
from cagegrasp.validate import check_keys, floats, matrix, number, required, vector

__all__ = ["ParsedSpec", "grasp_to_spec", "parse_spec"]

_TOP_KEYS = {
    "dimension",
    "mass",
    "inertia",
    "com",
    "known_wrench",
    "friction",
    "cone_edges",
    "tau_max",
    "fingers",
    "directions",
    "name",
}
_REQUIRED = ("dimension", "mass", "inertia", "known_wrench", "friction", "fingers")
_FINGER_KEYS = {"joint", "jacobians", "joint_names", "tau_max", "tau_min", "contacts", "name"}
_CONTACT_KEYS = {"position", "normal", "tangent"}


@dataclass(frozen=True)
class ParsedSpec:
    """A validated spec: the grasp (positions in the COM frame), directions, COM and name."""

    grasp: Grasp
    directions: np.ndarray
    com: np.ndarray
    name: str | None = None


def _tau(value, where: str) -> float:
    if value is None:
        return math.inf
    tau = number(value, where, SpecError)
    if tau < 0:
        raise SpecError(f"must be >= 0 (null: position-controlled), got {value!r}", where)
    return tau


def parse_spec(obj) -> ParsedSpec:
    """Validate a spec (a decoded JSON object) and build the grasp.

    Parameters
    ----------
    obj : dict
        See the module docstring.

    Returns
    -------
    ParsedSpec

    Raises
    ------
    SpecError
        On any problem, naming where it is.
    """
    check_keys(obj, _TOP_KEYS, "", SpecError, name_key=True)
    for key in _REQUIRED:
        required(obj, key, "", SpecError)
    dim = obj["dimension"]
    if isinstance(dim, bool) or not isinstance(dim, int) or dim not in (2, 3):
        raise SpecError(f"must be 2 or 3, got {short_repr(dim)}", "dimension")
    nw = 3 if dim == 2 else 6

    mass = number(obj["mass"], "mass", SpecError)
    if mass <= 0:
        raise SpecError(f"must be > 0, got {obj['mass']!r}", "mass")
    inertia: float | np.ndarray
    if dim == 2:
        inertia = number(obj["inertia"], "inertia", SpecError)
        if inertia <= 0:
            raise SpecError(f"must be > 0, got {obj['inertia']!r}", "inertia")
    else:
        inertia = matrix(obj["inertia"], 3, "inertia", SpecError)
        scale = float(np.linalg.norm(inertia))
        if scale == 0 or np.linalg.norm(inertia - inertia.T) > 1e-8 * scale:
            raise SpecError("not symmetric", "inertia")
        if np.linalg.eigvalsh(0.5 * (inertia + inertia.T))[0] <= 0:
            raise SpecError("not positive definite", "inertia")

    com_list = floats(obj["com"], dim, "com", SpecError) if "com" in obj else [0.0] * dim
    com = np.array(com_list)
    wrench = vector(obj["known_wrench"], nw, "known_wrench", SpecError)
    mu = number(obj["friction"], "friction", SpecError)
    if mu < 0:
        raise SpecError(f"must be >= 0, got {obj['friction']!r}", "friction")
    edges = 8
    if "cone_edges" in obj:
        if dim == 2:
            raise SpecError("applies to 3D only (a 2D friction cone has 2 edges)", "cone_edges")
        e = obj["cone_edges"]
        if not is_integer(e, 3):
            raise SpecError(f"must be an integer >= 3, got {short_repr(e)}", "cone_edges")
        edges = e
    has_default_tau = "tau_max" in obj
    default_tau = _tau(obj["tau_max"], "tau_max") if has_default_tau else None

    fingers_obj = obj["fingers"]
    if not isinstance(fingers_obj, list) or not fingers_obj:
        raise SpecError("expected a non-empty list of fingers", "fingers")
    fingers = []
    stacked: list[list[float]] = []  # every contact's numbers, in the grasp's order
    for i, f in enumerate(fingers_obj):
        fw = f"fingers[{i}]"
        check_keys(f, _FINGER_KEYS, fw, SpecError, name_key=True)
        required(f, "contacts", fw, SpecError)
        if "joint" not in f and "jacobians" not in f:
            raise SpecError("missing key 'joint' (a prismatic finger; or 'jacobians')", fw)
        if "joint" in f and "jacobians" in f:
            raise SpecError("give 'joint' (a prismatic finger) or 'jacobians', not both", fw)
        joint = None
        if "joint" in f:
            jw = f"{fw}.joint"
            joint = floats(f["joint"], dim, jw, SpecError)
            if not any(joint):
                raise SpecError("zero vector", jw)
            if "tau_min" in f:
                raise SpecError("applies to 'jacobians' fingers (held joints)", f"{fw}.tau_min")
        if "tau_max" in f:
            tau = f["tau_max"]
            if joint is not None or not isinstance(tau, list):
                tau = _tau(tau, f"{fw}.tau_max")
            else:
                tau = [_tau(t, f"{fw}.tau_max[{j}]") for j, t in enumerate(tau)]
        elif has_default_tau:
            tau = default_tau
        else:
            raise SpecError(
                "no tau_max (give it here or at the top level; null means position-controlled)",
                fw,
            )
        name = f.get("name")
        if name is not None and not isinstance(name, str):
            raise SpecError(f"expected a string, got {short_repr(name)}", f"{fw}.name")
        contacts_obj = f["contacts"]
        if not isinstance(contacts_obj, list) or not contacts_obj:
            raise SpecError("expected a non-empty list of contacts", f"{fw}.contacts")
        contacts = []
        for j, c in enumerate(contacts_obj):
            cw = f"{fw}.contacts[{j}]"
            check_keys(c, _CONTACT_KEYS, cw, SpecError, name_key=True)
            position = required(c, "position", cw, SpecError)
            normal = required(c, "normal", cw, SpecError)
            # (numbers as Python floats: the same checks and bits as vector and nonzero, and
            # _contact_values normalises them as the constructor does)
            p = floats(position, dim, f"{cw}.position", SpecError)
            p = [a - b for a, b in zip(p, com_list, strict=True)]
            n = floats(normal, dim, f"{cw}.normal", SpecError)
            if not any(n):
                raise SpecError("zero vector", f"{cw}.normal")
            t = None
            if "tangent" in c:
                t = floats(c["tangent"], dim, f"{cw}.tangent", SpecError)
                if not any(t):
                    raise SpecError("zero vector", f"{cw}.tangent")
            try:
                values = _contact_values(p, n, t)
            except InputError as exc:
                raise SpecError(str(exc).removeprefix("contact "), cw) from None
            contacts.append(Contact._from_values(values, dim))
            stacked.append(values)
        if joint is not None:
            fingers.append(Finger._prismatic_floats(tuple(contacts), joint, tau, name))
        else:
            fingers.append(_jacobian_finger(f, contacts, tau, dim, name, fw))

    try:
        directions = parse_directions(obj.get("directions", "paper"), dim)
    except InputError as exc:  # "directions: ..." or "directions[3]: ...": said once
        where, _, what = str(exc).partition(": ")
        if not (where.startswith("directions") and what):
            where, what = "directions", str(exc)
        raise SpecError(what, where) from None
    try:
        grasp = Grasp._from_checked(tuple(fingers), mass, inertia, wrench, mu, edges)
    except InputError as exc:
        raise SpecError(str(exc).removeprefix("grasp: "), None) from None
    grasp._stack_from(stacked)
    name = obj.get("name")
    if name is not None and not isinstance(name, str):
        raise SpecError(f"expected a string, got {short_repr(name)}", "name")
    return ParsedSpec(grasp, directions, com, name)


def _jacobian_finger(f: dict, contacts, tau, dim: int, name, fw: str) -> Finger:
    """A finger of the general form (``jacobians``, per-joint ``tau_max``)."""
    jac_obj = f["jacobians"]
    if not isinstance(jac_obj, list) or len(jac_obj) != len(contacts):
        raise SpecError(
            f"expected one {dim}xL matrix per contact ({len(contacts)})", f"{fw}.jacobians"
        )
    mats = []
    width: int | None = None
    for j, m in enumerate(jac_obj):
        jw = f"{fw}.jacobians[{j}]"
        if not isinstance(m, list) or len(m) != dim:
            raise SpecError(f"expected a {dim}xL matrix (a list of {dim} rows)", jw)
        rows = []
        for r, row in enumerate(m):
            if not isinstance(row, list):  # [] rows: a body without joints (a palm)
                raise SpecError("expected a list of numbers", f"{jw}[{r}]")
            width = len(row) if width is None else width
            rows.append(vector(row, width, f"{jw}[{r}]", SpecError))
        mats.append(np.array(rows))
    assert width is not None  # one matrix per contact, and a finger has contacts
    jac = np.array(mats).reshape(len(mats), dim, width)
    if isinstance(tau, list):
        if len(tau) != width:
            raise SpecError(f"expected {width} limits (one per joint)", f"{fw}.tau_max")
        tau_arr = np.array(tau, dtype=float)
    else:
        tau_arr = np.full(width, tau, dtype=float)
    tau_min = None
    if "tau_min" in f:
        low = f["tau_min"]
        if not isinstance(low, list) or len(low) != width:
            raise SpecError(f"expected {width} numbers (one per joint)", f"{fw}.tau_min")
        tau_min = vector(low, width, f"{fw}.tau_min", SpecError)
    names = f.get("joint_names")
    if names is not None and (
        not isinstance(names, list)
        or len(names) != width
        or not all(isinstance(x, str) for x in names)
    ):
        raise SpecError(f"expected {width} joint names", f"{fw}.joint_names")
    try:
        return Finger(contacts, jac, tau_arr, name, tau_min=tau_min)
    except InputError as exc:
        raise SpecError(str(exc).removeprefix("finger: "), fw) from None


def grasp_to_spec(
    grasp: Grasp,
    directions="paper",
    name: str | None = None,
) -> dict:
    """The spec of a grasp (COM at the origin): a finger of one prismatic joint (every
    contact's Jacobian the same unit axis) as ``joint``, any other as ``jacobians``.

    ``parse_spec(grasp_to_spec(g))`` rebuilds the same grasp.
    """
    fingers = []
    for f in grasp.fingers:
        assert f.tau_min is not None  # set by Finger.__post_init__
        axis = f.jacobians[0, :, 0] if f.num_joints == 1 else None
        prismatic = (
            axis is not None
            and abs(float(np.linalg.norm(axis)) - 1.0) < 1e-12
            and np.array_equal(f.jacobians, np.repeat(f.jacobians[:1], len(f.contacts), axis=0))
            and not np.any(f.tau_min < 0)
        )
        if prismatic and axis is not None:
            entry = {
                "joint": axis.tolist(),
                "tau_max": None if math.isinf(f.tau_max[0]) else float(f.tau_max[0]),
            }
        else:
            entry = {
                "jacobians": f.jacobians.tolist(),
                "tau_max": [None if math.isinf(t) else float(t) for t in f.tau_max],
            }
            if np.any(f.tau_min < 0):
                entry["tau_min"] = f.tau_min.tolist()
        entry.update(
            {
                "contacts": [
                    {
                        "position": c.position.tolist(),
                        "normal": c.normal.tolist(),
                        "tangent": c.tangents[0].tolist(),  # the first tangent: t1
                    }
                    for c in f.contacts
                ],
            }
        )
        if f.name is not None:
            entry["name"] = f.name
        fingers.append(entry)
    spec = {
        "dimension": grasp.dimension,
        "mass": grasp.mass,
        "inertia": float(grasp.inertia) if grasp.dimension == 2 else grasp.inertia.tolist(),
        "known_wrench": grasp.known_wrench.tolist(),
        "friction": grasp.friction,
        "fingers": fingers,
    }
    if grasp.dimension == 3:
        spec["cone_edges"] = grasp.cone_edges
    if isinstance(directions, str):
        spec["directions"] = directions
    else:
        spec["directions"] = np.asarray(directions, dtype=float).tolist()
    if name is not None:
        spec["name"] = name
    return spec
