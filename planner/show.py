"""Pictures of a grasps document: a PNG (matplotlib) and an HTML page (trimesh's scene export).

The object is rebuilt by the document (:attr:`GraspsDocument.object`: the source with its
intake options, checked against the recorded SHA-256); contacts, inward normals and finger
bodies come from the grasps (COM frame), and everything is drawn in the **view frame**
(:func:`view_transform`): the table's frame when the document has a table (its surface
``z = 0``, ``z`` up, the object resting on it, the hand coming from where it comes), else
gravity down.  Each 3D panel is fitted to the object and the contacts (the hand's parts are
cut at the panel's box, so a 20 cm palm does not shrink a 5 cm object to a speck); the HTML
page opens looking at the object.  The profiles are one strip per grasp: the 12 axis
directions labelled, the combined ones after them, the value as a colour (log scale), blocked
directions black, each grasp's weakest direction marked.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from cagegrasp.fileio import write_text
from cagegrasp.objects.transforms import pose_matrix, rotation_onto
from cagegrasp.planner.document import GraspsDocument
from cagegrasp.planner.figures import plain_text, pyplot, save_png
from cagegrasp.planner.hands import hand_kind
from cagegrasp.planner.record import GraspRecord

__all__ = ["MAX_SHOW_TOP", "hand_meshes", "view_transform", "write_html", "write_png"]

_COLOURS = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown"]

#: Most grasps one picture draws: beyond a dozen the panels are unreadable and the HTML page
#: (one mesh per finger part) grows by megabytes per grasp.
MAX_SHOW_TOP = 12


def hand_meshes(hand, cand) -> list:
    """The hand's parts at a grasp as trimesh meshes (COM frame, 3D): the gripper's palm and
    fingers (boxes), a URDF hand's link geometry at the grasp's joint configuration (placed by
    pinocchio's forward kinematics), or each free finger's tip sphere and body capsule
    (:meth:`~cagegrasp.planner.hands.HandKind.meshes`)."""
    return hand_kind(hand).meshes(cand)


def view_transform(doc: GraspsDocument) -> np.ndarray:
    """The 4x4 transform from the COM frame to the view frame (m): the table's frame
    (``Table.object_pose``: its surface ``z = 0``, ``z`` up) when the document has a table,
    else a rotation taking gravity to ``-z`` (planar documents: the identity)."""
    if doc.dimension == 2:
        return np.eye(4)
    table = doc.scene.table
    if table is not None:
        return table.object_pose()
    g = np.asarray(doc.gravity, dtype=float)
    norm = float(np.linalg.norm(g))
    rot = np.eye(3) if norm == 0 else rotation_onto(g / norm, np.array([0.0, 0.0, -1.0]))
    return pose_matrix(rot, np.zeros(3))


def _apply(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    return np.asarray(points, dtype=float) @ t[:3, :3].T + t[:3, 3]


#: Width of an axis direction's column in the profile strips, in combined directions' widths
#: (12 labelled columns and 64 narrow ones share the row).
AXIS_COLUMN = 3.0

#: Margin of a 3D panel's box around the object and the contacts, as a fraction of the
#: object's size: room for the normals and a hint of the fingers, not the whole arm.
VIEW_MARGIN = 0.35


def _view_box(obj, points: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cube a 3D panel shows (view frame): the object and ``points`` (COM frame), with a
    margin of :data:`VIEW_MARGIN` of the object's size."""
    pts = np.vstack([_apply(t, obj.mesh.vertices), _apply(t, points)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) + VIEW_MARGIN * obj.size
    return mid - half, mid + half


def _clipped(triangles: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """The parts of triangles (shape (F, 3, 3)) inside the box ``[lo, hi]``: polygons
    (Sutherland-Hodgman against the six faces), those wholly inside as they are."""
    tri = np.asarray(triangles, dtype=float)
    inside = np.all((tri >= lo) & (tri <= hi), axis=(1, 2))
    out = list(tri[inside])
    outside = np.any(np.all(tri < lo, axis=1) | np.all(tri > hi, axis=1), axis=1)
    for poly in tri[~inside & ~outside]:
        pts = list(poly)
        for axis in range(3):
            for bound, keep in ((lo[axis], 1.0), (hi[axis], -1.0)):
                if not pts:
                    break
                new = []
                for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
                    da, db = keep * (a[axis] - bound), keep * (b[axis] - bound)
                    if da >= 0:
                        new.append(a)
                    if (da >= 0) != (db >= 0):
                        new.append(a + (b - a) * (da / (da - db)))
                pts = new
        if len(pts) >= 3:
            out.append(np.array(pts))
    return out


def _grasp_title(g: GraspRecord) -> str:
    if g.status == "failed":
        value = "evaluation failed"
    elif not g.holds:
        value = "does not hold"
    elif g.all_blocked:
        value = "min z: all blocked"
    else:
        value = f"min z {g.min:.2f} N"
    width = g.width_m
    extra = "" if width is None else f", width {width * 1e3:.1f} mm"
    return f"rank {g.rank}: {value}{extra}"


def _panel_3d(ax, doc: GraspsDocument, obj, g: GraspRecord, colour: str) -> None:
    """The object, the hand at the grasp (cut at the panel's box), the contacts with their
    inward normals and the table, in the view frame, fitted to the object and the contacts."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    t = view_transform(doc)
    cand = g.candidate
    contacts = np.vstack([cand.finger_contacts(k) for k in range(len(cand.joints))])
    lo, hi = _view_box(obj, contacts, t)
    table = doc.scene.table
    if table is not None:  # the table under the box, drawn first (everything rests on it)
        quad = np.array(
            [[lo[0], lo[1], 0], [hi[0], lo[1], 0], [hi[0], hi[1], 0], [lo[0], hi[1], 0]]
        )
        ax.add_collection3d(Poly3DCollection([quad], facecolor="tan", alpha=0.35), autolim=False)
    v = _apply(t, obj.mesh.vertices)
    ax.plot_trisurf(
        v[:, 0], v[:, 1], v[:, 2], triangles=obj.mesh.faces, color="0.7", alpha=0.45, lw=0.0
    )
    for part in hand_meshes(doc.hand, cand):
        part.apply_transform(t)
        polys = _clipped(part.triangles, lo, hi)
        if polys:
            # (no autoscaling: the panel's limits are set below; matplotlib's autoscale of
            # a 3D collection overflowed once in CI on a degenerate data box)
            ax.add_collection3d(
                Poly3DCollection(polys, facecolor=colour, alpha=0.3, edgecolor="none"),
                autolim=False,
            )
    for k in range(len(cand.joints)):
        pts = _apply(t, cand.finger_contacts(k))
        nor = cand.finger_normals(k) @ t[:3, :3].T
        ax.scatter(*pts.T, color="k", s=10, depthshade=False)
        for p, n in zip(pts, nor, strict=True):
            ax.plot(*np.array([p, p + 0.15 * obj.size * n]).T, color="k", lw=0.9)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-58)
    frame = "table frame" if table is not None else "gravity down"
    ax.set_xlabel(f"x [m] ({frame})", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_zlabel("z [m]" + (", table z = 0" if table is not None else ""), fontsize=7)
    ax.tick_params(labelsize=6)
    ax.set_title(_grasp_title(g), fontsize=9)


def _panel_2d(ax, doc: GraspsDocument, obj, g: GraspRecord, colour: str) -> None:
    poly = np.vstack([obj.polygon, obj.polygon[:1]])
    ax.fill(poly[:, 0], poly[:, 1], color="0.85", edgecolor="0.3")
    hand = doc.hand
    size = obj.size
    for p, n, m in zip(g.candidate.positions, g.candidate.normals, g.candidate.joints, strict=True):
        centre = p - hand.tip_radius * n
        end = centre - hand.body_length * m
        ax.plot([centre[0], end[0]], [centre[1], end[1]], color=colour, lw=3)
        ax.add_patch(_circle(centre, hand.tip_radius, colour))
        ax.annotate(
            "", xy=p + 0.15 * size * n, xytext=p, arrowprops={"arrowstyle": "->", "color": "k"}
        )
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_title(_grasp_title(g), fontsize=9)


def _circle(centre, radius, colour):
    from matplotlib.patches import Circle

    return Circle(tuple(centre[:2]), radius, color=colour, alpha=0.6)


def _profile_strips(fig, ax, grasps: list[GraspRecord], dimension: int) -> None:
    """One strip per grasp: ``z_i`` per direction as a colour (log scale), the axis
    directions labelled, the combined ones after them; blocked directions black, a grasp that
    does not hold grey, each grasp's weakest direction marked with a white cross."""
    from matplotlib.colors import ListedColormap, LogNorm
    from matplotlib.patches import Patch

    if not grasps:
        ax.set_axis_off()
        return
    labels = [p.get("label", str(i)) for i, p in enumerate(grasps[0].profile)] or [""]
    n = max(len(g.profile) for g in grasps) or 1
    values = np.full((len(grasps), n), np.nan)
    blocked = np.zeros((len(grasps), n), dtype=bool)
    for r, g in enumerate(grasps):
        for i, p in enumerate(g.profile):
            if p.get("blocked"):
                blocked[r, i] = True
            elif p.get("value") is not None:
                values[r, i] = max(float(p["value"]), 1e-6)
    # the axis directions get wide columns, the combined ones narrow: each family readable
    axes = min(12 if dimension == 3 else 6, n)
    widths = np.where(np.arange(n) < axes, AXIS_COLUMN, 1.0)
    edges = np.concatenate([[0.0], np.cumsum(widths)])
    centres = 0.5 * (edges[:-1] + edges[1:])
    rows = np.arange(len(grasps) + 1) - 0.5
    finite = values[np.isfinite(values)]
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        norm = LogNorm(vmin=lo, vmax=hi if hi > lo else lo * 1.01)
        mesh = ax.pcolormesh(edges, rows, np.ma.masked_invalid(values), cmap="viridis", norm=norm)
        bar = fig.colorbar(mesh, ax=ax, fraction=0.03, pad=0.01)
        bar.set_label("z_i [N]", fontsize=7)
        bar.ax.tick_params(labelsize=6)
    unknown = ~blocked & ~np.isfinite(values)
    for mask, colour in ((unknown, "0.85"), (blocked, "black")):
        ax.pcolormesh(
            edges,
            rows,
            np.ma.masked_where(~mask, np.ones_like(values)),
            cmap=ListedColormap([colour]),
        )
    for r, g in enumerate(grasps):
        weak = g.weakest
        if weak is not None:
            x = centres[weak["index"]]
            ax.plot(x, r, marker="x", color="white", ms=7, mew=2.2)
            ax.plot(x, r, marker="x", color="red", ms=5, mew=1.2)
    ticks = list(centres[:axes])
    names = [plain_text(labels[i]) if i < len(labels) else str(i) for i in range(axes)]
    if n > axes:
        ax.axvline(edges[axes], color="white", lw=2)
        ticks.append(0.5 * (edges[axes] + edges[-1]))
        names.append(f"{n - axes} combined directions (paper order)")
    ax.set_xticks(ticks)
    ax.set_xticklabels(names, fontsize=7)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(len(grasps) - 0.5, -0.5)
    ax.set_yticks(range(len(grasps)))
    ax.set_yticklabels([f"rank {g.rank}" for g in grasps], fontsize=7)
    ax.set_title("robustness per direction (x: the weakest)", fontsize=9, loc="left")
    ax.legend(
        handles=[
            Patch(facecolor="black", label="blocked (inf)"),
            Patch(facecolor="0.85", label="does not hold"),
        ],
        fontsize=7,
        loc="lower right",
        bbox_to_anchor=(1.0, 1.0),
        ncol=2,
        frameon=False,
    )


def write_png(doc: GraspsDocument, path: str, top: int = 3, inputs: Iterable[str] = ()) -> str:
    """One panel per top grasp (the object, the hand at the grasp, contacts with their
    inward normals, the table) and a panel of their per-direction profiles."""
    plt = pyplot()
    obj = doc.object
    grasps = doc.grasps[:top]
    cols = max(1, min(len(grasps), 3))
    rows = -(-len(grasps) // cols)
    strip = 0.9 + 0.28 * len(grasps)  # the profile row's height, inches
    fig = plt.figure(figsize=(4.6 * max(cols, 2), 4.2 * rows + strip + 0.6), dpi=100)
    grid = fig.add_gridspec(rows + 1, cols, height_ratios=[4.2] * rows + [strip])
    for k, g in enumerate(grasps):
        colour = _COLOURS[k % len(_COLOURS)]
        cell = grid[k // cols, k % cols]
        if obj.dimension == 2:
            _panel_2d(fig.add_subplot(cell), doc, obj, g, colour)
        else:
            _panel_3d(fig.add_subplot(cell, projection="3d"), doc, obj, g, colour)
    _profile_strips(fig, fig.add_subplot(grid[rows, :]), grasps, doc.dimension)
    title = f"{doc.name}: top {len(grasps)} grasps, hand {doc.hand.name}"
    fig.suptitle(plain_text(title), fontsize=10)
    fig.tight_layout()
    return save_png(fig, path, "--png", inputs)


#: glTF (the HTML page's three.js viewer) is y-up: the view frame's z-up turned onto it.
_Y_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])

#: The viewer's line that aims its controls at the whole scene's centre, and the one that
#: aims them at the object (a 20 cm palm beside a 5 cm object would take the view).
_AIM_SCENE = "centerControls(scene,camera,controls);"
_AIM_OBJECT = "centerControls(scene.getObjectByName('object')||scene,camera,controls);"


def write_html(doc: GraspsDocument, path: str, top: int = 3, inputs: Iterable[str] = ()) -> str:
    """A page with the object (semi-transparent), the hand of each top grasp in its own
    colour, the table, and a legend of ranks and values (trimesh's three.js export), in the
    view frame (:func:`view_transform`, table horizontal, turned y-up for glTF), opening on
    the object."""
    import html as html_lib

    import trimesh
    from trimesh.viewer.notebook import scene_to_html

    obj = doc.object
    t = _Y_UP @ view_transform(doc)
    scene = trimesh.Scene()
    mesh = obj.mesh.copy()
    mesh.apply_transform(t)
    mesh.visual.face_colors = [200, 200, 200, 110]
    scene.add_geometry(mesh, node_name="object")
    palette = [[220, 40, 40, 200], [40, 80, 220, 200], [40, 160, 60, 200], [230, 140, 20, 200]]
    names = ["red", "blue", "green", "orange"]
    legend = []
    for k, g in enumerate(doc.grasps[:top]):
        for j, part in enumerate(hand_meshes(doc.hand, g.candidate)):
            part.apply_transform(t)
            part.visual.face_colors = palette[k % len(palette)]
            scene.add_geometry(part, node_name=f"rank{g.rank}_part{j}")
        legend.append(f"{names[k % len(names)]}: {_grasp_title(g)}")
    table = doc.scene.table
    if table is not None:  # its surface at height 0 of the view frame, under the object
        centre = _apply(view_transform(doc), np.zeros((1, 3)))[0]
        slab = trimesh.creation.box((2.5 * obj.size, 2.5 * obj.size, 0.002))
        slab.apply_transform(_Y_UP @ pose_matrix(np.eye(3), [centre[0], centre[1], -0.001]))
        slab.visual.face_colors = [210, 180, 140, 120]
        scene.add_geometry(slab, node_name="table")
    bounds = mesh.bounds
    scene.set_camera(
        angles=(-0.35, 0.55, 0.0),  # from the side and a little above, rad
        distance=4.5 * obj.size,
        center=0.5 * (bounds[0] + bounds[1]),
    )
    page = scene_to_html(scene).replace(_AIM_SCENE, _AIM_OBJECT, 1)
    items = "".join(f"<li>{html_lib.escape(x)}</li>" for x in legend)
    header = (
        '<div style="position:absolute;top:8px;left:8px;z-index:10;background:#fffd;'
        'font:13px sans-serif;padding:6px 10px;border-radius:4px">'
        f"<b>{html_lib.escape(doc.name)}</b>, hand {html_lib.escape(doc.hand.name)}<ul>"
        f"{items}</ul></div>"
    )
    page = page.replace("<body>", "<body>" + header, 1) if "<body>" in page else header + page
    return write_text(path, page, "--html", inputs)
