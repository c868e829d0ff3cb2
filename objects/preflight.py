"""What a mesh file holds, read before the file is loaded: its size and its face count.

trimesh builds every triangle in memory before one can count them: a 1.5 MB glTF of
instanced meshes took 4.3 GB before ``--max-faces`` refused it.  Here the count comes from
what the format states up front, so the limits of :mod:`cagegrasp.limits` and ``--max-faces``
answer in a fraction of a second:

* binary STL: the triangle count of its header (checked against the file's size); ASCII STL:
  the ``endfacet`` keywords;
* PLY: the ``element face N`` line of its header; OFF: the counts line after ``OFF``;
* OBJ: the ``f`` lines, each polygon of ``k`` corners counted as its ``k - 2`` triangles;
* glTF and GLB: the JSON only (no buffer is read): the triangles of each mesh's primitives
  (from their accessors' counts) times the number of times the scene graph places the mesh,
  with the graph's node count and depth checked first.

The counts are what trimesh will build (an OBJ's or a glTF's may be an upper bound by the few
faces a loader drops as degenerate); a file that states nothing readable is left for the
loader to refuse with its own message.
"""

from __future__ import annotations

import json
import os
import re
import struct

from cagegrasp.errors import InputError
from cagegrasp.limits import MAX_GLTF_DEPTH, MAX_GLTF_NODES, MAX_MESH_BYTES

__all__ = ["check_mesh_file", "count_faces"]

#: Bytes read at a time when scanning a text mesh.
_CHUNK = 1 << 22

#: Bytes of a glTF's JSON (a GLB's first chunk) read at most: the scene description of a real
#: asset is kilobytes to a few megabytes; its geometry lives in buffers.
_MAX_GLTF_JSON_BYTES = 64 * 2**20


class _Refused(InputError):
    pass


def check_mesh_file(path: str, max_faces: int | None) -> int | None:
    """Refuse a mesh file too large to read, or with more faces than ``max_faces``.

    Parameters
    ----------
    path : str
        An existing regular file with a mesh extension.
    max_faces : int or None
        ``None``: only the size and the scene graph's limits are checked.

    Returns
    -------
    int or None
        The faces the file states (``None``: it states nothing readable).

    Raises
    ------
    InputError
        More than :data:`~cagegrasp.limits.MAX_MESH_BYTES`, more faces than ``max_faces``,
        a glTF scene graph beyond :data:`~cagegrasp.limits.MAX_GLTF_NODES` nodes or
        :data:`~cagegrasp.limits.MAX_GLTF_DEPTH` levels, or one that places a node inside
        itself.
    """
    size = os.path.getsize(path)
    if size > MAX_MESH_BYTES:
        raise InputError(
            f"{path}: {size / 2**20:.0f} MB, more than the {MAX_MESH_BYTES // 2**20} MB a mesh "
            "file may have (a grasp planner needs a few thousand faces: simplify it first)"
        )
    faces = count_faces(path)
    if max_faces is not None and faces is not None and faces > max_faces:
        raise InputError(
            f"{path}: {faces} faces (counted before loading), more than --max-faces "
            f"{max_faces}: simplify the mesh first (a grasp planner needs a few thousand) or "
            "raise --max-faces"
        )
    return faces


def count_faces(path: str) -> int | None:
    """Triangles a mesh file holds, from what it states (see the module docstring).

    Returns
    -------
    int or None
        ``None`` when the file states nothing readable (the loader then decides).

    Raises
    ------
    InputError
        A glTF scene graph beyond the limits.
    """
    ext = os.path.splitext(path)[1].lower()
    counters = {
        ".stl": _stl,
        ".ply": _ply,
        ".off": _off,
        ".obj": _obj,
        ".gltf": _gltf,
        ".glb": _glb,
    }
    counter = counters.get(ext)
    if counter is None:
        return None
    try:
        with open(path, "rb") as fh:
            return counter(fh, path)
    except _Refused:
        raise
    except (OSError, ValueError, KeyError, TypeError, IndexError, struct.error):
        return None


def _stl(fh, path: str) -> int | None:
    head = fh.read(84)
    size = os.fstat(fh.fileno()).st_size
    if len(head) == 84:
        (n,) = struct.unpack("<I", head[80:84])
        if 84 + 50 * n == size:  # binary: the header's count fits the file exactly
            return n
    fh.seek(0)
    return _count_token(fh, b"endfacet")


def _count_token(fh, token: bytes) -> int:
    count, tail = 0, b""
    while chunk := fh.read(_CHUNK):
        data = tail + chunk
        count += data.count(token)
        tail = data[-(len(token) - 1) :]  # shorter than the token: nothing counted twice
    return count


