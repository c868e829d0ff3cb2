"""The planner's main job: an object and a hand in, ranked grasps out.

Pipeline: sampler (candidate placements) -> FCL checks (rejections counted by reason) ->
robustness profile per surviving candidate (in ``jobs`` worker processes, while sampling goes
on) -> ranking (:mod:`cagegrasp.planner.ranking`) -> :class:`PlanResult`.  The Ferrari-Canny
epsilon is computed on demand, for the grasps a caller reads it of.  Everything stays an
object (candidates, :class:`~cagegrasp.quality.Grasp`,
:class:`~cagegrasp.quality.RobustnessResult`) until :meth:`PlanResult.document` serialises
it once, as the grasps document of :mod:`cagegrasp.planner.document`.
"""

from __future__ import annotations

import contextlib
import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cagegrasp.errors import InputError, error_class, one_line_error
from cagegrasp.objects.gripper import GripperModel
from cagegrasp.objects.hands import HandModel
from cagegrasp.objects.meshes import ObjectModel
from cagegrasp.objects.normals import NORMALS
from cagegrasp.objects.urdf_hand import UrdfHandModel
from cagegrasp.planner.budgets import DEFAULT_SAMPLE_TIME_S
from cagegrasp.planner.collision import SAFETY_MARGIN_M, check_safety_margin
from cagegrasp.planner.diagnosis import diagnose
from cagegrasp.planner.hands import CollisionChecker, StreamOptions, hand_kind
from cagegrasp.planner.hands.base import UNCERTAINTY_HANDS_ONLY
from cagegrasp.planner.hands.grasp import grasp_of_candidate
from cagegrasp.planner.ranking import TIE_RTOL, rank_order
from cagegrasp.planner.sampler import Candidate, Closure
from cagegrasp.planner.scene import Scene
from cagegrasp.planner.uncertainty import RobustStats, check_uncertainty, evaluate_perturbed
from cagegrasp.planner.workers import OrderedPool, RoundPool, map_in_processes
from cagegrasp.quality import Grasp, RobustnessResult, parse_directions
from cagegrasp.quality import robustness as measure
from cagegrasp.quality.epsilon import ferrari_canny_epsilon
from cagegrasp.quality.limits import DEFAULT_TIME_LIMIT_S, check_range

__all__ = [
    "PRUNE_ROUND",
    "PlanResult",
    "PlanSettings",
    "PlannedGrasp",
    "grasp_of_candidate",
    "plan",
    "prune_threshold",
]

#: The first ranking key of each status: a pruned grasp holds, but its ``z`` is only bounded
#: (below the ``top``-th best), so it comes after every grasp evaluated in full that holds.
STATUS_CODES = {"holds": 0, "pruned": 1, "does_not_hold": 2, "failed": 3}

#: Candidates per round of top-K pruning (see :func:`plan`).  Round ``k``'s threshold comes
#: from rounds ``< k``: the smaller the rounds, the sooner the threshold is known and the
#: tighter it is, but each round is a barrier (a worker idles while the other ends the
#: round's last chunk; with ``--jobs`` > 1 the parent samples meanwhile).  Measured with
#: ``--jobs 2`` on 500 gripper candidates on the torus (``benchmarks/plan_speed.py
#: --rounds 16 32 64``, README "Figures measured"): 10,196, 10,799 and 11,795 of the 38,000
#: directions evaluated, the measure's time 21.5, 25.2 and 36.8 s, and 0.08, 0.27 and 0.95 s of
#: evaluation left after sampling: 16 (with the default ``--top 10``, the first threshold
#: after one round when most candidates hold).
PRUNE_ROUND = 16

#: Largest ``samples``: at about 150 evaluated candidates per second, 100,000 take over ten
#: minutes and hold every candidate in memory; larger studies are benchmark suites.
MAX_SAMPLES = 100_000

#: Placements drawn per requested sample at most (``samples`` counts placements that pass the
#: checks): where fewer than 1 in 50 pass, the hand does not suit the object (or the units are
#: wrong), and the document says how many were found.
ATTEMPTS_PER_SAMPLE = 50

#: Approach directions about each antipodal pair's closing axis (gripper), by default.
DEFAULT_ROLLS = 4


