"""Limits on what the commands read and how long each stage may run, in one place, each
with its reason (the measure's own limits are in :mod:`cagegrasp.quality.limits`).

Every limit is checked before the expensive work it guards (counts read from a file's header
or its JSON, sizes from the file system) and answers with one line and exit code 2
(:class:`~cagegrasp.errors.InputError`), naming the option that raises it where there is one.
The README's "Safety and limits" lists them with their defaults.
"""

from __future__ import annotations

__all__ = [
    "FIFO_WAIT_S",
    "INTAKE_TIME_S",
    "MAX_GLOB_FILES",
    "MAX_GLTF_DEPTH",
    "MAX_GLTF_NODES",
    "MAX_HAND_FACES",
    "MAX_LINK_FACES",
    "MAX_MESH_BYTES",
    "MAX_SUITE_BYTES",
    "MAX_TASKS",
    "MAX_URDF_BYTES",
    "MAX_URDF_JOINTS",
    "MAX_URDF_LINKS",
    "SCHEDULER_TIMEOUT_S",
    "VALIDATE_TIME_S",
]

#: Seconds a named pipe given as an output may go without a reader opening it, or without
#: its reader taking the next part of the output: a pipe nobody reads would hang the command
#: after all its work is done.
FIFO_WAIT_S = 30.0

#: Seconds reading, repairing and preparing one mesh may take by default (``--intake-time``;
#: a suite task: its ``time_limit``).  Real scans of 200,000 faces take under 10 s; a file
#: of thousands of bodies or a remesh of a broken scan took minutes.
INTAKE_TIME_S = 120.0

#: Bytes of a mesh file.  The 200,000 faces of ``--max-faces`` take at most 60 MB as ASCII STL
#: (about 260 bytes a triangle); a larger file is refused before it is read.
MAX_MESH_BYTES = 256 * 2**20

#: Nodes of a glTF scene graph, and its nesting depth.  A glTF of instanced meshes multiplies
#: faces by its node count (a 1.5 MB file held 4.3 GB of triangles); a real asset has
#: hundreds of nodes, nested a dozen deep.
MAX_GLTF_NODES = 10_000
MAX_GLTF_DEPTH = 64

#: Links and joints of a URDF hand: the Allegro has 22 links, a humanoid about 60; every link
#: is a collision body tested against every placement.
MAX_URDF_LINKS = 256
MAX_URDF_JOINTS = 256

#: Bytes of a URDF: the Allegro's is 30 kB, a humanoid's a few hundred kB.
MAX_URDF_BYTES = 8 * 2**20

#: Faces of one collision mesh of a URDF hand, and of all of them: FCL builds a BVH of each,
#: tested against the object at every closing step; the Allegro's and the Panda hand's have
#: a few thousand each.  A hand of million-face link meshes took minutes and gigabytes.
MAX_LINK_FACES = 200_000
MAX_HAND_FACES = 1_000_000

#: Bytes of a suite file, tasks of a suite and files one glob of a suite may match.  The
#: shipped suites are 1-2 kB with 12-30 tasks; a suite of a million tasks took 54 s and 530
#: MB to load and a 372 MB ``suite.json`` before the first task ran.
MAX_SUITE_BYTES = 2**20
MAX_TASKS = 10_000
MAX_GLOB_FILES = 10_000

#: Seconds to reach a Dask scheduler (``--scheduler``) and hear it answer: connecting and the
#: handshake both; a port that accepts and says nothing would hang ``bench``.
SCHEDULER_TIMEOUT_S = 10.0

#: Seconds ``validate`` may run in all by default (``--time-limit``): thousands of directions
#: or 3D specs simulate for minutes each.
VALIDATE_TIME_S = 600.0
