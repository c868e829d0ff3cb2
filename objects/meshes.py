"""Mesh objects: loading (STL, OBJ, PLY, OFF, GLB/GLTF through trimesh), validation on
intake, mass properties, and the move into the centre-of-mass frame.

Units: the file's coordinates times ``scale`` are metres (``units`` gives the factor: mm, cm,
m, in; ``auto`` reads it off the file and the hand, :mod:`cagegrasp.objects.units`); mass in kg,
density in kg/m^3, inertia in kg m^2 about the COM, in the file's axes.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from cagegrasp.alarms import time_limit
from cagegrasp.errors import InputError, MeshError
from cagegrasp.fileio import check_input_file, check_system_folder, read_input_bytes
from cagegrasp.limits import INTAKE_TIME_S
from cagegrasp.objects.parallel_rays import ContactSurface, contact_surface
from cagegrasp.objects.preflight import check_mesh_file
from cagegrasp.objects.rays import RayCaster
from cagegrasp.objects.units import UNITS, Graspable, UnitReading, read_units

if TYPE_CHECKING:
    import trimesh

__all__ = [
    "DEFAULT_MAX_FACES",
    "UNITS",
    "Intake",
    "MeshError",
    "ObjectModel",
    "load_mesh",
    "object_from_mesh",
    "polygon_prism",
    "triangulate_polygon",
]

#: Faces a mesh file may have by default (``max_faces``, ``--max-faces``).  Sampling casts
#: rays against every face and FCL builds a BVH of them: a 10,000-face torus plans 500
#: candidates in seconds, a 1.3-million-face scan took two minutes and 1.4 GB before any grasp.
#: A grasp planner needs a few thousand faces; simplify larger scans first.
DEFAULT_MAX_FACES = 200_000

#: Extent (largest bounding-box side, after scaling) accepted for a graspable object, m.
#: Outside this range the units are almost certainly wrong (a part in mm read as m, say).
MIN_EXTENT_M = 1e-4
MAX_EXTENT_M = 100.0


#: A mesh whose volume is below this fraction of its extent cubed bounds no solid (a sheet,
#: or a hole "filled" by faces lying on the surface): 1e-9 is a 5 cm part 0.05 nm thick.
ZERO_VOLUME_FRACTION = 1e-9


@dataclass(frozen=True)
class Intake:
    """The options an object was loaded with: what it takes to rebuild it exactly.

    Attributes
    ----------
    units : {"auto", "m", "cm", "mm", "in"}
        Unit of the file's coordinates (mesh files only; ``auto`` reads it off the file, the
        hand and the format).
    scale : float, tuple of 3 floats, or None
        Extra factor after ``units`` (mesh files only); three factors scale the file's axes
        separately.
    mass : float or None
        kg, as given (overrides ``density``).
    density : float or None
        kg/m^3 (kg/m^2 for planar objects), as given; ``None``: the default.
    repair : bool
        Whether trimesh repaired the mesh first.
    body : int or None
        Which of several separate pieces (0 the largest), ``None``: one piece expected.
    remesh : bool
        Whether a mesh that repair cannot close is made a solid (voxels, or the hull).
    """

    units: str = "auto"
    scale: float | tuple[float, float, float] | None = None
    mass: float | None = None
    density: float | None = None
    repair: bool = False
    body: int | None = None
    remesh: bool = False

    def to_dict(self) -> dict:
        """JSON form (the grasps document's ``object.intake``)."""
        return {
            "units": self.units,
            "scale": list(self.scale) if isinstance(self.scale, tuple) else self.scale,
            "mass_kg": self.mass,
            "density_kg_m3": self.density,
            "repair": self.repair,
            "body": self.body,
            "remesh": self.remesh,
        }

    @classmethod
    def from_dict(cls, data, where: str = "intake") -> Intake:
        """The inverse of :meth:`to_dict`, checking every field."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected an object")
        allowed = {"units", "scale", "mass_kg", "density_kg_m3", "repair", "body", "remesh"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise InputError(f"{where}.{unknown[0]}: unknown key")
        units = data.get("units", "m")
        if units != "auto" and units not in UNITS:
            raise InputError(f"{where}.units: one of {', '.join(UNITS)}, got {units!r}")
        repair = data.get("repair", False)
        remesh = data.get("remesh", False)
        for key, flag in (("repair", repair), ("remesh", remesh)):
            if not isinstance(flag, bool):
                raise InputError(f"{where}.{key}: expected true or false")
        body = data.get("body")
        if body is not None and (isinstance(body, bool) or not isinstance(body, int) or body < 0):
            raise InputError(f"{where}.body: expected an integer >= 0 or null")
        values = {}
        sc = data.get("scale")
        if isinstance(sc, list):
            if len(sc) != 3 or any(
                isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                for v in sc
            ):
                raise InputError(f"{where}.scale: expected a number, 3 numbers or null")
            data = {**data, "scale": None}
            sx, sy, sz = (float(v) for v in sc)
            values_scale: tuple[float, float, float] | None = (sx, sy, sz)
        else:
            values_scale = None
        for key in ("scale", "mass_kg", "density_kg_m3"):
            v = data.get(key)
            if v is not None and (
                isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
            ):
                raise InputError(f"{where}.{key}: expected a finite number or null")
            values[key] = None if v is None else float(v)
        return cls(
            units,
            values_scale if values_scale is not None else values["scale"],
            values["mass_kg"],
            values["density_kg_m3"],
            repair,
            body,
            remesh,
        )


#: The cached properties of :class:`ObjectModel` (left out when it is pickled).
_CACHED = ("ray_caster", "contact_surface")


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A validated object in its centre-of-mass frame.

    Attributes
    ----------
    name : str
        File name or built-in name.
    dimension : int
        3 for meshes; 2 for planar (polygon) objects, whose ``mesh`` is the prism used for
        collision checks and ``polygon`` the outline (COM frame, m).
    mesh : trimesh.Trimesh
        In the COM frame, m.
    mass : float
        kg.
    inertia : ndarray, shape (3, 3) or ()
        About the COM, kg m^2 (planar: the scalar polar moment).
    com_in_file : ndarray, shape (3,) or (2,)
        COM in the file's own frame and units (so ``p_file = p / scale + com_in_file``).
    scale : float or ndarray, shape (3,)
        Metres per file unit (per axis when the scale is not uniform).
    source : str
        Path, or ``builtin:NAME``.
    sha256 : str or None
        Of the file's bytes (``None`` for built-ins).
    polygon : ndarray, shape (V, 2), or None
    notes : list of str
        What intake repaired or assumed.
    intake : Intake
        The options it was loaded with.
    contact_faces : ndarray of bool, shape (F,), or None
        Faces of ``mesh`` on which contacts may lie (``None``: all): a convex hull that
        stands in for an open mesh has faces the real object does not.
    units : UnitReading or None
        How a mesh file's coordinates were read (``None``: a built-in, in metres).
    """

    name: str
    dimension: int
    mesh: trimesh.Trimesh
    mass: float
    inertia: np.ndarray
    com_in_file: np.ndarray
    scale: float | np.ndarray = 1.0
    source: str = ""
    sha256: str | None = None
    polygon: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)
    intake: Intake = field(default_factory=Intake)
    contact_faces: np.ndarray | None = None
    units: UnitReading | None = None

    @cached_property
    def ray_caster(self) -> RayCaster:
        """The mesh's :class:`~cagegrasp.objects.rays.RayCaster`, built on first use (the
        mesh is fixed once intake made it)."""
        return RayCaster(self.mesh.triangles)

    @cached_property
    def contact_surface(self) -> ContactSurface:
        """The faces a gripper's pads may touch
        (:class:`~cagegrasp.objects.parallel_rays.ContactSurface`: ``contact_faces``, else
        every face), built on first use."""
        return contact_surface(self.mesh, self.contact_faces)

    def __getstate__(self) -> dict:
        """The fields without the caches (rebuilt on first use: a worker process gets the
        object, not its ray structures)."""
        state = dict(self.__dict__)
        for key in _CACHED:
            state.pop(key, None)
        return state

    @property
    def size(self) -> float:
        """Largest bounding-box side, m."""
        return float(np.max(self.mesh.extents))

    @property
    def circumradius(self) -> float:
        """Largest distance of the object's surface from its COM, m (planar: of the
        outline)."""
        points = self.mesh.vertices
        if self.dimension == 2:
            assert self.polygon is not None, self.name  # a planar object has its outline
            points = self.polygon
        return float(np.max(np.linalg.norm(points, axis=1)))

    def to_dict(self) -> dict:
        """JSON form (for the grasps document)."""
        return {
            "name": self.name,
            "source": self.source,
            "sha256": self.sha256,
            "intake": self.intake.to_dict(),
            "dimension": self.dimension,
            "scale_m_per_unit": (
                float(self.scale) if np.ndim(self.scale) == 0 else np.asarray(self.scale).tolist()
            ),
            "mass_kg": self.mass,
            "inertia_kg_m2": (
                float(self.inertia)
                if self.dimension == 2
                else (np.asarray(self.inertia) + 0.0).tolist()
            ),
            "units": None if self.units is None else self.units.to_dict(),
            "com_in_file": np.asarray(self.com_in_file).tolist(),
            "extents_m": np.asarray(self.mesh.extents).tolist(),
            "faces": len(self.mesh.faces),
            "notes": list(self.notes),
        }


