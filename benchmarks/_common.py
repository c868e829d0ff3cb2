"""What every benchmark script records beside its figures: the machine, its load, and the
JSON results file (``benchmarks/results/``, not in the repository)."""

from __future__ import annotations

import json
import os
import platform
import statistics
import time

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")


#: Packages whose version moves the figures (highspy 1.16.0 against 1.15.1: 15-20 % of the
#: measure's LP time, README "Figures measured").
_VERSIONED = ("highspy", "numpy")


def _versions() -> dict:
    from importlib import metadata

    out = {}
    for name in _VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def machine() -> dict:
    """Python, CPU count, the 1/5/15-minute load averages (as ``uptime`` prints them) and
    the versions of the packages that set the LP time."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (None, None, None)
    return {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_1_5_15": [round(x, 2) for x in load] if load[0] is not None else None,
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        **_versions(),
    }


def median_of(fn, repeats: int):
    """``(median seconds, last result)`` of ``repeats`` calls of ``fn()``."""
    times = []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def write_results(path: str, payload: dict) -> str:
    """Write ``payload`` (with :func:`machine` added) as indented JSON; returns ``path``."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as fh:
        json.dump({**payload, "machine": machine()}, fh, indent=1)
    return path