@dataclass(frozen=True)
class PlanSettings:
    """The planning options a document records (with the object, hand and scene).

    Attributes
    ----------
    samples : int
        Candidate placements wanted that pass the collision checks.
    seed : int
        Seed of the ``numpy.random.Generator`` behind every random choice.
    friction : float
        Coulomb ``mu``.
    gravity : tuple of float
        m/s^2 in the object's (file) axes.
    directions : str
        Disturbance directions (``paper``, ``uniform:N``, ``uniform:N:SEED``).
    top : int
        Grasps kept in the document.
    points : str or None
        Where contacts were restricted to (e.g. ``"edge midpoints"``), or ``None``.
    rolls : int or None
        Approach directions per antipodal pair (gripper) or palm rolls per surface point
        (URDF hands), ``None`` for free fingertips.
    sample_time_s : float or None
        The sampler's time budget, s (``None``: none).
    uncertainty : dict or None
        The uncertainty model (:data:`~cagegrasp.planner.uncertainty.UNCERTAINTY`) when the
        plan evaluated perturbed grasps and ranks by them, else ``None``.
    normals : str
        The contacts' normals: ``"facet"`` or ``"surface"``
        (:data:`~cagegrasp.objects.normals.NORMALS`).
    safety_margin_m : float
        The safety margin between the hand and the table and object (``plan --clearance``;
        :mod:`cagegrasp.planner.collision`), m; 0: none.
    """

    samples: int
    seed: int
    friction: float
    gravity: tuple[float, ...]
    directions: str
    top: int
    points: str | None = None
    rolls: int | None = None
    sample_time_s: float | None = DEFAULT_SAMPLE_TIME_S
    uncertainty: dict | None = None
    normals: str = "facet"
    safety_margin_m: float = 0.0


@dataclass
class PlannedGrasp:
    """One evaluated candidate: what a document's grasp is made of
    (:meth:`cagegrasp.planner.record.GraspRecord.of`), and the interface it shares with a
    grasp read back from one (:class:`~cagegrasp.planner.record.GraspView`).

    Attributes
    ----------
    candidate_index : int
        Its index among the sampled candidates.
    candidate : Candidate
    grasp : Grasp
        What the measure evaluated (COM frame, SI).
    result : RobustnessResult or None
        ``None`` when the evaluation failed (``error`` says why).
    error : str or None
    rank : int
        1 = best; set by :func:`plan`.
    escape : dict or None
        The escape search's report (``plan --escape``), JSON form.
    epsilon_length : float
        The length dividing torques in :attr:`epsilon`, m.
    robust : RobustStats or None
        The measure under uncertainty (``plan(..., uncertainty=...)``), else ``None``.
    nominal_rank : int or None
        With uncertainty, its rank by the measure at the planned pose (:attr:`rank` is then
        the robust ranking's), else ``None``.
    """

    candidate_index: int
    candidate: Candidate
    grasp: Grasp
    result: RobustnessResult | None
    error: str | None = None
    rank: int = 0
    escape: dict | None = None
    epsilon_length: float = 1.0
    robust: RobustStats | None = None
    nominal_rank: int | None = None
    _epsilon: float | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def epsilon(self) -> float | None:
        """Ferrari-Canny epsilon (L1, torques divided by :attr:`epsilon_length`); ``None``
        when the evaluation failed.  Computed on first use: ranking does not read it, and a
        6D convex hull per candidate would cost a quarter of a plan (only the grasps kept in
        the document are asked for it)."""
        if self.result is None:
            return None
        if self._epsilon is None:
            self._epsilon = ferrari_canny_epsilon(self.grasp, self.epsilon_length)
        return self._epsilon

    @property
    def status(self) -> str:
        """``"holds"``, ``"pruned"`` (it holds; its evaluation stopped below the ``top``-th
        best, see :func:`plan`), ``"does_not_hold"`` or ``"failed"``."""
        if self.result is None:
            return "failed"
        return self.result.status

    @property
    def rank_status(self) -> int:
        """0 holds, 1 pruned, 2 does not hold, 3 failed (the first ranking key)."""
        return STATUS_CODES[self.status]

    @property
    def z(self) -> float | None:
        """``min_i z_i``, N; ``inf`` when every direction is blocked; ``None`` unless it
        holds and was evaluated in full (a pruned grasp's upper bound:
        ``result.bound``)."""
        return None if self.result is None else self.result.min

    @property
    def holds(self) -> bool:
        """Whether it holds (a pruned grasp does; a failed one does not)."""
        return self.result is not None and bool(self.result.holds)

    @property
    def all_blocked(self) -> bool:
        """Whether every direction is blocked (``z`` is ``inf``)."""
        return self.z == math.inf

    @property
    def min(self) -> float | None:
        """``min_i z_i``, N, as a document gives it: ``None`` when it does not hold, was
        pruned, or every direction is blocked (:attr:`all_blocked`)."""
        z = self.z
        return None if z is None or z == math.inf else z

    @property
    def sum_finite(self) -> float | None:
        """Sum of the finite ``z_i``, N."""
        return None if self.result is None else self.result.sum_finite


