"""The robustness measure of a grasp (paper eqs. 12-13): the fast path and the entry point.

``z_i = max over feasible modes (B, S) of the force LP`` (see :mod:`cagegrasp.quality.forces`)
and ``z = min_i z_i``.  The fast path gives the same answers as the literal enumeration
(:mod:`cagegrasp.quality.reference`) with far fewer LPs:

1. the modes are never listed: a branch and bound over partial modes
   (:class:`cagegrasp.quality.search.ModeSearch`) finds the best one.  A partial mode's LP
   (open contacts' friction free) is the force-largest element of its subtree, so it bounds
   every mode below it (dominance); an infeasible partial mode prunes its subtree;
2. kinematic feasibility does not depend on the direction: it is decided once per partial
   mode and cached for the grasp;
3. whether the grasp holds (``zeta = 0`` feasible for some mode) is decided once;
4. a direction whose best mode holds is covered from 0 (the mode's interval of admissible
   ``zeta`` contains 0); otherwise sufficient tests without LPs or with few (see
   :func:`_segment_covers` and :func:`_sweep`) come first, and only then does the gap check
   sweep, with a two-copy LP that asks for the largest ``zeta`` of a mode that also admits
   the current one;
5. one persistent LP model per grasp and kind (:func:`cagegrasp.quality.lp.new_model`: the
   compiled simplex by default) is re-solved with changed bounds and coefficients (warm
   start).
"""

from __future__ import annotations

import functools
import math
import numbers
import time

import numpy as np

from cagegrasp.errors import InputError, SolverError
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.cuts import CUT_CAPACITY
from cagegrasp.quality.directions import parse_directions
from cagegrasp.quality.forces import ForceModel, force_model
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.limits import DEFAULT_TIME_LIMIT_S, Deadline
from cagegrasp.quality.lp import LPStatus, NeedsFallback, default_backend
from cagegrasp.quality.modes import code_bounds, contact_states, mode_string
from cagegrasp.quality.results import (
    DirectionResult,
    RobustnessResult,
    SolveStats,
    not_holding_profile,
)
from cagegrasp.quality.search import ModeSearch

__all__ = ["METHODS", "robustness"]

METHODS = ("fast", "enumerate")


def robustness(
    grasp: Grasp,
    directions="paper",
    method: str = "fast",
    time_limit_s: float | None = DEFAULT_TIME_LIMIT_S,
    stop_below: float | None = None,
) -> RobustnessResult:
    """Robustness profile of a grasp against disturbances in the given directions.

    Parameters
    ----------
    grasp : Grasp
    directions : str or array_like, shape (K, nw)
        ``"paper"`` (14 in 2D, 76 in 3D), ``"uniform:N"``, ``"uniform:N:SEED"`` or unit vectors
        (normalised on input); see :func:`cagegrasp.quality.parse_directions`.
    method : {"fast", "enumerate"}
        ``"enumerate"`` is the literal reference (every mode, every direction, fresh LPs).
    time_limit_s : float or None
        Wall-clock budget of this evaluation, s (default
        :data:`~cagegrasp.quality.limits.DEFAULT_TIME_LIMIT_S`); ``None``: no limit.
    stop_below : float or None
        A threshold, N (``>= 0``; ``inf`` allowed): the compiled fast path stops at the first
        direction whose ``z_i`` is strictly below it, and the result is
        :attr:`~RobustnessResult.pruned`, with that ``z_i`` as its
        :attr:`~RobustnessResult.bound` (an upper bound of ``min_i z_i``; see
        :class:`RobustnessResult`).  It stops exactly when the grasp holds and its ``min_i
        z_i`` is below the threshold; a grasp that does not hold is decided as always.  The
        ``highs`` backend and ``enumerate`` evaluate every direction (their results are never
        pruned, which is as correct).  ``None`` (default): every direction.

    Returns
    -------
    RobustnessResult

    Raises
    ------
    InputError
        Bad arguments (a grasp above the limits of :mod:`cagegrasp.quality.limits`).
    SolverError
        Numerical trouble, or the time limit reached (the message says which).
    """
    if not isinstance(grasp, Grasp):
        raise InputError("robustness: grasp must be a cagegrasp.quality.Grasp")
    if stop_below is not None:
        ok = isinstance(stop_below, numbers.Real) and not isinstance(stop_below, bool)
        if not ok or not stop_below >= 0:  # (NaN fails the comparison)
            raise InputError(
                f"stop_below: a number >= 0 N (inf allowed) or None, got {stop_below!r}"
            )
        stop_below = float(stop_below)
    dirs = parse_directions(directions, grasp.dimension)
    deadline = Deadline(time_limit_s)
    if method == "fast":
        return _fast(grasp, dirs, deadline, stop_below)
    if method == "enumerate":
        from cagegrasp.quality.reference import robustness_enumerate

        return robustness_enumerate(grasp, dirs, deadline)
    raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


