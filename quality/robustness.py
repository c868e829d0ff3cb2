"""The robustness measure of a grasp (paper eqs. 12-13): the fast path and the entry point.

``z_i = max over feasible modes (B, S) of the force LP`` (see :mod:`cagegrasp.quality.forces`)
and ``z = min_i z_i``.  The fast path gives the same answers as the literal enumeration
(:mod:`cagegrasp.quality.reference`) with far fewer LPs:

1. the modes are never listed: a branch and bound over partial modes
   (:mod:`cagegrasp.quality.search`) finds the best one.  A partial mode's LP (open
   contacts' friction free) is the force-largest element of its subtree, so it bounds every
   mode below it (dominance); an infeasible partial mode prunes its subtree;
2. kinematic feasibility does not depend on the direction: it is decided once per partial
   mode and cached for the grasp;
3. whether the grasp holds (``zeta = 0`` feasible for some mode) is decided once;
4. a direction whose best mode holds is covered from 0 (the mode's interval of admissible
   ``zeta`` contains 0).  Otherwise the gap check asks, in this order, for
   a. the segment test, without an LP: the winner's optimum (``zeta = z``, tangential
      forces ``t1``) and a holding mode's solution at rest (``zeta = 0``, ``t0``) satisfy
      the rows that do not depend on the mode, and so does every point between them; where
      the holding mode's interval of ``lam`` (forces ``t0 + lam (t1 - t0)`` inside its
      friction rows) meets the winner's, the two intervals of ``zeta`` join and cover
      ``[0, z]`` (:data:`_SEGMENT_TRIES` holding modes tried);
   b. modes known to hold whose maximum reaches the winner's lower end ``lo_w``
      (:data:`_POOL_TRIES` of them, the cuts of earlier LPs skipping those they keep below);
   c. a search among the modes that admit the newest force distribution at rest (all of
      them hold, and they form one node of the search tree) for one reaching ``lo_w``;
   d. the sweep: from ``c = 0``, a two-copy LP finds the largest ``zeta`` of a mode that
      also admits ``c``, until the reach joins ``lo_w`` (no gap) or stalls (a gap just
      above ``c``);
5. one persistent LP model per grasp and kind is re-solved with changed bounds and
   coefficients (warm start), each search node from its parent's basis.

:func:`robustness` runs all of it in one call of the compiled core (:func:`_compiled`,
``quality/cpp/measure.cpp``); the Python twin of this loop and of the search, against which
the core was built step for step, went with issue 23: the literal enumeration is the
reference the tests hold it to.  An LP the compiled simplex cannot settle is solved by
HiGHS, LP by LP (:class:`~cagegrasp.quality.lp.HighsFallback`), and counted in
``stats.lp_fallbacks``.
"""

from __future__ import annotations

import functools
import numbers
import time
from collections.abc import Sequence

import numpy as np

from cagegrasp.errors import InputError, SolverError
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.cuts import CUT_CAPACITY
from cagegrasp.quality.directions import parse_directions
from cagegrasp.quality.grasp import Grasp
from cagegrasp.quality.limits import DEFAULT_TIME_LIMIT_S, Deadline
from cagegrasp.quality.lp import BACKENDS, HighsFallback, default_backend
from cagegrasp.quality.mechanics import shared_disturbance_scaling
from cagegrasp.quality.modes import contact_states, mode_string
from cagegrasp.quality.results import (
    RobustnessResult,
    new_result,
    new_stats,
    not_holding_profile,
    toured_direction_results,
)

__all__ = ["METHODS", "robustness", "robustness_batch"]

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
        z_i`` is below the threshold; a grasp that does not hold is decided as always.
        ``enumerate`` evaluates every direction (its results are never pruned, which is as
        correct).  ``None`` (default): every direction.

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
    stop_below = _check_stop_below(stop_below)
    dirs = parse_directions(directions, grasp.dimension)
    deadline = Deadline(time_limit_s)
    if method == "fast":
        return _fast(grasp, dirs, deadline, stop_below)
    if method == "enumerate":
        from cagegrasp.quality.reference import robustness_enumerate

        return robustness_enumerate(grasp, dirs, deadline)
    raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


