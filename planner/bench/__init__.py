"""Benchmark suites: suites as data (TOML), run on Dask with resumable results, and a report.

``cagegrasp bench SUITE --out DIR`` runs :func:`run_suite`; ``cagegrasp report DIR`` writes
:func:`write_report`.  Dask is the ``bench`` extra and is imported only when a suite runs.
"""

from cagegrasp.planner.bench.store import ResultStore
from cagegrasp.planner.bench.suite import SHIPPED, Suite, Task, load_suite

__all__ = ["SHIPPED", "ResultStore", "Suite", "Task", "load_suite", "run_suite", "write_report"]


def __getattr__(name: str):
    if name == "run_suite":
        from cagegrasp.planner.bench.run import run_suite

        return run_suite
    if name == "write_report":
        from cagegrasp.planner.bench.report import write_report

        return write_report
    raise AttributeError(f"module 'cagegrasp.planner.bench' has no attribute {name!r}")
