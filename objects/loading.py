"""One way in for objects: a mesh file or a built-in name, with the intake options, and the
same object rebuilt later from what a grasps document recorded of it."""

from __future__ import annotations

import os

from cagegrasp.errors import InputError
from cagegrasp.fileio import check_input_file
from cagegrasp.limits import INTAKE_TIME_S
from cagegrasp.objects.builtin import DEFAULT_OBJECT, builtin_object
from cagegrasp.objects.meshes import (
    DEFAULT_MAX_FACES,
    Intake,
    MeshError,
    ObjectModel,
    load_mesh,
)
from cagegrasp.objects.units import Graspable, UnitReading

__all__ = ["is_mesh_path", "load_object", "object_from_source"]

BUILTIN_PREFIX = "builtin:"


def is_mesh_path(name: str) -> bool:
    """Whether ``name`` means a file (it exists, or it has an extension) rather than a
    built-in object."""
    return os.path.lexists(name) or bool(os.path.splitext(name)[1])


def load_object(
    name: str | None = None,
    intake: Intake | None = None,
    max_faces: int | None = DEFAULT_MAX_FACES,
    graspable: Graspable | None = None,
    time_limit_s: float | None = INTAKE_TIME_S,
) -> ObjectModel:
    """A mesh file or a built-in object, validated, in its COM frame.

    Parameters
    ----------
    name : str, optional
        A mesh file path (STL, OBJ, PLY, OFF, GLB, GLTF) or a built-in name; default
        :data:`~cagegrasp.objects.builtin.DEFAULT_OBJECT`.
    intake : Intake, optional
        Units, scale, mass or density, repair.  Built-in objects have fixed sizes in metres:
        units other than ``m`` and a scale are refused for them, not ignored.
    max_faces : int or None
        Mesh files with more faces are refused (``None``: no limit).
    graspable : Graspable, optional
        What the hand in use can grasp: ``units="auto"`` prefers the reading of a mesh file
        that suits it (:mod:`cagegrasp.objects.units`).
    time_limit_s : float or None
        Seconds a mesh file's intake may take (see :func:`~.meshes.load_mesh`).

    Raises
    ------
    InputError, MeshError, TimeLimitError
    """
    intake = intake or Intake()
    name = name or DEFAULT_OBJECT
    if is_mesh_path(name):
        return load_mesh(
            name,
            intake,
            max_faces=max_faces,
            graspable=graspable,
            time_limit_s=time_limit_s,
        )
    _builtin_intake_ok(name, intake)
    return builtin_object(name, mass=intake.mass, density=intake.density)


def _builtin_intake_ok(name: str, intake: Intake) -> None:
    if intake.units not in ("m", "auto") or intake.scale is not None:
        raise InputError(
            f"--units and --scale apply to mesh files; the built-in {name!r} has a fixed size "
            "in metres"
        )
    if intake.repair or intake.remesh or intake.body is not None:
        raise InputError(
            f"--repair, --remesh and --body apply to mesh files; the built-in {name!r} needs none"
        )


def object_from_source(
    source: str,
    intake: Intake,
    sha256: str | None = None,
    units_read: UnitReading | None = None,
) -> ObjectModel:
    """Rebuild an object from a recorded ``source`` (``builtin:NAME`` or a file's path) and
    intake options, exactly as it was planned (``units_read``: the units it was read in, which
    ``--units auto`` decided with the hand of the plan).

    Raises
    ------
    MeshError
        The file is gone, or changed since (its SHA-256 is not ``sha256``).
    """
    if source.startswith(BUILTIN_PREFIX):
        name = source[len(BUILTIN_PREFIX) :]
        _builtin_intake_ok(name, intake)
        return builtin_object(name, mass=intake.mass, density=intake.density)
    if not os.path.lexists(source):
        raise MeshError(f"{source}: the object's mesh file is gone (the document refers to it)")
    check_input_file(source, error=MeshError)  # there, but a named pipe or a device
    # no face limit: the file was accepted when it was planned
    return load_mesh(
        source,
        intake,
        expect_sha256=sha256,
        max_faces=None,
        units_read=units_read,
    )
