"""Speed of ``plan``: candidates ranked per second and the time split (sampling, FCL, LPs).

The ``three`` hand on a torus of 10,000 faces (major radius 0.05 m, minor 0.02 m), 76 paper
directions per candidate.  Target on the 2-core machine: 500 candidates in <= 60 s with
``--jobs 2``.

Usage: ``python benchmarks/plan_speed.py [--samples N] [--jobs J] [--out FILE]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import trimesh
from _common import RESULTS, machine, write_results

from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.meshes import object_from_mesh
from cagegrasp.planner.planning import plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting (median)")
    parser.add_argument("--out", default=os.path.join(RESULTS, "plan_speed.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    mesh = trimesh.creation.torus(0.05, 0.02, major_sections=100, minor_sections=50)
    obj = object_from_mesh(mesh, name="torus-10k", source="benchmark:torus", density=1000.0)
    rows = []
    for jobs in args.jobs:
        walls, splits = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = plan(obj, hand_preset("three"), samples=args.samples, seed=args.seed, jobs=jobs)
            walls.append(time.perf_counter() - t0)
            splits.append(res.timings)
        wall = statistics.median(walls)
        split = {k: statistics.median(t[k] for t in splits) for k in splits[0]}
        row = {
            "jobs": jobs,
            "faces": len(obj.mesh.faces),
            "candidates": res.candidates,
            "evaluated": len(res.grasps),
            "holding": res.holding,
            "rejected": res.rejected,
            "wall_s_median": wall,
            "wall_s_runs": walls,
            "candidates_per_s": res.candidates / wall,
            "split_s_median": split,
            "target_s": 60.0,
            "meets_target": wall <= 60.0,
        }
        rows.append(row)
        print(
            f"jobs {jobs}: {res.candidates} candidates ({len(res.grasps)} evaluated, "
            f"{res.holding} hold) on {row['faces']} faces in {wall:.1f} s (median of "
            f"{args.repeats}) = {row['candidates_per_s']:.1f}/s; sampling "
            f"{split['sampling_s']:.2f} s, FCL {split['fcl_s']:.2f} s, evaluation "
            f"{split['evaluation_s']:.2f} s, ranking {split['ranking_s']:.2f} s (target 60 s: "
            f"{'met' if row['meets_target'] else 'MISSED'})"
        )
    print(f"wrote {write_results(args.out, {'benchmark': 'plan_speed', 'rows': rows})}")


if __name__ == "__main__":
    main()
