"""Result dataclasses of the robustness measure and their JSON form.

Units: a robustness value ``z_i`` is the magnitude ``zeta`` of the scaled disturbance
``zeta (R^(1/2))^-1 l_i``: N along force axes; the torque part of the disturbance is
``zeta (J0 / M0)^(1/2) l_i`` in N m.  ``inf`` means the fingers block that direction outright.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.directions import direction_label
from cagegrasp.quality.tolerances import GAP_TOL

__all__ = ["DirectionResult", "RobustnessResult", "SolveStats"]


@dataclass(frozen=True)
class DirectionResult:
    """The measure for one disturbance direction.

    Attributes
    ----------
    direction : ndarray, shape (nw,)
        ``l_i`` (unit).
    value : float or None
        ``z_i`` (N); ``inf`` when blocked; ``None`` when the grasp does not hold.
    blocked : bool
        The LP is unbounded: the fingers block this direction geometrically.
    mode : str or None
        A displacement mode attaining ``z_i`` (see :func:`cagegrasp.quality.mode_string`).
    covered_to : float or None
        Largest ``c`` such that every disturbance magnitude in ``[0, c]`` is resisted by some
        feasible mode (the gap check); equal to ``value`` unless there is a gap.
    """

    direction: np.ndarray
    value: float | None
    blocked: bool = False
    mode: str | None = None
    covered_to: float | None = None

    @property
    def label(self) -> str:
        """Readable direction name, e.g. ``+x`` or ``(+-+)/sqrt3``."""
        return direction_label(self.direction)

    @property
    def gap(self) -> bool:
        """Whether the modes' intervals leave a gap below ``value``."""
        return _gap(self.value, self.covered_to)

    def to_dict(self) -> dict:
        """JSON form; ``value`` and ``covered_to`` are ``null`` when blocked or not holding."""
        return {
            "direction": [float(x) for x in self.direction],
            "label": self.label,
            "value": _finite_or_none(self.value),
            "blocked": bool(self.blocked),
            "mode": self.mode,
            "covered_to": _finite_or_none(self.covered_to),
            "gap": bool(self.gap),
        }


@dataclass
class SolveStats:
    """Counts and timings of one evaluation (timings in seconds, wall clock).

    ``modes_total`` is ``S^M``; ``modes_feasible`` and ``modes_holding`` are counted by the
    ``enumerate`` path only (the fast path never lists modes), ``nodes`` (partial modes whose LP
    was solved) and ``nodes_cut`` (nodes that the cuts of earlier LPs bounded below their
    parent's bound before their own LP, :mod:`cagegrasp.quality.cuts`) by the fast path
    only.  ``time_modes_s`` is model set-up (fast) or the feasibility of every mode
    (enumerate).  ``time_lp_s`` is the time inside the LP solver (fast path; the rest of
    ``time_total_s`` is Python around it; a fallback's time is inside).  ``lp_backend``
    names the fast path's LP backend (:data:`cagegrasp.quality.lp.BACKENDS`) and
    ``lp_fallbacks`` counts the LPs (force and kinematic, of ``lp_force + lp_kinematic``) that
    the compiled simplex could not settle, which HiGHS solved instead
    (:class:`~cagegrasp.quality.lp.HighsFallback`): all of them on ``highs``, 0 for
    ``enumerate``.
    """

    modes_total: int = 0
    modes_feasible: int | None = None
    modes_holding: int | None = None
    nodes: int | None = None
    nodes_cut: int | None = None
    lp_kinematic: int = 0
    lp_force: int = 0
    time_modes_s: float = 0.0
    time_holds_s: float = 0.0
    time_directions_s: float = 0.0
    time_total_s: float = 0.0
    time_lp_s: float | None = None
    lp_backend: str | None = None
    lp_fallbacks: int = 0

    def set_times(self, start: float, modes: float, holds: float, end: float) -> None:
        """Fill the timings from ``time.perf_counter()`` marks."""
        self.time_modes_s = modes - start
        self.time_holds_s = holds - modes
        self.time_directions_s = end - holds
        self.time_total_s = end - start

    def to_dict(self) -> dict:
        """JSON form: ``counts`` and ``timings``."""
        return {
            "counts": {
                "modes_total": self.modes_total,
                "modes_feasible": self.modes_feasible,
                "modes_holding": self.modes_holding,
                "search_nodes": self.nodes,
                "search_nodes_cut": self.nodes_cut,
                "lp_kinematic": self.lp_kinematic,
                "lp_force": self.lp_force,
                "lp_fallbacks": self.lp_fallbacks,
            },
            "lp_backend": self.lp_backend,
            "timings": {
                "modes_s": self.time_modes_s,
                "holds_s": self.time_holds_s,
                "directions_s": self.time_directions_s,
                "total_s": self.time_total_s,
                "lp_s": self.time_lp_s,
            },
        }


