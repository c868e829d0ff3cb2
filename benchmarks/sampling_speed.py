"""Speed of the sampler: placements tested per second and candidates found per second, per
hand, on the shipped suites (issue 22, item 5).

Every task of each suite (``builtin``; ``pybullet`` with the ``meshes`` extra) is planned in
this process as ``cagegrasp bench`` would (:func:`cagegrasp.planner.bench.task.run_task`),
and the sampler's own time is read off the plan's timings: ``sampling_s`` (drawing and
closing placements) plus ``fcl_s`` (the collision checks).  Per hand, over the suite's tasks:

* placements tested per second = placements drawn / sampler time;
* candidates found per second = placements that passed / sampler time;
* the slowest task (sampler seconds per candidate found).

Medians of ``--repeats`` runs, with the machine's load.

Usage: ``python benchmarks/sampling_speed.py [--suites builtin pybullet] [--repeats R]
[--out FILE]``
"""

from __future__ import annotations

import argparse
import os
import statistics

from _common import RESULTS, machine, write_results

from cagegrasp.planner.bench import load_suite
from cagegrasp.planner.bench.task import run_task


def _suite_rows(name: str) -> list[dict]:
    suite = load_suite(name)
    out = []
    for task in suite.tasks:
        res = run_task(task.spec)
        if res["status"] != "ok":
            continue
        t = res["timings"]
        c = res["counts"]
        out.append(
            {
                "object": task.spec["label"],
                "hand": os.path.basename(task.spec["hand"]),
                "drawn": c["candidates"],
                "found": c["evaluated"],
                "sampler_s": t["sampling_s"] + t["fcl_s"],
            }
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suites", nargs="+", default=["builtin", "pybullet"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=os.path.join(RESULTS, "sampling_speed.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    report = []
    for suite in args.suites:
        try:
            runs = [_suite_rows(suite) for _ in range(args.repeats)]
        except Exception as exc:  # a suite whose extra is missing: said, and skipped
            print(f"{suite}: skipped ({type(exc).__name__}: {exc})")
            continue
        hands = sorted({r["hand"] for r in runs[0]})
        for hand in hands:
            tested, found, slowest = [], [], []
            for rows in runs:
                mine = [r for r in rows if r["hand"] == hand]
                secs = sum(r["sampler_s"] for r in mine)
                tested.append(sum(r["drawn"] for r in mine) / secs)
                found.append(sum(r["found"] for r in mine) / secs)
                worst = max(mine, key=lambda r: r["sampler_s"] / max(r["found"], 1))
                slowest.append((worst["sampler_s"] / max(worst["found"], 1), worst["object"]))
            row = {
                "suite": suite,
                "hand": hand,
                "tasks": len([r for r in runs[0] if r["hand"] == hand]),
                "placements_tested_per_s": statistics.median(tested),
                "candidates_found_per_s": statistics.median(found),
                "runs_tested_per_s": tested,
                "runs_found_per_s": found,
                "slowest_task_s_per_candidate": max(slowest),
            }
            report.append(row)
            s, obj = row["slowest_task_s_per_candidate"]
            print(
                f"{suite} / {hand}: {row['placements_tested_per_s']:.0f} placements tested/s, "
                f"{row['candidates_found_per_s']:.1f} candidates found/s over {row['tasks']} "
                f"tasks (median of {args.repeats}); slowest: {obj}, {s:.3f} s per candidate"
            )
    print(f"machine after: {machine()}")
    path = write_results(args.out, {"benchmark": "sampling_speed", "rows": report})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