def check_mesh_path(path: str) -> None:
    """Refuse a mesh path that is in (or leads by links into) a system folder
    (:func:`~cagegrasp.fileio.check_system_folder`), whether it exists or not (a glob's
    pattern), or that exists and is not a regular file; checked before anything reads it.

    Raises
    ------
    MeshError
    """
    if os.path.isdir(path):
        raise MeshError(f"{path}: a directory, not a mesh file")
    if os.path.exists(path):  # a pipe, a device, a socket named; then the folder
        check_input_file(path, error=MeshError)
    check_system_folder(path, error=MeshError)  # also a glob's pattern, before it is listed


def file_sha256(path: str) -> str:
    """SHA-256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _resolver(trimesh, path: str):
    """trimesh's resolver of the files a mesh names (an OBJ's material library, a glTF's
    buffers and images), reading regular files only: a named pipe among them would block the
    load, a device never end it.  One that is refused is an error of the mesh where the file
    is needed (a glTF buffer); trimesh goes on without an OBJ's materials."""

    class RegularFiles(trimesh.resolvers.FilePathResolver):
        def get(self, name: str):
            for candidate in (name.strip(), name.strip().lstrip("/"), os.path.split(name)[-1]):
                try:
                    found = self.absolute(candidate)
                except ValueError:  # outside the mesh's folder: trimesh refuses it below
                    continue
                if os.path.lexists(found):
                    return read_input_bytes(str(found), f"{path}: {name}", error=MeshError)
            return super().get(name)

        def namespaced(self, namespace: str):
            return RegularFiles(os.path.join(self.parent, namespace))

    return RegularFiles(path)