def _force_scale(grasp: Grasp) -> float:
    """A force scale of the grasp, N: the known wrench and the finite joint limits."""
    finite = grasp.tau_max[np.isfinite(grasp.tau_max)]
    return max(1.0, float(np.abs(grasp.known_wrench).max()), float(finite.sum()))


class _Models:
    """The persistent force models of one evaluation, each built on first use.

    ``force`` runs the search; ``low`` the lower ends of winning modes (always minimising);
    ``probe`` the gap check's holding modes; ``pair`` the two-copy sweep.  Keeping them apart
    lets each re-solve from a basis of the same kind of LP: ``force`` then sees mostly
    direction changes (its search ends at the root or near it), ``probe`` most often the same
    holding mode again, and neither pays for the other's mode changes.
    """

    def __init__(self, grasp: Grasp, backend: str | None = None):
        self.grasp = grasp
        self.force = force_model(grasp, backend=backend)
        self._low: ForceModel | None = None
        self._probe: ForceModel | None = None
        self._pair: ForceModel | None = None
        self.direction: np.ndarray | None = None

    def _ready(self, model: ForceModel) -> ForceModel:
        model.set_direction(self.direction)
        return model

    @property
    def low(self) -> ForceModel:
        if self._low is None:
            self._low = self.force.like()
            self._low.set_sense(maximize=False)
        return self._ready(self._low)

    @property
    def probe(self) -> ForceModel:
        if self._probe is None:
            self._probe = self.force.like()
        return self._ready(self._probe)

    @property
    def pair(self) -> ForceModel:
        if self._pair is None:
            self._pair = self.force.like(copies=2)
        return self._ready(self._pair)

    def release(self) -> None:
        """Give every model's HiGHS instance back for reuse (the evaluation is over)."""
        for m in self.all():
            m.release()

    def all(self) -> list[ForceModel]:
        return [m for m in (self.force, self._low, self._probe, self._pair) if m is not None]


def _fast(
    grasp: Grasp, dirs: np.ndarray, deadline: Deadline, stop_below: float | None = None
) -> RobustnessResult:
    backend = default_backend()
    try:
        if backend == "compiled":
            return _compiled(grasp, dirs, deadline, stop_below)
        return _fast_on(grasp, dirs, deadline, backend)
    except NeedsFallback:
        # an LP the compiled search could not settle: the whole grasp again, on the Python
        # search and HiGHS, counted
        result = _fast_on(grasp, dirs, deadline, "highs")
        result.stats.lp_fallbacks += 1
        return result


