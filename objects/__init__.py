"""Objects: planar polygons and their mass properties (meshes and hands come with the planner).

Importing this package is cheap; mesh support (trimesh) is imported only where it is used.
"""

from cagegrasp.objects.polygons import (
    PolygonMassProperties,
    polygon_mass_properties,
    prism_inertia,
    square_polygon,
    t_polygon,
)

__all__ = [
    "PolygonMassProperties",
    "polygon_mass_properties",
    "prism_inertia",
    "square_polygon",
    "t_polygon",
]