#: Bytes of a binary STL: an 80-byte header, a triangle count (uint32), 50 bytes a triangle.
STL_HEADER_BYTES, STL_TRIANGLE_BYTES = 84, 50


def stl_problem(path: str, exc: Exception | None = None) -> str | None:
    """Why an STL file that trimesh could not read (or read as no triangles) is malformed,
    in one line; ``None`` for a well-formed file (a binary STL of 0 triangles, say).

    A binary STL is exactly ``84 + 50 n`` bytes for the ``n`` its header gives; an ASCII one
    is text that starts with ``solid`` and holds ``facet ... vertex x y z ... endfacet``
    triangles.  Text that starts with ``solid`` is judged as ASCII, anything else as binary
    (some exporters start a binary header with ``solid`` too).
    """
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError as err:
        return f"cannot read: {err.strerror}"
    solid = head.lstrip()[:5].lower() == b"solid"
    if solid and b"\0" not in head:
        if isinstance(exc, ValueError) and str(exc):  # trimesh's reason, e.g. "incorrect
            why = " ".join(str(exc).split())[:80]  # number of vertices"
            return f"malformed STL file: ASCII STL (it starts with 'solid') cut or garbled: {why}"
        return (
            "malformed STL file: ASCII STL (it starts with 'solid') without one complete "
            "'facet ... vertex x y z ... endfacet' triangle"
        )
    text = "" if solid else ", and not ASCII STL (it does not start with 'solid')"
    if size < STL_HEADER_BYTES:
        return (
            f"malformed STL file: {size} bytes, shorter than a binary STL's "
            f"{STL_HEADER_BYTES}-byte header{text}"
        )
    count = int.from_bytes(head[80:84], "little")
    expected = STL_HEADER_BYTES + STL_TRIANGLE_BYTES * count
    if expected == size and exc is None:
        return None  # a binary STL as its header says (trimesh found it empty: 0 triangles)
    return (
        f"malformed STL file: a binary STL's header says {count} triangle"
        f"{'' if count == 1 else 's'} ({expected} bytes), "
        f"the file has {size} bytes{text}"
    )


