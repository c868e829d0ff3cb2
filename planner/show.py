"""Pictures of a grasps document: a PNG (matplotlib) and an HTML page (trimesh's scene export).

The object is rebuilt by the document (:attr:`GraspsDocument.object`: the source with its
intake options, checked against the recorded SHA-256); contacts, inward normals and finger
bodies come from the grasps, all in the object's COM frame.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from cagegrasp.fileio import write_text
from cagegrasp.objects.gripper import GripperModel
from cagegrasp.planner.collision import rotation_z_to
from cagegrasp.planner.document import DocumentGrasp, GraspsDocument
from cagegrasp.planner.figures import pyplot, save_png
from cagegrasp.planner.transforms import pose_matrix

__all__ = ["MAX_SHOW_TOP", "hand_meshes", "write_html", "write_png"]

_COLOURS = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown"]

#: Most grasps one picture draws: beyond a dozen the panels are unreadable and the HTML page
#: (one mesh per finger part) grows by megabytes per grasp.
MAX_SHOW_TOP = 12


def hand_meshes(hand, cand) -> list:
    """The hand's parts at a grasp as trimesh meshes (COM frame, 3D): the gripper's palm and
    fingers (boxes), a URDF hand's link geometry at the grasp's joint configuration (placed by
    pinocchio's forward kinematics), or each free finger's tip sphere and body capsule."""
    import trimesh

    out = []
    if getattr(hand, "kind", None) == "urdf":
        return _urdf_meshes(hand, cand)
    if isinstance(hand, GripperModel):
        rot, tcp = cand.pose[:3, :3], cand.pose[:3, 3]
        for _, centre, size in hand.boxes(cand.width):
            box = trimesh.creation.box(size)
            box.apply_transform(pose_matrix(rot, tcp + rot @ centre))
            out.append(box)
        return out
    for p, n, m in zip(cand.positions, cand.normals, cand.joints, strict=True):
        if p.shape == (2,):
            p, n, m = (np.append(x, 0.0) for x in (p, n, m))
        centre = p - hand.tip_radius * n
        tip = trimesh.creation.icosphere(2, max(hand.tip_radius, 1e-4))
        tip.apply_translation(centre)
        out.append(tip)
        if hand.body_length > 0 and hand.body_radius > 0:
            cap = trimesh.creation.capsule(height=hand.body_length, radius=hand.body_radius)
            t = pose_matrix(rotation_z_to(-m), centre - 0.5 * hand.body_length * m)
            cap.apply_transform(t)
            out.append(cap)
    return out


def _urdf_meshes(hand, cand) -> list:
    import trimesh

    from cagegrasp.objects.urdf_hand import kinematic_hand

    kin = kinematic_hand(hand)
    out = []
    for g, m in zip(kin.geometries, kin.placements(cand.configuration), strict=True):
        if g.shape == "box":
            part = trimesh.creation.box(g.size)
        elif g.shape == "sphere":
            part = trimesh.creation.icosphere(2, float(g.size[0]))
        elif g.shape == "cylinder":
            part = trimesh.creation.cylinder(float(g.size[0]), float(g.size[1]))
        elif g.shape == "capsule":
            part = trimesh.creation.capsule(height=float(g.size[1]), radius=float(g.size[0]))
        else:
            part = trimesh.Trimesh(g.vertices, g.faces, process=False)
        part.apply_transform(cand.pose @ m)
        out.append(part)
    return out


def _table_quad(table, centre: np.ndarray, half: float) -> np.ndarray:
    """A square of the table plane around the point below ``centre``, shape (4, 3)."""
    pose = table.object_pose()
    axes = pose[:3, :3]  # rows: table x, y, z in the COM frame
    foot = centre - (table.heights(centre)) * table.normal
    return np.array(
        [
            foot + half * (sx * axes[0] + sy * axes[1])
            for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
        ]
    )


def _grasp_title(g: DocumentGrasp) -> str:
    d = g.data
    if d.get("status") == "failed":
        value = "evaluation failed"
    elif not d.get("holds"):
        value = "does not hold"
    elif d.get("all_blocked"):
        value = "min z: all blocked"
    else:
        value = f"min z {d['min']:.2f} N"
    width = d.get("width_m")
    extra = "" if width is None else f", width {width * 1e3:.1f} mm"
    return f"rank {g.rank}: {value}{extra}"


def _panel_3d(ax, doc: GraspsDocument, obj, g: DocumentGrasp, colour: str) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v, f = obj.mesh.vertices, obj.mesh.faces
    ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=f, color="0.75", alpha=0.3, linewidth=0.0)
    points = [v]
    for part in hand_meshes(doc.hand, g.candidate):
        ax.add_collection3d(
            Poly3DCollection(part.triangles, facecolor=colour, alpha=0.35, edgecolor="none")
        )
        points.append(part.vertices)
    for k in range(len(g.candidate.joints)):
        pts = g.candidate.finger_contacts(k)
        nor = g.candidate.finger_normals(k)
        ax.scatter(*pts.T, color="k", s=8)
        for p, n in zip(pts, nor, strict=True):
            ax.plot(*np.array([p, p + 0.12 * obj.size * n]).T, color="k", lw=0.8)
    table = doc.scene.table
    if table is not None:
        quad = _table_quad(table, np.zeros(3), 0.75 * obj.size)
        ax.add_collection3d(Poly3DCollection([quad], facecolor="tan", alpha=0.25))
        points.append(quad)
    allp = np.vstack(points)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_zlabel("z [m]", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.set_title(_grasp_title(g), fontsize=9)


def _panel_2d(ax, doc: GraspsDocument, obj, g: DocumentGrasp, colour: str) -> None:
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


def write_png(doc: GraspsDocument, path: str, top: int = 3, inputs: Iterable[str] = ()) -> str:
    """One panel per top grasp (the object, the hand at the grasp, contacts with their
    inward normals, the table) and a panel of their per-direction profiles."""
    plt = pyplot()
    obj = doc.object
    grasps = doc.grasps[:top]
    panels = len(grasps) + 1
    cols = min(panels, 3)
    rows = -(-panels // cols)
    fig = plt.figure(figsize=(4.6 * cols, 4.2 * rows), dpi=100)
    for k, g in enumerate(grasps):
        colour = _COLOURS[k % len(_COLOURS)]
        if obj.dimension == 2:
            _panel_2d(fig.add_subplot(rows, cols, k + 1), doc, obj, g, colour)
        else:
            _panel_3d(fig.add_subplot(rows, cols, k + 1, projection="3d"), doc, obj, g, colour)
    bx = fig.add_subplot(rows, cols, panels)
    finite = [
        p["value"] for g in grasps for p in g.data["profile"] if p.get("value") is not None
    ] or [1.0]
    ceiling = 1.15 * max(finite)
    width = 0.8 / max(1, len(grasps))
    for k, g in enumerate(grasps):
        vals = np.array(
            [ceiling if p.get("blocked") else (p.get("value") or 0.0) for p in g.data["profile"]]
        )
        x = np.arange(len(vals)) - 0.4 + width * (k + 0.5)
        bx.bar(
            x,
            vals,
            width,
            color=_COLOURS[k % len(_COLOURS)],
            label=f"rank {g.rank}" + ("" if g.holds else " (does not hold)"),
        )
    bx.set_xlabel("direction index i (paper order)", fontsize=8)
    bx.set_ylabel("z_i [N] (blocked: top of the axis)", fontsize=8)
    bx.set_title("robustness per direction", fontsize=9)
    if grasps:
        bx.legend(fontsize=7)
    fig.suptitle(f"{doc.name}: top {len(grasps)} grasps, hand {doc.hand.name}", fontsize=10)
    fig.tight_layout()
    return save_png(fig, path, "--png", inputs)


def write_html(doc: GraspsDocument, path: str, top: int = 3, inputs: Iterable[str] = ()) -> str:
    """A page with the object (semi-transparent), the hand of each top grasp in its own
    colour, the table, and a legend of ranks and values (trimesh's three.js export)."""
    import html as html_lib

    import trimesh
    from trimesh.viewer.notebook import scene_to_html

    obj = doc.object
    scene = trimesh.Scene()
    mesh = obj.mesh.copy()
    mesh.visual.face_colors = [200, 200, 200, 110]
    scene.add_geometry(mesh, node_name="object")
    palette = [[220, 40, 40, 200], [40, 80, 220, 200], [40, 160, 60, 200], [230, 140, 20, 200]]
    names = ["red", "blue", "green", "orange"]
    legend = []
    for k, g in enumerate(doc.grasps[:top]):
        for j, part in enumerate(hand_meshes(doc.hand, g.candidate)):
            part.visual.face_colors = palette[k % len(palette)]
            scene.add_geometry(part, node_name=f"rank{g.rank}_part{j}")
        legend.append(f"{names[k % len(names)]}: {_grasp_title(g)}")
    table = doc.scene.table
    if table is not None:
        slab = trimesh.creation.box((1.5 * obj.size, 1.5 * obj.size, 0.002))
        to_com = np.linalg.inv(table.object_pose())
        slab.apply_transform(to_com @ pose_matrix(np.eye(3), [0.0, 0.0, -0.001]))
        slab.visual.face_colors = [210, 180, 140, 90]
        scene.add_geometry(slab, node_name="table")
    page = scene_to_html(scene)
    items = "".join(f"<li>{html_lib.escape(x)}</li>" for x in legend)
    header = (
        '<div style="position:absolute;top:8px;left:8px;z-index:10;background:#fffd;'
        'font:13px sans-serif;padding:6px 10px;border-radius:4px">'
        f"<b>{html_lib.escape(doc.name)}</b>, hand {html_lib.escape(doc.hand.name)}<ul>"
        f"{items}</ul></div>"
    )
    page = page.replace("<body>", "<body>" + header, 1) if "<body>" in page else header + page
    return write_text(path, page, "--html", inputs)