@dataclass
class PlanResult:
    """A planning run: inputs, counts, every evaluated grasp in rank order, and wall-clock
    timings (not in the document, which must be byte-identical for the same inputs and
    seed).

    Attributes
    ----------
    obj : ObjectModel
    hand : HandModel
    scene : Scene
    settings : PlanSettings
    candidates : int
        Placements drawn (those rejected included).
    rejected : dict
        Rejections by reason (:data:`~cagegrasp.planner.collision.REJECT_REASONS`).
    grasps : list of PlannedGrasp
        Every candidate that passed the checks, ranked (the pruned ones after every grasp
        evaluated in full that holds, by candidate index).
    epsilon_length : float
        The length (m) dividing torques in the epsilon: the object's largest COM distance.
    timings : dict
        Wall-clock seconds: ``sampling_s`` (drawing and closing placements, FCL checks
        excluded), ``fcl_s``, ``evaluation_s`` (the measure; with ``jobs > 1`` it overlaps
        sampling and counts only the wait after sampling ended), ``ranking_s``, ``total_s``.
    warnings : list of str
        Why the plan found little, if it did (:func:`cagegrasp.planner.diagnosis.diagnose`).
    failures : dict
        Candidates that failed, by ``"<stage>: <error class>"`` (:data:`FAILURE_STAGES`):
        an exception while closing, checking, building or evaluating one candidate is that
        candidate's failure (its one-line reason in :attr:`PlannedGrasp.error` when it was
        evaluated), and the plan goes on.
    sampling_stopped : bool
        Whether the sampler's time budget ended sampling before ``samples`` placements passed.
    """

    obj: ObjectModel
    hand: HandModel | GripperModel | UrdfHandModel
    scene: Scene
    settings: PlanSettings
    candidates: int
    rejected: dict
    grasps: list[PlannedGrasp]
    epsilon_length: float
    timings: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    failures: dict = field(default_factory=dict)
    sampling_stopped: bool = False

    @property
    def object(self) -> ObjectModel:
        """The object planned for (:attr:`obj`; the name a read-back document gives it)."""
        return self.obj

    @property
    def gravity(self) -> np.ndarray:
        """Gravity, m/s^2 in the object's (file) axes, shape (d,)."""
        return np.asarray(self.settings.gravity, dtype=float)

    @property
    def holding(self) -> int:
        """Grasps that hold (the pruned ones included: holding is decided before any
        direction, and pruning does not change this count)."""
        return sum(1 for g in self.grasps if g.result is not None and g.result.holds)

    @property
    def pruned(self) -> int:
        """Grasps that hold whose evaluation stopped early, their ``z`` below the ``top``-th
        best (see :func:`plan`; 0 with ``exhaustive``)."""
        return sum(1 for g in self.grasps if g.status == "pruned")

    @property
    def failed(self) -> int:
        """Candidates that failed at any stage (closing, checks, building the grasp, its
        evaluation): the sum of :attr:`failures`."""
        return sum(self.failures.values())

    @property
    def perturbed(self) -> int:
        """Grasps evaluated under uncertainty (as many as the top needs, or all with
        ``exhaustive``; 0 without uncertainty)."""
        return sum(1 for g in self.grasps if g.robust is not None)

    @property
    def top(self) -> list[PlannedGrasp]:
        """The grasps the document keeps."""
        return self.grasps[: self.settings.top]

    def document(self) -> dict:
        """The grasps document (JSON-ready; :func:`cagegrasp.planner.document.plan_document`)."""
        from cagegrasp.planner.document import plan_document

        return plan_document(self)


def _gravity(gravity, d: int, scene: Scene) -> np.ndarray:
    """The gravity vector: given, or into the table, or the default down."""
    if gravity is None:
        if scene.table is not None:
            return scene.table.gravity()
        return np.array([0.0, -9.81] if d == 2 else [0.0, 0.0, -9.81])
    g = np.asarray(gravity, dtype=float)
    if g.shape != (d,) or not np.all(np.isfinite(g)):
        raise InputError(f"--gravity: expected {d} finite numbers (m/s^2), got {g.tolist()}")
    norm = float(np.linalg.norm(g))
    if scene.table is not None and not (norm > 0 and -(g @ scene.table.normal) > norm * (1 - 1e-9)):
        raise InputError(
            "--gravity: with a table, gravity points into it; give --no-table to set another"
        )
    return g