def robustness_batch(
    grasps: Sequence[Grasp],
    directions="paper",
    method: str = "fast",
    time_limit_s: float | None = DEFAULT_TIME_LIMIT_S,
    stop_below=None,
    threads: int = 1,
    errors: str = "raise",
) -> list:
    """:func:`robustness` of many grasps in one call of the compiled core.

    The grasps' LPs are built in Python, then the compiled measure runs them all without the
    GIL, shared by ``threads`` workers (each grasp on one worker from start to end, so every
    result is the one :func:`robustness` gives, whatever ``threads``; only the timings
    differ), and the results come back in the order of ``grasps``.

    Parameters
    ----------
    grasps : sequence of Grasp, length G
    directions : str, array_like of shape (K, nw), or sequence of those of length G
        One specification for every grasp (as in :func:`robustness`; parsed once per
        dimension), or a list or tuple of G of them (each a string or a 2-D array), one per
        grasp.
    method : {"fast", "enumerate"}
        ``"enumerate"`` evaluates the grasps one after the other with the literal reference.
    time_limit_s : float or None
        Each grasp's own wall-clock budget, s, counted from the start of its run in the
        compiled core (a grasp waiting for a worker spends none, and the Python that builds
        its LPs, which :func:`robustness` counts, is not counted; an LP solved by the HiGHS
        fallback waits for the GIL, which the other workers' fallbacks may hold);
        ``None``: no limit.
    stop_below : None, float, or sequence (or 1-D array) of G of those
        :func:`robustness`'s ``stop_below``, for every grasp or one per grasp.
    threads : int
        Workers (``>= 1``; at most one per grasp are started; ``"enumerate"`` runs in this
        thread).  A Ctrl-C (any signal whose Python handler raises) stops the batch within
        about 50 ms plus the time its searches take to reach their next node, and is raised.
    errors : {"raise", "return"}
        A grasp whose measure fails (:class:`~cagegrasp.errors.SolverError`: the time limit,
        the node limit, an LP nothing settled): ``"raise"`` raises the first such error, in
        the order of ``grasps``; ``"return"`` puts the error in that grasp's place in the
        list.

    Returns
    -------
    list of RobustnessResult (or SolverError with ``errors="return"``), length G

    Raises
    ------
    InputError
        Bad arguments.
    SolverError
        With ``errors="raise"``, the first grasp's failure (its message names the grasp's
        index).
    """
    from cagegrasp.quality import _core
    from cagegrasp.quality.search import compiled_settings

    grasps = list(grasps)
    for i, g in enumerate(grasps):
        if not isinstance(g, Grasp):
            raise InputError(f"robustness_batch: grasps[{i}] must be a cagegrasp.quality.Grasp")
    n = len(grasps)
    if isinstance(threads, bool) or not isinstance(threads, numbers.Integral) or threads < 1:
        raise InputError(f"threads: an integer >= 1, got {threads!r}")
    if errors not in ("raise", "return"):
        raise InputError(f"errors must be 'raise' or 'return', got {errors!r}")
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if n == 0:
        return []
    per_dirs = _per_grasp(directions, n, "directions", _is_direction_spec)
    if isinstance(stop_below, np.ndarray) and stop_below.ndim == 1:
        stop_below = stop_below.tolist()
    per_stop = _per_grasp(stop_below, n, "stop_below", lambda v: not isinstance(v, list | tuple))
    Deadline(time_limit_s)  # checks the value
    parsed: dict = {}
    dirs_of = []
    for g, spec in zip(grasps, per_dirs, strict=True):
        key = (id(spec), g.dimension)
        if key not in parsed:
            parsed[key] = parse_directions(spec, g.dimension)
        dirs_of.append(parsed[key].copy())  # each result its own array, as robustness gives
    stops = [_check_stop_below(v) for v in per_stop]
    if method == "enumerate":
        out: list = []
        for i, (g, dirs) in enumerate(zip(grasps, dirs_of, strict=True)):
            try:
                out.append(robustness(g, dirs, "enumerate", time_limit_s))
            except SolverError as exc:
                if errors == "raise":
                    raise SolverError(f"grasps[{i}]: {exc}") from None
                out.append(exc)
        return out
    backend = default_backend()
    t_start = time.perf_counter()
    built = [_problem(g, dirs, stop) for g, dirs, stop in zip(grasps, dirs_of, stops, strict=True)]
    settings = compiled_settings(Deadline(None))
    settings.update(_MEASURE_SETTINGS)
    settings["iteration_limit"] = BACKENDS[backend].simplex_iteration_limit
    workers = min(int(threads), n)
    fallbacks = [HighsFallback() for _ in range(workers)]
    t_built = time.perf_counter()
    try:
        outs = _core.measure_batch(
            [problem for problem, _ in built],
            settings,
            0.0 if time_limit_s is None else float(time_limit_s),
            workers,
            fallbacks,
        )
    finally:
        for fb in fallbacks:
            fb.release()
    # each grasp's share of the set-up, then its own run: the timings of one evaluation
    t_each = (t_built - t_start) / n
    results: list = []
    for i, (g, dirs, (_, back), out) in enumerate(zip(grasps, dirs_of, built, outs, strict=True)):
        kind = out.get("error")
        if kind is not None:
            if kind == "deadline":
                message = Deadline(time_limit_s).error().args[0]
            else:
                message = str(out["message"])
            err = SolverError(message)
            if errors == "raise":
                raise SolverError(f"grasps[{i}]: {message}")
            results.append(err)
            continue
        t0 = time.perf_counter()
        res = _result(g, dirs, back, out, backend, 0.0, t_each)
        # the result's own Python time, and the run in the core in place of the wall clock
        took = time.perf_counter() - t0
        res.stats.set_times(
            0.0, t_each, t_each + out["holds_seconds"], t_each + out["seconds"] + took
        )
        results.append(res)
    return results


