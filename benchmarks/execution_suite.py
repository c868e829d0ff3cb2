"""Do the rankings pick grasps that work when executed?  The shipped ``execution`` suite (the
parallel gripper on the built-in 3D objects and pybullet_data's meshes, every evaluated
candidate executed in MuJoCo under the ``tug`` protocol), compared per object: the successes
of the top-5 and top-10 by the measure, by epsilon and at random, the precision and recall of
"holds", the failure causes, the CPU time per simulated grasp; for a suite with
``settings.simulate_trials`` (``benchmarks/execution_trials.toml``) a second table: the
rankings' expected successes under pose and friction error, the precision of "holds" and
"holds robustly" against success under error, the trials' failures and CPU per trial.

Usage: ``python benchmarks/execution_suite.py [--suite execution] [--results DIR]
[--workers 2] [--out FILE]``.  ``--results`` keeps the suite's results (a later run skips
what is done: the figures of a finished suite come back in seconds); without it they go to a
temporary folder.  Prints a Markdown table, writes the rows and totals as JSON.
"""

from __future__ import annotations

import argparse
import os
import tempfile

from _common import RESULTS, machine, write_results

from cagegrasp.planner.bench import load_suite
from cagegrasp.planner.bench.execution import simulation_rows
from cagegrasp.planner.bench.run import run_suite
from cagegrasp.planner.bench.store import ResultStore


def _table(rows: list[dict]) -> str:
    head = (
        "| object | simulated | succeeded | holds (succeeded) | precision | recall | top-5: "
        "measure / epsilon / random | top-10: measure / epsilon / random | causes | CPU s per "
        "grasp |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        lines.append(
            f"| {r['object']} | {r['simulated']} | {r['succeeded']} | {r['holds']} "
            f"({r['holds_succeeded']}) | {r['precision']} | {r['recall']} | "
            f"{r['top5_measure']} / {r['top5_epsilon']} / {r['top5_random']:.3g} of "
            f"{r['top5_of']} | {r['top10_measure']} / {r['top10_epsilon']} / "
            f"{r['top10_random']:.3g} of {r['top10_of']} | {r['causes']} | "
            f"{r['cpu_s_per_grasp']:.2f} |"
        )
    return "\n".join(lines)


def _error_table(rows: list[dict]) -> str:
    """Under pose and friction error (``settings.simulate_trials``): expected successes of
    the top-5 and top-10 (sums of success rates), precision of "holds" and "holds robustly"
    against a success rate >= 0.5, CPU per trial."""

    def cell(v, fmt="{:.3g}"):
        return "-" if v == "" else fmt.format(v)

    head = (
        "| object | trials | succeed under error (rate >= 0.5) | top-5: robust / measure / "
        "epsilon / random | top-10: robust / measure / epsilon / random | precision of holds "
        "| of holds robustly | trials' failures | CPU s per trial |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        t5 = " / ".join(cell(r[f"top5_err_{by}"]) for by in ("robust", "measure", "epsilon"))
        t10 = " / ".join(cell(r[f"top10_err_{by}"]) for by in ("robust", "measure", "epsilon"))
        lines.append(
            f"| {r['object']} | {r['trials']} | {r['err_succeeded']} of {r['simulated']} | "
            f"{t5} / {cell(r['top5_err_random'])} of {r['top5_of']} | {t10} / "
            f"{cell(r['top10_err_random'])} of {r['top10_of']} | "
            f"{cell(r['err_precision'])} ({r['err_holds_succeeded']}/{r['holds']}) | "
            f"{cell(r['err_robust_precision'])} ({r['err_robust_holds_succeeded']}/"
            f"{r['robust_holds']}) | {r['err_causes']} | {cell(r['cpu_s_per_trial'], '{:.2f}')} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="execution")
    parser.add_argument("--results", help="the suite's results folder (kept; resumed)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=os.path.join(RESULTS, "execution_suite.json"))
    args = parser.parse_args()
    before = machine()
    print(f"machine: {before}")
    suite = load_suite(args.suite)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.results or tmp
        summary = run_suite(suite, folder, workers=args.workers)
        results, damaged = ResultStore(folder).scan()
    rows, totals = simulation_rows(results)
    failed = [
        f"{r['spec']['label']}: {r.get('error_class')}: {r.get('error')}"
        for r in results
        if r["status"] != "ok"
    ]
    print(_table([*rows, *totals]))
    if totals and all(t["trials"] != "" for t in totals):
        print()
        print(_error_table([*rows, *totals]))
    for line in failed:
        print(f"failed task: {line}")
    out = {
        "benchmark": "execution_suite",
        "suite": args.suite,
        "machine_before": before,
        "machine_after": machine(),
        "run": summary,
        "damaged": damaged,
        "failed": failed,
        "rows": rows,
        "totals": totals,
    }
    print(f"wrote {write_results(args.out, out)}")


if __name__ == "__main__":
    main()
