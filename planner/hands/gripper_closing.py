"""Parallel-jaw grasps: antipodal pairs, rolls about the closing axis, and the closing of the
pads onto the surface (the contact patches).

For each antipodal pair (a surface point and the point where the ray along its inward normal
leaves the object) the closing axis is the pair's line, and ``rolls`` approach directions
are spread around it (the first at a random angle).  At each such pose the pads start fully
open (``stroke`` apart) and close along the axis, every pad point along its own line
(:class:`~cagegrasp.objects.parallel_rays.ProjectedMesh`), until each pad first touches; the
gripper is then centred between the two touches (a parallel gripper's fingers close
together, so the pose is where both touch at once).  The pad points within ``compliance``
of the surface are the contact patch: each a point contact with the surface normal there, and
at most :data:`PATCH_POINTS` of them, the patch's extreme points along the pad's diagonals
(a pad flat on a face: its four corners).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from cagegrasp.objects.gripper import GripperModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.planner.collision import box_corners
from cagegrasp.planner.sampler import (
    Candidate,
    Closure,
    diagonal_extremes,
    exit_point,
    surface_draws,
)
from cagegrasp.planner.scene import Table
from cagegrasp.quality.grasp import default_tangent
from cagegrasp.quality.mechanics import cross3

__all__ = [
    "PAD_GRID",
    "GripperCandidate",
    "PatchQuality",
    "approach_push",
    "close_after_push",
    "close_gripper",
    "gripper_lowest",
    "gripper_stream",
    "patch_quality",
    "touches_at_edge",
]

#: Pad points tested per side of the pad (a PAD_GRID x PAD_GRID grid with the corners).
PAD_GRID = 7


@dataclass(frozen=True, eq=False)
class GripperCandidate(Candidate):
    """A grasp of the parallel gripper (COM frame, m): the two pads' contacts (``positions``
    and ``normals`` each pad's first touch, ``joints`` the closing directions ``y, -y``,
    ``pads`` and ``pad_normals`` each patch's contacts) and the gripper's placement.

    Attributes
    ----------
    pose : ndarray, shape (4, 4)
        The gripper frame in the COM frame (:mod:`cagegrasp.objects.gripper`).
    width : float
        The opening at the grasp, m.
    patches : tuple of PatchQuality, optional
        Per pad, how it touches (``None`` for a grasp read back from a document).
    """

    pose: np.ndarray | None = None
    width: float | None = None
    patches: tuple[PatchQuality, ...] | None = None


def _across(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors across ``y`` (a fixed choice), ``e1 = default_tangent(y)``, ``e2 =
    y x e1``."""
    e1 = default_tangent(y)
    return e1, cross3(y, e1)


def frame(closing: np.ndarray, angle: float) -> np.ndarray:
    """The gripper's rotation (columns ``x, y, z``) for closing axis ``y`` and the approach
    ``z`` at ``angle`` (rad) about it, from a fixed reference direction across ``y``."""
    y = closing / np.linalg.norm(closing)
    e1, e2 = _across(y)
    z = math.cos(angle) * e1 + math.sin(angle) * e2
    x = cross3(y, z)
    return np.column_stack([x, y, z])


def top_down_angle(closing: np.ndarray, up: np.ndarray) -> float | None:
    """The roll angle (as :func:`frame` takes it) whose approach points most downwards, or
    ``None`` when the closing axis is vertical (every roll is as good)."""
    y = closing / np.linalg.norm(closing)
    e1, e2 = _across(y)
    c1, c2 = float(-up @ e1), float(-up @ e2)
    if math.hypot(c1, c2) < 1e-6:
        return None
    return math.atan2(c2, c1)


