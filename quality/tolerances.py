"""Numerical tolerances of the robustness measure, in one place, each with its reason.

All quantities are dimensionless unless stated; forces are in N, torques in N m.
"""

#: (Input normals, tangents, joint axes and directions have no least norm: they are
#: normalised after their largest component is divided out, which is exact, so a vector of
#: 1e-160 keeps its direction; only the zero vector is refused.  See
#: ``cagegrasp.validate.unit_vector``.)

#: Largest |t . n| / |t| accepted for a user-given tangent before it is made orthogonal to the
#: normal.  Gram-Schmidt fixes small misalignments; a tangent almost parallel to the normal
#: carries no tangential information and is rejected.
MAX_TANGENT_NORMAL_COSINE = 1.0 - 1e-6

#: Relative asymmetry accepted in a 3x3 inertia tensor, ||J - J^T|| / ||J||.  Mesh mass
#: properties and hand-typed tensors are symmetric up to rounding.
INERTIA_SYMMETRY_RTOL = 1e-8

#: Primal feasibility tolerance given to HiGHS.  The LPs are small (at most a few hundred
#: columns) and well scaled (unit cone edges, forces of order 1-100 N); 1e-9 keeps the optimum
#: accurate to ~1e-8 relative, well inside the 1e-6 agreement required between solution paths.
LP_FEASIBILITY_TOL = 1e-9

#: A kinematic infeasibility certificate (a dual ray ``y`` of an earlier query, with
#: ``A^T y = 0`` on the free columns) refutes a new query when its bound ``L(y)`` (the least
#: ``y . s`` over the row bounds) exceeds this times ``|y|_1``.  The queries' only nonzero
#: bounds are the ``>= 1`` rows, so a real refutation has ``L(y)`` of order ``|y|_1``; 1e-6
#: leaves a margin of a thousand over the rays' rounding (``|A^T y|`` at most 1e-9 ``|y|_1``).
CERTIFICATE_MARGIN = 1e-6

#: Entries of a dual ray below this times its largest are rounding (seen: 1e-14 on rows
#: whose bound is infinite, where any nonzero entry voids the certificate); they are set to
#: zero before the ray is checked, so the check still decides whether it is kept.
CERTIFICATE_ROUNDING = 1e-12

#: Largest ``|A^T y|_inf / |y|_1`` (free columns, ``A`` of unit-scale rows) for which a dual ray
#: of HiGHS is kept as a certificate.
CERTIFICATE_RESIDUAL = 1e-9

#: Simplex iterations allowed per LP.  The LPs have at most a few hundred columns and need tens
#: of iterations; a run past this limit is numerical trouble, and is solved again from scratch.
LP_ITERATION_LIMIT = 20000

#: Tolerance used when testing whether an LP solution (a vector of tangential forces, N) lies in
#: a displacement mode's force set: a tangential force with |t . f| below this counts as zero.
#: It sits a little above the LP feasibility tolerance, so that a vertex HiGHS returns with
#: rounding noise is still recognised as the exact zero it stands for.
MODE_MEMBERSHIP_TOL = 1e-7

#: Relative tolerance under which a mode's optimum counts as reaching the upper bound given by the
#: relaxed LP (all tangential forces free), so that no other mode can do better.  Far below the
#: 1e-6 agreement required between the fast and the reference path.
UPPER_BOUND_RTOL = 1e-9

#: Relative (and, for values near zero, absolute, in N) tolerance of the gap check: intervals of
#: admissible disturbance magnitudes that overlap or touch within this count as joined.
GAP_TOL = 1e-7

#: Relative margin added to a node's bound from the cuts of earlier LPs
#: (:mod:`cagegrasp.quality.cuts`) before it prunes or orders the node.  The cuts hold up to
#: the LPs' feasibility and dual tolerances (1e-9, relative), which a cut's ratio amplifies by
#: at most ``1 / CUT_MIN_COSINE``; this covers that.  A larger margin only leaves more nodes
#: to their own LPs: it never changes an answer.
CUT_MARGIN = 1e-6

#: Least cosine between a cut's ``-y_eq`` and a direction's ``zeta`` column for the cut to
#: bound that direction (:mod:`cagegrasp.quality.cuts`): the bound ``B / (y_eq . s)``
#: divides the LPs' rounding by ``y_eq . s``, which vanishes where the direction runs along
#: the cut.  At 1e-3 the benchmark's grasps keep every useful cut (the same LP counts as with
#: none left out).
CUT_MIN_COSINE = 1e-3

#: Relative difference under which two directions' values count as tied when the weakest
#: direction is named (the first of the tied ones is): the two solution paths and the two LP
#: backends give symmetric directions values that differ in the last digits (1e-15 relative
#: on Table 1), far below the 1e-6 agreement required of them.
WEAKEST_TIE_RTOL = 1e-9
