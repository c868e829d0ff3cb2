"""Pictures of a grasps document: a PNG (matplotlib) and an HTML page (trimesh's scene export).

The object is rebuilt by the document (:attr:`GraspsDocument.object`: the source with its
intake options, checked against the recorded SHA-256); contacts, inward normals and finger
bodies come from the grasps, all in the object's COM frame.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from cagegrasp.fileio import write_text
from cagegrasp.planner.document import DocumentGrasp, GraspsDocument
from cagegrasp.planner.figures import pyplot, save_png

__all__ = ["MAX_SHOW_TOP", "write_html", "write_png"]

_COLOURS = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown"]

#: Most grasps one picture draws: beyond a dozen the panels are unreadable and the HTML page
#: (one mesh per finger part) grows by megabytes per grasp.
MAX_SHOW_TOP = 12


def _fingers(doc: GraspsDocument, grasp: DocumentGrasp):
    """Per finger: contact, normal, tip centre and body end (COM frame, 3D)."""
    hand = doc.hand
    cand = grasp.candidate
    out = []
    for p, n, m in zip(cand.positions, cand.normals, cand.joints, strict=True):
        if p.shape == (2,):
            p, n, m = (np.append(x, 0.0) for x in (p, n, m))
        centre = p - hand.tip_radius * n
        out.append((p, n, centre, centre - hand.body_length * m))
    return out


def write_png(doc: GraspsDocument, path: str, top: int = 3, inputs: Iterable[str] = ()) -> str:
    """Object, the top grasps (contacts, normals, finger bodies) and their profiles."""
    plt = pyplot()
    obj = doc.object
    grasps = doc.grasps[:top]
    fig = plt.figure(figsize=(12, 5.5), dpi=110)
    size = obj.size
    if obj.dimension == 2:
        ax = fig.add_subplot(1, 2, 1)
        poly = np.vstack([obj.polygon, obj.polygon[:1]])
        ax.fill(poly[:, 0], poly[:, 1], color="0.85", edgecolor="0.3")
        ax.set_aspect("equal")
    else:
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        v, f = obj.mesh.vertices, obj.mesh.faces
        ax.plot_trisurf(
            v[:, 0],
            v[:, 1],
            v[:, 2],
            triangles=f,
            color="0.8",
            alpha=0.35,
            linewidth=0.1,
            edgecolor="0.5",
        )
        lim = 0.75 * size
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(-lim, lim)
    for k, g in enumerate(grasps):
        col = _COLOURS[k % len(_COLOURS)]
        for j, (p, n, centre, end) in enumerate(_fingers(doc, g)):
            pts = np.array([centre, end])
            tip = p + 0.15 * size * n
            label = f"rank {g.rank}" if j == 0 else None
            if obj.dimension == 2:
                ax.plot(pts[:, 0], pts[:, 1], color=col, lw=3, label=label)
                ax.plot(*p[:2], "o", color=col)
                ax.annotate(
                    "", xy=tip[:2], xytext=p[:2], arrowprops={"arrowstyle": "->", "color": col}
                )
            else:
                ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=col, lw=3, label=label)
                ax.scatter(*p, color=col, s=20)
                ax.plot(*np.array([p, tip]).T, color=col, lw=1)
    ax.set_title(
        f"{doc.name}: top {len(grasps)} grasps ({doc.hand.name} hand)",
        fontsize=9,
    )
    if grasps:
        ax.legend(fontsize=7)
    bx = fig.add_subplot(1, 2, 2)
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
    bx.set_xlabel("direction index (paper order)")
    bx.set_ylabel("z_i [N] (blocked: top of the axis)")
    bx.set_title("robustness per direction", fontsize=9)
    if grasps:
        bx.legend(fontsize=7)
    fig.tight_layout()
    return save_png(fig, path, "--png", inputs)


def write_html(doc: GraspsDocument, path: str, top: int = 3, inputs: Iterable[str] = ()) -> str:
    """A page with the object and the top grasps' finger bodies (trimesh scene export)."""
    import trimesh
    from trimesh.viewer.notebook import scene_to_html

    obj = doc.object
    scene = trimesh.Scene()
    mesh = obj.mesh.copy()
    mesh.visual.face_colors = [200, 200, 200, 160]
    scene.add_geometry(mesh, node_name="object")
    hand = doc.hand
    palette = [[220, 40, 40, 255], [40, 80, 220, 255], [40, 160, 60, 255], [230, 140, 20, 255]]
    for k, g in enumerate(doc.grasps[:top]):
        for j, (_, _, centre, end) in enumerate(_fingers(doc, g)):
            length = float(np.linalg.norm(end - centre))
            radius = max(hand.body_radius, 1e-4)
            cap = trimesh.creation.capsule(height=max(length, 1e-6), radius=radius)
            axis = (end - centre) / length if length > 0 else np.array([0.0, 0.0, 1.0])
            rot = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], axis)
            rot[:3, 3] = centre
            cap.apply_transform(rot)
            tip = trimesh.creation.icosphere(2, max(hand.tip_radius, 1e-4))
            tip.apply_translation(centre)
            for part in (cap, tip):
                part.visual.face_colors = palette[k % len(palette)]
            scene.add_geometry(cap, node_name=f"rank{g.rank}_finger{j}")
            scene.add_geometry(tip, node_name=f"rank{g.rank}_tip{j}")
    return write_text(path, scene_to_html(scene), "--html", inputs)
