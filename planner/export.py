"""Gripper grasps of a document in the layouts other grasp tools read.

``graspnet``
    graspnetAPI's ``GraspGroup`` array, saved with ``numpy.save`` (``.npy``): one row of 17 per
    grasp, ``[score, width, height, depth, R (9, row-major), t (3), object_id]``.  GraspNet's
    gripper frame has ``x`` the approach, ``y`` the closing axis and ``z = x cross y``, its
    origin at the grasp centre (our TCP): ``R = [approach, closing, approach x closing]``
    (columns).  ``t`` and ``width`` in metres, in the object file's frame scaled to metres
    (``scale_m_per_unit``); ``height`` the finger width (the gripper's extent along ``z``),
    ``depth`` the distance from the grasp centre to the fingertips; ``score`` the measure's
    ``min`` in N (``inf`` where every direction is blocked).
``acronym``
    ACRONYM's HDF5 layout (through ``h5py``, the ``export`` extra): ``grasps/transforms``
    (N, 4, 4), the gripper's frame in the object's mesh frame (the file's frame scaled to
    metres), ACRONYM's Franka convention: ``z`` the approach, ``x`` the closing axis, the
    origin at the gripper's mounting point, ``tcp_depth`` behind the TCP;
    ``grasps/qualities/flex/object_in_gripper`` (N,) 1 where the grasp succeeded in its
    ``simulation`` section (a document written by ``cagegrasp simulate -o``: MuJoCo, where
    ACRONYM's own labels come from FleX), else, for a grasp without one, 1 where it holds by
    the measure; ``grasps/qualities/cagegrasp/`` ``min_z_N``, ``sum_finite_N``, ``epsilon``,
    ``holds``, ``rank``, and when some grasp has a simulation ``simulated`` (which labels
    came from one) and ``protocol`` (per grasp, its protocol or ``""``); ``grasps/widths_m``;
    ``object/file``,
    ``object/scale``, ``object/mass``; ``gripper/type``.

Only grasps that hold are exported unless ``include_all`` (then the others get score 0 and
``object_in_gripper`` 0, or their simulated success where they have a simulation).
"""

from __future__ import annotations

import io

import numpy as np

from cagegrasp.errors import ExtraMissingError, InputError
from cagegrasp.fileio import write_bytes
from cagegrasp.objects.gripper import GripperModel
from cagegrasp.planner.hands import hand_kind
from cagegrasp.planner.record import GraspRecord

__all__ = ["FORMATS", "acronym_transform", "export_grasps", "graspnet_rows"]

FORMATS = ("graspnet", "acronym")


def _gripper_grasps(doc, include_all: bool) -> list[GraspRecord]:
    refusal = hand_kind(doc.hand).export_refusal()
    if refusal is not None:
        raise InputError(f"{doc.where}: {refusal}")
    out = [g for g in doc.grasps if include_all or g.holds]
    if not out:
        raise InputError(f"{doc.where}: no grasp that holds to export (--all exports every one)")
    return out


def _pose_m(g: GraspRecord) -> np.ndarray:
    """The grasp's gripper frame in the file's frame scaled to metres (4x4)."""
    m = g.pose_in_file()
    if m is None:
        raise InputError(f"{g.where}.pose: missing (the grasp has no gripper pose)")
    m[:3, 3] *= np.asarray(g.frame.scale, dtype=float)
    return m


def _score(g: GraspRecord) -> float:
    """The measure's ``min`` (N; ``inf`` where every direction is blocked), 0 where it does
    not hold."""
    z = g.z
    return 0.0 if z is None else float(z)


def _width(g: GraspRecord) -> float:
    """The grasp's opening, m."""
    width = g.width_m
    if width is None:
        raise InputError(f"{g.where}: the grasp has no width_m")
    return width


def graspnet_rows(doc, include_all: bool = False, object_id: int = 0) -> np.ndarray:
    """The GraspGroup array of a document's gripper grasps, shape (N, 17)."""
    hand = doc.hand
    rows = []
    for g in _gripper_grasps(doc, include_all):
        m = _pose_m(g)
        y, z = m[:3, 1], m[:3, 2]
        rot = np.column_stack([z, y, np.cross(z, y)])
        rows.append(
            [
                _score(g),
                _width(g),
                hand.finger_width,
                hand.tip_z,
                *rot.ravel(),
                *m[:3, 3],
                float(object_id),
            ]
        )
    return np.array(rows, dtype=np.float64)