def _evaluate(job: tuple[Grasp, np.ndarray, float | None], stop_below: float | None = None):
    """Worker: ``(result, None)`` of one grasp, or ``(None, error)`` when the measure fails on
    it, whatever it raised (module level, so worker processes can run it): one candidate's
    failure is that candidate's, never the plan's.  ``stop_below``: see
    :func:`cagegrasp.quality.robustness`."""
    grasp, directions, time_limit = job
    below: dict[str, Any] = {} if stop_below is None else {"stop_below": stop_below}  # as before
    try:
        return measure(grasp, directions, time_limit_s=time_limit, **below), None
    except Exception as exc:
        return None, one_line_error(exc)


def _evaluate_built(job, stop_below: float | None = None):
    """Worker: ``(True, result, error)`` of :func:`_evaluate` for a grasp built in the parent,
    or ``(False, None, error)`` when building it failed (``job[0]`` is then the error): a
    failed build keeps its place in the rounds of pruning, as in :func:`_build_and_evaluate`."""
    if isinstance(job[0], str):
        return False, None, job[0]
    return (True, *_evaluate(job, stop_below))


@dataclass(frozen=True)
class _Body:
    """What :func:`grasp_of_candidate` reads of an object (sent to workers instead of it)."""

    dimension: int
    mass: float
    inertia: np.ndarray | float


def _build_and_evaluate(job, stop_below: float | None = None):
    """Worker: ``(grasp, result, None)`` or ``(grasp, None, error)`` for a candidate (free
    fingertips or the gripper; the grasp is built here, off the sampling process);
    ``(None, None, error)`` when building the grasp failed."""
    body, hand, cand, friction, gravity, directions, time_limit = job
    try:
        grasp = grasp_of_candidate(body, hand, cand, friction, gravity)
    except Exception as exc:
        return None, None, one_line_error(exc)
    return (grasp, *_evaluate((grasp, directions, time_limit), stop_below))


def prune_threshold(z_top: float) -> float | None:
    """The ``stop_below`` of a round whose ``top``-th best ``z`` so far is ``z_top`` (N), or
    ``None`` (no pruning): ``inf`` when ``z_top`` is (every direction of the ``top`` best
    blocked), else ``z_top - 2 TIE_RTOL max(z_top, 1e-12)`` when that is positive.

    Why it is safe: a grasp pruned with it has ``z < z_top (1 - 2 TIE_RTOL)`` (or a finite
    ``z`` when ``z_top = inf``), and it can change nothing of the first ``top`` grasps of the
    ranking (:func:`~cagegrasp.planner.ranking.rank_order`, which orders by ``z`` and then,
    within runs of ``z`` tied to a relative :data:`~cagegrasp.planner.ranking.TIE_RTOL` of
    the run's lead, by the sum).  ``z_top`` only grows as candidates come, so at least
    ``top`` grasps that hold have ``z >= z_top``: the ``top``-th of the final order by ``z``
    has some ``z_K >= z_top``, and the run holding it has a lead ``L >= z_K``.  The runs are
    formed from the largest ``z`` down, each from its lead, so removing a grasp whose ``z``
    is below every member of these runs and not tied to their leads changes neither their
    members nor their order.  The pruned ``z`` is not tied to ``L``:
    ``L - z > L - z_top + 2 TIE_RTOL max(z_top, 1e-12) >= TIE_RTOL max(L, 1e-12)`` (for
    ``L >= 1e-12`` since ``L (1 - TIE_RTOL) - z_top + 2 TIE_RTOL z_top >= TIE_RTOL z_top >
    0``, else since ``L >= z_top``), a margin of ``TIE_RTOL z_top`` far above rounding; and
    a finite ``z`` is never tied to ``inf``.  So the first ``top`` grasps are the same
    grasps, in the same order, with or without it.

    Parameters
    ----------
    z_top : float
        The ``top``-th largest ``z`` (N, ``>= 0``; ``inf``: blocked) among the grasps
        evaluated in full that hold.

    Returns
    -------
    float or None
        The ``stop_below`` of :func:`cagegrasp.quality.robustness`, or ``None``.
    """
    if math.isinf(z_top):
        return math.inf
    below = z_top - 2.0 * TIE_RTOL * max(z_top, 1e-12)
    return below if below > 0 else None


class _TopThreshold:
    """The ``advance`` of the rounds of pruning (:class:`~cagegrasp.planner.workers.RoundPool`):
    told each round's results in order, it keeps the ``top`` largest ``z`` of the grasps
    evaluated in full that hold, and gives the next round's :func:`prune_threshold`
    (``None`` until ``top`` such grasps are known)."""

    def __init__(self, top: int):
        self.top = top
        self._best: list[float] = []  # a min-heap of the `top` largest z so far

    def __call__(self, results: list) -> float | None:
        for out in results:
            res = out[1]  # (grasp or built flag, result, error)
            if res is None or res.status != "holds":
                continue
            z = res.min
            if len(self._best) < self.top:
                heapq.heappush(self._best, z)
            elif z > self._best[0]:
                heapq.heapreplace(self._best, z)
        if len(self._best) < self.top:
            return None
        return prune_threshold(self._best[0])