def _compiled(
    grasp: Grasp, dirs: np.ndarray, deadline: Deadline, stop_below: float | None = None
) -> RobustnessResult:
    """The fast path in one call of the compiled core (``quality/cpp/measure.hpp``): the
    direction loop below (:func:`_fast_with`), step for step, on the compiled search.

    With ``stop_below``, the loop stops at the first direction (in the tour's order) whose
    value is strictly below it, before that direction's gap check: the result is pruned
    (:attr:`RobustnessResult.bound` that value; the directions after it in the tour are not
    evaluated).  The grasp's ``z`` is the minimum of the values (the gap check's
    ``covered_to`` does not enter it), so a value below the threshold proves ``z`` below it,
    and a grasp whose ``z`` is below it has such a direction: the loop stops exactly when
    ``z < stop_below``, and otherwise runs as without it, step for step."""
    from cagegrasp.quality import _core
    from cagegrasp.quality.forces import force_lp_matrices, one_copy_lp
    from cagegrasp.quality.kinematics import kinematic_rows
    from cagegrasp.quality.search import compiled_settings

    t_start = time.perf_counter()
    d = grasp.dimension
    mats = force_lp_matrices(grasp)
    a1, row_lo, row_hi = one_copy_lp(grasp, mats)
    q = grasp.known_wrench
    full, kin_lo, kin_hi = kinematic_rows(grasp)
    settings = compiled_settings(deadline)
    settings.update(
        gap_tol=tol.GAP_TOL,
        cut_min_cosine=tol.CUT_MIN_COSINE,
        cap=_CAP_FACTOR * _force_scale(grasp),
        cap_factor=_CAP_FACTOR,
        segment_tries=_SEGMENT_TRIES,
        admitting_tries=_ADMITTING_TRIES,
        at_rest_size=_AT_REST_SIZE,
        pool_tries=_POOL_TRIES,
        pool_size=_POOL_SIZE,
        cut_capacity=CUT_CAPACITY,
    )
    if stop_below is not None:
        settings["stop_below"] = stop_below
    order = direction_tour(dirs)
    t_modes = time.perf_counter()
    try:
        out = _core.measure(
            grasp.num_contacts,
            d,
            a1,
            row_lo,
            row_hi,
            mats["scaling"],
            mats["tangential"],
            q,
            mats["tau_max"],
            mats["tau_min"],
            full,
            kin_lo,
            kin_hi,
            np.ascontiguousarray(dirs[order]),
            settings,
        )
    except _core.DeadlineReached:
        raise deadline.error() from None
    except (_core.SearchGaveUp, _core.MeasureError) as exc:
        raise SolverError(str(exc)) from None
    except _core.NeedsFallback:
        raise NeedsFallback from None
    stats = SolveStats(modes_total=len(contact_states(d)) ** grasp.num_contacts)
    bound = None
    if out["holds"]:
        back = np.empty(len(order), dtype=int)
        back[order] = np.arange(len(order))
        names: dict[bytes, str] = {}
        profile = []
        values, covered, states = out["values"], out["covered"], out["states"]
        reached = len(values)  # the tour's first `reached` directions were evaluated
        if out["stopped"]:
            bound = float(values[reached - 1])
        for i in back.tolist():
            if i >= reached:  # not evaluated (the loop stopped before it)
                profile.append(DirectionResult(direction=dirs[order[i]], value=None))
                continue
            key = states[i].tobytes()
            if key not in names:
                names[key] = _mode_name(tuple(states[i].tolist()), d)
            value = float(values[i])
            profile.append(
                DirectionResult(
                    direction=dirs[order[i]],
                    value=value,
                    blocked=value == math.inf,
                    mode=names[key],
                    covered_to=float(covered[i]) if i < len(covered) else None,
                )
            )
        profile = tuple(profile)
    else:
        profile = not_holding_profile(dirs)
    stats.nodes = out["nodes"]
    stats.nodes_cut = out["nodes_cut"]
    stats.lp_kinematic = out["lp_kinematic"]
    stats.lp_force = out["lp_force"]
    stats.time_lp_s = out["lp_seconds"]
    stats.lp_backend = "compiled"
    t_end = time.perf_counter()
    t_holds = t_modes + out["holds_seconds"]
    stats.set_times(t_start, t_modes, t_holds, t_end)
    return RobustnessResult(
        holds=bool(out["holds"]),
        dimension=d,
        directions=dirs,
        profile=tuple(profile),
        method="fast",
        stats=stats,
        bound=bound,
    )