def _is_direction_spec(v) -> bool:
    """A per-grasp item of ``robustness_batch``'s ``directions``: a string or a 2-D array."""
    if isinstance(v, str):
        return True
    try:
        return np.ndim(v) == 2
    except ValueError:  # ragged: not an array (parse_directions says what is wrong with it)
        return False


def _per_grasp(value, n: int, name: str, is_item) -> list:
    """``value`` for each of ``n`` grasps: a list or tuple of ``n`` items each passing
    ``is_item`` is taken as one per grasp; anything else is repeated."""
    if isinstance(value, list | tuple) and value and all(is_item(v) for v in value):
        if len(value) != n:
            raise InputError(f"{name}: {len(value)} given, one per grasp needs {n}")
        return list(value)
    return [value] * n


def _check_stop_below(stop_below) -> float | None:
    """:func:`robustness`'s check of ``stop_below``."""
    if stop_below is None:
        return None
    ok = isinstance(stop_below, numbers.Real) and not isinstance(stop_below, bool)
    if not ok or not stop_below >= 0:  # (NaN fails the comparison)
        raise InputError(f"stop_below: a number >= 0 N (inf allowed) or None, got {stop_below!r}")
    return float(stop_below)


def _fast(
    grasp: Grasp, dirs: np.ndarray, deadline: Deadline, stop_below: float | None = None
) -> RobustnessResult:
    return _compiled(grasp, dirs, deadline, default_backend(), stop_below)


