"""What the safety margin (``plan --clearance``) does to plans of the built-ins: per object and
hand, the placements drawn, those rejected as ``clearance``, the candidates evaluated, those
that hold, and those that hold among the top 10, at each margin (README "Clearance").

Each plan is ``cagegrasp plan OBJECT --hand HAND --top 10 --jobs 1 --clearance M`` (100
samples, seed 0) through the command line, one at a time; the duck is
``pybullet_data/duck_vhacd.obj --units m --scale 0.05`` (the 'meshes' extra; left out
without it), the URDF hands need the 'robots' extra.  About 10 minutes for the default set
(the Allegro's plans take most of it).

Usage: ``python benchmarks/clearance_effect.py [--margins 0 0.002 0.003] [--hands ...]
[--objects ...] [--out DIR]`` (``--out``: keep the documents there).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile

from cagegrasp.planner.cli import main as cagegrasp

HANDS = ("parallel", "three", "panda", "allegro")
OBJECTS = ("box", "cylinder", "sphere", "cup", "torus", "l", "duck")


def _object_args(name: str) -> list[str] | None:
    if name != "duck":
        return [name]
    try:
        import pybullet_data
    except ImportError:
        return None
    path = os.path.join(pybullet_data.getDataPath(), "duck_vhacd.obj")
    return [path, "--units", "m", "--scale", "0.05"]


def row(doc: dict) -> tuple[int, int, int, int, int]:
    """(drawn, rejected as clearance, evaluated, holding, holding in the top)."""
    top = sum(1 for g in doc["grasps"] if g["holds"])
    clear = doc["rejected"].get("clearance", 0)
    return doc["candidates"], clear, doc["evaluated"], doc["holding"], top


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--margins", nargs="+", default=["0", "0.002", "0.003"])
    parser.add_argument("--hands", nargs="+", default=list(HANDS))
    parser.add_argument("--objects", nargs="+", default=list(OBJECTS))
    parser.add_argument("--out", help="keep the documents in this folder")
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="clearance-effect-")
    os.makedirs(out, exist_ok=True)
    print("| hand | object | " + " | ".join(f"{m} m" for m in args.margins) + " |")
    print("|---|---|" + "---|" * len(args.margins))
    for hand in args.hands:
        for name in args.objects:
            obj = _object_args(name)
            if obj is None:
                continue
            cells = []
            for m in args.margins:
                path = os.path.join(out, f"{name}_{hand}_{m}.json")
                argv = ["plan", *obj, "--hand", hand, "--top", "10", "--jobs", "1"]
                status = cagegrasp([*argv, "--clearance", m, "--quiet", "-o", path])
                if status != 0:
                    cells.append(f"exit {status}")
                    continue
                with open(path, encoding="utf-8") as fh:
                    cells.append(", ".join(str(v) for v in row(json.load(fh))))
            print(f"| {hand} | {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