@functools.lru_cache(maxsize=4096)
def _mode_name(states: tuple[int, ...], dimension: int) -> str:
    """:func:`~cagegrasp.quality.modes.mode_string`, kept for the modes met again."""
    return mode_string(states, dimension)


def _fast_on(grasp: Grasp, dirs: np.ndarray, deadline: Deadline, backend: str) -> RobustnessResult:
    t_start = time.perf_counter()
    search = ModeSearch(grasp, deadline, backend=backend)
    models = _Models(grasp, backend)
    try:
        return _fast_with(grasp, dirs, search, models, t_start)
    finally:  # the HiGHS instances go to the next evaluation, whatever happened
        models.release()
        search.release()


def _fast_with(
    grasp: Grasp, dirs: np.ndarray, search: ModeSearch, models: _Models, t_start: float
) -> RobustnessResult:
    d = grasp.dimension
    stats = SolveStats(modes_total=len(contact_states(d)) ** grasp.num_contacts)
    force = models.force
    t_modes = time.perf_counter()

    force.set_direction(dirs[0])
    force.set_zeta_bounds(0.0, 0.0)
    found = search.find_feasible(force)
    holding_mode = found.states
    holds = holding_mode is not None
    # tangential forces of solutions at zeta = 0 (they balance the known wrench within the
    # joint limits whatever the mode): a mode whose friction rows admit one of them holds
    at_rest = [] if found.forces is None else [found.forces[0]]
    # per holding mode, one of them that it admits (for the segment test of the gap check)
    rest_of: dict[tuple[int, ...], np.ndarray] = {}
    if holds and at_rest:
        rest_of[tuple(holding_mode.tolist())] = at_rest[0]
    t_holds = time.perf_counter()

    profile: list[DirectionResult] = []
    holding_cache: dict[tuple[int, ...], bool] = {}
    mode_names: dict[tuple[int, ...], str] = {}
    pool: list[np.ndarray] = [] if holding_mode is None else [holding_mode]  # modes that hold
    # row bounds of the modes known to hold (for the dominance test of the gap check)
    held = [] if holding_mode is None else [code_bounds(search.codes(holding_mode))]
    if holds:
        cap = _CAP_FACTOR * _force_scale(grasp)
        order = direction_tour(dirs)
        for l_i in dirs[order]:
            models.direction = l_i
            force.set_direction(l_i)
            out, cap = _maximize(search, force, cap, lower=0.0)
            if out.value == -math.inf:
                raise SolverError("no mode feasible for a direction although the grasp holds")
            value = float(out.value)
            # gap check: a winner that holds covers [0, value] by itself.  Holding does not
            # depend on the direction (cached per mode); a mode not yet known is decided by
            # the lower end of its interval, lo_w = 0 exactly when it holds.
            key = tuple(out.states.tolist())
            lo_w = None
            if key not in holding_cache:
                lo, hi = code_bounds(search.codes(out.states))
                if (rest := _admitted(lo, hi, at_rest)) is not None:
                    holding_cache[key] = True  # a force distribution at rest fits it
                    rest_of[key] = rest
                elif any((lo <= h_lo).all() and (hi >= h_hi).all() for h_lo, h_hi in held):
                    # its friction rows are looser than those of a mode that holds: the same
                    # forces at zeta = 0 satisfy it too, so it holds (no LP needed)
                    holding_cache[key] = True
                else:
                    lo_w, rest = _lower_end(search, models.low, out.states, cap, at_rest=True)
                    holding_cache[key] = lo_w <= tol.GAP_TOL
                    if rest is not None:
                        at_rest.append(rest)
                        del at_rest[:-_AT_REST_SIZE]
                        rest_of[key] = rest
                if holding_cache[key]:
                    held.append((lo, hi))
            if holding_cache[key]:
                covered = value
                search.prefer(out.states)
                states_bytes = out.states.tobytes()  # (pool entries: int arrays of shape (M,))
                if not any(p.tobytes() == states_bytes for p in pool):
                    pool.insert(0, out.states)
                    del pool[_POOL_SIZE:]
            elif out.forces is not None and _segment_covers(search, out, pool, rest_of):
                covered = value  # a holding mode meets the winner on a segment of solutions
            else:
                if lo_w is None:
                    lo_w, _ = _lower_end(search, models.low, out.states, cap)
                covered, cap = _sweep(search, models, lo_w, value, cap, pool, at_rest)
            profile.append(
                DirectionResult(
                    direction=l_i,
                    value=value,
                    blocked=value == math.inf,
                    mode=mode_names.get(key) or mode_names.setdefault(key, mode_string(key, d)),
                    covered_to=covered,
                )
            )
        back = np.empty(len(order), dtype=int)
        back[order] = np.arange(len(order))
        profile = [profile[k] for k in back]
    else:
        profile = not_holding_profile(dirs)
    stats.nodes = search.nodes
    stats.nodes_cut = search.cut_hits
    stats.lp_kinematic = search.kinematic_lp_count
    stats.lp_force = sum(m.lp_count for m in models.all())
    stats.time_lp_s = sum(m.clock.seconds for m in models.all()) + search.kinematic_lp_seconds
    stats.lp_fallbacks = sum(m.fallbacks for m in models.all()) + search.kinematic_fallbacks
    stats.lp_backend = force.backend
    stats.set_times(t_start, t_modes, t_holds, time.perf_counter())
    return RobustnessResult(
        holds=holds,
        dimension=d,
        directions=dirs,
        profile=tuple(profile),
        method="fast",
        stats=stats,
    )


