"""Branch and bound over displacement modes: the fast path's search.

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

import heapq
import itertools
import math

import numpy as np

from cagegrasp.errors import SolverError
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.forces import ForceModel
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.kinematics import (
    ROW_FREE,
    ROW_GE0,
    ROW_GE1,
    ROW_LE0,
    ROW_LE1,
    ROW_ZERO,
    SUM_SIGNS,
    KinematicModel,
)
from cagegrasp.quality.limits import Deadline
from cagegrasp.quality.lp import LPStatus
from cagegrasp.quality.modes import (
    FREE,
    MINUS,
    PLUS,
    ZERO,
    code_bounds,
    contact_states,
    mode_codes,
)

__all__ = ["MAX_NODES", "ModeSearch", "SearchOutcome", "compiled_settings"]

#: LPs one search may solve before it gives up with a SolverError rather than run on: the
#: searches of the grasps tried need tens to a few thousand.
MAX_NODES = 200_000

# sign sets of one tangent, as bit masks
S_POS, S_NEG, S_ZERO = 1, 2, 4
S_ALL = S_POS | S_NEG | S_ZERO

#: join of the force codes of a sign set (no displacement handled separately)
_MASK_CODE = {
    mask: {code for bit, code in ((S_POS, PLUS), (S_NEG, MINUS), (S_ZERO, FREE)) if mask & bit}
    for mask in range(8)
}

#: a sign set as a union of sets with at most one strict sign (closed half-lines, strict
#: half-lines, the point 0), whose products are convex
_ONE_SIDED_PARTS = {
    0: (),
    S_POS: (S_POS,),
    S_NEG: (S_NEG,),
    S_ZERO: (S_ZERO,),
    S_POS | S_ZERO: (S_POS | S_ZERO,),
    S_NEG | S_ZERO: (S_NEG | S_ZERO,),
    S_POS | S_NEG: (S_POS, S_NEG),
    S_ALL: (S_POS | S_ZERO, S_NEG | S_ZERO),
}

#: convex row condition implied by a sign set (a relaxation for {+, -})
_MASK_ROW = {
    S_POS: ROW_GE1,
    S_NEG: ROW_LE1,
    S_ZERO: ROW_ZERO,
    S_POS | S_ZERO: ROW_GE0,
    S_NEG | S_ZERO: ROW_LE0,
    S_POS | S_NEG: ROW_FREE,
    S_ALL: ROW_FREE,
}


#: row codes that pin a tangent's sign exactly (strict or zero): a witness with only these is
#: the mode's own eq. 9 (a lookup table over the int8 codes, cheaper than ``np.isin``)
_EXACT_ROW = np.zeros(256, dtype=bool)
_EXACT_ROW[[ROW_GE1, ROW_LE1, ROW_ZERO]] = True


_MISS = object()

#: Whether the search keeps the duals of its LPs as cuts and bounds nodes with them before
#: their LPs (:mod:`cagegrasp.quality.cuts`); off only to compare against (tests).
USE_CUTS = True

#: Preferred modes (:meth:`ModeSearch.prefer`) tried before a node's kinematic realisation.
_PREFERRED = 8


def _join(codes: set[int]) -> int:
    if FREE in codes or (PLUS in codes and MINUS in codes):
        return FREE
    if PLUS in codes:
        return PLUS
    if MINUS in codes:
        return MINUS
    return ZERO


def _slides(masks) -> bool:
    """Whether a product of sign sets holds a nonzero sign vector (a displaced state)."""
    return all(masks) and any(m & (S_POS | S_NEG) for m in masks)


def _consistent(g: np.ndarray, eps: float) -> tuple[tuple[bool, ...], tuple[tuple[int, ...], ...]]:
    """Per contact: whether ``b = 0`` holds the forces ``g`` (shape (copies, M, d-1)), and per
    tangent the slip signs whose friction constraint holds them.  Plain Python over the few
    numbers (a handful of numpy calls on arrays this small cost several times more)."""
    copies = g.tolist()
    b0_ok, cons = [], []
    if len(copies) == 1:  # the common case, without the per-copy lists
        for row in copies[0]:
            tangents = tuple(
                S_ALL if -eps <= v <= eps else (S_NEG | S_ZERO) if v > 0 else (S_POS | S_ZERO)
                for v in row
            )
            cons.append(tangents)
            b0_ok.append(all(t == S_ALL for t in tangents))
        return tuple(b0_ok), tuple(cons)
    for l_ in range(len(copies[0])):
        tangents = []
        for m in range(len(copies[0][l_])):
            values = [c[l_][m] for c in copies]
            if all(-eps <= v <= eps for v in values):
                tangents.append(S_ALL)
            elif all(v >= -eps for v in values):
                tangents.append(S_NEG | S_ZERO)
            elif all(v <= eps for v in values):
                tangents.append(S_POS | S_ZERO)
            else:
                tangents.append(S_ZERO)
        cons.append(tuple(tangents))
        b0_ok.append(all(t == S_ALL for t in tangents))
    return tuple(b0_ok), tuple(cons)


def _with_margin(bound: float) -> float:
    """A bound from the cuts with :data:`~cagegrasp.quality.tolerances.CUT_MARGIN` added."""
    return bound + tol.CUT_MARGIN * max(1.0, abs(bound)) if bound != math.inf else bound


class SearchOutcome:
    """Result of a search: ``value`` (``-inf`` if no mode is feasible), ``states`` (M,), and
    ``forces``, the tangential forces ``T^T C k`` of an optimum of that mode's LP, shape
    (copies, M (d-1)) (``None`` when the search did not keep them)."""

    __slots__ = ("forces", "states", "value")

    def __init__(self, value: float, states: np.ndarray | None, forces=None):
        self.value = value
        self.states = states
        self.forces = forces


class _Node:
    __slots__ = ("b0", "masks")

    def __init__(self, b0: tuple[bool, ...], masks: tuple[tuple[int, ...], ...]):
        self.b0 = b0
        self.masks = masks


class ModeSearch:
    """Branch and bound over the modes of one grasp (see the module docstring).

    Parameters
    ----------
    grasp : Grasp
    deadline : Deadline, optional
        Checked at every node: the search raises a SolverError when it is past.
    backend : str, optional
        LP backend of its kinematic model (:data:`cagegrasp.quality.lp.BACKENDS`; default
        the one in use).

    Attributes
    ----------
    nodes : int
        Force LPs solved for nodes and leaves.
    cut_hits : int
        Nodes the cuts of earlier LPs bounded below their parent's bound before their own LP
        (:mod:`cagegrasp.quality.cuts`).
    kinematic : KinematicModel
        With its LP count; built on first use (a grasp whose root LP is infeasible never
        needs it).
    """

    def __init__(self, grasp: Grasp, deadline: Deadline | None = None, backend: str | None = None):
        self.grasp = grasp
        self.deadline = deadline or Deadline(None)
        self._backend = backend
        self.dimension = grasp.dimension
        self.num_contacts = grasp.num_contacts
        self.nt = grasp.dimension - 1
        self._kinematic: KinematicModel | None = None
        # columns of a row-code array: d, plus the sum-row column in 3D
        self.width = KinematicModel.code_width_of(grasp.dimension)
        self.nodes = 0
        self.cut_hits = 0  # nodes the cuts bounded below their parent's bound before their LP
        states = contact_states(grasp.dimension)
        self._state_index = {(True, s): i for i, (disp, s) in enumerate(states) if disp}
        sign_bit = {1: S_POS, -1: S_NEG, 0: S_ZERO}
        self._state_bits = [
            tuple(sign_bit[x] for x in signs) if disp else None for disp, signs in states
        ]
        self._preferred: list = []
        self._state_codes = mode_codes(np.arange(len(states)), grasp.dimension)
        self._node_codes: dict = {}
        self._node_ok: dict = {}
        self._node_forbid: dict = {}
        self._contact_code_cache: dict = {}
        self._contact_forbid: dict = {}
        self._mode_forbid: dict = {}
        self._pieces_cache: dict = {}
        self._realise_cache: dict = {}
        self._leaf_bounds: dict = {}

    @property
    def kinematic(self) -> KinematicModel:
        """The grasp's kinematic model (built on first use)."""
        if self._kinematic is None:
            self._kinematic = KinematicModel(self.grasp, backend=self._backend)
        return self._kinematic

    def release(self) -> None:
        """Give the kinematic model's HiGHS instance back for reuse (the search is over)."""
        if self._kinematic is not None:
            self._kinematic.release()

    @property
    def kinematic_lp_count(self) -> int:
        """Kinematic LPs solved so far (0 if the model was never needed)."""
        return 0 if self._kinematic is None else self._kinematic.lp_count

    @property
    def kinematic_fallbacks(self) -> int:
        """Kinematic LPs the solver could not settle and HiGHS solved instead."""
        return 0 if self._kinematic is None else self._kinematic.fallbacks

    @property
    def kinematic_lp_seconds(self) -> float:
        """Seconds inside HiGHS for the kinematic LPs."""
        return 0.0 if self._kinematic is None else self._kinematic.clock.seconds

    # -- domains ------------------------------------------------------------------------------
    def _root(self) -> _Node:
        m, nt = self.num_contacts, self.nt
        return _Node((True,) * m, ((S_ALL,) * nt,) * m)

    def node_codes(self, node: _Node) -> np.ndarray:
        """Force codes of a node (join over its domains), shape (M (d-1),); cached."""
        key = (node.b0, node.masks)
        hit = self._node_codes.get(key)
        if hit is None:
            hit = self._node_codes[key] = self._join_codes(node)
        return hit

    def cut_bound(self, force: ForceModel, node: _Node) -> float:
        """An upper bound on ``zeta`` over the node's modes in ``force``'s current direction
        from the cuts of earlier LPs alone (:mod:`cagegrasp.quality.cuts`), with the margin
        :data:`~cagegrasp.quality.tolerances.CUT_MARGIN` added; ``inf`` without cuts."""
        cuts = force.cuts
        if cuts is None or not USE_CUTS:
            return math.inf
        cuts.keeping = True
        key = (node.b0, node.masks)
        forbidden = self._node_forbid.get(key)
        if forbidden is None:
            forbidden, shift = 0, 0
            for ckey in zip(node.b0, node.masks, strict=True):
                bits = self._contact_forbid.get(ckey)
                if bits is None:
                    bits = self._contact_forbid[ckey] = cuts.forbidden(self._contact_codes(*ckey))
                forbidden |= bits << shift
                shift += 2 * self.nt
            self._node_forbid[key] = forbidden
        return _with_margin(cuts.bound(force.direction_list, forbidden))

    def mode_cut_bound(self, force: ForceModel, states: np.ndarray) -> float:
        """:meth:`cut_bound` of one mode (state indices, shape (M,))."""
        if force.cuts is None or not USE_CUTS:
            return math.inf
        key = states.tobytes()
        forbidden = self._mode_forbid.get(key)
        if forbidden is None:
            forbidden = self._mode_forbid[key] = force.cuts.forbidden(self.codes(states))
        return _with_margin(force.cuts.bound(force.direction_list, forbidden))

    def _node_feasible(self, node: _Node) -> bool:
        key = (node.b0, node.masks)
        hit = self._node_ok.get(key)
        if hit is None:
            hit = self._node_ok[key] = self.kinematic.is_feasible(self._node_rows(node))
        return hit

    def _join_codes(self, node: _Node) -> np.ndarray:
        out = []
        for b0, masks in zip(node.b0, node.masks, strict=True):
            out += self._contact_codes(b0, masks)
        return np.array(out, dtype=np.int8)

    def _contact_codes(self, b0: bool, masks: tuple[int, ...]) -> list[int]:
        """Force codes of one contact's domain (join over it); cached."""
        key = (b0, masks)
        hit = self._contact_code_cache.get(key)
        if hit is None:
            hit = []
            slides = _slides(masks)
            for mask in masks:
                codes = set(_MASK_CODE[mask]) if slides else set()
                if b0:
                    codes.add(ZERO)
                hit.append(_join(codes))
            self._contact_code_cache[key] = hit
        return hit

    def codes(self, states: np.ndarray) -> np.ndarray:
        """Force codes of an exact mode, shape (M (d-1),)."""
        return self._state_codes[np.asarray(states, dtype=int)].reshape(-1)

    def _node_rows(self, node: _Node) -> np.ndarray:
        """Necessary kinematic condition of a node, as row codes (M, d)."""
        rows = np.zeros((self.num_contacts, self.width), dtype=np.int8)
        for l_, (b0, masks) in enumerate(zip(node.b0, node.masks, strict=True)):
            if not b0:
                rows[l_, 0] = ROW_ZERO
                rows[l_, 1 : self.dimension] = [_MASK_ROW[m] for m in masks]
        return rows

    # -- realisation ------------------------------------------------------------------------
    def _pieces(self, masks) -> list[tuple[int, ...]]:
        """Convex pieces of a product of sign sets minus the origin; each piece is a tuple of
        row codes (``self.width`` of them) that forces a nonzero slip: a strict
        (``>= 1`` / ``<= -1``) tangent, or in 3D a sum row (one closed quadrant minus the
        origin is one convex piece, see :data:`cagegrasp.quality.kinematics.SUM_SIGNS`)."""
        key = tuple(masks)
        hit = self._pieces_cache.get(key)
        if hit is not None:
            return hit
        hit = self._pieces_cache[key] = self._pieces_of(key)
        return hit

    def _pieces_of(self, masks) -> list[tuple[int, ...]]:
        """:meth:`_pieces`, computed."""
        if self.width > self.dimension:  # 3D: split into closed quadrants, one piece each
            pieces = []
            for combo in itertools.product(*(_ONE_SIDED_PARTS[m] for m in masks)):
                if all(c == S_ZERO for c in combo):
                    continue
                rows = tuple(_MASK_ROW[c] for c in combo)
                if any(r in (ROW_GE1, ROW_LE1) for r in rows):
                    pieces.append((ROW_ZERO, *rows, 0))
                else:
                    signs = tuple(-1 if c & S_NEG else 1 for c in combo)
                    pieces.append((ROW_ZERO, *rows, SUM_SIGNS.index(signs) + 1))
            return pieces
        pieces = []
        for first in range(self.nt):  # first tangent with a nonzero sign
            if any(not (masks[j] & S_ZERO) for j in range(first)):
                break
            for strict in (S_POS, S_NEG):
                if not masks[first] & strict:
                    continue
                rest = [
                    [ROW_GE1, ROW_LE1] if masks[j] == S_POS | S_NEG else [_MASK_ROW[masks[j]]]
                    for j in range(first + 1, self.nt)
                ]
                head = [ROW_ZERO] * first + [ROW_GE1 if strict == S_POS else ROW_LE1]
                for tail in itertools.product(*rest):
                    pieces.append((ROW_ZERO, *head, *tail))
        return pieces

    def _realise(self, node: _Node, consistent) -> np.ndarray | None:
        """A feasible mode of the node whose force set contains the node's optimal forces
        (given by :func:`_consistent`), or ``None``.

        The answer depends only on the node and the consistency pattern (the kinematic
        queries are cached per grasp), and the same pair recurs from one direction to the
        next, so it is cached: a repeat costs a dictionary lookup."""
        key = (node.b0, node.masks, *consistent)
        hit = self._realise_cache.get(key, _MISS)
        if hit is _MISS:
            hit = self._preferred_in(node, consistent)
            if hit is None:
                hit = self._realise_new(node, consistent)
                if hit is not None:
                    hit.flags.writeable = False  # shared by every direction that finds it
            self._realise_cache[key] = hit
        return hit

    def prefer(self, states: np.ndarray) -> None:
        """A feasible mode (state indices, shape (M,)) to try first when realising a node: the
        measure passes the modes it found to hold, so that a node they realise needs no gap
        check and no kinematic query (the newest :data:`_PREFERRED` are kept)."""
        states = np.array(states, dtype=int)
        states.flags.writeable = False
        bits = tuple(self._state_bits[st] for st in states.tolist())
        self._preferred = [p for p in self._preferred if p[1] != bits]
        self._preferred.insert(0, (states, bits))
        del self._preferred[_PREFERRED:]

    def _preferred_in(self, node: _Node, consistent) -> np.ndarray | None:
        """A preferred mode that lies in the node and whose friction holds the forces of the
        pattern (which depends on their signs only): it realises the node."""
        b0_ok, cons_all = consistent
        for states, bits in self._preferred:
            for l_, b in enumerate(bits):
                if b is None:
                    if not (node.b0[l_] and b0_ok[l_]):
                        break
                elif not all(
                    x & mk & c for x, mk, c in zip(b, node.masks[l_], cons_all[l_], strict=True)
                ):
                    break
            else:
                return states
        return None

    def _realise_new(self, node: _Node, consistent) -> np.ndarray | None:
        """:meth:`_realise`, computed."""
        b0_ok, cons_all = consistent
        pieces_per_contact = []
        cons_per_contact = []
        for l_, (b0, masks) in enumerate(zip(node.b0, node.masks, strict=True)):
            if b0 and b0_ok[l_]:
                pieces_per_contact.append(None)  # b = 0 holds the forces and costs nothing
                continue
            cons = [mask & c for mask, c in zip(masks, cons_all[l_], strict=True)]
            if not _slides(cons):
                return None
            pieces_per_contact.append(self._pieces(cons))
            cons_per_contact.append((l_, cons))
        sliding = [l_ for l_, p in enumerate(pieces_per_contact) if p is not None]
        rows = np.zeros((self.num_contacts, self.width), dtype=np.int8)
        if not sliding:
            return np.zeros(self.num_contacts, dtype=int)
        # all first pieces at once (the common case: one piece per contact)
        for l_ in sliding:
            rows[l_] = pieces_per_contact[l_][0]
        x = self.kinematic.witness(rows)
        if x is None and any(len(pieces_per_contact[l_]) > 1 for l_ in sliding):
            x, rows = self._relaxed_witness(rows, sliding, pieces_per_contact, cons_per_contact)
            if x is False:  # not even the relaxation can be met: no piece combination can
                return None
            if x is None:
                x, rows = self._piece_search(sliding, pieces_per_contact)
        if x is None:
            return None
        states = self._mode_from_witness(x, rows, sliding)
        if states is None:  # the witness's signs were too close to call: decide exactly
            states = self._exact_search(cons_per_contact)
        return states

    def _exact_search(self, cons_per_contact) -> np.ndarray | None:
        """A feasible mode with each sliding contact's signs in its sign sets (exact eq. 9,
        depth first over contacts)."""
        states = np.zeros(self.num_contacts, dtype=int)
        options = []
        for l_, cons in cons_per_contact:
            allowed = [
                [s for s, bit in ((1, S_POS), (-1, S_NEG), (0, S_ZERO)) if mask & bit]
                for mask in cons
            ]
            options.append(
                (
                    l_,
                    [
                        self._state_index[(True, sg)]
                        for sg in itertools.product(*allowed)
                        if any(sg)
                    ],
                )
            )

        def visit(k: int) -> bool:
            if k == len(options):
                return True
            l_, choices = options[k]
            for st in choices:
                states[l_] = st
                if self.kinematic.mode_feasible(states) and visit(k + 1):
                    return True
            states[l_] = 0
            return False

        return states if visit(0) else None

    def _relaxed_witness(self, rows, sliding, pieces_per_contact, cons_per_contact):
        """The contacts of several pieces relaxed to their closed sign sets (slip allowed to
        vanish; one convex cone each), the others kept at their one piece.  Returns
        ``(False, None)`` when that cannot be met (then no combination of pieces can), a
        witness and its rows when it gives every relaxed contact a slip in its sign sets (a
        realisation, without the piece search), else ``(None, None)``."""
        relaxed = rows.copy()
        multi = {}
        for l_, cons in cons_per_contact:
            if len(pieces_per_contact[l_]) > 1:
                relaxed[l_] = (ROW_ZERO, *(_MASK_ROW[c] for c in cons)) + (0,) * (
                    self.width - self.dimension
                )
                multi[l_] = cons
        x = self.kinematic.witness(relaxed)
        if x is None:
            return False, None
        vel = self.kinematic.velocities(x)
        tiny = 1e-7 * max(1.0, float(np.abs(vel).max()))
        for l_, cons in multi.items():
            slipping = False
            for m, mask in enumerate(cons):
                v = float(vel[l_, 1 + m])
                if abs(v) <= tiny:
                    if not mask & S_ZERO:
                        return None, None
                elif not mask & (S_POS if v > 0 else S_NEG):
                    return None, None
                else:
                    slipping = True
            if not slipping:
                return None, None
        return x, relaxed

    def _piece_search(self, sliding, pieces_per_contact):
        rows = np.zeros((self.num_contacts, self.width), dtype=np.int8)

        def visit(k: int):
            if k == len(sliding):
                return self.kinematic.witness(rows)
            l_ = sliding[k]
            for piece in pieces_per_contact[l_]:
                rows[l_] = piece
                if self.kinematic.witness(rows) is not None:
                    x = visit(k + 1)
                    if x is not None:
                        return x
            rows[l_] = ROW_FREE  # and no sum row
            return None

        x = visit(0)
        return x, rows.copy()

    def _mode_from_witness(self, x, rows, sliding) -> np.ndarray | None:
        vel_arr = self.kinematic.velocities(x)
        tiny = 1e-7 * max(1.0, float(np.abs(vel_arr).max()))
        vel, codes = vel_arr.tolist(), rows.tolist()  # Python scalars: cheaper per element
        states = np.zeros(self.num_contacts, dtype=int)
        rounded = False  # a sign taken from a slip below ``tiny``: the mode must be checked
        for l_ in sliding:
            signs = []
            for m in range(self.nt):
                code = codes[l_][1 + m]
                v = vel[l_][1 + m]
                if code == ROW_GE1:
                    signs.append(1)
                elif code == ROW_LE1:
                    signs.append(-1)
                elif code == ROW_ZERO or abs(v) <= tiny:
                    signs.append(0)
                else:
                    signs.append(1 if v > 0 else -1)
            if not any(signs):
                # Every slip of this contact is below ``tiny``, which is relative to the
                # witness's largest velocity: a witness LP without an objective can put other
                # contacts at 1e9 while this one slips at the 1 its rows ask for (seen on
                # planned bunny grasps).  The rows still ask for a slip, so the largest
                # component the codes allow gives the sign, and eq. 9 decides below.
                free = [m for m in range(self.nt) if codes[l_][1 + m] != ROW_ZERO]
                m = max(free, key=lambda j: abs(vel[l_][1 + j]), default=None)
                if m is None or vel[l_][1 + m] == 0.0:
                    return None  # no slip at all: not a realisation of this contact
                signs[m] = 1 if vel[l_][1 + m] > 0 else -1
                rounded = True
            states[l_] = self._state_index[(True, tuple(signs))]
        exact = not rounded and bool(_EXACT_ROW[rows[sliding, 1 : self.dimension]].all())
        if exact or self.kinematic.mode_feasible(states):
            # with only strict or zero tangent rows the witness LP was the mode's own eq. 9
            return states
        return None  # rounding of the witness failed: treat as not realised (branch instead)

    # -- branching ----------------------------------------------------------------------------
    def _children(self, node: _Node, g: np.ndarray, consistent) -> list[_Node]:
        """Children of an unrealisable node; each excludes the node's optimal forces ``g``."""
        b0_ok, cons_all = consistent
        order = np.argsort(-np.abs(g).max(axis=(0, 2)), kind="stable")
        kept_b0 = list(node.b0)
        kept_masks = [tuple(m) for m in node.masks]
        children = []
        for l_ in order.tolist():
            b0, masks = node.b0[l_], node.masks[l_]
            zero_force = b0_ok[l_]
            cons = cons_all[l_]
            # the parts of this contact's domain that do not contain g
            parts = []
            if b0 and not zero_force:
                parts.append((True, (0,) * self.nt))
            if _slides(masks):
                for m in range(self.nt):
                    out = masks[m] & ~cons[m] & S_ALL  # signs of tangent m whose friction
                    for sign in (S_POS, S_NEG):  # constraint excludes g, one at a time
                        if not out & sign:
                            continue
                        piece = [masks[j] & cons[j] for j in range(m)]
                        piece += [sign, *masks[m + 1 :]]
                        if _slides(piece):
                            parts.append((False, tuple(piece)))
            for b0_part, masks_part in parts:
                b0s = list(kept_b0)
                ms = list(kept_masks)
                b0s[l_] = b0_part
                ms[l_] = masks_part
                children.append(_Node(tuple(b0s), tuple(ms)))
            # later children keep this contact in the part that contains g
            inside = tuple(masks[j] & cons[j] for j in range(self.nt))
            kept_b0[l_] = b0 and zero_force
            kept_masks[l_] = inside if _slides(inside) else (0,) * self.nt
            if not kept_b0[l_] and not _slides(kept_masks[l_]):
                break  # nothing of this contact contains g: later children would be empty
        return children

    # -- the search ---------------------------------------------------------------------------
    def _solve(self, force: ForceModel, codes: np.ndarray, cap: float = math.inf, basis=None):
        force.set_codes(codes)
        if basis is not None:
            force.set_basis(basis)
        self.nodes += 1
        res = force.solve(want_x=True, keep_cut=USE_CUTS)
        if res.status != LPStatus.OPTIMAL:
            return None
        basis = force.basis()
        x = res.x
        if res.value >= cap * (1.0 - tol.UPPER_BOUND_RTOL):
            # At the cap the optimum is a whole face (the direction is likely blocked); take
            # its least-force point, whose friction pattern is the informative one for the
            # realisation and the branching.  The bound stays the cap.
            least = force.solve_least_force(res.value)
            if least is not None:
                x = least
        g = force.tangential_forces(x).reshape(force.copies, self.num_contacts, -1)
        return res.value, g, basis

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

    def reach_admitting(
        self, force: ForceModel, cap: float, target: float, t: np.ndarray
    ) -> SearchOutcome:
        """Some mode whose friction constraints admit the tangential forces ``t`` (shape
        (M (d-1),), N) and whose optimum in ``force`` reaches ``target``: ``states`` ``None``
        when there is none (the search never looks below ``target``).  With ``t`` a solution
        at ``zeta = 0`` every such mode holds."""
        return self._best_first(
            force, cap, target, first_only=False, root=self._admitting(t), floor=target
        )

    def _admitting(self, t: np.ndarray) -> _Node:
        """The modes whose friction constraints hold the tangential forces ``t`` (shape
        (M (d-1),)), as a node: at each contact ``b = 0`` if its forces are zero, and per
        tangent the slip signs that oppose them (all of them where it is zero)."""
        g = np.asarray(t, dtype=float).reshape(1, self.num_contacts, self.nt)
        eps = tol.LP_FEASIBILITY_TOL * max(1.0, float(np.abs(g).max(initial=0.0)))
        b0_ok, cons = _consistent(g, eps)
        return _Node(b0_ok, cons)

    def find_feasible(self, force: ForceModel) -> SearchOutcome:
        """Some mode whose LP in ``force`` is feasible (used with ``zeta = 0``): ``states``
        ``None`` when there is none."""
        return self._best_first(force, math.inf, math.inf, first_only=True)

    def _best_first(
        self,
        force: ForceModel,
        cap: float,
        target: float,
        first_only: bool,
        root: _Node | None = None,
        floor: float = -math.inf,
    ) -> SearchOutcome:
        best = SearchOutcome(-math.inf, None)
        root = root or self._root()
        if floor > -math.inf and self.cut_bound(force, root) < floor:
            return best  # the cuts of earlier LPs keep every mode of the root below the floor
        first = self._solve(force, self.node_codes(root), cap)
        if first is None or first[0] < floor:
            return best
        counter = itertools.count()

        def key(bound: float, needs_lp: bool, depth: int) -> tuple:
            # Best bound first.  With a finite target any mode reaching it will do: the nodes
            # that may reach it come first, deepest first (a dive finds a realisable mode in
            # far fewer LPs than raising the best bound level by level); the others after,
            # best bound first, in case none reaches it.
            if bound >= target:
                return (0, depth, -bound, needs_lp, next(counter))
            return (1, 0, -bound, needs_lp, depth, next(counter))

        # (key, node, bound, g, needs_lp, depth, basis): needs_lp is False once the node's LP
        # is solved, True before, 2 once the cuts have bounded it too; depth is minus the
        # node's depth, basis the optimal basis of the node (of its parent until its own LP)
        heap = [(key(first[0], False, 0), root, first[0], first[1], False, 0, first[2])]

        def beats(bound: float) -> bool:
            if first_only:
                return best.states is None
            if bound < floor:
                return False
            if best.value >= target:
                return False
            if best.value == -math.inf:
                return True
            return bound > best.value + tol.UPPER_BOUND_RTOL * max(1.0, abs(best.value))

        start_nodes = self.nodes
        while heap:
            self.deadline.check()
            if self.nodes - start_nodes > MAX_NODES:
                raise SolverError(
                    f"mode search gave up after {MAX_NODES} LPs (a plateau of equal bounds?)"
                )
            _, node, bound, g, needs_lp, depth, basis = heapq.heappop(heap)
            if best.value == math.inf or not beats(bound):
                if first_only:
                    break
                continue
            if needs_lp:
                if needs_lp is True and force.cuts is not None:
                    cut = self.cut_bound(force, node)
                    if cut < bound:
                        self.cut_hits += 1
                        if not beats(cut):
                            continue
                        entry = (key(cut, True, depth), node, cut, None, 2, depth, basis)
                        heapq.heappush(heap, entry)
                        continue
                if not self._node_feasible(node):
                    continue
                out = self._solve(force, self.node_codes(node), cap, basis)
                if out is not None and beats(out[0]):
                    entry = (key(out[0], False, depth), node, out[0], out[1], False, depth, out[2])
                    heapq.heappush(heap, entry)
                continue
            eps = tol.MODE_MEMBERSHIP_TOL * max(1.0, float(np.abs(g).max(initial=0.0)))
            consistent = _consistent(g, eps)
            states = self._realise(node, consistent)
            if states is not None:
                value, forces = self._leaf_value(force, states, cap, bound, g, basis)
                if value is not None:
                    if value > best.value or best.states is None:
                        best.value, best.states, best.forces = value, states, forces
                    continue
            for child in self._children(node, g, consistent):
                entry = (key(bound, True, depth - 1), child, bound, None, True, depth - 1, basis)
                heapq.heappush(heap, entry)
        return best

    def _leaf_value(
        self,
        force: ForceModel,
        states: np.ndarray,
        cap: float,
        bound: float,
        g: np.ndarray,
        basis=None,
    ) -> tuple[float | None, np.ndarray | None]:
        """The exact optimum of a realised mode, and the tangential forces of an optimum
        (shape (copies, M (d-1)); ``None`` where unbounded).  When the node's optimum
        satisfies the mode's constraints to the LP's own feasibility tolerance it is the
        mode's optimum too (the mode lies inside the node), and no LP is needed."""
        key = states.tobytes()
        hit = self._leaf_bounds.get(key)
        if hit is None:
            codes = self.codes(states)
            hit = self._leaf_bounds[key] = (codes, *code_bounds(codes))
        codes, lo, hi = hit
        gf = g.reshape(g.shape[0], -1)
        slack = tol.LP_FEASIBILITY_TOL * max(1.0, float(np.abs(gf).max(initial=0.0)))
        if bound < cap * (1.0 - tol.UPPER_BOUND_RTOL) and bool(
            ((gf >= lo - slack) & (gf <= hi + slack)).all()
        ):
            return (bound if bound > 0 else 0.0), gf
        out = self._solve(force, codes, basis=basis)
        if out is None:
            return None, None
        value = out[0] if out[0] > 0 else 0.0  # zeta >= 0: clear -0.0 and rounding negatives
        if value >= cap * (1.0 - tol.UPPER_BOUND_RTOL):
            lower = force.zeta_bounds()[0]
            force.set_zeta_bounds(lower, math.inf)
            res = force.solve()
            force.set_zeta_bounds(lower, cap)
            if res.status == LPStatus.UNBOUNDED:
                return math.inf, None
            if res.status == LPStatus.OPTIMAL:
                return res.value, None
            return None, None
        return value, out[1].reshape(out[1].shape[0], -1)


def compiled_settings(deadline: Deadline) -> dict:
    """The tolerances and limits the compiled search (``quality/cpp/search.hpp``, run by
    :func:`cagegrasp.quality.robustness.robustness` through ``_core.measure``) takes (from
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
