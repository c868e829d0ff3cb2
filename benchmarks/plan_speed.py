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

Top-K pruning (issue 23, item 4): each setting runs with pruning (rounds of
``--rounds`` candidates, default the planner's ``PRUNE_ROUND``; several values compare them)
and with ``--exhaustive`` in the same run, the runs of a repeat back to back, and the
documents' top grasps are checked equal byte for byte.  ``--modes`` picks the modes.

Usage: ``python benchmarks/plan_speed.py [--samples N] [--jobs J ...] [--hands H ...]
[--modes pruned exhaustive] [--rounds R ...] [--repeats R] [--out FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import trimesh
from _common import RESULTS, machine, write_results

from cagegrasp.objects.hands import hand_preset
from cagegrasp.objects.meshes import Intake, object_from_mesh
from cagegrasp.planner import planning
from cagegrasp.planner.planning import plan
from cagegrasp.planner.scene import Scene, table_for

#: Wall time of 500 ``three`` candidates on the torus with ``--jobs 2``, s (issue 13).
THREE_JOBS2_TARGET_S = 1.5


def _work(res) -> dict:
    """What the evaluations of a plan did: the measure's own time summed over the candidates
    (s, in the workers; what pruning saves, whether or not it overlapped sampling), the
    directions evaluated, and the candidates pruned."""
    done = [g.result for g in res.grasps if g.result is not None]
    return {
        "measure_s": sum(r.stats.time_total_s for r in done),
        "directions": int(sum(int(r.evaluated.sum()) for r in done)),
        "pruned": res.pruned,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--hands", nargs="+", default=["three", "parallel"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="runs per setting (median)")
    parser.add_argument(
        "--modes", nargs="+", choices=["pruned", "exhaustive"], default=["pruned", "exhaustive"]
    )
    parser.add_argument(
        "--rounds",
        type=int,
        nargs="+",
        default=[planning.PRUNE_ROUND],
        help="round sizes of the pruned runs (default: the planner's PRUNE_ROUND)",
    )
    parser.add_argument("--out", default=os.path.join(RESULTS, "plan_speed.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    mesh = trimesh.creation.torus(0.05, 0.02, major_sections=100, minor_sections=50)
    obj = object_from_mesh(
        mesh, name="torus-10k", source="benchmark:torus", intake=Intake(density=1000.0)
    )
    rows = []
    default_round = planning.PRUNE_ROUND
    for name in args.hands:
        hand = hand_preset(name)
        scene = Scene(table_for(obj)) if name == "parallel" else Scene()
        settings = [(m, r) for m in args.modes for r in (args.rounds if m == "pruned" else [0])]
        for jobs in args.jobs:
            runs = {key: ([], [], [], []) for key in settings}
            for _ in range(args.repeats):  # each repeat runs every mode, back to back
                for mode, size in settings:
                    walls, splits, tops, work = runs[(mode, size)]
                    if size:
                        planning.PRUNE_ROUND = size
                    t0 = time.perf_counter()
                    res = plan(
                        obj,
                        hand,
                        samples=args.samples,
                        seed=args.seed,
                        jobs=jobs,
                        scene=scene,
                        exhaustive=mode == "exhaustive",
                    )
                    walls.append(time.perf_counter() - t0)
                    splits.append(res.timings)
                    work.append(_work(res))
                    tops.append(json.dumps(res.document()["grasps"]))
                    planning.PRUNE_ROUND = default_round
                    print(
                        f"  {name} jobs {jobs} {mode} {size or ''}: {walls[-1]:.1f} s, "
                        f"evaluation {res.timings['evaluation_s']:.2f} s, {os.getloadavg()[0]:.2f} "
                        "load",
                        flush=True,
                    )
                    last = res
            same_top = len({t for _, _, ts, _ in runs.values() for t in ts}) == 1
            for (mode, size), (walls, splits, _, work) in runs.items():
                wall = statistics.median(walls)
                split = {k: statistics.median(t[k] for t in splits) for k in splits[0]}
                row = {
                    "hand": name,
                    "jobs": jobs,
                    "mode": mode,
                    "round": size or None,
                    "faces": len(obj.mesh.faces),
                    "candidates": last.candidates,
                    "evaluated": len(last.grasps),
                    "holding": last.holding,
                    "rejected": last.rejected,
                    "top_same_as_every_other_run": same_top,
                    "wall_s_median": wall,
                    "wall_s_runs": walls,
                    "evaluation_s_runs": [t["evaluation_s"] for t in splits],
                    "evaluated_per_s": len(last.grasps) / wall,
                    "split_s_median": split,
                    "measure_s_median": statistics.median(w["measure_s"] for w in work),
                    "measure_s_runs": [w["measure_s"] for w in work],
                    "directions_evaluated": work[-1]["directions"],
                    "pruned": work[-1]["pruned"],
                }
                rows.append(row)
                label = mode + (f" (rounds of {size})" if size else "")
                print(
                    f"{name} jobs {jobs} {label}: {last.candidates} candidates drawn, "
                    f"{len(last.grasps)} evaluated, {last.holding} hold, on {row['faces']} "
                    f"faces in {wall:.1f} s (median of {args.repeats}) = "
                    f"{row['evaluated_per_s']:.1f} evaluated/s; sampling "
                    f"{split['sampling_s']:.2f} s, FCL {split['fcl_s']:.2f} s, evaluation "
                    f"{split['evaluation_s']:.2f} s after sampling; the measure "
                    f"{row['measure_s_median']:.2f} s summed over the candidates, "
                    f"{row['directions_evaluated']} directions, {row['pruned']} pruned"
                )
            if len(runs) > 1:
                print(f"{name} jobs {jobs}: top grasps the same in every run: {same_top}")
    by = {(r["hand"], r["jobs"]): r["wall_s_median"] for r in rows if r["mode"] == args.modes[0]}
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
