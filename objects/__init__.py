"""Objects and hands: meshes (validated on intake, in their COM frame), planar polygons and
their mass properties, built-in objects by name, hand models.

Importing this package is cheap: trimesh is imported only where meshes are built or loaded.
"""

from cagegrasp.objects.builtin import (
    BUILTIN_OBJECTS,
    DEFAULT_OBJECT,
    builtin_object,
    describe_builtins,
    planar_object,
)
from cagegrasp.objects.hands import HAND_PRESETS, HandModel, hand_from_file, hand_preset
from cagegrasp.objects.loading import is_mesh_path, load_object, object_from_source
from cagegrasp.objects.meshes import (
    UNITS,
    Intake,
    MeshError,
    ObjectModel,
    load_mesh,
    object_from_mesh,
    polygon_prism,
)
from cagegrasp.objects.polygons import (
    PolygonMassProperties,
    polygon_mass_properties,
    prism_inertia,
    square_polygon,
    t_polygon,
)
from cagegrasp.objects.urdf_hand import (
    URDF_HAND_PRESETS,
    FingerChain,
    UrdfHandModel,
    urdf_hand_from_dict,
    urdf_hand_from_file,
    urdf_hand_preset,
)
from cagegrasp.objects.urdf_kinematics import KinematicHand, kinematic_hand

__all__ = [
    "BUILTIN_OBJECTS",
    "DEFAULT_OBJECT",
    "HAND_PRESETS",
    "UNITS",
    "URDF_HAND_PRESETS",
    "FingerChain",
    "HandModel",
    "Intake",
    "KinematicHand",
    "MeshError",
    "ObjectModel",
    "PolygonMassProperties",
    "UrdfHandModel",
    "builtin_object",
    "describe_builtins",
    "hand_from_file",
    "hand_preset",
    "is_mesh_path",
    "kinematic_hand",
    "load_mesh",
    "load_object",
    "object_from_mesh",
    "object_from_source",
    "planar_object",
    "polygon_mass_properties",
    "polygon_prism",
    "prism_inertia",
    "square_polygon",
    "t_polygon",
    "urdf_hand_from_dict",
    "urdf_hand_from_file",
    "urdf_hand_preset",
]
