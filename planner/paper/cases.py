"""The paper's numerical examples (Makita & Makihara, section 4) as grasps to evaluate.

* 4.1.1: the square of side 2 (M0 = 1, uniform) with point fingers at edge midpoints, the seven
  cases of Table 1 (Fig. 1(a)-(b), Fig. 2(a)-(e));
* 4.1.2: the planar T pinched by a parallel-jaw gripper, two contacts per finger, upside down
  (Fig. 3(a)) and upright (Fig. 3(b));
* 4.2: the same T extruded in 3D, four contacts per finger (Fig. 5(a)-(b)).

Common parameters (section 4): mu = 0.3, tau_max = 40 N, Q_known = (0, -9.8, 0 ...) N.
The values the paper prints and the verified ones are kept side by side, with their source,
in one file, ``values.json`` beside this module (:func:`paper_values`): the printed ones are
shown next to the recomputed ones, the verified ones are what the tests hold the code to.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from cagegrasp.objects.polygons import (
    polygon_mass_properties,
    prism_inertia,
    square_polygon,
    t_polygon,
)
from cagegrasp.quality import Contact, Finger, Grasp

__all__ = [
    "PAPER_FRICTION",
    "PAPER_GRAVITY",
    "PAPER_TAU_MAX",
    "T_DEPTH",
    "PaperCase",
    "paper_cases",
    "paper_values",
    "square_case",
    "t_case_2d",
    "t_case_3d",
]

PAPER_FRICTION = 0.3
PAPER_TAU_MAX = 40.0
PAPER_GRAVITY = 9.8
PAPER_MASS = 1.0
#: Depth of the 3D T (along z), m; the paper gives none.  Contacts sit at z = +-T_DEPTH / 4.
T_DEPTH = 1.0

#: Edge-midpoint contacts of the square (section 4.1.1): position, inward normal, tangent.
SQUARE_CONTACTS = {
    "bottom": ((0.0, -1.0), (0.0, 1.0), (1.0, 0.0)),
    "left": ((-1.0, 0.0), (1.0, 0.0), (0.0, 1.0)),
    "top": ((0.0, 1.0), (0.0, -1.0), (1.0, 0.0)),
    "right": ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0)),
}

#: The seven cases of Table 1: which edges carry a finger, in the paper's numbering order.
SQUARE_CASES = {
    "fig1a": ("bottom", "left", "right"),
    "fig1b": ("left", "top", "right"),
    "fig2a": ("left", "right"),
    "fig2b": ("bottom", "top"),
    "fig2c": ("bottom", "top", "right"),
    "fig2d": ("bottom", "left", "top"),
    "fig2e": ("bottom", "left", "top", "right"),
}

SQUARE_TITLES = {
    "fig1a": "Fig. 1(a): without contacts on the top",
    "fig1b": "Fig. 1(b): without contacts on the bottom",
    "fig2a": "Fig. 2(a): pinching the object horizontally",
    "fig2b": "Fig. 2(b): pinching the object vertically",
    "fig2c": "Fig. 2(c): without contacts on the left side",
    "fig2d": "Fig. 2(d): without contacts on the right side",
    "fig2e": "Fig. 2(e): complete caging",
}


@dataclass(frozen=True)
class PaperCase:
    """One example: a key (``fig1a`` ...), a title, the grasp and the object's description."""

    key: str
    title: str
    grasp: Grasp
    object_note: str


def _planar_grasp(fingers, inertia) -> Grasp:
    """A planar grasp with the paper's mass, weight and friction."""
    return Grasp(
        fingers,
        mass=PAPER_MASS,
        inertia=inertia,
        known_wrench=[0.0, -PAPER_GRAVITY, 0.0],
        friction=PAPER_FRICTION,
    )


def square_case(key: str) -> PaperCase:
    """A Table 1 case of the square (``fig1a`` ... ``fig2e``)."""
    props = polygon_mass_properties(square_polygon(2.0), PAPER_MASS)
    fingers = []
    for edge in SQUARE_CASES[key]:
        p, n, t = SQUARE_CONTACTS[edge]
        fingers.append(
            Finger.prismatic([Contact(p, n, t)], joint=n, tau_max=PAPER_TAU_MAX, name=edge)
        )
    grasp = _planar_grasp(fingers, props.inertia)
    note = f"square, side 2 m, M0 = 1 kg, J0 = {props.inertia:.6g} kg m^2"
    return PaperCase(key, SQUARE_TITLES[key], grasp, note)


def _t_props():
    poly = t_polygon()
    props = polygon_mass_properties(poly, PAPER_MASS)
    return poly, props


def _t_note(props) -> str:
    stem = t_polygon()[0, 1]
    return (
        f"T: bar 4 x 1 m on a stem 2 x {-stem:.4g} m (COM on the junction), M0 = 1 kg, "
        f"J0 = {props.inertia:.6g} kg m^2"
    )


