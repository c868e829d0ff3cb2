"""Built-in objects by name (``cagegrasp objects`` lists them).

Planar objects (the paper's problems are planar) are polygons: the physics is 2D (wrench
``(fx, fy, mz)``), and a thin prism of the outline stands in for collision checks.  The paper's
square and T keep the paper's mass (1 kg) and size (side 2 m); the everyday objects are sized
for a robot hand and made of a water-like 1000 kg/m^3 unless a mass is given.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.objects.meshes import Intake, ObjectModel, object_from_mesh, polygon_prism
from cagegrasp.objects.polygons import polygon_mass_properties, square_polygon, t_polygon

__all__ = ["BUILTIN_OBJECTS", "DEFAULT_OBJECT", "builtin_object", "describe_builtins"]

#: The object ``cagegrasp plan`` uses when none is named.
DEFAULT_OBJECT = "box"


def _l_polygon():
    return np.array(
        [[0.0, 0.0], [0.08, 0.0], [0.08, 0.03], [0.03, 0.03], [0.03, 0.10], [0.0, 0.10]]
    )


def _cup_profile():
    # (radius, height) outline of a cup's wall and base, revolved about the z axis
    return np.array(
        [[0.0, 0.0], [0.04, 0.0], [0.04, 0.09], [0.035, 0.09], [0.035, 0.006], [0.0, 0.006]]
    )


#: name -> (description, planar?)
BUILTIN_OBJECTS = {
    "square": ("the paper's square (section 4.1.1): planar, side 2 m, 1 kg", True),
    "t": ("the paper's T (section 4.1.2): planar, bar 4 x 1 m on a 2 x 1.414 m stem, 1 kg", True),
    "square3d": ("the paper's square extruded 1 m: a 2 x 2 x 1 m box, 1 kg", False),
    "t3d": ("the paper's 3D T (section 4.2): the planar T extruded 1 m, 1 kg", False),
    "box": ("box 0.10 x 0.06 x 0.04 m, 240 g", False),
    "cylinder": ("cylinder, radius 0.03 m, height 0.10 m, 283 g", False),
    "sphere": ("sphere, radius 0.04 m (icosphere, 1280 faces), 268 g", False),
    "l": ("L-shaped bar (non-convex): 0.08 x 0.10 m outline, 0.03 m thick, extruded 0.03 m", False),
    "torus": ("ring (non-convex): torus, radii 0.05 m and 0.015 m, 219 g", False),
    "cup": ("cup without handle (non-convex): radius 0.04 m, height 0.09 m, 5 mm wall", False),
}


def describe_builtins() -> list[tuple[str, str]]:
    """``(name, description)`` of every built-in object, in a stable order."""
    return [(name, desc) for name, (desc, _) in BUILTIN_OBJECTS.items()]


def builtin_object(
    name: str, mass: float | None = None, density: float | None = None
) -> ObjectModel:
    """A built-in object in its COM frame.

    Parameters
    ----------
    name : str
        One of :data:`BUILTIN_OBJECTS`.
    mass, density : float, optional
        Override the default (kg; kg/m^3, or kg/m^2 for planar objects).
    """
    import trimesh

    if name not in BUILTIN_OBJECTS:
        raise InputError(
            f"unknown object {name!r}: not a file, and not a built-in "
            f"({', '.join(BUILTIN_OBJECTS)}; see 'cagegrasp objects')"
        )
    intake = Intake(units="m", mass=mass, density=density)
    if name in ("square", "t"):
        poly = square_polygon(2.0) if name == "square" else t_polygon()
        obj = planar_object(
            name, poly, mass=1.0 if mass is None and density is None else mass, density=density
        )
        return replace(obj, intake=intake)
    if name in ("square3d", "t3d"):
        poly = square_polygon(2.0) if name == "square3d" else t_polygon()
        mesh = polygon_prism(poly, 1.0)
        mass = 1.0 if mass is None and density is None else mass
    elif name == "box":
        mesh = trimesh.creation.box((0.10, 0.06, 0.04))
    elif name == "cylinder":
        mesh = trimesh.creation.cylinder(0.03, 0.10, sections=48)
    elif name == "sphere":
        mesh = trimesh.creation.icosphere(3, 0.04)
    elif name == "l":
        mesh = polygon_prism(_l_polygon(), 0.03)
    elif name == "torus":
        mesh = trimesh.creation.torus(0.05, 0.015, major_sections=48, minor_sections=24)
    else:  # cup
        mesh = trimesh.creation.revolve(_cup_profile(), sections=48)
    obj = object_from_mesh(
        mesh, name=name, source=f"builtin:{name}", intake=Intake(mass=mass, density=density)
    )
    return replace(obj, notes=[], intake=intake)


def planar_object(
    name: str,
    polygon: np.ndarray,
    mass: float | None = None,
    density: float | None = None,
) -> ObjectModel:
    """A planar object from its outline (m); ``density`` in kg/m^2.

    The returned model has ``dimension = 2``, ``polygon`` in the COM frame, the scalar polar
    inertia, and ``mesh``: a prism of the outline, 20 % of its size thick, for collision checks.
    """
    poly = np.asarray(polygon, dtype=float)
    area_props = polygon_mass_properties(poly, 1.0)
    if mass is None:
        rho = 1.0 if density is None else float(density)
        if not (math.isfinite(rho) and rho > 0):
            raise InputError(f"density must be > 0, got {density!r}")
        mass = rho * area_props.area
    props = polygon_mass_properties(poly, float(mass))
    local = poly - props.com
    size = float(np.max(local.max(axis=0) - local.min(axis=0)))
    mesh = polygon_prism(local, 0.2 * size)
    return ObjectModel(
        name=name,
        dimension=2,
        mesh=mesh,
        mass=props.mass,
        inertia=np.asarray(props.inertia),
        com_in_file=props.com,
        scale=1.0,
        source=f"builtin:{name}",
        polygon=local,
    )