@dataclass(frozen=True)
class RobustnessResult:
    """The robustness profile of one grasp.

    Attributes
    ----------
    holds : bool
        Some feasible mode balances the known wrench with no disturbance.  When ``False`` the
        per-direction values are ``None``: the object is not held, whatever eq. 13 says.
    dimension : int
        2 or 3.
    directions : ndarray, shape (K, nw)
    profile : tuple of DirectionResult, length K
    method : str
        ``"fast"`` or ``"enumerate"``.
    stats : SolveStats
    raw_values : ndarray, shape (K,), or None
        Eq. 13 alone per direction, without the holding test (``nan`` where no mode is
        feasible).  Only the ``enumerate`` path computes it; it shows why the holding test is
        needed (a disturbance against gravity can itself complete the balance).
    bound : float or None
        ``None``: every direction was evaluated.  A number: the evaluation was asked to stop
        below a threshold (``robustness(..., stop_below=...)``) and did, at a direction whose
        ``z_i`` is this number (strictly below the threshold): the grasp holds, and its true
        ``z = min_i z_i <= bound``.  Such a result is :attr:`pruned`: the directions the
        evaluation did not reach have ``value=None`` and ``mode=None`` in :attr:`profile`
        (:attr:`evaluated` is ``False`` for them), the one it stopped at has its ``value``
        and ``mode`` but ``covered_to=None`` (its gap check did not run), and
        :attr:`values`, :attr:`min`, :attr:`sum_finite` and :attr:`weakest` are ``None``.
    """

    holds: bool
    dimension: int
    directions: np.ndarray
    profile: tuple[DirectionResult, ...]
    method: str
    stats: SolveStats = field(default_factory=SolveStats)
    raw_values: np.ndarray | None = None
    bound: float | None = None

    @property
    def pruned(self) -> bool:
        """Whether the evaluation stopped below its threshold (see :attr:`bound`)."""
        return self.bound is not None

    @property
    def status(self) -> str:
        """``"holds"``, ``"does_not_hold"``, or ``"pruned"`` (it holds, and its ``z`` is at
        most :attr:`bound`, below the threshold it was evaluated against)."""
        if self.bound is not None:
            return "pruned"
        return "holds" if self.holds else "does_not_hold"

    @property
    def evaluated(self) -> np.ndarray:
        """Per direction, shape (K,), bool: whether its ``z_i`` was computed (every direction
        unless :attr:`pruned`; none of a grasp that does not hold)."""
        if not self.holds:
            return np.zeros(len(self.profile), dtype=bool)
        if self.bound is None:
            return np.ones(len(self.profile), dtype=bool)
        return np.array([d.value is not None for d in self.profile], dtype=bool)

    def __reduce__(self):
        """Pickle the profile as columns (one direction array, not one per entry): results
        travel back from ``plan --jobs`` workers, and 76 small arrays per grasp made the
        pickle five times larger and as slow to load as a grasp's evaluation."""
        dirs = np.asarray(self.directions)
        same = len(self.profile) == len(dirs) and all(
            np.shape(p.direction) == dirs.shape[1:] for p in self.profile
        )
        if same and len(dirs):
            same = np.array_equal(np.array([p.direction for p in self.profile]), dirs)
        if not same:  # profile directions not the rows of ``directions``: pickle as is
            return (_rebuild_plain, (self.__dict__.copy(),))
        columns = [(p.value, p.blocked, p.mode, p.covered_to) for p in self.profile]
        head = (
            self.holds,
            self.dimension,
            dirs,
            self.method,
            self.stats,
            self.raw_values,
            self.bound,
        )
        return (_rebuild_columns, (head, columns))

    @property
    def values(self) -> np.ndarray | None:
        """``z_i`` per direction, shape (K,), ``inf`` where blocked; ``None`` if not holding
        or :attr:`pruned`."""
        if not self.holds or self.bound is not None:
            return None
        return np.array([d.value for d in self.profile], dtype=float)

    @property
    def blocked(self) -> np.ndarray:
        """Blocked flags, shape (K,), bool."""
        return np.array([d.blocked for d in self.profile], dtype=bool)

    @property
    def min(self) -> float | None:
        """``z = min_i z_i`` (eq. 12), N; ``inf`` if every direction is blocked; ``None`` if
        the grasp does not hold or the evaluation was :attr:`pruned` (then :attr:`bound`)."""
        v = self.values
        return None if v is None else float(v.min())

    @property
    def sum_finite(self) -> float | None:
        """Sum of the finite ``z_i`` (the paper's "amount", section 4.1.1), N."""
        v = self.values
        return None if v is None else float(v[np.isfinite(v)].sum())

    @property
    def weakest(self) -> int | None:
        """Index of the direction with the smallest ``z_i`` (the first of those within
        :data:`~cagegrasp.quality.tolerances.WEAKEST_TIE_RTOL` of it, so that symmetric
        directions whose values differ in the last digits do not swap with the solver);
        ``None`` when the grasp does not hold, every direction is blocked or the evaluation
        was :attr:`pruned`."""
        return _weakest(self.values)

    @property
    def gaps(self) -> list[int]:
        """Indices of the directions whose modes leave a gap in ``[0, z_i]``."""
        return [i for i, d in enumerate(self.profile) if d.gap]

    def to_dict(self) -> dict:
        """The JSON form (see the README, "evaluate output").

        The same document as the properties and :meth:`DirectionResult.to_dict` give, built
        in one pass over the profile (the values array once, the labels of all the
        directions in one look-up)."""
        profile, num_blocked, gaps = _profile_dicts(self.profile)
        out = self._head(num_blocked, gaps)
        out["profile"] = profile
        out.update(self.stats.to_dict())
        return out

    def to_json(self, prefix: dict | None = None) -> str:
        """``json.dumps(doc, allow_nan=False)`` of ``doc``, the keys of ``prefix`` (none of
        :meth:`to_dict`'s) followed by :meth:`to_dict`'s: the same text, the profile's part
        written from cached pieces (each direction's ``"direction"`` and ``"label"`` are the
        same for every grasp evaluated on those directions; ``cagegrasp evaluate --json``
        writes a line per spec).

        Raises
        ------
        ValueError
            A number JSON cannot hold (as ``json.dumps``).
        """
        written = _profile_json(self.profile)
        if written is None:  # a profile of unusual entries: the document as to_dict has it
            doc = dict(prefix) if prefix else {}
            doc.update(self.to_dict())
            return _JSON.encode(doc)
        profile, num_blocked, gaps = written
        head = dict(prefix) if prefix else {}
        head.update(self._head(num_blocked, gaps))
        # a JSON object's text is "{" + its items joined by ", " + "}": the head's items, the
        # profile, then the stats' items
        tail = _JSON.encode(self.stats.to_dict())
        return _JSON.encode(head)[:-1] + ', "profile": ' + profile + ", " + tail[1:]

    def _head(self, num_blocked: int, gaps: list[int]) -> dict:
        """The items of :meth:`to_dict` before ``"profile"``, given the count of blocked
        directions and the indices of those with a gap."""
        v = self.values
        w = _weakest(v)
        m = None if v is None else float(v.min())
        weakest = None
        if w is not None:
            weakest = {
                "index": w,
                "label": self.profile[w].label,
                "direction": [float(x) for x in self.profile[w].direction],
                "value": self.profile[w].value,
            }
        return {
            "holds": self.holds,
            "status": self.status,
            "bound": self.bound,
            "dimension": self.dimension,
            "method": self.method,
            "min": _finite_or_none(m),
            "all_blocked": bool(self.holds and m is not None and math.isinf(m)),
            "sum_finite": None if v is None else float(v[np.isfinite(v)].sum()),
            # of a pruned result only a part of the directions is known: no count of them
            "num_blocked": None if self.pruned else num_blocked,
            "weakest": weakest,
            "gaps": None if self.pruned else gaps,
        }


