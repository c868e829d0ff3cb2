"""Seeded random LPs shared by the simplex tests (tests/test_simplex.py, test_lp_fallback.py)."""

from __future__ import annotations

import numpy as np


def kinematic_like_lp(rng: np.random.Generator):
    """An LP shaped like the kinematic model's: 2-13 rows of half-integer entries over 1-5
    free columns, rows bounded by 0 or 1 on one side or both (many infeasible).

    Returns ``(a, row_lo, row_hi, free)``: shapes (m, n), (m,), (m,), and (n,) of ``inf`` (the
    columns' bounds are ``-free, free``)."""
    m, n = int(rng.integers(2, 14)), int(rng.integers(1, 6))
    a = np.round(rng.normal(size=(m, n)) * 2) / 2
    lo = np.where(rng.random(m) < 0.5, rng.choice([0.0, 1.0], size=m), -np.inf)
    hi = np.where(rng.random(m) < 0.5, np.maximum(lo, 0.0), np.inf)
    return a, lo, hi, np.full(n, np.inf)
