"""Speed of the robustness measure: fast path against the literal enumeration.

Per grasp: the median wall time over repeated evaluations, and the LPs solved.  Groups:

* ``table1``: the seven square grasps of the paper's Table 1 (14 directions), fast and
  enumerate;
* ``random3d``: seeded random 3D grasps with 3 contacts that hold (76 directions), fast;
  enumerate on the first few only (``--enumerate-3d``, each takes seconds);
* ``t3d``: the paper's 3D T with 8 contacts (76 directions), fast only;
* ``pads``: the grasps the default parallel gripper plans on the built-in box, cylinder and
  cup on their tables (12 candidates each, seed 0; two pads of 4 contacts, 76 directions),
  fast only (``9^8`` modes).

Targets (2-core machine, issue 23, the compiled core): Table 1 <= 0.15 ms median, 3D
3-contact <= 1.5 ms, the 3D T <= 5 ms, pad grasps <= 5 ms (issue 13's, on the Python search:
2 ms, 15 ms, 0.1 s, 50 ms).  The profile splits a grasp's time into its LPs (the compiled
simplex, or HiGHS on ``CAGEGRASP_LP=highs``) and the rest.

Each group is also timed through :func:`~cagegrasp.quality.robustness_batch` (one call for the
group's grasps: the Table 1 grasps 20 times, the T both ways 10 times, the random and pad grasps
once each), by 1 and 2 threads: the wall time of the call per grasp, the throughput ``plan`` and
``evaluate`` get, against the latency of one :func:`robustness` call above.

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
from cagegrasp.quality import random_grasp, robustness, robustness_batch

#: Threads of the batch figures: one, and this 2-core machine's two.
BATCH_THREADS = (1, 2)

TARGETS_S = {"table1": 0.00015, "random3d": 0.0015, "t3d": 0.005, "pads": 0.005}


def pad_grasps() -> list[tuple[str, object]]:
    """``(name, grasp)`` of the ``pads`` group (see the module docstring)."""
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import hand_preset
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.scene import Scene, table_for

    out = []
    for name in ("box", "cylinder", "cup"):
        obj = builtin_object(name)
        res = plan(obj, hand_preset("parallel"), samples=12, seed=0, scene=Scene(table_for(obj)))
        ranked = sorted(res.grasps, key=lambda pg: pg.candidate_index)
        out += [(f"{name}-{k}", pg.grasp) for k, pg in enumerate(ranked) if pg.status == "holds"]
    return out


def _time(grasp, method, repeats):
    times, lp_times = [], []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = robustness(grasp, "paper", method=method)
        times.append(time.perf_counter() - t0)
        lp_times.append(result.stats.time_lp_s)
    lp = statistics.median(lp_times) if method == "fast" else None
    return statistics.median(times), lp, result


def _row(name, grasp, method, repeats):
    median, lp_s, r = _time(grasp, method, repeats)
    lps = r.stats.lp_force + r.stats.lp_kinematic
    return {
        "lp_s": lp_s,
        "rest_us_per_lp": None if lp_s is None else 1e6 * (median - lp_s) / max(lps, 1),
        "lp_us_per_lp": None if lp_s is None else 1e6 * lp_s / max(lps, 1),
        "nodes": r.stats.nodes,
        "nodes_cut": r.stats.nodes_cut,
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


def _batch(grasps: list, threads: int, repeats: int) -> float:
    """Wall time per grasp of ``robustness_batch(grasps, threads=threads)``, median of
    ``repeats`` calls (the throughput of one process; the grasps' answers are those of
    :func:`robustness`)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        robustness_batch(grasps, "paper", threads=threads)
        times.append((time.perf_counter() - t0) / len(grasps))
    return statistics.median(times)


