"""Speed of the robustness measure: fast path against the literal enumeration.

Per grasp: the median wall time over repeated evaluations, and the LPs solved.  Groups:

* ``table1``: the seven square grasps of the paper's Table 1 (14 directions), fast and
  enumerate;
* ``random3d``: seeded random 3D grasps with 3 contacts that hold (76 directions), fast;
  enumerate on the first few only (``--enumerate-3d``, each takes seconds);
* ``t3d``: the paper's 3D T with 8 contacts (76 directions), fast only.

Targets (2-core machine): Table 1 <= 5 ms median, 3D 3-contact <= 50 ms, 3D 8-contact <= 1 s.

Usage: ``python benchmarks/robustness_speed.py [--repeats N] [--out FILE]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from _common import RESULTS, machine, write_results

from cagegrasp.planner.paper import SQUARE_CASES, square_case, t_case_3d
from cagegrasp.quality import random_grasp, robustness

TARGETS_S = {"table1": 0.005, "random3d": 0.050, "t3d": 1.0}


def _time(grasp, method, repeats):
    times = []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = robustness(grasp, "paper", method=method)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def _row(name, grasp, method, repeats):
    median, r = _time(grasp, method, repeats)
    return {
        "grasp": name,
        "method": method,
        "contacts": grasp.num_contacts,
        "directions": len(r.profile),
        "median_s": median,
        "lp_force": r.stats.lp_force,
        "lp_kinematic": r.stats.lp_kinematic,
        "holds": r.holds,
        "min": r.min,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="evaluations per grasp (fast)")
    parser.add_argument("--random-3d", type=int, default=20, help="random 3D grasps")
    parser.add_argument("--enumerate-3d", type=int, default=2, help="of those, also enumerated")
    parser.add_argument("--seed", type=int, default=1, help="seed of the random grasps")
    parser.add_argument(
        "--out",
        default=os.path.join(RESULTS, "robustness_speed.json"),
    )
    args = parser.parse_args()
    print(f"machine: {machine()}")
    rows = []
    for key in SQUARE_CASES:
        g = square_case(key).grasp
        rows.append(dict(_row(key, g, "fast", args.repeats), group="table1"))
        rows.append(dict(_row(key, g, "enumerate", 1), group="table1"))
    rng = np.random.default_rng(args.seed)
    for i in range(args.random_3d):
        g = random_grasp(rng, 3, 3)
        while not robustness(g, "paper").holds:  # time grasps that hold: the real work
            g = random_grasp(rng, 3, 3)
        rows.append(dict(_row(f"random3d-{i}", g, "fast", args.repeats), group="random3d"))
        if i < args.enumerate_3d:
            rows.append(dict(_row(f"random3d-{i}", g, "enumerate", 1), group="random3d"))
    for upright in (False, True):
        case = t_case_3d(upright)
        rows.append(
            dict(_row(case.key, case.grasp, "fast", max(1, args.repeats // 2)), group="t3d")
        )

    summary = {}
    for group in ("table1", "random3d", "t3d"):
        for method in ("fast", "enumerate"):
            sel = [r for r in rows if r["group"] == group and r["method"] == method]
            if not sel:
                continue
            med = statistics.median(r["median_s"] for r in sel)
            entry = {
                "grasps": len(sel),
                "median_s": med,
                "max_s": max(r["median_s"] for r in sel),
                "median_lp_force": statistics.median(r["lp_force"] for r in sel),
                "median_lp_kinematic": statistics.median(r["lp_kinematic"] for r in sel),
            }
            if method == "fast":
                entry["target_s"] = TARGETS_S[group]
                entry["meets_target"] = med <= TARGETS_S[group]
            summary[f"{group}/{method}"] = entry

    print(
        f"{'grasp':<14}{'method':<10}{'M':>3}{'dirs':>5}{'median':>12}{'LP force':>10}"
        f"{'LP kin':>8}  min z"
    )
    for r in rows:
        z = "-" if r["min"] is None else f"{r['min']:.3f}"
        print(
            f"{r['grasp']:<14}{r['method']:<10}{r['contacts']:>3}{r['directions']:>5}"
            f"{r['median_s'] * 1e3:>10.2f}ms{r['lp_force']:>10}{r['lp_kinematic']:>8}  {z}"
        )
    ratios = {}
    for group in ("table1", "random3d"):
        pairs = [
            (f["median_s"], e["median_s"])
            for f in rows
            for e in rows
            if f["group"] == e["group"] == group
            and f["grasp"] == e["grasp"]
            and f["method"] == "fast"
            and e["method"] == "enumerate"
        ]
        if pairs:
            ratios[group] = statistics.median(e / f for f, e in pairs)
    summary["enumerate_over_fast"] = ratios
    print()
    for key, e in summary.items():
        if key == "enumerate_over_fast":
            continue
        tgt = (
            f"  (target {e['target_s'] * 1e3:.0f} ms: {'met' if e['meets_target'] else 'MISSED'})"
            if "target_s" in e
            else ""
        )
        print(
            f"{key:<20} median {e['median_s'] * 1e3:9.2f} ms  max {e['max_s'] * 1e3:9.2f} ms"
            f"  LPs {e['median_lp_force']:.0f}+{e['median_lp_kinematic']:.0f}{tgt}"
        )
    print(
        "enumerate / fast, same grasps, same run: "
        + ", ".join(f"{k} {v:.0f}x" for k, v in ratios.items())
    )
    doc = {
        "benchmark": "robustness_speed",
        "repeats": args.repeats,
        "rows": rows,
        "summary": summary,
    }
    print(f"\nwrote {write_results(args.out, doc)}")


if __name__ == "__main__":
    main()