def new_stats(**counts) -> SolveStats:
    """``SolveStats(**counts)`` of counts given by keyword (the fields of :class:`SolveStats`;
    the others at their defaults): the same object, filled without the dataclass's
    ``__init__`` (a grasp's evaluation makes one)."""
    if not counts.keys() <= _STATS_DEFAULTS.keys():  # as SolveStats(**counts) would
        unknown = sorted(counts.keys() - _STATS_DEFAULTS.keys())
        raise TypeError(f"SolveStats has no field {unknown[0]!r}")
    stats = object.__new__(SolveStats)
    fields = stats.__dict__
    fields.update(_STATS_DEFAULTS)  # every field, in their order
    fields.update(counts)
    return stats


def new_result(
    holds: bool,
    dimension: int,
    directions: np.ndarray,
    profile: tuple[DirectionResult, ...],
    method: str,
    stats: SolveStats,
    raw_values: np.ndarray | None = None,
    bound: float | None = None,
) -> RobustnessResult:
    """``RobustnessResult(holds, dimension, directions, profile, method, stats, raw_values,
    bound)``: the same object, its fields stored without the frozen dataclass's eight guarded
    attribute stores (see :func:`direction_results`)."""
    result = object.__new__(RobustnessResult)
    fields = result.__dict__  # (in their order)
    fields["holds"] = holds
    fields["dimension"] = dimension
    fields["directions"] = directions
    fields["profile"] = profile
    fields["method"] = method
    fields["stats"] = stats
    fields["raw_values"] = raw_values
    fields["bound"] = bound
    return result


