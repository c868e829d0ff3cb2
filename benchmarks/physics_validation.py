"""The physics check of the measure (MuJoCo), the full set: its figures are in the README.

* ``table1``: the seven Table 1 cases, all 14 directions each (target: median |error| <= 2 %,
  max <= 5 %);
* ``blocked``: the T of Fig. 3(a)-(b), whose hooks block one direction (target: it holds to
  3x the largest finite ``z_i``);
* ``box3d``: the built-in box, planned three-finger, four-finger and parallel-jaw (pads)
  grasps, rank 1 each, all 76 directions (target: max <= 10 %, or the reason, measured);
* ``planned``: 30 planned grasps on built-in objects, 12 seeded directions each: the rank
  correlation (Spearman) between the measure's ``min`` and the simulated weakest break-away,
  with a scatter plot;
* ``sensitivity``: each simulation setting and protocol value moved one at a time on
  Fig. 1(b) and Fig. 2(b) (28 directions): how the error moves.

Usage: ``python benchmarks/physics_validation.py [--parts table1 blocked box3d planned
sensitivity] [--jobs J] [--out FILE] [--plots DIR]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter

from _common import RESULTS, machine, write_results

PARTS = ("table1", "blocked", "box3d", "planned", "sensitivity")

#: Planned grasps of the ``planned`` part: (object, hand, grasps kept).
PLANNED = [
    ("box", "three", 6),
    ("box", "four", 6),
    ("cylinder", "three", 6),
    ("sphere", "four", 6),
    ("box", "parallel", 6),
]

#: Values tried in the ``sensitivity`` part, beside each default.
SWEEP = {
    "settings": {
        "timestep_s": [0.0005, 0.002],
        "impratio": [100.0, 10000.0],
        "contact_timeconst_s": [0.0025, 0.01],
        "object_damping_per_kg": [0.0, 30.0, 300.0],
        "finger_damping_N_s_per_m": [0.0, 300.0],
        "finger_mass_fraction": [0.01, 0.2],
        "servo_kp_N_per_m": [3e4, 3e5],
    },
    "protocol": {
        "ramp_per_s_fraction": [1.0 / 20.0, 1.0 / 180.0],
        "threshold_fraction": [0.0025, 0.01],
        "refine_factor": [3.0, 30.0],
    },
}


def _summary(checks) -> dict:
    errs = [abs(e) for c in checks for e in c.errors]
    return {
        "directions": sum(len(c.directions) for c in checks),
        "median_abs_error": statistics.median(errs) if errs else None,
        "max_abs_error": max(errs) if errs else None,
        "wall_s": sum(c.wall_s for c in checks),
    }


def _notes(checks) -> dict:
    kinds = Counter()
    for c in checks:
        for d in c.directions:
            if d.note:
                kinds[d.note.split(":")[0]] += 1
    return dict(kinds)


def part_table1(plots):
    from cagegrasp.planner.paper import SQUARE_CASES, square_case
    from cagegrasp.planner.physics import check_grasp

    checks = [check_grasp(square_case(k).grasp, name=k) for k in SQUARE_CASES]
    rows = {c.name: c.summary() for c in checks}
    out = {"cases": rows, "all": _summary(checks), "notes": _notes(checks)}
    a = out["all"]
    print(
        f"table1: {a['directions']} directions, median |error| "
        f"{100 * a['median_abs_error']:.2f} %, max {100 * a['max_abs_error']:.2f} %, "
        f"{a['wall_s']:.1f} s"
    )
    if plots:
        from cagegrasp.planner.physics.plots import check_chart

        out["plot"] = check_chart(checks, os.path.join(plots, "physics_table1.png"))
    return out, checks


def part_blocked(plots):
    from cagegrasp.planner.paper import t_case_2d
    from cagegrasp.planner.physics import check_grasp

    out = {}
    for upright in (False, True):
        case = t_case_2d(upright)
        c = check_grasp(case.grasp, name=case.key)
        finite = [d.predicted for d in c.directions if d.predicted and math.isfinite(d.predicted)]
        blocked = [d for d in c.directions if d.predicted == math.inf]
        out[case.key] = {
            **c.summary(),
            "largest_finite": max(finite),
            "blocked_held_to": [d.held_to for d in blocked],
            "notes": _notes([c]),
        }
        held = all(d.held_to is not None for d in blocked)
        print(
            f"blocked {case.key}: {len(blocked)} blocked, held to "
            f"{[round(d.held_to or 0, 1) for d in blocked]} N "
            f"(largest finite z_i {max(finite):.2f} N): {'held' if held else 'BROKE'}; "
            f"finite: median {100 * c.summary()['median_abs_error']:.2f} %, "
            f"max {100 * c.summary()['max_abs_error']:.2f} %"
        )
    return out


def _plan(obj, hand, top, seed, folder) -> str:
    path = os.path.join(folder, f"{obj}_{hand}.json")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "cagegrasp",
            "plan",
            obj,
            "--hand",
            hand,
            "--samples",
            "80",
            "--top",
            str(top),
            "--seed",
            str(seed),
            "--quiet",
            "-o",
            path,
        ],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return path


def _check_entry(item):
    """Worker: one document grasp's physics check (module level, for the process pool)."""
    path, rank, directions, name = item
    from cagegrasp.planner.document import load_document
    from cagegrasp.planner.physics import check_grasp

    g = load_document(path).grasp(rank)
    return check_grasp(g.grasp, directions, name=name)


