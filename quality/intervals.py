"""Unions of intervals of admissible disturbance magnitudes (the gap check)."""

from __future__ import annotations

import math

from cagegrasp.quality import tolerances as tol

__all__ = ["covered_up_to"]


def covered_up_to(intervals: list[tuple[float, float]]) -> float:
    """How far from 0 a union of closed intervals reaches without a gap.

    Parameters
    ----------
    intervals : list of (lo, hi)
        ``hi`` may be ``inf``.

    Returns
    -------
    c : float
        Largest ``c`` with ``[0, c]`` inside the union (``-inf`` if 0 is not covered).
    """
    reach = None
    for lo, hi in sorted(intervals):
        if reach is None:
            if lo > tol.GAP_TOL:
                break  # no interval contains 0
            reach = hi
        elif lo <= reach + tol.GAP_TOL * max(1.0, abs(reach)):
            reach = max(reach, hi)
        else:
            break
    if reach is None:
        return -math.inf
    return reach