def _gap(value: float | None, covered_to: float | None) -> bool:
    """:attr:`DirectionResult.gap` of a direction's ``value`` and ``covered_to``."""
    if value is None or covered_to is None:
        return False
    if math.isinf(value):
        return not math.isinf(covered_to)
    return bool(covered_to < value - GAP_TOL * max(1.0, abs(value)))


def _weakest(v: np.ndarray | None) -> int | None:
    """:attr:`RobustnessResult.weakest` of its :attr:`~RobustnessResult.values` (on the
    numbers as Python floats: the same minimum and comparisons as numpy's, without five
    reductions on a few values; numpy's for a NaN, which ``min`` does not propagate)."""
    if v is None:
        return None
    values = v.tolist()
    if any(map(math.isnan, values)):
        if not np.isfinite(v).any():
            return None
        low = float(v.min())
        return int(np.flatnonzero(v <= low + tol.WEAKEST_TIE_RTOL * max(1.0, abs(low)))[0])
    if not any(map(math.isfinite, values)):
        return None
    low = min(values)
    cut = low + tol.WEAKEST_TIE_RTOL * max(1.0, abs(low))
    return next(i for i, x in enumerate(values) if x <= cut)


def _profile_dicts(profile: Sequence[DirectionResult]) -> tuple[list[dict], int, list[int]]:
    """``[d.to_dict() for d in profile]``, the count of blocked entries and the indices of
    those with a gap, in one pass: the directions converted as one array and labelled in one
    look-up (:func:`_labels`)."""
    rows = [np.asarray(d.direction, dtype=float) for d in profile]
    if not rows or len({r.shape for r in rows}) > 1:  # none, or of mixed lengths: one by one
        dicts = [d.to_dict() for d in profile]
        return dicts, sum(e["blocked"] for e in dicts), [i for i, e in enumerate(dicts) if e["gap"]]
    stacked = np.array(rows, dtype=float).reshape(len(rows), -1)
    labels = _labels(stacked.tobytes(), stacked.shape[1])
    out: list[dict] = []
    blocked = 0
    gaps: list[int] = []
    for i, (d, direction, label) in enumerate(zip(profile, stacked.tolist(), labels, strict=True)):
        gap = _gap(d.value, d.covered_to)
        block = bool(d.blocked)
        out.append(
            {
                "direction": direction,
                "label": label,
                "value": _finite_or_none(d.value),
                "blocked": block,
                "mode": d.mode,
                "covered_to": _finite_or_none(d.covered_to),
                "gap": gap,
            }
        )
        blocked += block
        if gap:
            gaps.append(i)
    return out, blocked, gaps


@functools.lru_cache(maxsize=64)
def _labels(raw: bytes, n: int) -> tuple[str, ...]:
    """:func:`~cagegrasp.quality.directions.direction_label` of each row of a (K, n) float
    array given by its bytes (cached: a plan or a file of specs labels the same directions
    for every grasp)."""
    rows = np.frombuffer(raw, dtype=float).reshape(-1, n)
    return tuple(direction_label(row) for row in rows)


