"""Speed of the escape search: median time to a verdict, and to the escape energy.

Cases: the paper's seven square grasps (``benchmarks/cases``) and the top grasps that hold of a
planned 3D mesh (the built-in cup, three-finger hand).  Per grasp: ``--runs`` RRTConnect runs of
``--time`` s each; the verdict time is the wall time of the whole search (a fresh process, its
imports included); with gravity, the energy bisection on the square cases.  Targets (2-core
machine): a verdict within 2 s per grasp; the escape energy within 30 s.

Usage: ``python benchmarks/escape_speed.py [--runs N] [--time T] [--out FILE]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from _common import RESULTS, machine, write_results

from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import hand_preset
from cagegrasp.planner.document import load_document
from cagegrasp.planner.escape import EscapeProblem, escape_search
from cagegrasp.planner.planning import plan

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--time", type=float, default=0.4)
    parser.add_argument("--out", default=os.path.join(RESULTS, "escape_speed.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    rows = []
    problems = []
    for key in ("fig1a", "fig1b", "fig2a", "fig2b", "fig2c", "fig2d", "fig2e"):
        doc = load_document(os.path.join(HERE, "cases", f"square_{key}.grasps.json"))
        problems.append((f"square {key}", EscapeProblem.of(doc, doc.grasp(1)), True))
    cup = plan(builtin_object("cup"), hand_preset("three"), samples=60, seed=0, top=20)
    for pg in [g for g in cup.top if g.status == "holds"][:3]:
        problems.append((f"cup rank {pg.rank}", EscapeProblem.of(cup, pg), False))
    for name, problem, energy in problems:
        t0 = time.perf_counter()
        res = escape_search(problem, runs=args.runs, time_limit=args.time, seed=0)
        verdict_s = time.perf_counter() - t0
        row = {
            "grasp": name,
            "verdict": res.verdict,
            "verdict_s": verdict_s,
            "success_rate": res.success_rate,
            "median_time_s": res.median_time_s,
        }
        if energy:
            t0 = time.perf_counter()
            e = escape_search(problem, runs=args.runs, time_limit=args.time, seed=0, energy=True)
            row["energy_J"] = e.energy
            row["energy_bracket"] = e.energy_bracket
            row["energy_s"] = time.perf_counter() - t0
        rows.append(row)
        extra = ""
        if "energy_s" in row:
            en = "-" if row["energy_J"] is None else f"{row['energy_J']:.2f} J"
            extra = f"; energy {en} in {row['energy_s']:.1f} s"
        print(f"{name:<16} {res.verdict:<60} {verdict_s:5.2f} s{extra}")
    summary = {
        "median_verdict_s": statistics.median(r["verdict_s"] for r in rows),
        "max_verdict_s": max(r["verdict_s"] for r in rows),
        "max_energy_s": max(r.get("energy_s", 0.0) for r in rows),
        "targets": {"verdict_s": 2.0, "energy_s": 30.0},
    }
    print(
        f"verdict: median {summary['median_verdict_s']:.2f} s, max "
        f"{summary['max_verdict_s']:.2f} s (target 2 s); energy: max "
        f"{summary['max_energy_s']:.1f} s (target 30 s)"
    )
    payload = {
        "benchmark": "escape_speed",
        "runs": args.runs,
        "time_s": args.time,
        "rows": rows,
        "summary": summary,
    }
    print(f"wrote {write_results(args.out, payload)}")


if __name__ == "__main__":
    main()