def gripper_lowest(
    gripper: GripperModel,
    pose: np.ndarray,
    width: float,
    table: Table,
    back: float = 0.0,
    pads: bool = False,
    shrink: float = 0.0,
) -> float:
    """Height of the gripper's lowest point above the table, m: its palm and fingers (and,
    with ``pads``, its pads) at opening ``width``, at ``pose`` (4x4, COM frame) backed off
    ``back`` (m) along the approach; with ``shrink`` (m) every box shrunk by it on each face
    (the collision checks' clearance).  The one table test of the gripper's boxes."""
    rot, tcp = pose[:3, :3], pose[:3, 3] - back * pose[:3, 2]
    parts = gripper.boxes(width) + (gripper.pad_boxes(width) if pads else [])
    if shrink > 0:
        parts = [(name, c, np.maximum(size - 2 * shrink, 1e-9)) for name, c, size in parts]
    corners = [box_corners(rot, tcp + rot @ c, size) for _, c, size in parts]
    return float(table.heights(np.vstack(corners)).min())


def palm_cannot_clear(gripper: GripperModel, tcp, rot, table: Table) -> bool:
    """Whether the palm is below the table at this pose whatever the closing does: closing
    moves the gripper along ``y`` by at most half the stroke (centring it between the
    touches) and backs it off along ``-z`` by at most half the pad length
    (:func:`lifted_closure`), so a palm lower than that can rise stays below.  A cheap test
    before the closing."""
    _, centre, size = gripper.boxes(gripper.stroke)[0]
    low = float(table.heights(box_corners(rot, tcp + rot @ centre, size)).min())
    n = table.normal
    rise = 0.5 * gripper.stroke * abs(float(rot[:, 1] @ n))
    rise += 0.5 * gripper.pad_length * max(0.0, -float(rot[:, 2] @ n))
    return low + rise < 0


def lifted_closure(
    obj, gripper, tcp, rot, table: Table | None, normals: str = "facet", margin: float = 0.0
):
    """:func:`close_gripper`, and when a table is in the way of a downward approach, again
    with the gripper backed off along ``-z`` just enough to clear it (by at most half the pad
    length, so the contact stays on the pad): the grasp a gripper makes as deep as the table
    lets it.  With a safety ``margin`` (m, ``plan --clearance``) > 0 the table is in the way
    when any part, the pads too, closed or open at the grasp, is within the margin of it."""
    cand = close_gripper(obj, gripper, tcp, rot, normals)
    if table is None or isinstance(cand, Closure):
        return cand
    if margin > 0:
        assert cand.pose is not None and cand.width is not None  # a gripper's candidate
        low = min(
            gripper_lowest(gripper, cand.pose, w, table, pads=True)
            for w in (cand.width, gripper.stroke)
        )
        low -= margin
    else:
        assert cand.pose is not None and cand.width is not None  # a gripper's candidate
        low = gripper_lowest(gripper, cand.pose, cand.width, table)
    down = -float(rot[:, 2] @ table.normal)
    if low >= 0 or down < 0.1:
        return cand
    back = (-low + 1e-3 * gripper.pad_length) / down
    if back > 0.5 * gripper.pad_length:
        return cand
    return close_gripper(obj, gripper, tcp - back * rot[:, 2], rot, normals)


@dataclass(frozen=True)
class PatchQuality:
    """How one pad touches the object: the pad points of its grid within the compliance of
    the surface (:data:`PAD_GRID` x :data:`PAD_GRID` points over the pad face).

    Attributes
    ----------
    points : int
        Grid points touching (of ``PAD_GRID**2``).
    area_m2 : float
        The pad area they stand for (each point its share of the pad), m^2.
    offset_m : tuple of float
        Their centroid from the pad's centre, ``(x, z)`` in the gripper frame (``x`` across
        the finger, ``z`` the approach), m.
    edge_only : bool
        Every touching point is on the pad's boundary (its grid's outer ring): the pad
        touches on its edge or corner only, and the object can roll about that edge (the
        failure the project's notes on execution simulation saw on real meshes).
    """

    points: int
    area_m2: float
    offset_m: tuple[float, float]
    edge_only: bool

    def to_dict(self) -> dict:
        return {
            "points": self.points,
            "area_m2": self.area_m2,
            "offset_m": list(self.offset_m),
            "edge_only": self.edge_only,
        }


#: A pad **touches at its tip** when its patch's centroid lies in the outer quarter of the pad
#: along the approach (beyond this share of the half-length from the pad's centre).  On the
#: execution trials (``benchmarks/execution_trials.toml``, seeds 0 and 1, 634 grasps executed
#: under pose error) the bunny's grasps that rotate out in the lift touch with one pad 0.80-0.95
#: of the half-length out, those that succeed at most 0.76; a share anywhere in 0.6-0.75 ranks
#: those trials alike.
PATCH_TIP_SHARE = 0.75