def load_mesh(
    path: str,
    intake: Intake | None = None,
    *,
    expect_sha256: str | None = None,
    max_faces: int | None = DEFAULT_MAX_FACES,
    graspable: Graspable | None = None,
    units_read: UnitReading | None = None,
    time_limit_s: float | None = INTAKE_TIME_S,
) -> ObjectModel:
    """Load, validate and prepare a mesh file.

    Parameters
    ----------
    path : str
        STL, OBJ, PLY, OFF, GLB or GLTF file.
    intake : Intake, optional
        How to read it (default ``Intake()``): ``units`` of the file's coordinates (``auto``
        reads them off the file, the hand and the format,
        :func:`~cagegrasp.objects.units.read_units`, and says how in the object's ``units``);
        ``scale``, an extra factor after them; ``mass`` (kg, overrides ``density``) or
        ``density`` (kg/m^3, default 1000, water); ``repair`` (trimesh merges vertices, fixes
        winding and normals and fills small holes before the checks; what it repaired is in
        ``notes``); ``body``, of a mesh made of separate pieces the one to take (0 the
        largest); ``remesh``, make a solid of a mesh that repair cannot close
        (:func:`~.repair.remesh_solid`).
    expect_sha256 : str, optional
        The file must have this SHA-256 (e.g. the one recorded when a grasps document was
        planned): a file changed since is refused, not silently taken for the same object.
    max_faces : int or None
        Refuse meshes with more faces (``None``: no limit).
    graspable : Graspable, optional
        What the hand in use can grasp (``--units auto`` prefers a reading that suits it).
    units_read : UnitReading, optional
        A reading decided before (a grasps document's): used as it is, so that an object is
        rebuilt in the units it was planned in, whatever hand rebuilds it.
    time_limit_s : float or None
        Wall-clock seconds the whole intake may take (``--intake-time``; ``None``: no
        limit); enforced by ``SIGALRM`` in the main thread (:mod:`cagegrasp.alarms`).

    Returns
    -------
    ObjectModel

    Raises
    ------
    MeshError
        Unreadable or empty file, not a triangle mesh, non-finite vertices, degenerate or
        zero-volume mesh, not watertight, inconsistent winding, absurd scale, bad mass, a
        SHA-256 other than ``expect_sha256``.
    TimeLimitError
        The intake ran past ``time_limit_s``.
    """
    if time_limit_s is not None and not (
        isinstance(time_limit_s, int | float)
        and not isinstance(time_limit_s, bool)
        and 0 < time_limit_s <= 1e6
    ):
        raise InputError(f"--intake-time must be a number of s in (0, 1e6], got {time_limit_s!r}")
    message = (
        f"{path}: reading and preparing the mesh ran past its limit of {time_limit_s:g} s "
        "(--intake-time, or a suite's time_limit): simplify the mesh or raise the limit"
        if time_limit_s is not None
        else ""
    )
    with time_limit(time_limit_s, message):
        return _load_mesh(path, intake or Intake(), expect_sha256, max_faces, graspable, units_read)