#: The stages of one candidate at which a failure is counted (the keys of
#: :attr:`PlanResult.failures` are ``"<stage>: <error class>"``).
FAILURE_STAGES = ("closing", "collision check", "grasp", "evaluation")


def _count_failure(failures: dict, stage: str, reason: str) -> None:
    key = f"{stage}: {error_class(reason)}"
    failures[key] = failures.get(key, 0) + 1


def plan(
    obj: ObjectModel,
    hand: HandModel | GripperModel,
    samples: int = 100,
    seed: int = 0,
    friction: float = 0.5,
    gravity=None,
    directions: str = "paper",
    top: int = 10,
    jobs: int = 1,
    scene: Scene | None = None,
    points: tuple[np.ndarray, np.ndarray] | None = None,
    points_note: str | None = None,
    progress: Callable[[str, int, int | None, str], None] | None = None,
    time_limit_s: float | None = DEFAULT_TIME_LIMIT_S,
    rolls: int = DEFAULT_ROLLS,
    sample_time_s: float | None = DEFAULT_SAMPLE_TIME_S,
    exhaustive: bool = False,
    uncertainty: dict | None = None,
    normals: str = "facet",
    safety_margin_m: float = SAFETY_MARGIN_M,
) -> PlanResult:
    """Plan grasps of ``obj`` with ``hand``.

    Top-K pruning (unless ``exhaustive``): the candidates that pass the checks are evaluated
    in rounds of :data:`PRUNE_ROUND`, in the order they passed; round ``k`` gets the
    threshold :func:`prune_threshold` of the ``top``-th largest ``z`` among the grasps of
    rounds ``< k`` evaluated in full that hold (none until ``top`` of them are known), and a
    candidate's evaluation stops at the first direction whose ``z_i`` is below it
    (``robustness(..., stop_below=...)``).  Such a candidate holds, with ``z <= bound`` below
    the threshold: it is kept with status ``"pruned"``, counted in
    :attr:`PlanResult.holding` and :attr:`PlanResult.pruned`, ranked after every grasp
    evaluated in full that holds, and never among the ``top`` (see :func:`prune_threshold`
    for why the ``top`` grasps, their order and their values are those of the exhaustive
    plan).  The thresholds depend only on the candidates, so the result is the same for
    every ``jobs``.

    Parameters
    ----------
    obj : ObjectModel
    hand : HandModel or GripperModel
    samples : int
        Candidate placements wanted that pass the collision checks; placements are drawn
        until that many pass or :data:`ATTEMPTS_PER_SAMPLE` per sample were drawn (then the
        result says how many passed).
    seed : int
        Seed of the ``numpy.random.Generator`` behind every random choice.
    friction : float
        Coulomb ``mu``.
    gravity : array_like, shape (d,), optional
        m/s^2 in the object's (file) axes; default: into the table when the scene has one,
        else ``(0, 0, -9.81)`` (3D), ``(0, -9.81)`` (planar).
    directions : str
        Disturbance directions (``paper``, ``uniform:N``, ``uniform:N:SEED``).
    top : int
        Grasps the document keeps (every candidate is ranked).
    jobs : int
        Processes evaluating candidates, and closing a URDF hand's poses (the result does not
        depend on it).
    scene : Scene, optional
        The table; default none (the object floats).
    points : (positions, normals), optional
        Restrict contacts to these points (COM frame), shapes (P, d).
    points_note : str, optional
        What ``points`` are, for the document (e.g. ``"edge midpoints"``).
    progress : callable(stage, done, total, detail), optional
        Told how sampling (``"sampling"``: placements passed of ``samples``) and evaluation
        (``"evaluating"``: candidates evaluated) go, as often as they move
        (:class:`~cagegrasp.planner.cli.progress.Progress` keeps it to a few lines).
    time_limit_s : float or None
        Budget of one candidate's evaluation, s: a candidate past it is recorded as failed,
        and the others go on.
    rolls : int
        Approach directions about each antipodal pair's closing axis (gripper), palm rolls
        about the approach per surface point (URDF hands).
    sample_time_s : float or None
        The sampler's time budget, s (``None``: none): past it, sampling ends with the
        placements found so far, and a warning names the most frequent rejection.
    exhaustive : bool
        Evaluate every candidate in full (no pruning; the same ``top`` grasps, slower); with
        ``uncertainty``, perturb every candidate too.
    uncertainty : dict, optional
        Evaluate the candidates under uncertainty too (:mod:`cagegrasp.planner.uncertainty`;
        overrides of its ``UNCERTAINTY``, ``{}`` for the defaults) and rank by it: every
        candidate is then evaluated in full, and perturbed in nominal order until ``top`` of
        them hold robustly (every one with ``exhaustive``; the same ``top`` grasps).  The
        parallel gripper (its pads close again) and URDF hands (the approach from the
        pre-grasp and the fingers' closing again); not free fingertips.
    normals : str
        The contacts' normals (:data:`~cagegrasp.objects.normals.NORMALS`): ``"facet"``
        (each contact's face's) or ``"surface"`` (the smooth surface's,
        :mod:`cagegrasp.objects.normals`; the parallel gripper only).
    safety_margin_m : float
        The safety margin (``plan --clearance``), m, default
        :data:`~cagegrasp.planner.collision.SAFETY_MARGIN_M`: no part of the hand within it of
        the table, no part but the contact surfaces within it of the object, at the grasp,
        along the approach and at the pre-grasp (:mod:`cagegrasp.planner.collision`); the
        placements it rejects are counted as ``"clearance"``.  0: none (the checks of before
        it, exactly).

    Returns
    -------
    PlanResult

    Raises
    ------
    InputError
        Bad settings.
    """
    d = obj.dimension
    scene = scene or Scene()
    scene.check_dimension(d)
    gravity = _gravity(gravity, d, scene)
    check_range("friction", friction, "--mu")
    if samples < 1 or top < 1 or jobs < 1 or rolls < 1:
        raise InputError("--samples, --top, --jobs and --rolls must be >= 1")
    if sample_time_s is not None and not (
        isinstance(sample_time_s, int | float)
        and math.isfinite(sample_time_s)
        and sample_time_s > 0
    ):
        raise InputError(f"--sample-time: a positive number of seconds, got {sample_time_s!r}")
    if samples > MAX_SAMPLES:
        raise InputError(
            f"--samples {samples} is more than {MAX_SAMPLES} (over ten minutes of LPs; run a "
            "benchmark suite for larger studies)"
        )
    dirs = parse_directions(directions, d)  # validate before any work
    margin = check_safety_margin(safety_margin_m)
    if normals not in NORMALS:
        raise InputError(f"--normals: one of {', '.join(NORMALS)}, got {normals!r}")
    kind = hand_kind(hand)
    if normals != "facet" and "normals" not in kind.options:
        raise InputError("--normals surface applies to the parallel gripper in this version")
    if uncertainty is not None:
        uncertainty = check_uncertainty(uncertainty)
        if "uncertainty" not in kind.options:
            raise InputError(UNCERTAINTY_HANDS_ONLY)
        perturb_all = exhaustive  # else only as many as the top needs (_robust_ranking)
        exhaustive = True  # a pruned grasp's nominal bound says nothing of its robust value
    settings = PlanSettings(
        samples,
        seed,
        float(friction),
        tuple(gravity.tolist()),
        directions,
        top,
        points_note,
        rolls if kind.has_rolls else None,
        None if sample_time_s is None else float(sample_time_s),
        uncertainty,
        normals,
        margin,
    )
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    deadline = math.inf if sample_time_s is None else t0 + sample_time_s
    options = StreamOptions(points, rolls, scene.table, jobs, deadline, normals, margin)
    stream = kind.stream(obj, rng, options)
    # a stream closing in workers (a URDF hand) makes its poses in rounds: it ends itself at
    # the deadline (between rounds), so that a round made is not thrown away
    rounds = kind.closes_in_workers and jobs > 1
    checker = CollisionChecker(obj, hand, table=scene.table, safety_margin=margin)
    rejected = dict.fromkeys(kind.reject_reasons(margin), 0)
    # (candidate index, placement, its grasp: built here, or None when a worker builds it,
    # or the one-line error of building it)
    kept: list[tuple[int, Candidate, Grasp | str | None]] = []
    failures: dict[str, int] = {}
    attempts = 0
    check_s = 0.0
    cap = ATTEMPTS_PER_SAMPLE * samples
    items = iter(stream)
    # Candidates are evaluated while sampling goes on, except when the stream itself forks
    # workers (a URDF hand with jobs > 1): then after it, so that no fork meets a live pool.
    overlap = jobs > 1 and not kind.closes_in_workers
    body = _Body(obj.dimension, obj.mass, obj.inertia)
    pool: OrderedPool | RoundPool | None = None
    if overlap and exhaustive:
        pool = OrderedPool(_build_and_evaluate, jobs)
    elif overlap:
        pool = RoundPool(_build_and_evaluate, jobs, PRUNE_ROUND, _TopThreshold(top))
    stopped = False
    with pool or contextlib.nullcontext():
        while len(kept) < samples and attempts < cap:
            if progress is not None:
                progress("sampling", len(kept), samples, f"passed, {attempts} drawn")
            if isinstance(pool, RoundPool):
                pool.poll()  # the next round goes out as soon as the one before it is in
            if not rounds and time.perf_counter() > deadline:
                stopped = True
                break
            item = next(items, None)  # pulled only when needed: a parallel stream works in rounds
            if item is None:  # a finite stream (given points) ran out, or its rounds ended
                stopped = time.perf_counter() > deadline
                break
            attempts += 1
            if isinstance(item, Closure):
                if item.error is not None:
                    _count_failure(failures, "closing", item.error)
                else:
                    rejected[item.reason] += 1
                continue
            tc = time.perf_counter()
            try:
                reason = checker.check(item)
            except Exception as exc:  # one candidate's bug must not end the plan
                _count_failure(failures, "collision check", one_line_error(exc))
                continue
            finally:
                check_s += time.perf_counter() - tc
            if reason is not None:
                rejected[reason] += 1
                continue
            if overlap:  # the worker builds the grasp too: the parent only samples
                assert pool is not None  # made above when overlapping
                kept.append((attempts - 1, item, None))
                pool.submit((body, hand, item, friction, gravity, dirs, time_limit_s))
                continue
            grasp: Grasp | str
            try:
                grasp = grasp_of_candidate(obj, hand, item, friction, gravity)
            except Exception as exc:  # counted below, as a worker's would be: it passed
                grasp = one_line_error(exc)  # the checks, so it counts towards ``samples``
            kept.append((attempts - 1, item, grasp))
        t2 = time.perf_counter()
        evaluating = None
        if progress is not None:
            progress("sampling", len(kept), samples, f"passed, {attempts} drawn")

            def evaluating(done: int, total: int) -> None:
                progress("evaluating", done, total, "candidates")

        if overlap:
            assert pool is not None
            built = pool.results(evaluating)
            outcomes = []
            pairs = []
            for (i, c, _), (g, res, err) in zip(kept, built, strict=True):
                if g is None:  # building the grasp failed in the worker
                    _count_failure(failures, "grasp", err)
                    continue
                pairs.append((i, c, g))
                outcomes.append((res, err))
            kept = pairs
    if not overlap:
        # a grasp whose building failed keeps its place (the rounds are those of `overlap`)
        jobs_in = [(g, dirs, time_limit_s) for _, _, g in kept]
        if exhaustive:
            built = map_in_processes(_evaluate_built, jobs_in, jobs, evaluating)
        else:
            n = min(jobs, max(len(jobs_in), 1))
            with RoundPool(_evaluate_built, n, PRUNE_ROUND, _TopThreshold(top)) as rounds_pool:
                for job in jobs_in:
                    rounds_pool.submit(job)
                built = rounds_pool.results(evaluating)
        outcomes = []
        pairs = []
        for k, (ok, res, err) in zip(kept, built, strict=True):
            if not ok:  # building the grasp failed
                _count_failure(failures, "grasp", err)
                continue
            pairs.append(k)
            outcomes.append((res, err))
        kept = pairs
    t3 = time.perf_counter()
    length = obj.circumradius
    planned = []
    for (i, cand, g), (res, err) in zip(kept, outcomes, strict=True):
        assert isinstance(g, Grasp)  # failed builds were counted and left out above
        planned.append(PlannedGrasp(i, cand, g, res, err, epsilon_length=length))
    for pg in planned:
        if pg.error is not None:
            _count_failure(failures, "evaluation", pg.error)
    ranked = rank_order(planned)
    for r, pg in enumerate(ranked, start=1):
        pg.rank = r
    t4 = time.perf_counter()
    if uncertainty is not None:
        # the job of evaluate_perturbed: (obj, hand, table, POSE, friction, gravity,
        # directions, time limit, seed, INDEX, settings, normals, safety margin, closing
        # margin), POSE the hand's frame (the gripper's, a URDF hand's palm: kind.placement).
        # The perturbed placements are checked without the margin: the perturbation is the
        # positioning error the margin is there to absorb (a placement that comes within it
        # without touching is no failure; counting it would charge the same error twice).
        # A URDF hand's fingers close onto the table raised by it as planned (the closing
        # margin: it shapes the motion, rejects nothing), and its approach goes to the
        # (moved) planned palm pose unless the object stops it, so that an unperturbed
        # re-closing is the planned grasp (palm pose, joint values, contacts; to the last
        # bit, but for centring mimic jaws, which centre again to micrometres: UrdfHand.
        # recloser).
        context = (obj, hand, scene.table, friction, gravity, dirs, time_limit_s, seed)
        ranked = _robust_ranking(
            ranked,
            context,
            uncertainty,
            normals,
            jobs,
            progress,
            0.0,
            None if perturb_all else top,
            margin,
        )
    t5 = time.perf_counter()
    result = PlanResult(
        obj=obj,
        hand=hand,
        scene=scene,
        settings=settings,
        candidates=attempts,
        rejected=rejected,
        grasps=ranked,
        epsilon_length=length,
        failures=dict(sorted(failures.items())),
        sampling_stopped=stopped,
        timings={
            "sampling_s": t2 - t0 - check_s,
            "fcl_s": check_s,
            "evaluation_s": t3 - t2,
            "ranking_s": t4 - t3,
            **({"uncertainty_s": t5 - t4} if uncertainty is not None else {}),
            "total_s": t5 - t0,
        },
    )
    result.warnings = diagnose(result)
    return result


