"""Planar objects: simple polygons, their mass properties and the paper's shapes.

Units: lengths in m, mass in kg, inertia in kg m^2.  A uniform density is assumed.  For a
polygon extruded along z (a prism) the 3D inertia tensor follows from the same area moments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cagegrasp.errors import InputError

__all__ = [
    "PolygonMassProperties",
    "polygon_mass_properties",
    "prism_inertia",
    "square_polygon",
    "t_polygon",
]


@dataclass(frozen=True)
class PolygonMassProperties:
    """Mass properties of a uniform polygon.

    Attributes
    ----------
    area : float
        m^2.
    com : ndarray, shape (2,)
        Centre of mass in the polygon's frame, m.
    second_moments : ndarray, shape (2, 2)
        ``[[<x^2>, <xy>], [<xy>, <y^2>]]`` about the COM per unit mass, m^2.
    mass : float
        kg.
    inertia : float
        Polar moment about the COM, ``mass (<x^2> + <y^2>)``, kg m^2.
    """

    area: float
    com: np.ndarray
    second_moments: np.ndarray
    mass: float
    inertia: float


def polygon_mass_properties(vertices, mass: float) -> PolygonMassProperties:
    """Area, centroid and second moments of a simple polygon (shoelace formulas).

    Parameters
    ----------
    vertices : array_like, shape (V, 2)
        Vertices in order (either orientation), m.
    mass : float
        kg, > 0.

    Returns
    -------
    PolygonMassProperties
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise InputError(f"polygon: expected at least 3 vertices of 2 numbers, got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError("polygon: vertices not finite")
    if not (math.isfinite(mass) and mass > 0):
        raise InputError(f"polygon: mass must be > 0, got {mass!r}")
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = 0.5 * cross.sum()
    if abs(a) < 1e-12 * max(1.0, float(np.abs(v).max()) ** 2):
        raise InputError("polygon: zero area")
    cx = ((x + xn) * cross).sum() / (6 * a)
    cy = ((y + yn) * cross).sum() / (6 * a)
    ixx = ((x * x + x * xn + xn * xn) * cross).sum() / (12 * a)  # <x^2> about the origin
    iyy = ((y * y + y * yn + yn * yn) * cross).sum() / (12 * a)
    ixy = ((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross).sum() / (24 * a)
    mom = np.array([[ixx - cx * cx, ixy - cx * cy], [ixy - cx * cy, iyy - cy * cy]])
    return PolygonMassProperties(
        area=abs(a),
        com=np.array([cx, cy]),
        second_moments=mom,
        mass=float(mass),
        inertia=float(mass * (mom[0, 0] + mom[1, 1])),
    )


def prism_inertia(props: PolygonMassProperties, depth: float) -> np.ndarray:
    """Inertia tensor about the COM of the polygon extruded by ``depth`` along z.

    Returns
    -------
    J : ndarray, shape (3, 3)
        kg m^2, with the prism centred on z = 0.
    """
    m = props.mass
    s = props.second_moments
    zz = depth * depth / 12.0
    return m * np.array(
        [
            [s[1, 1] + zz, -s[0, 1], 0.0],
            [-s[0, 1], s[0, 0] + zz, 0.0],
            [0.0, 0.0, s[0, 0] + s[1, 1]],
        ]
    )


def square_polygon(side: float = 2.0) -> np.ndarray:
    """The paper's square (section 4.1.1: side 2), centred on the origin; shape (4, 2)."""
    h = side / 2.0
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])


def t_polygon(
    bar_width: float = 4.0,
    bar_thickness: float = 1.0,
    stem_width: float = 2.0,
    stem_length: float | None = None,
) -> np.ndarray:
    """An upright T: a bar on ``0 <= y <= bar_thickness`` over a stem on ``-stem_length <= y <= 0``.

    The paper (section 4.1.2) gives no dimensions, only contact points: the stem's sides at
    ``x = +-1`` and the underside of the bar at ``y = 0`` (``x = +-1.075``), all relative to the
    centre of mass.  So the stem is 2 wide and the COM lies on the bar-stem junction, which
    fixes ``stem_length = bar_thickness * sqrt(bar_width / stem_width)``: the default.

    Returns
    -------
    vertices : ndarray, shape (8, 2), counter-clockwise
    """
    if stem_length is None:
        stem_length = bar_thickness * math.sqrt(bar_width / stem_width)
    a, s = bar_width / 2.0, stem_width / 2.0
    return np.array(
        [
            [-s, -stem_length],
            [s, -stem_length],
            [s, 0.0],
            [a, 0.0],
            [a, bar_thickness],
            [-a, bar_thickness],
            [-a, 0.0],
            [-s, 0.0],
        ]
    )