def _load_mesh(path, intake, expect_sha256, max_faces, graspable, units_read) -> ObjectModel:
    import trimesh

    units, scale, mass, density = intake.units, intake.scale, intake.mass, intake.density

    if units != "auto" and units not in UNITS:
        raise MeshError(f"--units must be auto or one of {', '.join(UNITS)}, got {units!r}")
    check_mesh_path(path)  # nothing in /proc, /sys or /dev, no directory
    check_input_file(path, error=MeshError)  # a named pipe or a device is never opened
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in ("stl", "obj", "ply", "off", "glb", "gltf"):
        raise MeshError(f"{path}: unsupported format {ext!r} (STL, OBJ, PLY, OFF, GLB, GLTF)")
    if os.path.getsize(path) == 0:
        raise MeshError(f"{path}: empty file")
    try:
        check_mesh_file(path, max_faces)  # sizes and counts before anything is read
    except InputError as exc:
        raise MeshError(str(exc)) from None
    digest = file_sha256(path)
    if expect_sha256 is not None and digest != expect_sha256:
        raise MeshError(
            f"{path}: the file changed since it was planned (SHA-256 {digest[:12]}..., "
            f"the document records {str(expect_sha256)[:12]}...)"
        )
    try:
        loaded = trimesh.load(path, force="mesh", process=False, resolver=_resolver(trimesh, path))
    except MeshError:  # a file the mesh names (a glTF's buffer) that is a pipe or a device
        raise
    except Exception as exc:  # trimesh raises many types for broken files
        if ext == "stl":
            raise MeshError(f"{path}: {stl_problem(path, exc)}") from None
        if isinstance(exc, FileNotFoundError) and exc.args:  # a buffer a glTF names
            raise MeshError(f"{path}: a file it names is missing: {exc.args[0]}") from None
        raise MeshError(f"{path}: unreadable {ext.upper()} file ({type(exc).__name__})") from None
    empty = not isinstance(loaded, trimesh.Trimesh) or not len(loaded.faces)
    if empty and ext == "stl" and stl_problem(path) is not None:
        raise MeshError(f"{path}: {stl_problem(path)}")  # garbage read as no triangles
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{path}: not a triangle mesh (got {type(loaded).__name__})")
    mesh = loaded
    if len(mesh.vertices) == 0 or len(mesh.faces) == 0:
        raise MeshError(f"{path}: no triangles")
    if max_faces is not None and len(mesh.faces) > max_faces:
        raise MeshError(
            f"{path}: {len(mesh.faces)} faces, more than --max-faces {max_faces}: simplify the "
            "mesh first (a grasp planner needs a few thousand) or raise --max-faces"
        )
    extra = _scale_factors(scale)
    vertices = np.asarray(mesh.vertices, dtype=float)
    if not np.all(np.isfinite(vertices)):
        bad = int((~np.isfinite(vertices)).any(axis=1).sum())
        raise MeshError(f"{path}: {bad} vertices with NaN or infinite coordinates")
    if units_read is None:
        units_read = read_units(path, vertices, units, extra, graspable, mass, density)
    obj = object_from_mesh(
        mesh,
        name=os.path.basename(path),
        source=os.path.abspath(path),
        sha256=digest,
        scale=UNITS[units_read.unit] * extra,
        intake=intake,
    )
    recorded = None if scale is None else (extra if np.ndim(extra) == 0 else tuple(extra.tolist()))
    return replace(obj, intake=replace(intake, scale=recorded), units=units_read)


