"""Speed of ``plan``: candidates ranked per second and the time split (sampling, FCL, LPs).

The ``three`` hand on a torus of 10,000 faces (major radius 0.05 m, minor 0.02 m), 76 paper
directions per candidate.  Target on the 2-core machine: 500 candidates in <= 60 s with
``--jobs 2``.

Usage: ``python benchmarks/plan_speed.py [--samples N] [--jobs J] [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import trimesh

from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.meshes import object_from_mesh
from cagegrasp.planner.plan import plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", default=os.path.join(os.path.dirname(__file__), "results", "plan_speed.json")
    )
    args = parser.parse_args()
    mesh = trimesh.creation.torus(0.05, 0.02, major_sections=100, minor_sections=50)
    obj = object_from_mesh(mesh, name="torus-10k", source="benchmark:torus", density=1000.0)
    rows = []
    for jobs in args.jobs:
        t0 = time.perf_counter()
        res = plan(obj, hand_preset("three"), samples=args.samples, seed=args.seed, jobs=jobs)
        wall = time.perf_counter() - t0
        doc = res.document
        row = {
            "jobs": jobs,
            "faces": len(obj.mesh.faces),
            "candidates": doc["candidates"],
            "evaluated": doc["evaluated"],
            "holding": doc["holding"],
            "rejected": doc["rejected"],
            "wall_s": wall,
            "candidates_per_s": doc["candidates"] / wall,
            "split_s": res.timings,
            "target_s": 60.0,
            "meets_target": wall <= 60.0,
        }
        rows.append(row)
        print(
            f"jobs {jobs}: {doc['candidates']} candidates ({doc['evaluated']} evaluated, "
            f"{doc['holding']} hold) on {row['faces']} faces in {wall:.1f} s = "
            f"{row['candidates_per_s']:.1f}/s; sampling {res.timings['sampling_s']:.2f} s, "
            f"FCL {res.timings['fcl_s']:.2f} s, LPs {res.timings['lp_s']:.2f} s, "
            f"ranking {res.timings['ranking_s']:.2f} s (target 60 s: "
            f"{'met' if row['meets_target'] else 'MISSED'})"
        )
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(
            {
                "benchmark": "plan_speed",
                "python": platform.python_version(),
                "cpus": os.cpu_count(),
                "rows": rows,
            },
            fh,
            indent=1,
        )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