def acronym_transform(pose_m: np.ndarray, hand: GripperModel) -> np.ndarray:
    """ACRONYM's gripper transform of a cagegrasp gripper pose (both 4x4, metres)."""
    y, z = pose_m[:3, 1], pose_m[:3, 2]
    out = np.eye(4)
    out[:3, :3] = np.column_stack([y, np.cross(z, y), z])
    out[:3, 3] = pose_m[:3, 3] - hand.tcp_depth * z
    return out


def _simulated(g: GraspRecord) -> tuple[str, bool] | None:
    """``(protocol, success)`` of a grasp's ``simulation`` section, ``None`` without one.

    Raises
    ------
    InputError
        A section without a protocol name or a true/false ``outcome.success``.
    """
    sim = g.simulation
    if sim is None:
        return None
    outcome = sim.get("outcome") if isinstance(sim, dict) else None
    success = outcome.get("success") if isinstance(outcome, dict) else None
    protocol = sim.get("protocol") if isinstance(sim, dict) else None
    if not isinstance(success, bool) or not isinstance(protocol, str):
        raise InputError(
            f"grasp {g.rank}: simulation: expected a protocol name and outcome.success "
            "true or false (a section written by 'cagegrasp simulate -o')"
        )
    return protocol, success


def _acronym_bytes(doc, include_all: bool) -> bytes:
    try:
        import h5py
    except ImportError:
        raise ExtraMissingError(
            "export --format acronym needs h5py: pip install 'cagegrasp[export]'"
        ) from None
    grasps = _gripper_grasps(doc, include_all)
    transforms = np.array([acronym_transform(_pose_m(g), doc.hand) for g in grasps])
    o = doc.data["object"]
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        f["grasps/transforms"] = transforms
        sims = [_simulated(g) for g in grasps]
        f["grasps/qualities/flex/object_in_gripper"] = np.array(
            [int(g.holds if sim is None else sim[1]) for g, sim in zip(grasps, sims, strict=True)],
            dtype=np.int64,
        )
        q = "grasps/qualities/cagegrasp/"
        f[q + "min_z_N"] = np.array([_score(g) for g in grasps])
        f[q + "sum_finite_N"] = np.array([g.sum_finite or 0.0 for g in grasps])
        f[q + "epsilon"] = np.array([g.epsilon or 0.0 for g in grasps])
        f[q + "holds"] = np.array([g.holds for g in grasps], dtype=bool)
        f[q + "rank"] = np.array([g.rank for g in grasps], dtype=np.int64)
        if any(sim is not None for sim in sims):  # (a document never simulated: as before)
            f[q + "simulated"] = np.array([sim is not None for sim in sims], dtype=bool)
            f[q + "protocol"] = np.array(
                ["" if sim is None else sim[0] for sim in sims], dtype=h5py.string_dtype()
            )
        f["grasps/widths_m"] = np.array([_width(g) for g in grasps])
        f["object/file"] = str(o["source"])
        f["object/scale"] = np.asarray(doc.frame.scale, dtype=float)
        f["object/mass"] = float(o["mass_kg"])
        f["gripper/type"] = doc.hand.name
    return buf.getvalue()


def export_grasps(
    doc,
    path: str,
    fmt: str,
    include_all: bool = False,
    object_id: int = 0,
    inputs=(),
) -> int:
    """Write a document's gripper grasps in ``fmt`` (see the module docstring) to ``path``
    (safely, :mod:`cagegrasp.fileio`); returns the number of grasps written.

    Raises
    ------
    InputError
        Not a gripper's document, no grasp to export, an unknown format.
    ExtraMissingError
        ``acronym`` without h5py.
    """
    if fmt == "graspnet":
        rows = graspnet_rows(doc, include_all, object_id)
        buf = io.BytesIO()
        np.save(buf, rows)
        write_bytes(path, buf.getvalue(), "-o", inputs)
        return len(rows)
    if fmt == "acronym":
        data = _acronym_bytes(doc, include_all)
        write_bytes(path, data, "-o", inputs)
        return len(_gripper_grasps(doc, include_all))
    raise InputError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