def _scale_factors(scale):
    """``--scale``: ``None`` (1), a number, or 3 numbers (per axis), each > 0."""
    if scale is None:
        return 1.0
    arr = np.asarray(scale, dtype=float)
    if arr.shape not in ((), (3,)) or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise MeshError(f"--scale must be a positive number or 3 of them, got {scale!r}")
    return float(arr) if arr.shape == () else arr


def object_from_mesh(
    mesh,
    name: str,
    source: str,
    sha256: str | None = None,
    scale: float | np.ndarray = 1.0,
    intake: Intake | None = None,
) -> ObjectModel:
    """Validate a trimesh mesh (file units), scale it to metres and move it to its COM frame.

    ``scale``: metres per file unit (per axis: shape (3,)); of ``intake`` (default
    ``Intake()``) the mass, density, repair, body and remesh options are used (their units and
    scale are the caller's: see :func:`load_mesh` for them and for the errors).
    """
    import trimesh

    where = name
    vertices = np.asarray(mesh.vertices, dtype=float)
    if not np.all(np.isfinite(vertices)):
        bad = int((~np.isfinite(vertices)).any(axis=1).sum())
        raise MeshError(f"{where}: {bad} vertices with NaN or infinite coordinates")
    faces = np.asarray(mesh.faces)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(f"{where}: not a triangle mesh")
    with np.errstate(all="ignore"):  # degenerate meshes are reported below, not warned about
        return _validated(
            trimesh, mesh, vertices, faces, where, name, source, sha256, scale, intake or Intake()
        )


