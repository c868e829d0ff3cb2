"""Throughput of ``cagegrasp bench``: the shipped ``builtin`` suite (40 tasks: every built-in
object x every preset hand, 10 samples each) with 1 and 2 local Dask workers, from scratch
each time (a fresh results folder), median of ``--repeats`` runs.

Usage: ``python benchmarks/bench_throughput.py [--workers 1 2] [--repeats R] [--out FILE]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile

from _common import RESULTS, machine, write_results

from cagegrasp.planner.bench import load_suite
from cagegrasp.planner.bench.run import run_suite


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--suite", default="builtin")
    parser.add_argument("--out", default=os.path.join(RESULTS, "bench_throughput.json"))
    args = parser.parse_args()
    print(f"machine: {machine()}")
    suite = load_suite(args.suite)
    rows = []
    for workers in args.workers:
        walls = []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                summary = run_suite(suite, tmp, workers=workers)
            walls.append(summary["wall_s"])
        wall = statistics.median(walls)
        rows.append(
            {
                "workers": workers,
                "tasks": len(suite.tasks),
                "wall_s_median": wall,
                "wall_s_runs": walls,
                "tasks_per_min": 60 * len(suite.tasks) / wall,
            }
        )
        print(
            f"{args.suite}, {workers} workers: {len(suite.tasks)} tasks in {wall:.1f} s "
            f"= {60 * len(suite.tasks) / wall:.1f} tasks/min"
        )
    print(f"wrote {write_results(args.out, {'benchmark': 'bench_throughput', 'rows': rows})}")


if __name__ == "__main__":
    main()