def _compiled(
    grasp: Grasp,
    dirs: np.ndarray,
    deadline: Deadline,
    backend: str = "compiled",
    stop_below: float | None = None,
) -> RobustnessResult:
    """The fast path in one call of the compiled core (``quality/cpp/measure.hpp``): the
    direction loop of the module docstring, on the compiled search.

    Every LP is solved by the compiled dense simplex up to the iteration limit of
    ``backend`` (:data:`~cagegrasp.quality.lp.BACKENDS`: 0 for ``"highs"``); one it does not
    settle is solved by HiGHS (:class:`~cagegrasp.quality.lp.HighsFallback`), whose answer the
    core takes as the simplex's, counted in ``stats.lp_fallbacks``.

    With ``stop_below``, the loop stops at the first direction (in the tour's order) whose
    value is strictly below it, before that direction's gap check: the result is pruned
    (:attr:`RobustnessResult.bound` that value; the directions after it in the tour are not
    evaluated).  The grasp's ``z`` is the minimum of the values (the gap check's
    ``covered_to`` does not enter it), so a value below the threshold proves ``z`` below it,
    and a grasp whose ``z`` is below it has such a direction: the loop stops exactly when
    ``z < stop_below``, and otherwise runs as without it, step for step.

    Raises
    ------
    SolverError
        The time limit, the search's node limit, a failure of the measure, or an LP neither
        the simplex nor HiGHS settled (one line each, saying which).
    """
    from cagegrasp.quality import _core
    from cagegrasp.quality.search import compiled_settings

    t_start = time.perf_counter()
    problem, back = _problem(grasp, dirs, stop_below)
    settings = compiled_settings(deadline)
    settings.update(_MEASURE_SETTINGS)
    settings["iteration_limit"] = BACKENDS[backend].simplex_iteration_limit
    if stop_below is not None:
        settings["stop_below"] = stop_below
    t_modes = time.perf_counter()
    fallback = HighsFallback()
    try:
        out = _core.measure_grasp(*problem[:11], settings, fallback)
    except _core.DeadlineReached:
        raise deadline.error() from None
    except (_core.SearchGaveUp, _core.MeasureError, _core.NeedsFallback) as exc:
        raise SolverError(str(exc)) from None
    finally:
        fallback.release()
    return _result(grasp, dirs, back, out, backend, t_start, t_modes)


def _problem(grasp: Grasp, dirs: np.ndarray, stop_below: float | None) -> tuple[tuple, list]:
    """The compiled measure's inputs for one grasp: ``_core.measure_grasp``'s first 11
    arguments (the grasp's stacked arrays, friction and cone edges, its disturbance scaling
    and the directions in the order of the tour) and ``stop_below`` (the tuple
    ``_core.measure_batch`` takes), and the position of each direction in the tour (the order
    in which they are visited; see :func:`_tour_of`).

    The LP's matrices (forces.force_lp_matrices, forces.one_copy_lp,
    kinematics.kinematic_rows; ``_core.grasp_lp`` gives them to Python) are built by the core
    from these arrays, and the cap on ``zeta`` is ``_CAP_FACTOR`` times the grasp's force
    scale there (the settings' ``cap_factor``): no array goes through numpy and back."""
    _, back, toured = _tour_of(dirs)
    problem = (
        grasp.p,
        grasp.n,
        grasp.t,
        grasp.friction,
        grasp.cone_edges,
        grasp.jacobian,
        grasp.tau_max,
        grasp.tau_min,
        grasp.known_wrench,
        shared_disturbance_scaling(grasp.mass, grasp.inertia, grasp.dimension),
        toured,
        stop_below,
    )
    return problem, back


def _result(
    grasp: Grasp,
    dirs: np.ndarray,
    back: list,
    out: dict,
    backend: str,
    t_start: float,
    t_modes: float,
) -> RobustnessResult:
    """The :class:`RobustnessResult` of the compiled measure's output ``out`` (a dict of
    ``_core.measure_grasp``), the profile back in the order of ``dirs`` (``back``: the position of
    each in the tour)."""
    d = grasp.dimension
    num_contacts = grasp.num_contacts
    bound = None
    holds = bool(out["holds"])
    if holds:
        values = out["values"]
        covered = out["covered"]
        # per tour position: the first `reached` were evaluated (all but when pruned); the
        # last of a pruned loop has no gap check
        reached = len(values)
        if out["stopped"]:
            bound = float(values[reached - 1])
        modes: list = list(_mode_names(out["states"], num_contacts, d))
        missing = len(back) - reached
        if missing:
            values += [None] * missing
            modes += [None] * missing
        if len(covered) < len(back):
            covered += [None] * (len(back) - len(covered))
        profile = toured_direction_results(dirs, back, values, modes, covered)
    else:
        profile = not_holding_profile(dirs)
    t_end = time.perf_counter()
    t_holds = t_modes + out["holds_seconds"]
    stats = new_stats(
        modes_total=len(contact_states(d)) ** num_contacts,
        nodes=out["nodes"],
        nodes_cut=out["nodes_cut"],
        lp_kinematic=out["lp_kinematic"],
        lp_force=out["lp_force"],
        time_lp_s=out["lp_seconds"],
        lp_backend=backend,
        lp_fallbacks=out["lp_fallbacks"],
    )
    stats.set_times(t_start, t_modes, t_holds, t_end)
    return new_result(holds, d, dirs, profile, "fast", stats, None, bound)