def touches_at_edge(patches: tuple[PatchQuality, ...] | None, gripper: GripperModel) -> bool:
    """Whether a pad touches only at its edge (:attr:`PatchQuality.edge_only`) or at its tip
    (:data:`PATCH_TIP_SHARE`): the object can turn about that edge (the failure of executed
    grasps: ``rotated_out``).  ``False`` without patches (a grasp read back from a document)."""
    if not patches:
        return False
    tip = PATCH_TIP_SHARE * 0.5 * gripper.pad_length
    return any(p.edge_only or abs(p.offset_m[1]) > tip for p in patches)


def patch_quality(touching: np.ndarray, gripper: GripperModel) -> PatchQuality:
    """:class:`PatchQuality` of a pad's touching grid points ``touching`` (shape (K, 2), pad
    coordinates ``(x, z)``, m, as :meth:`GripperModel.pad_grid` gives them)."""
    hx, hz = 0.5 * gripper.pad_width, 0.5 * gripper.pad_length
    step = min(gripper.pad_width, gripper.pad_length) / (PAD_GRID - 1)
    on_ring = (np.abs(touching[:, 0]) > hx - 0.5 * step) | (
        np.abs(touching[:, 1]) > hz - 0.5 * step
    )
    centroid = touching.mean(axis=0)
    return PatchQuality(
        points=len(touching),
        area_m2=float(len(touching) * gripper.pad_width * gripper.pad_length / PAD_GRID**2),
        offset_m=(float(centroid[0]), float(centroid[1])),
        edge_only=bool(on_ring.all()),
    )


def _patch(pm, grid_uv, grid, start, sign, rot, compliance, base, smooth=False):
    """The contact patch of one pad: ``(first point, its normal, points, normals)`` or the
    reason it gives none; ``smooth``: the normals of the smooth surface
    (:meth:`~cagegrasp.objects.parallel_rays.ProjectedMesh.surface_normals`), else the facets'."""
    t, idx, entering = pm.first_hits(grid_uv, start, sign)
    if not np.isfinite(t).any():
        return "pad_misses_object"
    if (np.isfinite(t) & ~entering).any():
        return "wider_than_stroke"  # a pad point starts inside the object: it does not fit
    travel = float(t.min())
    near = np.flatnonzero(t <= travel + compliance)
    y = rot[:, 1]
    depth = start + sign * t[near]
    pts = base[near] + depth[:, None] * y
    if smooth:
        nor = -pm.surface_normals(grid_uv[near], idx[near])  # inward
    else:
        nor = -pm.normals[idx[near]]  # inward
    keep = diagonal_extremes(grid[near])
    first = int(np.argmin(t[near]))
    return travel, pts[first], nor[first], pts[keep], nor[keep], grid[near]


def _pad_lines(obj, gripper, tcp, rot):
    """The pads' grid at pose ``(rot, tcp)``: ``(grid, grid_uv, cd, window)``, the grid in pad
    coordinates ``(x, z)`` (m, shape (P, 2)), the same in the COM frame's ``(x, z)``
    coordinates, the TCP's depth along ``y`` and the window of the pad's lines."""
    x, y, z = rot[:, 0], rot[:, 1], rot[:, 2]
    grid = gripper.pad_grid(PAD_GRID)
    cu, cv, cd = float(tcp @ x), float(tcp @ z), float(tcp @ y)
    grid_uv = grid + np.array([cu, cv])
    margin = 1e-9 * obj.size
    window = (
        cu - 0.5 * gripper.pad_width - margin,
        cu + 0.5 * gripper.pad_width + margin,
        cv - 0.5 * gripper.pad_length - margin,
        cv + 0.5 * gripper.pad_length + margin,
    )
    return grid, grid_uv, cd, window


