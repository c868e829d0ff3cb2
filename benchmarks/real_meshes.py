"""Real meshes as they come: 90 meshes of pybullet's ``pybullet_data`` (the ``meshes`` extra)
through intake and planning, with default options and then with ``--repair``.

The set: the object-like meshes (bunny, duck, teddy, mugs, toys, trays, ...: 28) and the first
62 of ``random_urdfs``; robot links, terrains and scenes are left out.  For each mesh: the
outcome (``default``: plans as it is; ``repair``: plans with ``--repair``; ``failed``: the
one-line message), the notes intake made (units read, bodies merged, repairs), and the check
that no planned contact lies inside the object (a point just outside the contact, along the
outward normal, must be outside the solid; by ray parity, independent of the planner).  The
plan: the ``three`` hand, 10 samples, no table (the fastest check of intake and sampling).

Usage: ``python benchmarks/real_meshes.py [--out FILE]``; prints a table and writes JSON with
every mesh's outcome.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from _common import RESULTS, machine, write_results

from cagegrasp.errors import CagegraspError
from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.loading import load_object
from cagegrasp.objects.meshes import Intake
from cagegrasp.objects.rays import ray_hit
from cagegrasp.planner.planning import plan

OBJECTS = [
    "bunny.obj",
    "cube.obj",
    "duck.obj",
    "duck_vhacd.obj",
    "soccerball.obj",
    "sphere_smooth.obj",
    "stone.obj",
    "teddy2_VHACD_CHs.obj",
    "textured_sphere_smooth.obj",
    "domino/domino.obj",
    "jenga/jenga.obj",
    "lego/lego.obj",
    "lego/lego_vhacd.obj",
    "objects/mug.obj",
    "objects/mug_col.obj",
    "toys/concave_box.obj",
    "toys/cube.obj",
    "toys/cylinder.obj",
    "toys/prism.obj",
    "toys/shape_sorter.obj",
    "tray/tray_textured.obj",
    "tray/tray_textured2.obj",
    "tray/tray_textured4.obj",
    "torus/torus_textured.obj",
    "urdf/mug.obj",
    "urdf/mug_col.obj",
    "table/table.obj",
    "table_square/table.obj",
] + [f"random_urdfs/{k:03d}/{k:03d}.obj" for k in range(62)]


def _inside(triangles, point) -> bool:
    """Point in a closed mesh by ray parity (three rays, majority)."""
    votes = 0
    for d in ([0.577, 0.577, 0.578], [-0.3, 0.8, 0.52], [0.1, -0.2, -0.975]):
        d = np.asarray(d) / np.linalg.norm(d)
        origin = np.asarray(point, dtype=float)
        hits = 0
        for _ in range(64):
            t, k = ray_hit(triangles, origin, d)
            if k < 0:
                break
            hits += 1
            origin = origin + (t + 1e-9) * d
        votes += hits % 2
    return votes >= 2


def _try(path: str, repair: bool) -> dict:
    obj = load_object(path, Intake(repair=repair))
    res = plan(obj, hand_preset("three"), samples=10, seed=0)
    eps = 1e-3 * obj.size
    inside = 0
    contacts = 0
    for pg in res.grasps:
        for k in range(len(pg.candidate.joints)):
            for p, n in zip(
                pg.candidate.finger_contacts(k), pg.candidate.finger_normals(k), strict=True
            ):
                contacts += 1
                inside += _inside(obj.mesh.triangles, p - eps * n)
    return {
        "evaluated": len(res.grasps),
        "holding": res.holding,
        "contacts": contacts,
        "contacts_inside": int(inside),
        "notes": list(obj.notes),
        "size_m": obj.size,
        "mass_kg": obj.mass,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(RESULTS, "real_meshes.json"))
    args = parser.parse_args()
    try:
        import pybullet_data
    except ImportError:
        raise SystemExit("needs the 'meshes' extra: pip install 'cagegrasp[meshes]'") from None
    root = pybullet_data.getDataPath()
    print(f"machine: {machine()}")
    rows = []
    t0 = time.perf_counter()
    for name in OBJECTS:
        path = os.path.join(root, name)
        row = {"mesh": name}
        for outcome, repair in (("default", False), ("repair", True)):
            try:
                row.update(_try(path, repair))
                row["outcome"] = outcome
                break
            except CagegraspError as exc:
                row["outcome"] = "failed"
                row["message"] = str(exc)
        rows.append(row)
        extra = row.get("message", "; ".join(n for n in row.get("notes", []) if "density" not in n))
        inside = row.get("contacts_inside", "-")
        print(f"{name:<34} {row['outcome']:<8} inside {inside!s:<3} {extra[:110]}")
    counts = {k: sum(r["outcome"] == k for r in rows) for k in ("default", "repair", "failed")}
    planned = counts["default"] + counts["repair"]
    inside = sum(r.get("contacts_inside", 0) for r in rows)
    print(
        f"{len(rows)} meshes: {counts['default']} plan as they are, {counts['repair']} with "
        f"--repair, {counts['failed']} fail ({100 * planned / len(rows):.0f} % plan; target "
        f"85 %); contacts inside the object: {inside}; {time.perf_counter() - t0:.0f} s"
    )
    payload = {
        "benchmark": "real_meshes",
        "counts": counts,
        "contacts_inside": inside,
        "rows": rows,
    }
    print(f"wrote {write_results(args.out, payload)}")


if __name__ == "__main__":
    main()
