"""The collision bodies of a URDF hand's links (python-fcl): each body's shape, the surface
points its contact patches are found from, and which finger moves it.

Frames: every placement here is in the palm frame (m, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file
from cagegrasp.objects.hulls import sphere_directions

if TYPE_CHECKING:
    from cagegrasp.objects.urdf_hand import UrdfHandModel

__all__ = ["SURFACE_GRID", "SURFACE_POINTS", "LinkGeometry", "link_geometry", "link_thinnest"]

#: Points sampled on each side of a box face (and per ring of other primitives) for the
#: contact patches: a 7 x 7 grid finds the corners of a flat contact and resolves a curved one
#: to a seventh of the link's size.
SURFACE_GRID = 7

#: Points sampled on a sphere or on a mesh link (a fixed low-discrepancy set, so that the same
#: hand always gives the same contacts).
SURFACE_POINTS = 400


@dataclass(frozen=True, eq=False)
class LinkGeometry:
    """One collision body of a link.

    Attributes
    ----------
    name : str
        The URDF geometry's name (``LINK_k``).
    link : str
        Its link.
    finger : int
        The finger moving it, ``-1`` for the palm.
    joint : int
        pinocchio joint id of its parent joint (0: fixed to the palm).
    carrier : int
        Index, in its finger's chain, of the last chain joint it moves with (the chain joint
        at or above ``joint``); ``-1`` for the palm.
    shape : str
        ``box``, ``sphere``, ``cylinder``, ``capsule`` or ``mesh``.
    size : ndarray
        Box: full sizes (3,); sphere: (radius,); cylinder, capsule: (radius, length); mesh:
        (scale x, y, z).
    samples : ndarray, shape (S, 3)
        Surface points in the geometry's own frame, m.
    corners : ndarray, shape (C, 3)
        Points bounding it from below in any direction (box corners, mesh vertices, ...);
        with ``radius`` the table test.
    radius : float
        Added to ``corners`` (sphere, capsule), m.
    fcl_geometry : object
        The python-fcl geometry.
    vertices, faces : ndarray or None
        A mesh's, for drawing.
    """

    name: str
    link: str
    finger: int
    joint: int
    carrier: int
    shape: str
    size: np.ndarray
    samples: np.ndarray
    corners: np.ndarray
    radius: float
    fcl_geometry: object
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


def _box_samples(size: np.ndarray) -> np.ndarray:
    g = np.linspace(-0.5, 0.5, SURFACE_GRID)
    grid_a, grid_b = np.meshgrid(g, g, indexing="ij")
    a, b = grid_a.ravel(), grid_b.ravel()
    pts = []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        for side in (-0.5, 0.5):
            p = np.zeros((len(a), 3))
            p[:, axis] = side
            p[:, u], p[:, v] = a, b
            pts.append(p)
    return np.unique(np.vstack(pts), axis=0) * size


def _round_samples(radius: float, length: float, caps: str) -> np.ndarray:
    """A cylinder's (flat caps) or a capsule's (round caps) surface points, axis z."""
    rings = max(SURFACE_GRID, math.ceil(length / max(radius, 1e-9) * 3))
    ang = np.linspace(0, 2 * math.pi, 4 * SURFACE_GRID, endpoint=False)
    zs = np.linspace(-0.5 * length, 0.5 * length, rings)
    side = np.array([[radius * math.cos(a), radius * math.sin(a), z] for z in zs for a in ang])
    if caps == "round":
        s = sphere_directions(SURFACE_POINTS // 2) * radius
        ends = np.vstack(
            [s[s[:, 2] >= 0] + [0, 0, 0.5 * length], s[s[:, 2] < 0] - [0, 0, 0.5 * length]]
        )
    else:
        rr = np.linspace(0, radius, SURFACE_GRID)
        disc = np.array([[r * math.cos(a), r * math.sin(a)] for r in rr for a in ang])
        ends = np.vstack(
            [np.column_stack([disc, np.full(len(disc), z)]) for z in (-0.5 * length, 0.5 * length)]
        )
    return np.vstack([side, ends])


def link_geometry(
    go, model, hand: UrdfHandModel, finger_of_joint: dict, palm_frames: set, chain_ids: list
):
    """A :class:`LinkGeometry` of a pinocchio GeometryObject, or ``None`` if it is not part
    of the hand (a link outside the palm's subtree)."""
    import fcl

    frame = model.frames[go.parentFrame]
    if go.parentJoint not in finger_of_joint and frame.name not in palm_frames:
        return None
    finger = finger_of_joint.get(go.parentJoint, -1)
    g = go.geometry
    kind = type(g).__name__
    verts = faces = None
    radius = 0.0
    dims = {
        "Box": lambda: 2.0 * np.asarray(g.halfSide, dtype=float),
        "Sphere": lambda: np.array([g.radius], dtype=float),
        "Cylinder": lambda: np.array([g.radius, 2.0 * g.halfLength], dtype=float),
        "Capsule": lambda: np.array([g.radius, 2.0 * g.halfLength], dtype=float),
    }.get(kind)
    if dims is not None:
        d = dims()
        if not (np.all(np.isfinite(d)) and np.all(d > 0)):
            raise InputError(
                f"hand {hand.name}: link {frame.name}: {kind.lower()} of sizes "
                f"{np.round(d, 6).tolist()}: every size must be a positive finite length"
            )
    if kind == "Box":
        size = 2.0 * np.asarray(g.halfSide, dtype=float)
        samples = _box_samples(size)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = 0.5 * signs * size
        geom = fcl.Box(*size)
        shape = "box"
    elif kind == "Sphere":
        radius = float(g.radius)
        size = np.array([radius])
        samples = sphere_directions(SURFACE_POINTS) * radius
        corners = np.zeros((1, 3))
        geom = fcl.Sphere(radius)
        shape = "sphere"
    elif kind in ("Cylinder", "Capsule"):
        r, length = float(g.radius), 2.0 * float(g.halfLength)
        size = np.array([r, length])
        if kind == "Cylinder":
            samples = _round_samples(r, length, "flat")
            ang = np.linspace(0, 2 * math.pi, 16, endpoint=False)
            corners = np.array(
                [
                    [r * math.cos(a), r * math.sin(a), z]
                    for z in (-0.5 * length, 0.5 * length)
                    for a in ang
                ]
            ) / math.cos(math.pi / 16)
            geom = fcl.Cylinder(r, length)
            shape = "cylinder"
        else:
            samples = _round_samples(r, length, "round")
            corners = np.array([[0, 0, -0.5 * length], [0, 0, 0.5 * length]])
            radius = r
            geom = fcl.Capsule(r, length)
            shape = "capsule"
    elif kind in ("BVHModelOBBRSS", "BVHModelOBB", "Convex", "ConvexBase") or go.meshPath:
        import trimesh

        path = go.meshPath
        if not path:
            raise InputError(f"hand {hand.name}: link {frame.name}: mesh {path!r} not found")
        check_input_file(path, f"hand {hand.name}: link {frame.name}: mesh {path}")
        mesh = trimesh.load(path, force="mesh")
        scale = np.asarray(go.meshScale, dtype=float)
        verts = np.asarray(mesh.vertices, dtype=float) * scale
        faces = np.asarray(mesh.faces, dtype=np.int64)
        size = scale
        rng = np.random.default_rng(0)
        m = trimesh.Trimesh(verts, faces, process=False)
        pts, _ = trimesh.sample.sample_surface(m, SURFACE_POINTS, seed=rng)
        samples = np.vstack([verts, pts]) if len(verts) <= SURFACE_POINTS else pts
        corners = verts
        bvh = fcl.BVHModel()
        bvh.beginModel(len(verts), len(faces))
        bvh.addSubModel(verts, faces)
        bvh.endModel()
        geom = bvh
        shape = "mesh"
    else:
        raise InputError(
            f"hand {hand.name}: link {frame.name}: collision geometry {kind} is not supported "
            "(box, sphere, cylinder, capsule, mesh)"
        )
    carrier = -1
    if finger >= 0:
        owner = int(go.parentJoint)
        while owner > 0 and owner not in chain_ids[finger]:
            owner = model.parents[owner]
        carrier = chain_ids[finger].index(owner)
    return LinkGeometry(
        name=go.name,
        link=frame.name,
        finger=finger,
        joint=int(go.parentJoint),
        carrier=carrier,
        shape=shape,
        size=size,
        samples=np.asarray(samples, dtype=float),
        corners=np.asarray(corners, dtype=float),
        radius=radius,
        fcl_geometry=geom,
        vertices=verts,
        faces=faces,
    )


def link_thinnest(g: LinkGeometry) -> float:
    """The thinnest extent of a link body, m (a box's least side, a round body's diameter, a
    mesh's least bounding-box side)."""
    if g.shape == "box":
        return float(g.size.min())
    if g.shape in ("sphere", "cylinder", "capsule"):
        return 2.0 * float(g.size[0])
    assert g.vertices is not None, g.shape  # a mesh link: the one shape without a size
    ext = g.vertices.max(axis=0) - g.vertices.min(axis=0)
    return float(ext.min())