def close_gripper(
    obj: ObjectModel,
    gripper: GripperModel,
    tcp: np.ndarray,
    rot: np.ndarray,
    normals: str = "facet",
) -> GripperCandidate | Closure:
    """Close the open gripper at pose ``(rot, tcp)`` (COM frame) onto the object.

    ``normals``: the contacts' normals, ``"facet"`` (the normal of the face each lies on) or
    ``"surface"`` (of the smooth surface the mesh approximates, :mod:`cagegrasp.objects.normals`).

    Returns
    -------
    GripperCandidate or Closure
        The grasp (pose centred between the touches, width, patches) or why none.
    """
    x, y, z = rot[:, 0], rot[:, 1], rot[:, 2]
    grid, grid_uv, cd, window = _pad_lines(obj, gripper, tcp, rot)
    smooth = normals == "surface"
    pm = obj.contact_surface.projected(y, x, z, window, smooth)  # its contact faces only
    base = grid_uv[:, :1] * x + grid_uv[:, 1:] * z  # points of the pad's lines at depth 0
    half = 0.5 * gripper.stroke
    sides = []
    for start, sign in ((cd - half, 1.0), (cd + half, -1.0)):
        out = _patch(pm, grid_uv, grid, start, sign, rot, gripper.compliance, base, smooth)
        if isinstance(out, str):
            return Closure(out)
        sides.append(out)
    (t0, p0, n0, pts0, nor0, g0), (t1, p1, n1, pts1, nor1, g1) = sides
    width = gripper.stroke - t0 - t1
    if not width > 0:
        return Closure("pad_misses_object")
    touch0, touch1 = cd - half + t0, cd + half - t1
    centre = tcp + (0.5 * (touch0 + touch1) - cd) * y
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = centre
    return GripperCandidate(
        positions=np.array([p0, p1]),
        normals=np.array([n0, n1]),
        joints=np.array([y, -y]),
        pads=(pts0, pts1),
        pad_normals=(nor0, nor1),
        pose=pose,
        width=float(width),
        patches=(patch_quality(g0, gripper), patch_quality(g1, gripper)),
    )


#: How far past the deepest pad point a push takes the object, relative to the object's size:
#: a pad point left exactly on the surface would count as inside it (its line's first
#: crossing would be the far side's exit).
PUSH_CLEARANCE = 1e-6

#: The approach's largest angle to straight down for a push (rad, 30 deg): the model's
#: premise is a finger coming down onto the object on its table, which either presses it into
#: the table (and stops) or slides down its flank and pushes it sideways; a finger coming from
#: the side would shove it along the table ahead of it.  The closing axis, across the
#: approach, is then within 30 deg of the table.
PUSH_APPROACH_MAX = math.radians(30.0)

#: Steps of a push (:func:`close_after_push`): each clears the pad's overlap along the
#: closing axis; a push along the table off that axis can leave a new, smaller one.
PUSH_STEPS = 4

#: How far above the table a vertex of the object still supports it, m: a resting object
#: settles this much into a table top (or its pads), so a face whose vertices are within it
#: stands on the table.
SUPPORT_TOLERANCE_M = 5e-4


