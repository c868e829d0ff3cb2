"""Branch and bound over displacement modes: the fast path's search.

A *node* fixes the state of some contacts and leaves the others open.  Its LP gives the open
contacts' tangential forces no constraint (code FREE) and drops their kinematic conditions
(as ``b = 0`` would).  So

* the node's force set contains that of every mode below it (the dominance of DESIGN.md: a
  node is the force-largest element of its subtree), and its LP optimum bounds theirs;
* its kinematic feasibility (eq. 9 on the fixed contacts) is necessary for every mode below
  it: an infeasible node prunes its subtree.  Feasibility does not depend on the direction and
  is cached for the whole grasp;
* if the node's optimal forces have (numerically) zero friction at every open contact, the
  mode "open contacts at ``b = 0``" is feasible, contains that optimum and so attains the
  bound: a leaf, reached without listing the ``S^M`` modes.  Its LP is solved to get its exact
  value.

Otherwise the search branches on the open contact with the largest tangential force, over
all its states, best bound first, pruning nodes whose bound does not beat the incumbent.
"""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np

from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.forces import ForceModel
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.kinematics import KinematicModel
from cagegrasp.quality.lp import LPStatus
from cagegrasp.quality.modes import FREE, MINUS, PLUS, ZERO, contact_states, mode_codes

__all__ = ["ModeSearch", "SearchOutcome"]

OPEN = -1


class SearchOutcome:
    """Result of a search: ``value`` (``-inf`` if no mode is feasible), ``states`` (M,)."""

    __slots__ = ("states", "value")

    def __init__(self, value: float, states: np.ndarray | None):
        self.value = value
        self.states = states