def direction_tour(dirs: np.ndarray) -> np.ndarray:
    """An order of the directions (indices, shape (K,)) in which each is a nearest neighbour
    of the one before among those left (greedy, from the first): each direction's LPs then
    start from a neighbour's basis and its winning mode, which are most often right again.
    The profile is reported in the given order; the answers do not depend on it.  The last
    few tours are kept (a plan evaluates every candidate over the same directions)."""
    key = (dirs.shape, dirs.tobytes())
    hit = _TOURS.get(key)
    if hit is None:
        hit = _TOURS[key] = _tour(dirs)
        hit.flags.writeable = False
        while len(_TOURS) > _TOURS_KEPT:
            del _TOURS[next(iter(_TOURS))]
    return hit


_TOURS: dict = {}
_TOURS_KEPT = 8


def _tour(dirs: np.ndarray) -> np.ndarray:
    """:func:`direction_tour`, computed."""
    k = len(dirs)
    left = np.ones(k, dtype=bool)
    order = np.empty(k, dtype=int)
    cur = 0
    for i in range(k):
        order[i] = cur
        left[cur] = False
        if i + 1 < k:
            d = dirs @ dirs[cur]
            d[~left] = -np.inf
            cur = int(np.argmax(d))
    return order


#: zeta <= cap keeps every LP of the search bounded; cap = factor x the grasp's force scale.
#: A mode reaching the cap is re-solved without it (unbounded: blocked).  Should a finite
#: optimum exceed the cap, the search is repeated with a larger cap, so the cap never changes
#: an answer.
_CAP_FACTOR = 1e6


def _maximize(search: ModeSearch, force: ForceModel, cap: float, lower: float):
    while True:
        force.set_zeta_bounds(lower, cap)
        out = search.maximize(force, cap)
        if out.value == math.inf or out.value < cap:
            return out, cap
        cap *= _CAP_FACTOR