def approach_push(
    obj: ObjectModel,
    gripper: GripperModel,
    tcp: np.ndarray,
    rot: np.ndarray,
    friction: float,
    limit_m: float,
    table: Table | None = None,
    normals: str = "facet",
) -> np.ndarray | None:
    """The push of a descending finger: where the object ends when the open gripper, coming
    down along its approach ``z`` to pose ``(rot, tcp)`` (COM frame), finds a pad's lines
    starting inside the object on its table (a perturbed grasp's re-closing,
    ``wider_than_stroke``), or ``None`` when the finger cannot push it aside.

    The model, a finger sliding down a sloped flank:

    0. the object rests on a table and the approach is within :data:`PUSH_APPROACH_MAX` of
       straight down (without a table nothing holds the object against the push's other
       components; from the side the finger would shove it ahead);
    1. only one pad starts inside the object (both: it is wider than the stroke there);
    2. every pad point inside it entered it, as the gripper came down along ``z``, through a
       face the finger slides on: the face's inward normal ``m`` (facet or smooth surface, as
       ``normals``) more than the friction angle from the motion,
       ``z . m < 1 / sqrt(1 + mu^2)`` (within the friction cone the finger sticks and presses
       the object along the approach, into the table: it stops short), and facing away from
       the pad, ``m . (s y) > 0`` with ``s y`` that pad's closing direction (the slide pushes
       the object away from the pad);
    3. the object slides along the table away from the pad, along the closing axis' part in
       the table's plane (not along the flank's own horizontal direction: the two differ by
       the flank's slant across the pad, a second-order effect at the pushes this allows),
       until the line of the pad point deepest in it leaves it: by ``overlap / cos(tilt)``,
       ``overlap`` that point's depth along ``y`` and ``tilt`` the closing axis' angle to
       the table;
    4. on a table it slides before it tips or rolls: pushed sideways at height ``h`` (the
       highest entry point above the table) it slides once the push reaches ``mu m g`` and
       tips about its support's edge in the push direction, ``b`` beyond the COM, once it
       reaches ``m g b / h``; so it slides when ``b >= mu h`` (the table's friction taken as
       ``mu``; its support, the vertices within :data:`SUPPORT_TOLERANCE_M` of the table's
       plane).
       A cylinder or a sphere rolls (``b = 0``): a simulated approach kicks it rolling past
       the push;
    5. that push is at most ``limit_m`` (a robot's approach that moves a resting object
       further has collided: the simulated approach's ``moved_m``).

    The push's turning of the object about the vertical is not modelled (the simulated
    approach tolerates 0.05 rad).

    Parameters
    ----------
    friction : float
        The finger-object friction coefficient ``mu``.
    limit_m : float
        The largest push, m.
    table : Table, optional
        The table the object rests on (``None``: none, and no push).

    Returns
    -------
    ndarray, shape (3,), or None
        The gripper's shift relative to the object (COM frame, m) the push amounts to: the
        object is pushed by its opposite.
    """
    x, y, z = rot[:, 0], rot[:, 1], rot[:, 2]
    if table is None or -float(z @ table.normal) < math.cos(PUSH_APPROACH_MAX):
        return None
    _, grid_uv, cd, window = _pad_lines(obj, gripper, tcp, rot)
    smooth = normals == "surface"
    pm = obj.contact_surface.projected(y, x, z, window)
    half = 0.5 * gripper.stroke
    starting_inside = []
    for start, sign in ((cd - half, 1.0), (cd + half, -1.0)):
        t, _, entering = pm.first_hits(grid_uv, start, sign)
        inside = np.isfinite(t) & ~entering
        if inside.any():
            starting_inside.append((start, sign, inside))
    if len(starting_inside) != 1:
        return None
    start, sign, inside = starting_inside[0]
    points = grid_uv[inside]  # (K, 2): the inside points' (x, z) coordinates
    back, _, _ = pm.first_hits(points, start, -sign)  # outwards, to where the object ends
    if not np.isfinite(back).all():
        return None
    # the faces they entered through, coming down along z: the first crossing back along -z
    margin = 1e-9 * obj.size
    lines = np.column_stack([points[:, 0], np.full(len(points), start)])  # (x, y) coordinates
    entry_window = (
        float(lines[:, 0].min()) - margin,
        float(lines[:, 0].max()) + margin,
        start - margin,
        start + margin,
    )
    pz = obj.contact_surface.projected(z, x, y, entry_window, smooth)
    travel, idx, _ = pz.first_hits(lines, points[:, 1], -1.0)
    if not np.isfinite(travel).all():
        return None
    n_out = pz.surface_normals(lines, idx) if smooth else pz.normals[idx]
    m = -n_out  # inward
    if not (m @ z < 1.0 / math.sqrt(1.0 + friction**2)).all():
        return None
    if not (m @ (sign * y) > 0.0).all():
        return None
    up = table.normal
    q = y - float(y @ up) * up
    tilt_cos = float(np.linalg.norm(q))  # >= cos 30 deg: y is across an approach within 30
    along = q / tilt_cos
    distance = (float(back.max()) + PUSH_CLEARANCE * obj.size) / tilt_cos
    if distance > limit_m:
        return None
    # slides before it tips (4.)
    entry = lines[:, :1] * x + start * y + (points[:, 1] - travel)[:, None] * z
    height = float(table.heights(entry).max())
    vertices = np.asarray(obj.mesh.vertices, dtype=float)
    support = vertices[np.abs(table.heights(vertices)) <= SUPPORT_TOLERANCE_M]
    if len(support) == 0 or float((support @ (sign * along)).max()) < friction * height:
        return None
    return -sign * distance * along