def _ply(fh, path: str) -> int | None:
    for _ in range(1000):  # the header is a few lines; stop at end_header
        line = fh.readline(4096)
        if not line:
            return None
        words = line.split()
        if words[:2] == [b"element", b"face"] and len(words) == 3:
            return int(words[2])
        if words[:1] == [b"end_header"]:
            return None
    return None


def _off(fh, path: str) -> int | None:
    lines = []
    for _ in range(1000):
        line = fh.readline(4096)
        if not line:
            return None
        text = line.split(b"#", 1)[0].strip()
        if text:
            lines.append(text)
        words = b" ".join(lines).split()
        if words and words[0].endswith(b"OFF"):  # OFF, COFF, NOFF ...; else the counts first
            words = words[1:]
        if len(words) >= 2:
            return int(words[1])
    return None


def _obj(fh, path: str) -> int:
    count, carry = 0, b""
    while chunk := fh.read(_CHUNK):
        data = carry + chunk
        cut = data.rfind(b"\n") + 1
        lines, carry = data[:cut], data[cut:]
        for m in re.finditer(rb"(?m)^[ \t]*f[ \t]+([^\n]*)", lines):
            corners = len(m.group(1).split())
            count += max(corners - 2, 0)
    for m in re.finditer(rb"(?m)^[ \t]*f[ \t]+([^\n]*)", carry):
        count += max(len(m.group(1).split()) - 2, 0)
    return count


def _glb(fh, path: str) -> int | None:
    head = fh.read(20)
    if len(head) < 20 or head[:4] != b"glTF":
        return None
    length, kind = struct.unpack("<I4s", head[12:20])
    if kind != b"JSON":
        return None
    if length > _MAX_GLTF_JSON_BYTES:
        raise _Refused(f"{path}: a scene description of {length} bytes, more than glTF needs")
    return _gltf_faces(json.loads(fh.read(length)), path)


def _gltf(fh, path: str) -> int | None:
    text = fh.read(_MAX_GLTF_JSON_BYTES + 1)
    if len(text) > _MAX_GLTF_JSON_BYTES:
        raise _Refused(f"{path}: a scene description of over {_MAX_GLTF_JSON_BYTES} bytes")
    try:
        data = json.loads(text)
    except RecursionError:
        raise _Refused(f"{path}: not valid glTF: its JSON is nested too deeply") from None
    return _gltf_faces(data, path)


def _primitive_faces(prim: dict, accessors: list) -> int:
    mode = prim.get("mode", 4)
    if "indices" in prim:
        n = int(accessors[prim["indices"]]["count"])
    else:
        n = int(accessors[prim["attributes"]["POSITION"]]["count"])
    if mode == 4:  # triangles
        return n // 3
    if mode in (5, 6):  # strip, fan
        return max(n - 2, 0)
    return 0  # points and lines hold no faces


def _gltf_faces(data: dict, path: str) -> int:
    """Triangles the scene graph of a glTF places (each mesh's times its placements)."""
    nodes = data.get("nodes", [])
    if len(nodes) > MAX_GLTF_NODES:
        raise _Refused(f"{path}: {len(nodes)} nodes in its scene graph, more than {MAX_GLTF_NODES}")
    accessors = data.get("accessors", [])
    mesh_faces = [
        sum(_primitive_faces(p, accessors) for p in m.get("primitives", []))
        for m in data.get("meshes", [])
    ]
    scenes = data.get("scenes") or []
    if scenes:
        roots = scenes[int(data.get("scene", 0))].get("nodes", [])
    else:  # no scene: the loader takes every node without a parent
        children = {c for n in nodes for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    total = 0
    # depth-first over placements, with the path's nodes to catch a node inside itself
    stack: list[tuple[int, int, frozenset[int]]] = [(int(r), 1, frozenset()) for r in roots]
    placements = 0
    while stack:
        index, depth, above = stack.pop()
        if depth > MAX_GLTF_DEPTH:
            raise _Refused(f"{path}: its scene graph is nested more than {MAX_GLTF_DEPTH} deep")
        if index in above:
            raise _Refused(f"{path}: its scene graph places node {index} inside itself")
        placements += 1
        if placements > 100 * MAX_GLTF_NODES:
            raise _Refused(
                f"{path}: its scene graph places nodes over {100 * MAX_GLTF_NODES} times"
            )
        node = nodes[index]
        if "mesh" in node:
            total += mesh_faces[int(node["mesh"])]
        for child in node.get("children", []):
            stack.append((int(child), depth + 1, above | {index}))
    return total
