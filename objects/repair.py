"""Meshes as they come: what is wrong with them, in numbers, and how they become one solid.

* :func:`mesh_report`: open and non-manifold edges, holes, degenerate and duplicate faces,
  bodies, winding;
* :func:`repair_mesh` (``--repair``): remove degenerate and duplicate faces, merge
  vertices, make the winding consistent and outward, fill small holes;
* :func:`merge_bodies`: an object made of several bodies (a VHACD decomposition, parts
  sharing faces) becomes one solid by a boolean union (manifold3d) of the bodies that touch
  or overlap; bodies that are really separate objects are an error naming the count, unless
  ``body`` picks one;
* :func:`remesh_solid` (``--remesh``, after the repairs): when repair cannot close a mesh, a
  watertight solid from its filled voxels at a stated resolution (marching cubes), or as a
  last resort its convex hull, on whose faces only those the real surface has may take
  contacts.  The order is: repair, merge the bodies, voxels, hull.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cagegrasp.errors import ExtraMissingError, MeshError
from cagegrasp.objects.rays import RayCaster

__all__ = [
    "REMESH_CELLS",
    "MeshReport",
    "gap_faces",
    "merge_bodies",
    "mesh_report",
    "remesh_solid",
    "repair_mesh",
]

#: Voxel cells across the object's largest extent for ``--remesh`` (the stated resolution):
#: 64 keeps the surface within about 0.8 % of the object's size of the original (half a
#: cell) at a few tens of thousands of faces.
REMESH_CELLS = 64

#: Distance within which two bodies count as parts of one object, as a fraction of the
#: object's size: decompositions (VHACD) and parts exported side by side leave gaps of up to
#: about 1 % between pieces that belong together; separate objects stand farther apart.
TOUCH_FRACTION = 0.02


@dataclass(frozen=True)
class MeshReport:
    """What is wrong with a mesh, counted.

    Attributes
    ----------
    faces : int
    open_edges : int
        Edges used by one face only.
    nonmanifold_edges : int
        Edges used by more than two faces.
    holes : int
        Loops of open edges.
    degenerate_faces : int
        Faces without area.
    duplicate_faces : int
    bodies : int
        Connected pieces.
    winding_consistent : bool
    watertight : bool
    """

    faces: int
    open_edges: int
    nonmanifold_edges: int
    holes: int
    degenerate_faces: int
    duplicate_faces: int
    bodies: int
    winding_consistent: bool
    watertight: bool

    def problems(self) -> str:
        """The problems in words and numbers ("" when there are none)."""
        parts = []
        if self.open_edges:
            parts.append(f"{self.open_edges} open edges in {self.holes} holes")
        if self.nonmanifold_edges:
            parts.append(f"{self.nonmanifold_edges} non-manifold edges")
        if not self.winding_consistent:
            parts.append("inconsistent face winding")
        if self.degenerate_faces:
            parts.append(f"{self.degenerate_faces} degenerate faces")
        if self.duplicate_faces:
            parts.append(f"{self.duplicate_faces} duplicate faces")
        return ", ".join(parts)


def mesh_report(mesh) -> MeshReport:
    """Count what is wrong with a trimesh mesh (vertices merged)."""
    import trimesh

    edges = mesh.edges_sorted
    if len(edges):
        unique, counts = np.unique(edges, axis=0, return_counts=True)
        open_mask = counts == 1
        open_edges = int(open_mask.sum())
        nonmanifold = int((counts > 2).sum())
        holes = 0
        if open_edges:
            holes = len(trimesh.graph.connected_components(unique[open_mask], min_len=1))
    else:
        open_edges = nonmanifold = holes = 0
    degenerate = int((mesh.area_faces <= 1e-20 * max(float(mesh.area), 1e-30)).sum())
    sorted_faces = np.sort(mesh.faces, axis=1)
    duplicate = len(sorted_faces) - len(np.unique(sorted_faces, axis=0))
    bodies = len(
        trimesh.graph.connected_components(
            mesh.face_adjacency, nodes=np.arange(len(mesh.faces)), min_len=1
        )
    )
    return MeshReport(
        faces=len(mesh.faces),
        open_edges=open_edges,
        nonmanifold_edges=nonmanifold,
        holes=holes,
        degenerate_faces=degenerate,
        duplicate_faces=int(duplicate),
        bodies=bodies,
        winding_consistent=bool(mesh.is_winding_consistent),
        watertight=bool(mesh.is_watertight),
    )


#: Largest hole ``--repair`` fills, as the loop's extent over the object's size: defects of a
#: model, not openings that are part of the object's shape.
MAX_HOLE_FRACTION = 0.5


def fill_loops(mesh, max_extent: float):
    """Close each hole (a loop of open edges no wider than ``max_extent``) with a fan of
    triangles around the loop's centre, oriented to continue the surface's winding.

    Returns
    -------
    mesh, filled
        A new mesh and the number of holes closed.
    """
    import trimesh

    faces = np.asarray(mesh.faces)
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    existing = {(int(a), int(b)) for a, b in half}
    boundary = [(int(a), int(b)) for a, b in half if (int(b), int(a)) not in existing]
    nxt: dict[int, list[int]] = {}
    for a, b in boundary:
        nxt.setdefault(a, []).append(b)
    if any(len(v) > 1 for v in nxt.values()):
        return mesh, 0  # a vertex on two holes: leave it to --remesh
    vertices = [np.asarray(mesh.vertices)]
    new_faces = [faces]
    count = len(mesh.vertices)
    filled = 0
    seen: set[int] = set()
    for start in list(nxt):
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        while True:
            step = nxt.get(loop[-1], [None])[0]
            if step is None or step == start or step in seen:
                break
            loop.append(step)
            seen.add(step)
        if step != start or len(loop) < 3:
            continue
        pts = mesh.vertices[loop]
        if float(np.max(np.ptp(pts, axis=0))) > max_extent:
            continue
        vertices.append(pts.mean(axis=0)[None])
        centre = count
        count += 1
        # the surface has half-edge a->b on the loop: the fill takes b->a
        new_faces.append(
            np.array([[loop[(k + 1) % len(loop)], loop[k], centre] for k in range(len(loop))])
        )
        filled += 1
    if not filled:
        return mesh, 0
    out = trimesh.Trimesh(np.vstack(vertices), np.vstack(new_faces), process=True)
    return out, filled


def repair_mesh(mesh) -> tuple[object, list[str]]:
    """The common repairs; the repaired mesh and what changed, as notes."""
    import trimesh

    before = mesh_report(mesh)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.merge_vertices()
    mesh.remove_unreferenced_vertices()
    trimesh.repair.fix_winding(mesh)
    trimesh.repair.fill_holes(mesh)
    mesh, _ = fill_loops(mesh, MAX_HOLE_FRACTION * float(np.max(mesh.extents)))
    trimesh.repair.fix_winding(mesh)
    trimesh.repair.fix_inversion(mesh)
    trimesh.repair.fix_normals(mesh)
    after = mesh_report(mesh)
    if before == after:
        return mesh, []
    was = before.problems() or "no problems"
    now = after.problems() or "no problems left"
    return mesh, [f"repaired: {was} -> {now}"]


def _clusters(bodies, size: float) -> list[list[int]]:
    """Groups of bodies that touch or overlap (within :data:`TOUCH_FRACTION` of ``size``)."""
    import fcl

    objs = []
    for b in bodies:
        bvh = fcl.BVHModel()
        bvh.beginModel(len(b.vertices), len(b.faces))
        bvh.addSubModel(np.asarray(b.vertices, dtype=float), np.asarray(b.faces, dtype=int))
        bvh.endModel()
        objs.append(fcl.CollisionObject(bvh, fcl.Transform()))
    lo = np.array([b.bounds[0] for b in bodies])
    hi = np.array([b.bounds[1] for b in bodies])
    tol = TOUCH_FRACTION * size
    parent = list(range(len(bodies)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            if np.any(lo[i] > hi[j] + tol) or np.any(lo[j] > hi[i] + tol):
                continue  # boxes apart
            if fcl.collide(objs[i], objs[j], fcl.CollisionRequest(), fcl.CollisionResult()):
                touch = True
            else:
                d = fcl.distance(objs[i], objs[j], fcl.DistanceRequest(), fcl.DistanceResult())
                touch = d <= tol
            if touch:
                parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(len(bodies)):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def merge_bodies(mesh, where: str, body: int | None = None):
    """One solid from a mesh of several bodies.

    Bodies that touch or overlap are one object: their boolean union (manifold3d) when every
    body is closed, else the bodies side by side (for the caller's closed-solid check, or
    ``--remesh``).  Separate groups are separate objects: an error naming how many, unless
    ``body`` picks one (0 the largest by volume).

    Returns
    -------
    mesh, notes
    """
    import trimesh

    bodies = mesh.split(only_watertight=False)
    if len(bodies) <= 1:
        if body not in (None, 0):
            raise MeshError(f"{where}: --body {body}: the mesh has one body (use 0)")
        return mesh, []
    size = float(np.max(mesh.extents))
    groups = _clusters(bodies, size)
    notes = []
    if len(groups) > 1:
        volumes = [sum(abs(float(bodies[i].volume)) for i in g) for g in groups]
        order = np.argsort(volumes)[::-1]
        if body is None:
            listed = ", ".join(f"{volumes[k] * 1e6:.3g}" for k in order[:6])
            open_ = not all(b.is_volume for b in bodies)
            raise MeshError(
                f"{where}: {len(groups)} separate pieces (volumes {listed} cm^3, largest "
                "first): pick one with --body K (0 the largest)"
                + ("; some are open surfaces: --remesh makes solids of them" if open_ else "")
            )
        if not 0 <= body < len(groups):
            raise MeshError(
                f"{where}: --body {body}: the mesh has {len(groups)} pieces (0-{len(groups) - 1})"
            )
        chosen = groups[int(order[body])]
        notes.append(f"piece {body} of {len(groups)} separate pieces taken (--body)")
    else:
        chosen = groups[0]
    parts = [bodies[i] for i in chosen]
    if len(parts) == 1:
        return parts[0], notes
    if not all(p.is_volume for p in parts):
        together = trimesh.util.concatenate(parts)
        notes.append(f"{len(parts)} touching bodies, not all closed: not merged")
        return together, notes
    summed = sum(float(p.volume) for p in parts)
    union = trimesh.boolean.union(parts, engine="manifold")
    notes.append(
        f"{len(parts)} touching or overlapping bodies merged into one solid (boolean union): "
        f"volume {summed * 1e6:.4g} -> {float(union.volume) * 1e6:.4g} cm^3"
    )
    return union, notes


def gap_faces(mesh, gap: float) -> np.ndarray:
    """Per face whether it looks, across less than ``gap``, at another part of the mesh: a
    face of a small gap between bodies that belong together, where no finger can reach."""
    caster = RayCaster(mesh.triangles)
    out = np.zeros(len(mesh.faces), dtype=bool)
    tiny = 1e-9 * float(np.max(mesh.extents))
    for k, (c, n) in enumerate(zip(mesh.triangles_center, mesh.face_normals, strict=True)):
        t, _ = caster.hit(c + tiny * n, n)
        out[k] = t <= gap
    return out


def remesh_solid(mesh, where: str, cells: int = REMESH_CELLS):
    """A watertight solid for a mesh that repair could not close.

    Tried in order: the filled voxels at ``cells`` across the largest extent, meshed by
    marching cubes (needs scikit-image, the ``remesh`` extra); the convex hull.

    Returns
    -------
    mesh, contact_faces, notes
        ``contact_faces``: per face of the new mesh whether contacts may be sampled there
        (``None``: all of them); for the hull only the faces that lie on the real surface.
    """
    size = float(np.max(mesh.extents))
    pitch = size / cells
    hull_volume = float(mesh.convex_hull.volume)
    try:
        import skimage  # noqa: F401
    except ImportError:
        raise ExtraMissingError(
            "--remesh needs scikit-image: pip install 'cagegrasp[remesh]'"
        ) from None
    try:
        surface = mesh.voxelized(pitch)
        vox = surface.fill()
        solid = vox.marching_cubes
        solid.apply_transform(vox.transform)
    except Exception:  # voxelisation fails on some degenerate inputs: fall through
        solid = None
    if solid is not None and solid.is_watertight and solid.volume > 0:
        median, worst = surface_distance(solid, mesh)
        # filling added (almost) nothing: the surface encloses no volume, it was thickened
        shell = vox.filled_count <= SHELL_FILL_RATIO * surface.filled_count
        how = "a surface thickened into a solid" if shell else "remeshed"
        note = (
            f"{how} from voxels ({cells} cells across, {pitch * 1e3:.3g} mm each): the "
            f"surface {median * 1e3:.2g} mm from the file's (median), {worst * 1e3:.2g} mm at "
            f"most (measured); volume {float(solid.volume) * 1e6:.4g} cm^3, convex hull "
            f"{hull_volume * 1e6:.4g} cm^3"
        )
        return solid, None, [note]
    hull = mesh.convex_hull
    mask = _on_surface(hull, mesh, 1e-4 * size)
    if not mask.any():
        raise MeshError(f"{where}: cannot make a solid of it (voxels and convex hull failed)")
    note = (
        f"replaced by its convex hull (voxel remeshing failed): volume {hull_volume * 1e6:.4g} "
        f"cm^3; contacts only on the {int(mask.sum())} of {len(mask)} hull faces on the real "
        "surface"
    )
    return hull, mask, [note]


#: A voxelised surface whose filling adds less than this fraction of its own cells encloses
#: no volume (a sheet, an open shell): the remesh thickens it rather than fills it.
SHELL_FILL_RATIO = 1.05

#: Vertices of a remeshed surface whose distance to the file's is measured, at most (evenly
#: thinned beyond; a thinned sample misses the farthest vertices, at a sheet's rim say, so
#: the cap is high: 14 us a vertex, a 64-cell remesh has a few tens of thousands): the note
#: states the median and the largest.
DISTANCE_SAMPLES = 200_000


def surface_distance(new, original) -> tuple[float, float]:
    """How far a remeshed surface lies from the original one, m: the median and the largest
    distance (FCL) from its vertices (at most :data:`DISTANCE_SAMPLES`) to the original mesh."""
    import fcl

    bvh = fcl.BVHModel()
    bvh.beginModel(len(original.vertices), len(original.faces))
    bvh.addSubModel(
        np.asarray(original.vertices, dtype=float), np.asarray(original.faces, dtype=int)
    )
    bvh.endModel()
    target = fcl.CollisionObject(bvh, fcl.Transform())
    verts = np.asarray(new.vertices, dtype=float)
    step = max(1, len(verts) // DISTANCE_SAMPLES)
    point = fcl.CollisionObject(fcl.Sphere(1e-12), fcl.Transform())
    dist = []
    for v in verts[::step]:
        point.setTranslation(v)
        dist.append(
            max(0.0, fcl.distance(point, target, fcl.DistanceRequest(), fcl.DistanceResult()))
        )
    return float(np.median(dist)), float(np.max(dist))


def _on_surface(hull, original, tol: float) -> np.ndarray:
    """Per hull face whether its centre lies on the original surface (within ``tol``): a ray
    from just outside, against the face normal, meets the original surface right there."""
    caster = RayCaster(original.triangles)
    out = np.zeros(len(hull.faces), dtype=bool)
    for k, (c, n) in enumerate(zip(hull.triangles_center, hull.face_normals, strict=True)):
        t, _ = caster.hit(c + 10 * tol * n, -n)
        out[k] = abs(t - 10 * tol) <= tol
    return out