def part_box3d(plots, jobs, folder):
    from cagegrasp.planner.workers import map_in_processes

    items = []
    for hand in ("three", "four", "parallel"):
        path = _plan("box", hand, 1, 1, folder)
        items.append((path, 1, "paper", f"box {hand} rank 1"))
    checks = map_in_processes(_check_entry, items, jobs, chunksize=1)
    out = {}
    for c in checks:
        s = c.summary()
        out[c.name] = {**s, "notes": _notes([c]), "wall_s": c.wall_s}
        print(
            f"box3d {c.name}: {s['directions']} directions, median |error| "
            f"{100 * s['median_abs_error']:.2f} %, max {100 * s['max_abs_error']:.2f} %; "
            f"notes {_notes([c])}"
        )
    if plots:
        from cagegrasp.planner.physics.plots import check_chart

        out["plot"] = check_chart(checks, os.path.join(plots, "physics_box3d.png"))
    return out


def part_planned(plots, jobs, folder):
    from scipy.stats import spearmanr

    from cagegrasp.planner.workers import map_in_processes

    items = []
    for k, (obj, hand, top) in enumerate(PLANNED):
        path = _plan(obj, hand, top, 10 + k, folder)
        with open(path) as fh:
            ranks = [g["rank"] for g in json.load(fh)["grasps"]]
        for r in ranks:
            items.append((path, r, f"uniform:12:{len(items)}", f"{obj} {hand} rank {r}"))
    t0 = time.perf_counter()
    checks = map_in_processes(_check_entry, items, jobs, chunksize=1)
    wall = time.perf_counter() - t0
    pairs = []
    for c in checks:
        s = c.summary()
        if c.holds and s["predicted_min"] is not None and s["simulated_min"] is not None:
            pairs.append((s["predicted_min"], s["simulated_min"], c.name))
    rho, p = spearmanr([a for a, _, _ in pairs], [b for _, b, _ in pairs])
    ratio = [b / a for a, b, _ in pairs]
    out = {
        "grasps": len(items),
        "compared": len(pairs),
        "spearman_rho": float(rho),
        "spearman_p": float(p),
        "min_ratio_median": statistics.median(ratio),
        "min_ratio_range": [min(ratio), max(ratio)],
        "errors": _summary(checks),
        "wall_s": wall,
        "pairs": [{"grasp": n, "measure_min": a, "simulated_min": b} for a, b, n in pairs],
    }
    print(
        f"planned: {len(pairs)}/{len(items)} grasps, Spearman rho {rho:.3f} (p {p:.2g}); "
        f"simulated/measure min: median {statistics.median(ratio):.3f}, "
        f"range {min(ratio):.3f}..{max(ratio):.3f}; all directions: median |error| "
        f"{100 * out['errors']['median_abs_error']:.2f} %, "
        f"max {100 * out['errors']['max_abs_error']:.1f} %; {wall:.0f} s on {jobs} processes"
    )
    if plots:
        from cagegrasp.planner.physics.plots import scatter_chart

        out["plot"] = scatter_chart(
            [(a, b) for a, b, _ in pairs],
            f"{len(pairs)} planned grasps: Spearman rho = {rho:.2f}",
            os.path.join(plots, "physics_planned.png"),
        )
    return out


def _sweep_one(item):
    kind, key, value = item
    from cagegrasp.planner.paper import square_case
    from cagegrasp.planner.physics import check_grasp

    over = {} if key is None else {key: value}
    kw = {"settings": over} if kind == "settings" else {"protocol": over}
    checks = [check_grasp(square_case(k).grasp, name=k, **kw) for k in ("fig1b", "fig2b")]
    return kind, key, value, _summary(checks)


def part_sensitivity(jobs):
    from cagegrasp.planner.physics import PROTOCOL, SETTINGS
    from cagegrasp.planner.workers import map_in_processes

    items = [("settings", None, None)]
    for kind, table in SWEEP.items():
        for key, values in table.items():
            items += [(kind, key, v) for v in values]
    rows = []
    for kind, key, value, s in map_in_processes(_sweep_one, items, jobs, chunksize=1):
        default = None if key is None else (SETTINGS if kind == "settings" else PROTOCOL)[key]
        rows.append({"kind": kind, "key": key, "value": value, "default": default, **s})
        name = "defaults" if key is None else f"{key} = {value:g} (default {default:g})"
        print(
            f"sensitivity {name}: median |error| {100 * s['median_abs_error']:.2f} %, "
            f"max {100 * s['max_abs_error']:.2f} %, {s['wall_s']:.1f} s"
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=os.path.join(RESULTS, "physics_validation.json"))
    parser.add_argument("--plots", default=RESULTS, help="folder for the PNGs ('' for none)")
    args = parser.parse_args()
    print(f"machine: {machine()}")
    if args.plots:
        os.makedirs(args.plots, exist_ok=True)
    t0 = time.perf_counter()
    payload = {"benchmark": "physics_validation"}
    with tempfile.TemporaryDirectory() as folder:
        if "table1" in args.parts:
            payload["table1"], _ = part_table1(args.plots)
        if "blocked" in args.parts:
            payload["blocked"] = part_blocked(args.plots)
        if "box3d" in args.parts:
            payload["box3d"] = part_box3d(args.plots, args.jobs, folder)
        if "planned" in args.parts:
            payload["planned"] = part_planned(args.plots, args.jobs, folder)
        if "sensitivity" in args.parts:
            payload["sensitivity"] = part_sensitivity(args.jobs)
    payload["wall_s"] = time.perf_counter() - t0
    print(f"total {payload['wall_s']:.0f} s")
    print(f"wrote {write_results(args.out, payload)}")


if __name__ == "__main__":
    main()