class ModeSearch:
    """Branch and bound over the modes of one grasp (see the module docstring).

    Parameters
    ----------
    grasp : Grasp

    Attributes
    ----------
    nodes : int
        Nodes whose LP was solved.
    kinematic : KinematicModel
        With its LP count.
    """

    def __init__(self, grasp: Grasp):
        self.grasp = grasp
        self.dimension = grasp.dimension
        self.num_contacts = grasp.num_contacts
        self.num_states = len(contact_states(grasp.dimension))
        self.kinematic = KinematicModel(grasp)
        self._kin_cache: dict[tuple[int, ...], bool] = {(0,) * grasp.num_contacts: True}
        self._state_codes = mode_codes(np.arange(self.num_states), grasp.dimension)
        self.nodes = 0

    # -- kinematics -------------------------------------------------------------------------
    def is_feasible(self, states: np.ndarray) -> bool:
        """Eq. 9 for the fixed contacts of ``states`` (open contacts count as ``b = 0``)."""
        key = tuple(int(s) if s > 0 else 0 for s in states)
        hit = self._kin_cache.get(key)
        if hit is None:
            for contact, s in enumerate(key):
                self.kinematic.set_state(contact, s)
            hit = self.kinematic.is_feasible()
            self._kin_cache[key] = hit
        return hit

    # -- force LPs ----------------------------------------------------------------------------
    def codes(self, states: np.ndarray) -> np.ndarray:
        """Force codes of a node, shape (M (d-1),): open contacts FREE."""
        c = mode_codes(np.where(states < 0, 0, states), self.dimension).copy()
        c[states < 0] = FREE
        return c.reshape(-1)

    def _solve(self, force: ForceModel, states: np.ndarray):
        """The node's LP: ``(value, g)`` with ``g`` the tangential forces, shape
        (copies, M, d-1), or ``None`` when infeasible."""
        force.set_codes(self.codes(states))
        self.nodes += 1
        res = force.solve(want_x=True)
        if res.status != LPStatus.OPTIMAL:
            return None
        g = force.tangential_forces(res.x).reshape(force.copies, self.num_contacts, -1)
        return res.value, g

    def _children(self, g_contact: np.ndarray, eps: float):
        """States of a contact to branch on, each with whether the node's optimum (tangential
        forces ``g_contact``, shape (copies, d-1)) lies in the state's force set.  Those come
        first (larger force sets first); their bound and optimum are the node's own."""
        inside = []
        outside = []
        for s in range(self.num_states):
            codes = self._state_codes[s]
            ok = True
            for code, g in zip(codes, g_contact.T, strict=True):
                if code == ZERO:
                    ok &= bool(np.all(np.abs(g) <= eps))
                elif code == PLUS:
                    ok &= bool(np.all(g <= eps))
                elif code == MINUS:
                    ok &= bool(np.all(g >= -eps))
            (inside if ok else outside).append(s)
        inside.sort(key=lambda s: -int(np.sum(self._state_codes[s] == FREE)))
        return [(s, True) for s in inside] + [(s, False) for s in outside]

    def maximize(self, force: ForceModel, cap: float, target: float = math.inf) -> SearchOutcome:
        """Largest ``zeta`` over all feasible modes, the objective of ``force``.

        ``force`` must have ``zeta <= cap`` on its last copy so that every LP is bounded; a mode
        whose optimum reaches ``cap`` is re-solved without it and reported as ``inf`` when
        unbounded.  With a finite ``target`` the search stops at the first mode reaching it
        (the value returned is then a lower bound of the maximum, at least ``target``).

        Returns
        -------
        SearchOutcome
            ``value``: the optimum (``inf``: some mode is unbounded; ``-inf``: none feasible).
        """
        return self._best_first(force, cap, target, first_only=False)

    def find_feasible(self, force: ForceModel) -> np.ndarray | None:
        """Some mode whose LP in ``force`` is feasible (used with ``zeta = 0``), or ``None``."""
        out = self._best_first(force, math.inf, math.inf, first_only=True)
        return out.states

    def _best_first(
        self, force: ForceModel, cap: float, target: float, first_only: bool
    ) -> SearchOutcome:
        """Best-first branch and bound (module docstring).

        Queue entries carry a bound (the parent's, until the node's own LP is solved: LPs are
        solved lazily, when a node reaches the front).  Ties go to nodes that need no LP, then
        to deeper nodes, so that a node whose optimum already lies in a child's force set is
        followed to a leaf before anything else is solved.
        """
        best = SearchOutcome(-math.inf, None)
        root = np.full(self.num_contacts, OPEN, dtype=int)
        first = self._solve(force, root)
        if first is None:
            return best
        counter = itertools.count()
        # (-bound, needs_lp, -depth, seq, states, bound, g, needs_kin)
        heap = [(-first[0], False, 0, next(counter), root, first[0], first[1], False)]

        def beats(bound: float) -> bool:
            if first_only:
                return best.states is None
            if best.value >= target:
                return False
            if best.value == -math.inf:
                return True
            return bound > best.value + tol.UPPER_BOUND_RTOL * max(1.0, abs(best.value))

        while heap:
            _, needs_lp, neg_depth, _, states, bound, g, needs_kin = heapq.heappop(heap)
            if best.value == math.inf or not beats(bound):
                if first_only and best.states is not None:
                    break
                continue
            if needs_kin and not self.is_feasible(states):
                continue
            if needs_lp:
                out = self._solve(force, states)
                if out is not None and beats(out[0]):
                    heapq.heappush(
                        heap, (-out[0], False, neg_depth, next(counter), states, *out, False)
                    )
                continue
            open_ = states < 0
            slip = np.abs(g).max(axis=(0, 2))
            eps = self._violation_tol(slip)
            if not (slip[open_] > eps).any():
                leaf = np.where(open_, 0, states)
                value = self._leaf_value(force, leaf, cap)
                if value is not None:
                    if value > best.value or best.states is None:
                        best.value, best.states = value, leaf
                    continue
            if not open_.any():
                continue
            contact = int(np.argmax(np.where(open_, slip, -1.0)))
            for s, inherit in self._children(g[:, contact, :], eps):
                child = states.copy()
                child[contact] = s
                entry = (
                    -bound,
                    not inherit,
                    neg_depth - 1,
                    next(counter),
                    child,
                    bound,
                    g if inherit else None,
                    s != 0,
                )
                heapq.heappush(heap, entry)
        return best

    def _violation_tol(self, slip: np.ndarray) -> float:
        return tol.MODE_MEMBERSHIP_TOL * max(1.0, float(slip.max(initial=0.0)))

    def _leaf_value(self, force: ForceModel, leaf: np.ndarray, cap: float) -> float | None:
        out = self._solve(force, leaf)
        if out is None:
            return None
        value = max(out[0], 0.0)  # zeta >= 0: clear a -0.0 or a rounding-level negative
        if value >= cap * (1.0 - tol.UPPER_BOUND_RTOL):
            lower = force.zeta_bounds()[0]
            force.set_zeta_bounds(lower, math.inf)
            res = force.solve()
            force.set_zeta_bounds(lower, cap)
            if res.status == LPStatus.UNBOUNDED:
                return math.inf
            if res.status == LPStatus.OPTIMAL:
                return res.value
            return None
        return value