def _lower_end(search, low_model, states, cap, at_rest: bool = False):
    """Smallest admissible ``zeta`` of one mode in the current direction (its interval's
    lower end; 0 exactly when the mode holds); ``low_model`` minimises ``zeta``.

    Returns ``(lower end, forces)``: with ``at_rest``, the tangential forces of the solution
    (shape (M (d-1),)) when it is at ``zeta = 0`` to the LP's tolerance, else ``None``."""
    low_model.set_zeta_bounds(0.0, cap)
    low_model.set_codes(search.codes(states))
    low = low_model.solve(want_x=at_rest)
    if low.status != LPStatus.OPTIMAL:
        raise SolverError("lower end of the winning mode's interval not found")
    rest = None
    if at_rest and low.value <= tol.LP_FEASIBILITY_TOL:
        rest = low_model.tangential_forces(low.x)[0]
    return (low.value if low.value > 0 else 0.0), rest


def _admitted(lo: np.ndarray, hi: np.ndarray, at_rest: list[np.ndarray]) -> np.ndarray | None:
    """One of the force distributions ``at_rest`` that a mode's tangential bounds ``lo``,
    ``hi`` (shape (M (d-1),)) admit to the LP's feasibility tolerance, or ``None``: that
    solution at ``zeta = 0`` is then one of the mode's, and the mode holds."""
    for t in at_rest:
        slack = tol.LP_FEASIBILITY_TOL * max(1.0, float(np.abs(t).max(initial=0.0)))
        if bool(((t >= lo - slack) & (t <= hi + slack)).all()):
            return t
    return None


def _segment_covers(search, out, pool, rest_of) -> bool:
    """A sufficient test, without an LP, that a holding mode's interval meets the winner's.

    The winner's optimum (``zeta = z``, tangential forces ``t1``) and a holding mode's
    solution at rest (``zeta = 0``, ``t0``) both satisfy the rows that do not depend on the
    mode (equilibrium in this direction, joint limits, ``k >= 0``), and so does every point
    between them: ``zeta = lam z`` with forces ``t0 + lam (t1 - t0)``.  The values of ``lam``
    whose forces a mode's friction rows admit form an interval; where the holding mode's
    interval reaches the winner's, the holding mode admits some ``lam z`` that the winner
    admits too, so the two intervals of ``zeta`` join and cover ``[0, z]``.  The holding
    modes of the pool are tried in order; the one that works moves to the front.
    """
    if not math.isfinite(out.value):
        return False
    t1 = out.forces[0]
    w_lo, w_hi = (b.tolist() for b in code_bounds(search.codes(out.states)))
    t1_list = t1.tolist()
    tried = 0
    for i, mode in enumerate(pool[:_POOL_TRIES]):
        t0 = rest_of.get(tuple(mode.tolist()))
        if t0 is None:
            continue
        slack = tol.LP_FEASIBILITY_TOL * max(
            1.0, float(np.abs(t0).max(initial=0.0)), float(np.abs(t1).max(initial=0.0))
        )
        t0_list = t0.tolist()
        w_from, w_to = _segment_part(t0_list, t1_list, w_lo, w_hi, slack)
        if w_from <= w_to:
            h_lo, h_hi = (b.tolist() for b in code_bounds(search.codes(mode)))
            h_from, h_to = _segment_part(t0_list, t1_list, h_lo, h_hi, slack)
            if max(h_from, w_from) <= min(h_to, w_to):
                pool.insert(0, pool.pop(i))
                return True
        tried += 1
        if tried == _SEGMENT_TRIES:
            break
    return False