def _profile_json(profile: Sequence[DirectionResult]) -> tuple[str, int, list[int]] | None:
    """The JSON text of ``[d.to_dict() for d in profile]`` (as ``json.dumps`` writes it), the
    count of blocked entries and the indices of those with a gap; ``None`` for a profile this
    does not write (directions of mixed lengths or not finite, a mode not a string)."""
    rows = [np.asarray(d.direction, dtype=float) for d in profile]
    if not rows or len({r.shape for r in rows}) > 1:
        return None
    stacked = np.array(rows, dtype=float).reshape(len(rows), -1)
    pieces = _direction_pieces(stacked.tobytes(), stacked.shape[1])
    if pieces is None:
        return None
    out: list[str] = []
    append = out.append
    blocked = 0
    gaps: list[int] = []
    isfinite, isinf, number = math.isfinite, math.isinf, float.__repr__
    # (_number_json and _gap inlined: the same texts and tests, without two calls per number;
    # equal nonzero floats have the same bits, hence the same text: covered_to most often is
    # the value, and its text, a float's repr of 0.4-1.5 us, is not made again)
    for i, (d, piece) in enumerate(zip(profile, pieces, strict=True)):
        mode = d.mode
        if mode is not None and type(mode) is not str:
            return None
        value, cov = d.value, d.covered_to
        if value is None or not isfinite(value):
            value_text = "null"
        else:
            value_text = number(float(value))
        if cov is value or (value and cov == value):
            cov_text = value_text
        else:
            cov_text = "null" if cov is None or not isfinite(cov) else number(float(cov))
        if value is None or cov is None:
            gap = False
        elif isinf(value):
            gap = not isinf(cov)
        else:
            gap = bool(cov < value - GAP_TOL * max(1.0, abs(value)))
        block = bool(d.blocked)
        mode_text = "null" if mode is None else _string_json(mode)
        # (an f-string: the entry's text made at once, not by six concatenations)
        append(
            f"{piece}{value_text}{_BLOCKED if block else _NOT_BLOCKED}{mode_text}"
            f', "covered_to": {cov_text}{_GAP if gap else _NO_GAP}'
        )
        blocked += block
        if gap:
            gaps.append(i)
    return "[" + ", ".join(out) + "]", blocked, gaps


#: The fixed parts of a profile entry's JSON text (:func:`_profile_json`).
_BLOCKED, _NOT_BLOCKED = ', "blocked": true, "mode": ', ', "blocked": false, "mode": '
_GAP, _NO_GAP = ', "gap": true}', ', "gap": false}'


@functools.lru_cache(maxsize=64)
def _direction_pieces(raw: bytes, n: int) -> tuple[str, ...] | None:
    """Per row of a (K, n) float array given by its bytes, the start of its profile entry's
    JSON text up to its ``"value"``: ``{"direction": [...], "label": "...", "value": ``
    (cached as :func:`_labels`); ``None`` if a number is not finite (JSON has none)."""
    rows = np.frombuffer(raw, dtype=float).reshape(-1, n)
    if not np.isfinite(rows).all():
        return None
    return tuple(
        '{"direction": ' + _JSON.encode(row) + ', "label": ' + _string_json(label) + ', "value": '
        for row, label in zip(rows.tolist(), _labels(raw, n), strict=True)
    )


def _number_json(x: float | None) -> str:
    """A profile entry's ``value`` or ``covered_to`` as its JSON text (``null`` when blocked
    or not known; see :func:`_finite_or_none`)."""
    x = _finite_or_none(x)
    return "null" if x is None else float.__repr__(x)


#: The encoder of ``json.dumps(..., allow_nan=False)``; its string writer.
_JSON = json.JSONEncoder(allow_nan=False)
_string_json = json.encoder.encode_basestring_ascii


def _rebuild_columns(head, columns) -> RobustnessResult:
    holds, dimension, dirs, method, stats, raw, bound = head
    if not holds and all(c == (None, False, None, None) for c in columns):
        profile = not_holding_profile(dirs)
        return RobustnessResult(holds, dimension, dirs, profile, method, stats, raw, bound)
    profile = direction_results(dirs, *zip(*columns, strict=True))
    return RobustnessResult(holds, dimension, dirs, profile, method, stats, raw, bound)


