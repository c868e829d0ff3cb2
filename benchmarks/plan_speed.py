"""Speed of ``plan``: candidates ranked per second and the time split (sampling, FCL, LPs).

A torus of 10,000 faces (major radius 0.05 m, minor 0.02 m), 76 paper directions per
candidate, 500 candidates:

* ``three``: the three-finger hand, the torus floating (as before the gripper);
* ``parallel``: the default gripper (Franka-like), the torus on a table in its stable pose,
  4 rolls per antipodal pair (500 candidates that pass the collision checks).

Targets on the 2-core machine: ``three`` 500 candidates in <= 1.5 s with ``--jobs 2``
(issue 13; it was 60 s in issue 8); ``parallel`` at most twice the ``three`` figure (issue 8).
With ``--jobs`` > 1 the candidates are evaluated while sampling goes on, so ``evaluation``
is the wait after sampling ended.

Usage: ``python benchmarks/plan_speed.py [--samples N] [--jobs J ...] [--hands H ...]
[--repeats R] [--out FILE]``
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
from cagegrasp.planner.scene import Scene, table_for

#: Wall time of 500 ``three`` candidates on the torus with ``--jobs 2``, s (issue 13).
THREE_JOBS2_TARGET_S = 1.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--hands", nargs="+", default=["three", "parallel"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting (median)")
    parser.add_argument("--out", default=os.path.join(RESULTS, "plan_speed.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    mesh = trimesh.creation.torus(0.05, 0.02, major_sections=100, minor_sections=50)
    obj = object_from_mesh(mesh, name="torus-10k", source="benchmark:torus", density=1000.0)
    rows = []
    for name in args.hands:
        hand = hand_preset(name)
        scene = Scene(table_for(obj)) if name == "parallel" else Scene()
        for jobs in args.jobs:
            walls, splits = [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                res = plan(obj, hand, samples=args.samples, seed=args.seed, jobs=jobs, scene=scene)
                walls.append(time.perf_counter() - t0)
                splits.append(res.timings)
            wall = statistics.median(walls)
            split = {k: statistics.median(t[k] for t in splits) for k in splits[0]}
            row = {
                "hand": name,
                "jobs": jobs,
                "faces": len(obj.mesh.faces),
                "candidates": res.candidates,
                "evaluated": len(res.grasps),
                "holding": res.holding,
                "rejected": res.rejected,
                "wall_s_median": wall,
                "wall_s_runs": walls,
                "evaluated_per_s": len(res.grasps) / wall,
                "split_s_median": split,
            }
            rows.append(row)
            print(
                f"{name} jobs {jobs}: {res.candidates} candidates drawn, {len(res.grasps)} "
                f"evaluated, {res.holding} hold, on {row['faces']} faces in {wall:.1f} s "
                f"(median of {args.repeats}) = {row['evaluated_per_s']:.1f} evaluated/s; "
                f"sampling {split['sampling_s']:.2f} s, FCL {split['fcl_s']:.2f} s, "
                f"evaluation {split['evaluation_s']:.2f} s"
            )
    by = {(r["hand"], r["jobs"]): r["wall_s_median"] for r in rows}
    if ("three", 2) in by:
        met = "met" if by[("three", 2)] <= THREE_JOBS2_TARGET_S else "MISSED"
        print(f"three, jobs 2: {by[('three', 2)]:.2f} s (target {THREE_JOBS2_TARGET_S} s: {met})")
    for jobs in args.jobs:
        if ("three", jobs) in by and ("parallel", jobs) in by:
            ratio = by[("parallel", jobs)] / by[("three", jobs)]
            print(f"parallel / three, jobs {jobs}: {ratio:.1f}x (target <= 2x)")
    print(f"wrote {write_results(args.out, {'benchmark': 'plan_speed', 'rows': rows})}")


if __name__ == "__main__":
    main()