def close_after_push(
    obj: ObjectModel,
    gripper: GripperModel,
    tcp: np.ndarray,
    rot: np.ndarray,
    normals: str,
    friction: float,
    limit_m: float,
    table: Table | None = None,
) -> tuple[GripperCandidate | Closure, float]:
    """:func:`close_gripper`, and where a pad starts inside the object, the closing after the
    approach's push (:func:`approach_push`) when the finger can give it one.

    A push along the table that is not along the closing axis moves the pads across a curved
    flank, so the same pad can still start inside after it: the push goes on, in up to
    :data:`PUSH_STEPS` steps whose lengths add up to at most ``limit_m`` (the continuous push
    of a finger sliding down the flank).  When a step leaves the other pad inside, the
    object is as wide as the stroke there: it does not fit.

    Returns
    -------
    GripperCandidate or Closure, float
        The closing and the push that made it, m (0: none; a closing that still does not fit
        is returned as the closing without a push, with 0).
    """
    unpushed = close_gripper(obj, gripper, tcp, rot, normals)
    cand = unpushed
    total, spent, side = np.zeros(3), 0.0, 0.0
    for _ in range(PUSH_STEPS):
        if not (isinstance(cand, Closure) and cand.reason == "wider_than_stroke"):
            break
        room = limit_m - spent
        shift = None
        if room > 0:
            shift = approach_push(obj, gripper, tcp + total, rot, friction, room, table, normals)
        turned = shift is not None and side != 0.0 and side * float(shift @ rot[:, 1]) < 0
        if shift is None or turned:
            return unpushed, 0.0
        side = float(np.sign(shift @ rot[:, 1]))
        total = total + shift
        spent += float(np.linalg.norm(shift))
        cand = close_gripper(obj, gripper, tcp + total, rot, normals)
    if isinstance(cand, Closure):
        return unpushed, 0.0
    return cand, float(np.linalg.norm(total))


def gripper_stream(
    obj: ObjectModel,
    gripper: GripperModel,
    rng: np.random.Generator,
    rolls: int,
    table: Table | None = None,
    normals: str = "facet",
    margin: float = 0.0,
) -> Iterator[GripperCandidate | Closure]:
    """Endless candidate grasps (or the reason a drawn pose gives none), ``rolls`` per
    antipodal pair spread evenly about the closing axis; all randomness from ``rng``.  With a
    table the first roll is the one approaching most from above (:func:`top_down_angle`),
    without one it is at a random angle; ``margin``: the safety margin (m) the gripper is
    lifted to clear the table by (:func:`lifted_closure`)."""
    if obj.dimension != 3:
        from cagegrasp.errors import InputError

        raise InputError("the parallel-jaw gripper applies to 3D objects (use --hand three)")
    for p, n, offset in surface_draws(obj, rng):
        hit = exit_point(obj, p, n)
        if hit is None:
            for _ in range(rolls):
                yield Closure("pad_misses_object")
            continue
        q, _ = hit
        length = float(np.linalg.norm(q - p))
        if length > gripper.stroke:
            for _ in range(rolls):
                yield Closure("wider_than_stroke")
            continue
        axis = (q - p) / length if length > 0 else n
        tcp = 0.5 * (p + q)
        if table is not None:
            top = top_down_angle(axis, table.normal)
            offset = offset if top is None else top
        for k in range(rolls):
            rot = frame(axis, offset + 2 * math.pi * k / rolls)
            try:
                if table is not None and palm_cannot_clear(gripper, tcp, rot, table):
                    yield Closure("below_table")
                    continue
                closed = lifted_closure(obj, gripper, tcp, rot, table, normals, margin)
            except Exception as exc:  # one candidate's bug must not end the plan
                closed = Closure.failure(exc)
            yield closed