#: Fewest candidates perturbed in a round of the robust ranking (:func:`_robust_ranking`):
#: a round of one or two would leave workers idle and start a pool for each; a constant, so
#: that the rounds, and the document's ``perturbed``, do not depend on ``--jobs``.
ROBUST_ROUND = 4


def _robust_ranking(
    ranked: list[PlannedGrasp],
    context: tuple,
    u: dict,
    normals: str,
    jobs: int,
    progress,
    margin: float = 0.0,
    top: int | None = None,
    closing_margin: float = 0.0,
) -> list[PlannedGrasp]:
    """The candidates under uncertainty (:func:`~cagegrasp.planner.uncertainty.
    evaluate_perturbed`, in ``jobs`` processes), then ranked: those that hold robustly
    (:attr:`~cagegrasp.planner.uncertainty.RobustStats.holds`) first, and within each of the
    two groups those whose pads touch well before those with a pad touching only at its edge
    or at its tip (:meth:`~cagegrasp.planner.hands.HandKind.touches_at_edge`), each in the
    nominal order; :attr:`PlannedGrasp.nominal_rank` keeps the nominal rank.

    Since the nominal order orders each group, the first ``top`` of this ranking are the first
    ``top`` candidates in nominal order that hold robustly and touch well (or, when fewer do,
    all of those and then the first of the rest): the candidates are perturbed in nominal
    order, in rounds of as many as are still missing (at least :data:`ROBUST_ROUND`), until
    ``top`` such hold robustly or none is left.  The ranks
    1..``top`` are those of perturbing every candidate (``top=None``, ``plan(...,
    exhaustive=True)``); a candidate that was not perturbed has ``robust`` ``None`` and ranks
    below them.  The rounds do not depend on ``jobs``.

    ``margin``: the checks' safety margin (m; the plan passes 0); ``closing_margin``: the
    plan's, where it shapes the re-closing (m, :meth:`~cagegrasp.planner.hands.HandKind.
    recloser`).
    """
    todo = [pg for pg in ranked if pg.result is not None]
    head, rest = context[:3], context[3:]  # (obj, hand, table), (friction, ..., seed)
    kind = hand_kind(context[1])
    want = len(todo) if top is None else top
    done = found = 0
    while done < len(todo) and found < want:
        size = len(todo) if top is None else max(want - found, ROBUST_ROUND)
        batch = todo[done : done + size]
        jobs_in = [
            (
                *head,
                kind.placement(pg.candidate),
                *rest,
                pg.candidate_index,
                u,
                normals,
                margin,
                closing_margin,
            )
            for pg in batch
        ]
        told = None
        if progress is not None:

            def told(k: int, n: int, before: int = done) -> None:
                until = "" if top is None else f", until {want} hold robustly"
                progress("perturbing", before + k, len(todo), f"candidates x {u['samples']}{until}")

        stats = map_in_processes(evaluate_perturbed, jobs_in, jobs, told, chunksize=1)
        for pg, st in zip(batch, stats, strict=True):
            pg.robust = st
            found += st.holds and not kind.touches_at_edge(pg.candidate)
        done += len(batch)
    for pg in ranked:
        pg.nominal_rank = pg.rank
    order = sorted(
        ranked,
        key=lambda pg: (
            not (pg.robust is not None and pg.robust.holds),
            kind.touches_at_edge(pg.candidate),
            pg.nominal_rank,
        ),
    )
    for r, pg in enumerate(order, start=1):
        pg.rank = r
    return order