def _through_evaluate(repeats: int) -> dict:
    """Table 1 as 1,400 specs (the 7 grasps x 200) on one ``cagegrasp evaluate --json -``: wall
    time per grasp after subtracting the command's start (an empty input), median of
    ``repeats``."""
    import json
    import subprocess
    import sys

    from cagegrasp.quality.spec import grasp_to_spec

    specs = [grasp_to_spec(square_case(k).grasp, "paper") for k in SQUARE_CASES] * 200
    text = "".join(json.dumps(s) + "\n" for s in specs)
    cmd = [sys.executable, "-m", "cagegrasp", "evaluate", "--json", "-"]

    def run(stdin: str) -> float:
        t0 = time.perf_counter()
        subprocess.run(cmd, input=stdin, text=True, capture_output=True, check=False)
        return time.perf_counter() - t0

    start = statistics.median(run("") for _ in range(repeats))
    total = statistics.median(run(text) for _ in range(repeats))
    return {
        "specs": len(specs),
        "start_s": start,
        "total_s": total,
        "per_grasp_s": (total - start) / len(specs),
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
    random3d = []
    for i in range(args.random_3d):
        g = random_grasp(rng, 3, 3)
        while not robustness(g, "paper").holds:  # time grasps that hold: the real work
            g = random_grasp(rng, 3, 3)
        rows.append(dict(_row(f"random3d-{i}", g, "fast", args.repeats), group="random3d"))
        random3d.append(g)
        if i < args.enumerate_3d:
            rows.append(dict(_row(f"random3d-{i}", g, "enumerate", 1), group="random3d"))
    for upright in (False, True):
        case = t_case_3d(upright)
        rows.append(
            dict(_row(case.key, case.grasp, "fast", max(1, args.repeats // 2)), group="t3d")
        )
    pads = pad_grasps()
    for name, g in pads:
        rows.append(dict(_row(name, g, "fast", max(1, args.repeats // 5)), group="pads"))
    grasps_of = {
        "table1": [square_case(k).grasp for k in SQUARE_CASES] * 20,
        "random3d": random3d,
        "t3d": [t_case_3d(u).grasp for u in (False, True)] * 10,
        "pads": [g for _, g in pads],
    }

    summary = {}
    for group in ("table1", "random3d", "t3d", "pads"):
        for method in ("fast", "enumerate"):
            sel = [r for r in rows if r["group"] == group and r["method"] == method]
            if not sel:
                continue
            med = statistics.median(r["median_s"] for r in sel)
            entry = {
                "grasps": len(sel),
                "median_s": med,
                "max_s": max(r["median_s"] for r in sel),
                "mean_s": statistics.fmean(r["median_s"] for r in sel),
                "median_lp_force": statistics.median(r["lp_force"] for r in sel),
                "median_lp_kinematic": statistics.median(r["lp_kinematic"] for r in sel),
            }
            if method == "fast":
                entry["median_lp_s"] = statistics.median(r["lp_s"] for r in sel)
                entry["median_lp_us_per_lp"] = statistics.median(r["lp_us_per_lp"] for r in sel)
                entry["median_rest_us_per_lp"] = statistics.median(r["rest_us_per_lp"] for r in sel)
                entry["median_nodes"] = statistics.median(r["nodes"] for r in sel)
                entry["median_nodes_cut"] = statistics.median(r["nodes_cut"] for r in sel)
            if method == "fast":
                entry["target_s"] = TARGETS_S[group]
                entry["meets_target"] = med <= TARGETS_S[group]
                # one call for the group's grasps, by 1 and by 2 threads: per grasp
                reps = max(3, args.repeats // 2)
                entry["batch_s"] = {
                    str(t): _batch(grasps_of[group], t, reps) for t in BATCH_THREADS
                }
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
            f"  (target {e['target_s'] * 1e3:g} ms: {'met' if e['meets_target'] else 'MISSED'})"
            if "target_s" in e
            else ""
        )
        print(
            f"{key:<20} median {e['median_s'] * 1e3:9.2f} ms  mean {e['mean_s'] * 1e3:9.2f} ms"
            f"  max {e['max_s'] * 1e3:9.2f} ms"
            f"  LPs {e['median_lp_force']:.0f}+{e['median_lp_kinematic']:.0f}{tgt}"
        )
        if "batch_s" in e:
            print(
                f"{'':<20} robustness_batch, one call for the group's grasps, per grasp: "
                + ", ".join(
                    f"{t} thread{'s' if t != '1' else ''} {v * 1e3:.2f} ms"
                    for t, v in e["batch_s"].items()
                )
            )
        if "median_lp_s" in e:
            print(
                f"{'':<20} profile: LPs {e['median_lp_s'] * 1e3:.2f} ms "
                f"({e['median_lp_us_per_lp']:.0f} us per LP), the search, the measure and "
                f"Python around them {e['median_rest_us_per_lp']:.0f} us per LP, "
                f"{e['median_nodes']:.0f} nodes"
                f"; cuts bounded {e['median_nodes_cut']:.0f} nodes below their parent's bound"
            )
    cli = _through_evaluate(max(3, args.repeats // 2))
    summary["table1/evaluate"] = cli
    print(
        f"table1 through `cagegrasp evaluate --json -` ({cli['specs']} specs, one process, start "
        f"{cli['start_s'] * 1e3:.0f} ms subtracted): {cli['per_grasp_s'] * 1e3:.2f} ms per grasp "
        f"(in-process fast, same run: {summary['table1/fast']['median_s'] * 1e3:.2f} ms)"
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
