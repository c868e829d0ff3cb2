"""Convex decomposition of a non-convex object for the simulator, with ``coacd`` (the
``physics`` extra), cached by content.

MuJoCo collides meshes as their convex hulls: a non-convex object must be given as convex
parts, or a finger planned in a concavity (the torus's hole, the inside of a cup) starts
inside its hull.  A mesh file that already is a decomposition (VHACD bodies) is used as it is
(:func:`~cagegrasp.planner.physics.gripper_scene.object_geometry`); any other non-convex
object is decomposed here by CoACD (Wei et al., SIGGRAPH 2022) with :data:`COACD`.

The decomposition takes seconds (10 s for the built-in torus), so it is **cached**: one
``.npz`` file per decomposition in :func:`cache_dir`, named by the SHA-256 of the mesh's
vertices and faces (float64 and int64 bytes, in the object's COM frame, m), of the settings
and of coacd's version.  A cached file that does not read back whole is decomposed again and
rewritten; a cache folder that cannot be written is no error (the decomposition is then
recomputed next time).  CoACD is deterministic given its seed (``seed`` of :data:`COACD`):
the same mesh gives the same parts, cached or not.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile

import numpy as np

from cagegrasp.errors import ExtraMissingError

__all__ = ["COACD", "cache_dir", "convex_parts"]

#: CoACD's settings, each with its reason.
COACD = {
    # concavity threshold (of the mesh's size): 0.03 gives 10-40 parts on the shipped objects
    # (the torus 13); a finer 0.01 (about 128 parts) changed 1 of 11 simulated bunny outcomes
    # in the project's notes on execution simulation, at several times the time
    "threshold": 0.03,
    # CoACD's random choices (its tree search) from this seed: the same parts every time
    "seed": 0,
    # the mesh is made manifold first when it is not ("auto"), at this voxel resolution
    "preprocess_mode": "auto",
    "preprocess_resolution": 50,
    # sampling resolution of the concavity measure and the tree search's effort: CoACD's
    # defaults
    "resolution": 2000,
    "mcts_iterations": 150,
    "mcts_nodes": 20,
    "mcts_max_depth": 3,
    # at most this many vertices per part (MuJoCo's convex meshes are fastest small)
    "max_ch_vertex": 256,
}

#: The environment variable naming the cache folder.
CACHE_ENV = "CAGEGRASP_CACHE_DIR"


def cache_dir() -> str:
    """The cache folder: ``$CAGEGRASP_CACHE_DIR``, else ``$XDG_CACHE_HOME/cagegrasp``, else
    ``~/.cache/cagegrasp``."""
    given = os.environ.get(CACHE_ENV)
    if given:
        return given
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "cagegrasp")


def _coacd():
    try:
        import coacd
    except ImportError:
        raise ExtraMissingError(
            "simulating a non-convex object needs coacd: pip install 'cagegrasp[physics]'"
        ) from None
    return coacd


def _key(vertices: np.ndarray, faces: np.ndarray, settings: dict, version: str) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(faces, dtype="<i8").tobytes())
    h.update(json.dumps({"settings": settings, "coacd": version}, sort_keys=True).encode())
    return h.hexdigest()


def _read(path: str) -> list[np.ndarray] | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            count = int(data["count"])
            parts = [np.asarray(data[f"part_{i}"], dtype=float) for i in range(count)]
    except Exception:  # whatever a damaged file raises (a truncated zip: BadZipFile)
        return None
    if not parts or any(p.ndim != 2 or p.shape[1] != 3 or len(p) < 4 for p in parts):
        return None
    if not all(np.isfinite(p).all() for p in parts):
        return None
    return parts


def _write(path: str, parts: list[np.ndarray]) -> None:
    buf = io.BytesIO()
    np.savez(buf, count=np.array(len(parts)), **{f"part_{i}": p for i, p in enumerate(parts)})
    folder = os.path.dirname(path)
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".coacd-", dir=folder)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(buf.getvalue())
            os.replace(tmp, path)  # whole or not at all, also with two writers at once
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
    except OSError:
        pass  # an unwritable cache: computed again next time


def convex_parts(
    vertices: np.ndarray, faces: np.ndarray, settings: dict | None = None
) -> tuple[list[np.ndarray], bool]:
    """The convex parts of a mesh by CoACD, from the cache when it has them.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        m, the object's COM frame.
    faces : array_like, shape (f, 3)
        Vertex indices.
    settings : dict, optional
        Overrides of :data:`COACD`.

    Returns
    -------
    parts : list of ndarray, each shape (k, 3)
        The vertices of each convex part, m, same frame.
    cached : bool
        Whether they came from the cache.

    Raises
    ------
    ExtraMissingError
        coacd is not installed.
    """
    coacd = _coacd()
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    s = {**COACD, **(settings or {})}
    version = getattr(coacd, "__version__", "") or _version()
    path = os.path.join(cache_dir(), f"coacd-{_key(vertices, faces, s, version)[:32]}.npz")
    parts = _read(path) if os.path.isfile(path) else None
    if parts is not None:
        return parts, True
    coacd.set_log_level("error")
    found = coacd.run_coacd(coacd.Mesh(vertices, faces), **s)
    parts = [np.asarray(v, dtype=float) for v, _ in found if len(v) >= 4]
    _write(path, parts)
    return parts, False


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("coacd")
    except PackageNotFoundError:
        return ""