def _t_contacts(upright: bool, z: float | None):
    """Contacts of the two jaws on the T (section 4.1.2), optionally at depth ``z``."""
    sy = -1.0 if upright else 1.0  # Fig. 3(b): stem below the bar; Fig. 3(a): upside down
    jaws = []
    for side in (1.0, -1.0):  # finger 1 on +x (joint -x), finger 2 on -x (joint +x)
        stem = ((side * 1.0, sy * 0.075), (-side, 0.0), (0.0, 1.0))
        bar = ((side * 1.075, 0.0), (0.0, -sy), (1.0, 0.0))
        jaws.append((stem, bar, (-side, 0.0)))
    out = []
    for stem, bar, joint in jaws:
        contacts = []
        for p, n, t in (stem, bar):
            if z is None:
                contacts.append(Contact(p, n, t))
            else:
                for zz in (z, -z):
                    contacts.append(Contact((*p, zz), (*n, 0.0), (*t, 0.0)))
        j = joint if z is None else (*joint, 0.0)
        out.append((contacts, j))
    return out


def t_case_2d(upright: bool) -> PaperCase:
    """Fig. 3(a) (``upright=False``: upside down) or Fig. 3(b) (upright) in 2D."""
    _, props = _t_props()
    fingers = [
        Finger.prismatic(c, joint=j, tau_max=PAPER_TAU_MAX, name=f"jaw{i + 1}")
        for i, (c, j) in enumerate(_t_contacts(upright, None))
    ]
    grasp = _planar_grasp(fingers, props.inertia)
    key, title = (
        ("fig3b", "Fig. 3(b): pinching with support by the gripper")
        if upright
        else (
            "fig3a",
            "Fig. 3(a): pinching an upside-down object",
        )
    )
    return PaperCase(key, title, grasp, _t_note(props))


def t_case_3d(upright: bool, cone_edges: int = 8) -> PaperCase:
    """Fig. 5(a) (upside down) or Fig. 5(b) (upright): the T extruded, 4 contacts per finger."""
    _, props = _t_props()
    inertia = prism_inertia(props, T_DEPTH)
    fingers = [
        Finger.prismatic(c, joint=j, tau_max=PAPER_TAU_MAX, name=f"jaw{i + 1}")
        for i, (c, j) in enumerate(_t_contacts(upright, T_DEPTH / 4.0))
    ]
    grasp = Grasp(
        fingers,
        mass=PAPER_MASS,
        inertia=inertia,
        known_wrench=[0.0, -PAPER_GRAVITY, 0.0, 0.0, 0.0, 0.0],
        friction=PAPER_FRICTION,
        cone_edges=cone_edges,
    )
    key, title = (
        ("fig5b", "Fig. 5(b): 3D T, upright")
        if upright
        else (
            "fig5a",
            "Fig. 5(a): 3D T, upside down",
        )
    )
    diag = ", ".join(f"{x:.4g}" for x in np.diag(inertia))
    note = _t_note(props).replace("J0 = ", "planar J0 = ") + (
        f"; extruded {T_DEPTH:g} m along z, J0 = diag({diag}) kg m^2, "
        f"contacts at z = +-{T_DEPTH / 4:g} m, {cone_edges}-edge pyramids"
    )
    return PaperCase(key, title, grasp, note)


def paper_cases() -> list[PaperCase]:
    """Every example, in the paper's order: Table 1, Fig. 3(a)-(b), Fig. 5(a)-(b)."""
    cases = [square_case(k) for k in SQUARE_CASES]
    cases += [t_case_2d(False), t_case_2d(True), t_case_3d(False), t_case_3d(True)]
    return cases


def paper_values() -> dict:
    """The paper's values, printed and verified side by side, with their source.

    Returns
    -------
    dict
        ``{"source", "parameters", "tolerance": {"min", "sum_finite"}, "cases": {key:
        {"printed_min", "verified_min", "printed_sum_finite", "verified_sum_finite",
        "note"}}}`` (keys absent where the paper gives no value).
    """
    text = resources.files("cagegrasp.planner.paper").joinpath("values.json").read_text()
    return json.loads(text)


#: Finger geometry of the shipped square cases (m): tips of radius 0.05 on bodies 0.5 long.
SQUARE_CASE_TIP_RADIUS = 0.05
SQUARE_CASE_BODY = (0.05, 0.5)


def square_case_document(key: str) -> dict:
    """One Table 1 case as a grasps document: what ``cagegrasp plan square --midpoints``
    writes, restricted to the case's fingers (point fingers at the edge midpoints pushing
    along the inward normal, tau_max 40 N, mu 0.3, g = 9.8 m/s^2 along -y), with the key
    ``"case"`` added.  ``benchmarks/cases/square_KEY.grasps.json`` hold these."""
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import HandModel
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.sampler import edge_midpoints

    obj = builtin_object("square")
    edges = SQUARE_CASES[key]
    mid, normal = edge_midpoints(obj)
    wanted = [np.array(SQUARE_CONTACTS[e][0]) for e in edges]
    idx = [int(np.argmin(np.linalg.norm(mid - w, axis=1))) for w in wanted]
    radius, length = SQUARE_CASE_BODY
    hand = HandModel(
        f"paper-{len(edges)}",
        "spread",
        len(edges),
        SQUARE_CASE_TIP_RADIUS,
        radius,
        length,
        PAPER_TAU_MAX,
    )
    res = plan(
        obj,
        hand,
        samples=1,
        friction=PAPER_FRICTION,
        gravity=[0.0, -PAPER_GRAVITY],
        top=1,
        points=(mid[idx], normal[idx]),
        points_note=f"edge midpoints: {', '.join(edges)}",
    )
    doc = res.document()
    doc["case"] = key
    return doc
