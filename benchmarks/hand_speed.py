"""Speed of grasp synthesis with a URDF hand: palm poses per second through the approach,
the closing of the fingers, the contacts (FCL and pinocchio), and the measure of the grasps
they give.

Default: the Allegro hand (the ``robots`` extra) on pybullet's duck (the ``meshes`` extra)
scaled to 10 cm, 4212 faces, resting on a table in its stable pose; 76 paper directions.
Phases, each the median of ``--repeats`` runs:

* **poses**: ``--poses`` palm poses (4 rolls per surface point) through
  :meth:`HandPlacer.grasp`, counted by outcome;
* **measure**: the robustness profile of every grasp the poses gave;
* **plan**: ``cagegrasp plan`` end to end (``--samples`` grasps) with ``--jobs 1`` and ``2``.

Usage: ``python benchmarks/hand_speed.py [--hand allegro] [--poses N] [--samples N]
[--repeats R] [--out FILE]``
"""

from __future__ import annotations

import argparse
import collections
import os
import statistics
import time

import numpy as np
from _common import RESULTS, machine, write_results

from cagegrasp.objects.hands import load_hand
from cagegrasp.objects.loading import load_object
from cagegrasp.planner.hands.urdf_closing import HandCandidate, HandPlacer, hand_stream
from cagegrasp.planner.planning import grasp_of_candidate, plan
from cagegrasp.planner.scene import Scene, table_for
from cagegrasp.quality import parse_directions, robustness


def _duck() -> str:
    import pybullet_data

    return os.path.join(pybullet_data.getDataPath(), "duck.obj")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", default="allegro")
    parser.add_argument("--object", default=None, help="mesh file (default: the duck)")
    parser.add_argument("--scale", type=float, default=5.0)
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(RESULTS, "hand_speed.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    from cagegrasp.objects.meshes import Intake

    path = args.object or _duck()
    obj = load_object(path, Intake(scale=args.scale))
    hand = load_hand(args.hand)
    table = table_for(obj)
    dirs = parse_directions("paper", 3)
    print(
        f"{os.path.basename(path)}: {len(obj.mesh.faces)} faces, {obj.size:.3f} m; hand {hand.name}"
    )

    pose_walls, outcomes, cands = [], None, []
    for _ in range(args.repeats):
        placer = HandPlacer(obj, hand, table)
        rng = np.random.default_rng(args.seed)
        t0 = time.perf_counter()
        got = [
            item
            for _, item in zip(
                range(args.poses), hand_stream(obj, hand, rng, 4, table, placer), strict=False
            )
        ]
        pose_walls.append(time.perf_counter() - t0)
        outcomes = collections.Counter(
            "grasp" if isinstance(i, HandCandidate) else i.reason for i in got
        )
        cands = [i for i in got if isinstance(i, HandCandidate)]
    pose_s = statistics.median(pose_walls)
    print(
        f"poses: {args.poses} in {pose_s:.2f} s (median of {args.repeats}) = "
        f"{args.poses / pose_s:.0f} poses/s, {len(cands) / pose_s:.1f} grasps found/s; "
        f"{dict(outcomes)}"
    )

    grasps = [grasp_of_candidate(obj, hand, c, 0.5, table.gravity()) for c in cands]
    measure_walls, holding = [], 0
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        results = [robustness(g, dirs) for g in grasps]
        measure_walls.append(time.perf_counter() - t0)
        holding = sum(r.status == "holds" for r in results)
    measure_s = statistics.median(measure_walls)
    contacts = statistics.median([g.num_contacts for g in grasps]) if grasps else 0
    per = measure_s / max(len(grasps), 1)
    print(
        f"measure: {len(grasps)} grasps ({holding} hold, median {contacts:g} contacts) in "
        f"{measure_s:.2f} s = {1e3 * per:.0f} ms per grasp"
    )

    plans = []
    for jobs in (1, 2):
        walls = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = plan(
                obj, hand, samples=args.samples, seed=args.seed, jobs=jobs, scene=Scene(table)
            )
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        plans.append(
            {
                "jobs": jobs,
                "samples": args.samples,
                "candidates": res.candidates,
                "holding": res.holding,
                "wall_s_median": wall,
                "wall_s_runs": walls,
                "timings": res.timings,
            }
        )
        print(
            f"plan --samples {args.samples} --jobs {jobs}: {wall:.1f} s (median of "
            f"{args.repeats}), {res.candidates} poses drawn, {res.holding} hold"
        )
    payload = {
        "benchmark": "hand_speed",
        "object": os.path.basename(path),
        "faces": len(obj.mesh.faces),
        "hand": hand.name,
        "poses": args.poses,
        "poses_s_median": pose_s,
        "poses_s_runs": pose_walls,
        "poses_per_s": args.poses / pose_s,
        "grasps_found_per_s": len(cands) / pose_s,
        "outcomes": dict(outcomes),
        "grasps": len(grasps),
        "holding": holding,
        "median_contacts": contacts,
        "measure_s_median": measure_s,
        "measure_ms_per_grasp": 1e3 * per,
        "plans": plans,
    }
    print(f"wrote {write_results(args.out, payload)}")


if __name__ == "__main__":
    main()
