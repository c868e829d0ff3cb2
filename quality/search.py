"""Branch and bound over displacement modes: the fast path's search, and its settings.

The search runs in the compiled core (``quality/cpp/search.{hpp,cpp}``, called by
``quality/cpp/measure.cpp`` for each direction; the Python twin that it was held equal to
went with issue 23, and the literal enumeration, :mod:`cagegrasp.quality.reference`, is
the reference it is tested against).  This module defines its limits and passes them, with
the tolerances of :mod:`~cagegrasp.quality.tolerances`, to the core
(:func:`compiled_settings`).  The method:

A *node* restricts each contact to a *domain*: whether it may stay undisplaced (``b = 0``)
and, per tangent, which slip signs ``s in {+, -, 0}`` it may take (a product of sign sets).
The root allows everything.

* The node's force LP gives each tangential force the loosest constraint of its domain
  (the join of the codes ZERO < PLUS, MINUS < FREE), so its optimum bounds every mode of the
  node: the dominance of DESIGN.md, applied to whole sets of modes at once.
* A necessary kinematic condition of the domain (normal velocity zero where the contact must
  slide, the slip signs common to all its states) prunes nodes that hold no feasible mode.
* *Realisation*: given the node's optimal forces, each contact's states that contain them form
  again a product set (friction opposes slip, tangent by tangent).  Whether some feasible mode
  lies in that product is decided by a few kinematic LPs: a product of sign sets minus the
  origin splits into a handful of convex pieces.  Contacts of several pieces are first
  relaxed to their closed sign sets (one cone): if that cannot be met, nothing can, and a
  witness that slips at each of them realises the node without trying the pieces (on pad
  grasps on the torus, a quarter fewer kinematic LPs).  If one exists, that mode attains the
  node's bound: a leaf, found without listing modes.
* Otherwise no mode of the node contains the optimum, and the node splits into children that
  each exclude it: contact ``l_1`` takes a state not containing it, or ``l_1`` keeps one that
  does and ``l_2`` does not, and so on (each "does not" is a product set or ``b = 0`` alone).

Nodes are explored best bound first; a node's LP is solved when it reaches the front, from
its parent's optimal basis (a child only tightens row bounds, so that basis stays dual
feasible and the dual simplex repairs it in a few pivots: 6.2 -> 3.9 iterations per LP on
random 3D grasps, against starting from whatever the model solved last).
Kinematic queries are cached per grasp (they do not depend on the direction).
"""

from __future__ import annotations

import math

from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.limits import Deadline

__all__ = ["MAX_NODES", "USE_CUTS", "compiled_settings"]

#: LPs one search may solve before it gives up with a SolverError rather than run on: the
#: searches of the grasps tried need tens to a few thousand.
MAX_NODES = 200_000

#: Whether the search keeps the duals of its LPs as cuts and bounds nodes with them before
#: their LPs (:mod:`cagegrasp.quality.cuts`); off only to compare against (tests).
USE_CUTS = True

#: Preferred modes (those that held in earlier directions) tried before a node's kinematic
#: realisation.
_PREFERRED = 8


def compiled_settings(deadline: Deadline) -> dict:
    """The tolerances and limits the compiled search (``quality/cpp/search.hpp``, run by
    :func:`cagegrasp.quality.robustness.robustness` through ``_core.measure_grasp``) takes (from
    :mod:`~cagegrasp.quality.tolerances` and this module, the one place they are defined),
    with the deadline as steady-clock seconds (C++'s steady_clock and Python's
    ``time.monotonic`` are the same clock, CLOCK_MONOTONIC, on Linux; 0: none)."""
    end = deadline.end
    return {
        "lp_feasibility": tol.LP_FEASIBILITY_TOL,
        "certificate_margin": tol.CERTIFICATE_MARGIN,
        "certificate_rounding": tol.CERTIFICATE_ROUNDING,
        "certificate_residual": tol.CERTIFICATE_RESIDUAL,
        "iteration_limit": tol.LP_ITERATION_LIMIT,
        "mode_membership": tol.MODE_MEMBERSHIP_TOL,
        "upper_bound_rtol": tol.UPPER_BOUND_RTOL,
        "cut_margin": tol.CUT_MARGIN,
        "max_nodes": MAX_NODES,
        "preferred": _PREFERRED,
        "use_cuts": USE_CUTS,
        "deadline": end if math.isfinite(end) else 0.0,
    }
