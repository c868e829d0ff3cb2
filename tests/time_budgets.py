"""Time budgets of tests about values, not about time.

The measure's default limit per grasp (60 s, :data:`cagegrasp.quality.limits.DEFAULT_TIME_LIMIT_S`)
is a user's budget.  The reference enumeration of the slowest 3D cross-check grasps takes 17 s
at load 2.7 on two cores (``test_fast_vs_enumerate``'s 30 random 3D grasps, 250 s in all), so
on a loaded CI machine it can reach 60 s and fail a test that checks values: these tests give
the enumeration a budget no machine reaches.  Tests of the limits themselves set their own.
"""

#: The reference enumeration's time limit in cross-checks, s (finite: a hang still ends).
ENUMERATE_TIME_S = 3600.0