def _measure_settings() -> dict:
    """The compiled measure's settings that do not depend on the grasp (this module's and
    :mod:`~cagegrasp.quality.tolerances`' constants)."""
    return {
        "gap_tol": tol.GAP_TOL,
        "cut_min_cosine": tol.CUT_MIN_COSINE,
        "cap_factor": _CAP_FACTOR,
        "segment_tries": _SEGMENT_TRIES,
        "admitting_tries": _ADMITTING_TRIES,
        "at_rest_size": _AT_REST_SIZE,
        "pool_tries": _POOL_TRIES,
        "pool_size": _POOL_SIZE,
        "cut_capacity": CUT_CAPACITY,
    }


@functools.lru_cache(maxsize=4096)
def _mode_name(states: tuple[int, ...], dimension: int) -> str:
    """:func:`~cagegrasp.quality.modes.mode_string`, kept for the modes met again."""
    return mode_string(states, dimension)


@functools.lru_cache(maxsize=256)
def _mode_names(raw: bytes, contacts: int, dimension: int) -> tuple[str, ...]:
    """The modes (:func:`_mode_name`) of the rows of the measure's ``states`` (the winning
    state of each contact per direction, shape (K, contacts), int64), given by their bytes:
    one look-up for a grasp evaluated again, or one of a file's repeated specs."""
    rows = np.frombuffer(raw, dtype=np.int64).reshape(-1, contacts)
    return tuple(_mode_name(tuple(row), dimension) for row in rows.tolist())


def direction_tour(dirs: np.ndarray) -> np.ndarray:
    """An order of the directions (indices, shape (K,)) in which each is a nearest neighbour
    of the one before among those left (greedy, from the first): each direction's LPs then
    start from a neighbour's basis and its winning mode, which are most often right again.
    The profile is reported in the given order; the answers do not depend on it.  The last
    few tours are kept (a plan evaluates every candidate over the same directions)."""
    return _tour_of(dirs)[0]


def _tour_of(dirs: np.ndarray) -> tuple[np.ndarray, list[int], np.ndarray]:
    """:func:`direction_tour`, the position of each direction in it (the inverse
    permutation, a list of K ints) and the directions in its order (C-contiguous, shape (K,
    nw)): what a grasp's evaluation takes of the tour, kept with it (the arrays read-only)."""
    key = (dirs.shape, dirs.tobytes())
    hit = _TOURS.get(key)
    if hit is None:
        order = _tour(dirs)
        toured = np.ascontiguousarray(dirs[order])
        order.flags.writeable = False
        toured.flags.writeable = False
        hit = _TOURS[key] = (order, _inverse_tour(order).tolist(), toured)
        while len(_TOURS) > _TOURS_KEPT:
            del _TOURS[next(iter(_TOURS))]
    return hit


_TOURS: dict = {}


def _inverse_tour(order: np.ndarray) -> np.ndarray:
    """The inverse permutation of a tour (:func:`direction_tour`), shape (K,): position of
    each direction in the tour."""
    back = np.empty(len(order), dtype=np.intp)
    back[order] = np.arange(len(order))
    return back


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

_MEASURE_SETTINGS = _measure_settings()