def direction_results(
    dirs: np.ndarray, values: Sequence, blocked: Sequence, modes: Sequence, covered: Sequence
) -> tuple[DirectionResult, ...]:
    """``DirectionResult(dirs[i], values[i], blocked[i], modes[i], covered[i])`` for every
    ``i``: the same objects, filled without the frozen dataclass's ``__init__``, whose
    five guarded attribute stores cost a third of a Table 1 grasp's evaluation on the
    compiled core (and 0.4 ms of a 76-direction one)."""
    new, cls = object.__new__, DirectionResult
    out: list[DirectionResult] = []
    append = out.append
    for direction, value, block, mode, cov in zip(
        dirs, values, blocked, modes, covered, strict=True
    ):
        entry = new(cls)
        # the fields in their order, stored into the instance dict (no keyword dict built)
        fields = entry.__dict__
        fields["direction"] = direction
        fields["value"] = value
        fields["blocked"] = block
        fields["mode"] = mode
        fields["covered_to"] = cov
        append(entry)
    return tuple(out)


def toured_direction_results(
    dirs: np.ndarray, back: Sequence[int], values: Sequence, modes: Sequence, covered: Sequence
) -> tuple[DirectionResult, ...]:
    """:func:`direction_results` of values given in another order: entry ``i`` is
    ``DirectionResult(dirs[i], values[p], values[p] == inf, modes[p], covered[p])`` with ``p =
    back[i]`` (the compiled measure's outputs, in the order of its direction tour), built in
    one pass without the four reordered lists."""
    new, cls, inf = object.__new__, DirectionResult, math.inf
    out: list[DirectionResult] = []
    append = out.append
    for direction, p in zip(_rows(dirs), back, strict=True):
        value = values[p]
        entry = new(cls)
        fields = entry.__dict__  # (as direction_results stores them)
        fields["direction"] = direction
        fields["value"] = value
        fields["blocked"] = value == inf
        fields["mode"] = modes[p]
        fields["covered_to"] = covered[p]
        append(entry)
    return tuple(out)


def _rows(dirs: np.ndarray) -> Iterable[np.ndarray]:
    """The rows of ``dirs`` as iterating it gives them (views); of a read-only array (the
    shared ``"paper"`` directions every :func:`~cagegrasp.quality.robustness` call on them
    gets) the same views again for the last few arrays: views of the same memory, whatever
    it holds, without making 14 or 76 of them per grasp."""
    if dirs.flags.writeable:
        return dirs
    hit = _ROWS.get(id(dirs))
    if hit is None or hit[0] is not dirs:  # (the array kept with them: its id is not reused)
        if len(_ROWS) >= 8:
            _ROWS.clear()
        hit = _ROWS[id(dirs)] = (dirs, tuple(dirs))
    return hit[1]


_ROWS: dict[int, tuple[np.ndarray, tuple[np.ndarray, ...]]] = {}


def _rebuild_plain(state: dict) -> RobustnessResult:
    return RobustnessResult(**state)


def not_holding_profile(dirs: np.ndarray) -> tuple[DirectionResult, ...]:
    """The profile of a grasp that does not hold (every value ``None``), shared by the grasps
    evaluated on the same directions: most planned candidates do not hold, and building 76
    frozen entries each time cost a fifth of their evaluation."""
    key = (np.shape(dirs), np.asarray(dirs, dtype=float).tobytes())
    hit = _NOT_HOLDING.get(key)
    if hit is None:
        rows = np.array(dirs, dtype=float)
        rows.setflags(write=False)
        hit = tuple(DirectionResult(direction=l_i, value=None) for l_i in rows)
        if len(_NOT_HOLDING) >= 8:
            _NOT_HOLDING.clear()
        _NOT_HOLDING[key] = hit
    return hit


_NOT_HOLDING: dict[tuple, tuple[DirectionResult, ...]] = {}


def _finite_or_none(x: float | None) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(x)


#: :class:`SolveStats`' fields and their defaults, in their order (for :func:`new_stats`).
_STATS_DEFAULTS = dict(vars(SolveStats()))
# shared by every new_stats: only immutable defaults (a default_factory's list would be shared)
assert not any(
    f.default_factory is not dataclasses.MISSING for f in dataclasses.fields(SolveStats)
), "SolveStats: new_stats shares its defaults"