def _validated(
    trimesh, mesh, vertices, faces, where, name, source, sha256, scale, intake: Intake
) -> ObjectModel:
    from cagegrasp.objects.repair import (
        TOUCH_FRACTION,
        gap_faces,
        merge_bodies,
        mesh_report,
        remesh_solid,
        repair_mesh,
    )

    mass, density, repair, body, remesh = (
        intake.mass,
        intake.density,
        intake.repair,
        intake.body,
        intake.remesh,
    )
    notes: list[str] = []

    mesh = trimesh.Trimesh(vertices=vertices * scale, faces=faces, process=True)
    if len(mesh.faces) == 0:
        raise MeshError(f"{where}: degenerate mesh (no triangle with area)")
    if repair or remesh:  # --remesh tries the repairs first (the fallback order)
        mesh, done = repair_mesh(mesh)
        notes.extend(done)
    extent0 = float(np.max(mesh.extents))
    if not (MIN_EXTENT_M <= extent0 <= MAX_EXTENT_M):
        raise MeshError(
            f"{where}: absurd size {extent0:.3g} m across (accepted {MIN_EXTENT_M:g}-"
            f"{MAX_EXTENT_M:g} m); give the file's unit with --units mm|cm|m or --scale"
        )
    contact_faces = None
    report = mesh_report(mesh)
    if remesh and not report.watertight:
        # open surfaces (a sheet, a scan's shell, broken parts): one solid of all of it first,
        # then its pieces (a sheet has no volume to weigh pieces by, or to merge)
        mesh, contact_faces, done = remesh_solid(mesh, where)
        notes.extend(done)
        report = mesh_report(mesh)
    mesh, done = merge_bodies(mesh, where, body)
    if done:
        notes.extend(done)
        report = mesh_report(mesh)
        if report.bodies > 1 and report.watertight:  # parts with small gaps between them
            gaps = gap_faces(mesh, TOUCH_FRACTION * extent0)
            if gaps.any():
                contact_faces = ~gaps
                notes.append(
                    f"{int(gaps.sum())} faces across small gaps between the merged bodies take "
                    "no contacts"
                )
    flat = abs(float(mesh.volume)) <= ZERO_VOLUME_FRACTION * extent0**3
    if not (report.watertight and report.winding_consistent) or flat:
        if not remesh:
            if report.watertight and report.winding_consistent:  # closed, but on nothing
                raise MeshError(
                    f"{where}: zero volume: a surface that bounds no solid (--remesh thickens "
                    "it into one)"
                )
            problems = report.problems() or "not closed"
            hint = "try --remesh" if repair else "try --repair, or --remesh"
            raise MeshError(f"{where}: not a closed solid: {problems} ({hint})")
        original = mesh
        mesh, contact_faces, done = remesh_solid(original, where)
        notes.extend(done)
    areas = mesh.area_faces
    if len(mesh.faces) == 0 or float(areas.sum()) <= 0:
        raise MeshError(f"{where}: degenerate mesh (no triangle with area)")
    extent = float(np.max(mesh.extents))
    volume = float(mesh.volume)
    if volume < 0:
        mesh.invert()
        volume = -volume
        notes.append("faces pointed inwards: inverted")
    if volume <= ZERO_VOLUME_FRACTION * extent**3:
        hint = "" if remesh else " (--remesh thickens a surface into a solid)"
        raise MeshError(f"{where}: zero volume (flat or degenerate){hint}")
    if mass is not None:
        if not (math.isfinite(mass) and mass > 0):
            raise MeshError(f"--mass must be a positive number of kg, got {mass!r}")
        mesh.density = float(mass) / volume
    else:
        rho = 1000.0 if density is None else float(density)
        if not (math.isfinite(rho) and rho > 0):
            raise MeshError(f"--density must be a positive number of kg/m^3, got {density!r}")
        if density is None:
            notes.append("density 1000 kg/m^3 assumed (give --mass or --density)")
        mesh.density = rho
    com = np.asarray(mesh.center_mass, dtype=float)
    mesh.apply_translation(-com)
    inertia = np.asarray(mesh.moment_inertia, dtype=float)
    return ObjectModel(
        name=name,
        dimension=3,
        mesh=mesh,
        mass=float(mesh.mass),
        inertia=0.5 * (inertia + inertia.T),
        com_in_file=com / scale,
        scale=scale,
        source=source,
        sha256=sha256,
        notes=notes,
        contact_faces=contact_faces,
    )


def triangulate_polygon(vertices: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon.

    Parameters
    ----------
    vertices : ndarray, shape (V, 2)
        Counter-clockwise.

    Returns
    -------
    faces : ndarray of int, shape (V - 2, 3), counter-clockwise
    """
    v = np.asarray(vertices, dtype=float)
    idx = list(range(len(v)))
    tris: list[tuple[int, ...]] = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * len(v) ** 2:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = v[i0], v[i1], v[i2]
            if cross(a, b, c) <= 1e-15:
                continue  # reflex or flat corner
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = v[j]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                idx.pop(k)
                break
        else:
            raise InputError("polygon: cannot triangulate (self-intersecting?)")
    tris.append(tuple(idx))
    return np.array(tris, dtype=int)


def polygon_prism(vertices: np.ndarray, depth: float):
    """The polygon extruded along z, centred on z = 0: a watertight trimesh."""
    import trimesh

    v = np.asarray(vertices, dtype=float)
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    if area2 < 0:
        v = v[::-1]
    n = len(v)
    tri = triangulate_polygon(v)
    bottom = np.column_stack([v, np.full(n, -depth / 2)])
    top = np.column_stack([v, np.full(n, depth / 2)])
    verts = np.vstack([bottom, top])
    faces = [tri[:, ::-1], tri + n]
    sides = []
    for i in range(n):
        j = (i + 1) % n
        sides.append((i, j, n + j))
        sides.append((i, n + j, n + i))
    faces.append(np.array(sides))
    mesh = trimesh.Trimesh(vertices=verts, faces=np.vstack(faces), process=True)
    return mesh