def _segment_part(t0: list, t1: list, lo: list, hi: list, slack: float) -> tuple[float, float]:
    """``(from, to)``: the ``lam`` in ``[0, 1]`` with ``t0 + lam (t1 - t0)`` inside the bounds
    ``lo``, ``hi`` (lists of floats, one per tangential row) up to ``slack``; ``from > to``
    when there is none.  Plain Python: a few rows, called once or twice per direction."""
    start, stop = 0.0, 1.0
    for a, b, low, high in zip(t0, t1, lo, hi, strict=True):
        d = b - a
        below, above = low - slack - a, high + slack - a  # bounds on lam d
        if d > 0:
            start, stop = max(start, below / d), min(stop, above / d)
        elif d < 0:
            start, stop = max(start, above / d), min(stop, below / d)
        elif below > 0 or above < 0:
            return 1.0, 0.0
        if start > stop:
            break
    return start, stop


def _sweep(search, models, lo_w, value, cap, pool, at_rest):
    """How far from 0 the modes' intervals reach without a gap.

    The winner covers ``[lo_w, value]``.  First two sufficient tests: modes known to hold
    (their intervals start at 0) whose maximum reaches ``lo_w``; then a search among the
    modes that admit the newest force distribution at rest (``at_rest``: all of them hold,
    and they form one node of the search tree) for one whose maximum reaches ``lo_w``.
    Otherwise, from ``c = 0``, the two-copy LP finds the largest ``zeta`` of a mode that also
    admits ``c``, until the reach joins ``lo_w`` (no gap) or stalls (a gap just above ``c``);
    the holding mode it finds at ``c = 0`` joins the pool, and its forces at rest
    ``at_rest``.  On the benchmark's hardest pad grasps the search among modes at rest
    replaces two-copy searches of hundreds of nodes with tens of nodes.
    """
    joined = lo_w - tol.GAP_TOL * max(1.0, abs(lo_w))
    probe = models.probe if pool else None
    for i, mode in enumerate(pool[:_POOL_TRIES]):
        if search.mode_cut_bound(probe, mode) < joined:
            continue  # the cuts of earlier LPs keep it below lo_w
        probe.set_zeta_bounds(0.0, cap)
        probe.set_codes(search.codes(mode))
        res = probe.solve(keep_cut=True)
        if res.status == LPStatus.UNBOUNDED or (
            res.status == LPStatus.OPTIMAL and res.value >= joined
        ):
            pool.insert(0, pool.pop(i))  # move to front: neighbouring directions reuse it
            return value, cap
    for t0 in at_rest[::-1][:_ADMITTING_TRIES]:  # the newest first
        probe = models.probe  # (ready for this direction)
        probe.set_zeta_bounds(0.0, cap)
        out = search.reach_admitting(probe, cap, joined, t0)
        if out.states is not None:  # a mode that holds (it admits t0) reaches lo_w
            pool.insert(0, out.states)
            del pool[_POOL_SIZE:]
            return value, cap
    pair = models.pair
    c = 0.0
    while True:
        pair.set_zeta_bounds(c, c, copy=0)
        pair.set_zeta_bounds(0.0, cap)
        out = search.maximize(pair, cap, target=lo_w)
        reach = out.value
        if c == 0.0 and out.states is not None:  # a mode that holds: worth trying again
            pool.insert(0, out.states)
            del pool[_POOL_SIZE:]
            if out.forces is not None:  # and its forces at rest (the first copy's)
                at_rest.append(out.forces[0])
                del at_rest[:-_AT_REST_SIZE]
        if reach >= joined:
            return value, cap
        if reach <= c + tol.GAP_TOL * max(1.0, abs(c)):
            return c, cap
        c = reach


#: Holding modes (with a solution at rest) the segment test of the gap check tries: it
#: succeeds with the first or second or not at all, most often.
_SEGMENT_TRIES = 2

#: Force distributions at rest whose modes the gap check searches before the two-copy search
#: (the newest; on random 3D grasps a second try fails far more often than it succeeds).
_ADMITTING_TRIES = 1

#: Force distributions at rest kept for the holding test of new winning modes.
_AT_REST_SIZE = 16

#: Holding modes tried in the gap check before the two-copy search, and kept at most.
_POOL_TRIES = 8
_POOL_SIZE = 16
