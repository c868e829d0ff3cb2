"""``--units auto`` against the truth, and the time per plan, on meshes of known size.

The meshes are written here, each a part of known true size in a known unit and format (CAD
parts in mm and in inches as STL, a glTF and a GLB in metres, OBJ files in cm and m, a PLY scan
in mm), and, with the ``meshes`` extra, pybullet's duck, bunny and teddy at the scales the
``pybullet`` suite gives them.  Each is planned with ``cagegrasp plan`` (a fresh process, as a
user runs it) for the default gripper and the three-finger hand; the script prints the unit
read, the rule that decided (file, hand, format, size), whether it is the truth, the plan's
wall time and its warnings.

Usage: ``python benchmarks/unit_reading.py [--samples N] [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import trimesh
from _common import RESULTS, machine, write_results

from cagegrasp.objects.units import size_rule

UNIT_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}


def _bracket(size_m):
    """An L-bracket: two plates at a right angle (a CAD part), ``size_m`` its length."""
    a = trimesh.creation.box((size_m, 0.4 * size_m, 0.08 * size_m))
    b = trimesh.creation.box((0.08 * size_m, 0.4 * size_m, 0.5 * size_m))
    b.apply_translation((0.46 * size_m, 0.0, 0.29 * size_m))
    return trimesh.boolean.union([a, b])


def _cases():
    """(name, mesh in metres, unit written, format, header or None)."""
    rod = trimesh.creation.cylinder(radius=0.006, height=0.061, sections=48)
    cube = trimesh.creation.box((0.02, 0.02, 0.02))
    block_in = trimesh.creation.box((2 * 0.0254, 1 * 0.0254, 0.75 * 0.0254))
    mug = trimesh.creation.cylinder(radius=0.04, height=0.1, sections=64)
    scan = trimesh.creation.icosphere(subdivisions=4, radius=0.035)
    scan.apply_scale((1.0, 0.8, 0.6))
    return [
        ("cube 20 mm", cube, "mm", "stl", None),
        ("rod 61 mm", rod, "mm", "stl", None),
        ("bracket 60 mm", _bracket(0.06), "mm", "stl", None),
        ("block 2 x 1 x 0.75 in", block_in, "in", "stl", None),
        ("bracket 3 in", _bracket(3 * 0.0254), "in", "stl", None),
        ("bracket 3 in, header says", _bracket(3 * 0.0254), "in", "stl", "part UNITS=in"),
        ("cube 20 mm, glTF", cube, "m", "gltf", None),
        ("mug 8 x 10 cm, GLB", mug, "m", "glb", None),
        ("mug 8 x 10 cm, OBJ in cm", mug, "cm", "obj", None),
        ("scan 7 cm, PLY in mm", scan, "mm", "ply", None),
        ("mug 8 x 10 cm, OBJ in m", mug, "m", "obj", None),
    ]


def _write(folder, name, mesh, unit, fmt, header):
    path = os.path.join(folder, name.replace(" ", "_").replace(",", "") + "." + fmt)
    m = mesh.copy()
    m.apply_scale(1.0 / UNIT_M[unit])
    if header is not None and fmt == "stl":
        text = trimesh.exchange.stl.export_stl_ascii(m)
        with open(path, "w") as fh:
            fh.write(text.replace("solid", f"solid {header}", 1))
    else:
        m.export(path)
    return path


def _plan(path, hand, samples, extra=()):
    out = path + f".{hand}.json"
    cmd = [sys.executable, "-m", "cagegrasp", "plan", path, "--hand", hand]
    cmd += ["--samples", str(samples), *extra, "-o", out, "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return None, wall, proc.stderr.strip().splitlines()[-1:]
    with open(out) as fh:
        return json.load(fh), wall, []


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20)
    parser.add_argument("--out", default=os.path.join(RESULTS, "unit_reading.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        jobs = [
            (name, _write(folder, name, mesh, unit, fmt, header), unit, float(max(mesh.extents)))
            for name, mesh, unit, fmt, header in _cases()
        ]
        jobs = [(n, p, u, size, ()) for n, p, u, size in jobs]
        try:
            import pybullet_data

            data = pybullet_data.getDataPath()
            for file, scale in (("duck_vhacd.obj", 0.05), ("bunny.obj", 0.03)):
                path = os.path.join(data, file)
                size = float(max(trimesh.load(path, force="mesh").extents)) * scale
                jobs.append((f"{file} x {scale}", path, "m", size, ("--scale", str(scale))))
        except ImportError:
            print("pybullet_data: skipped (the 'meshes' extra)")
        for name, path, truth, size, extra in jobs:
            for hand in ("parallel", "three"):
                doc, wall, err = _plan(path, hand, args.samples, extra)
                units = None if doc is None else doc["object"]["units"]
                read = None if units is None else units["unit"]
                got = None if doc is None else float(max(doc["object"]["extents_m"]))
                # the rule before issue 22: the size alone (up to 1 unit m, to 100 cm, else mm)
                old = None if units is None else size_rule(max(units["extents_in_units"]))
                row = {
                    "old_rule": old,
                    "mesh": name,
                    "hand": hand,
                    "truth": truth,
                    "read": read,
                    "basis": None if units is None else units["basis"],
                    "right": read == truth
                    or (got is not None and np.isclose(got, size, rtol=0.02)),
                    "true_size_m": size,
                    "read_size_m": got,
                    "wall_s": wall,
                    "holding": None if doc is None else doc["holding"],
                    "warnings": err if doc is None else doc["warnings"],
                }
                rows.append(row)
                mark = "right" if row["right"] else "WRONG"
                print(
                    f"{name:<30} {hand:<9} truth {truth:<3} old rule {old or '-':<3} "
                    f"read {read or '-':<3} "
                    f"({row['basis'] or '-'}): {mark}; {wall:.1f} s, "
                    f"{row['holding']} hold; {'; '.join(row['warnings'])[:110]}"
                )
    right = sum(r["right"] for r in rows)
    old_right = sum(r["old_rule"] == r["truth"] for r in rows if r["old_rule"] is not None)
    print(f"the size rule alone (before issue 22): {old_right} of {len(rows)} right")
    walls = sorted(r["wall_s"] for r in rows)
    print(
        f"{right} of {len(rows)} readings right; plan wall time median "
        f"{walls[len(walls) // 2]:.1f} s, max {walls[-1]:.1f} s"
    )
    print(f"machine after: {machine()}")
    print(f"wrote {write_results(args.out, {'benchmark': 'unit_reading', 'rows': rows})}")


if __name__ == "__main__":
    main()
