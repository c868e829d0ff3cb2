"""The measure under uncertainty: each planned grasp (the parallel gripper's, a URDF
hand's) perturbed, re-closed and evaluated again (``plan --uncertainty N``).

A robot never has the planned geometry: the object lies a few millimetres and degrees from
where the plan put it, and friction is lower than assumed.  For each candidate, ``N``
perturbations, each drawn from its own seeded generator (``numpy.random.SeedSequence`` of the
plan's seed, the candidate's index and the perturbation's: the same draws for every
``--jobs`` and whichever candidates come before):

1. **pose**: the object displaced from where the plan put it.  On a table it still rests on
   the same face: moved along the table by ``t ~ N(0, position_sigma_m^2)`` in each of the
   plane's two directions and turned about the vertical through its COM by an angle
   ``~ N(0, rotation_sigma_rad^2)``.  Without a table (the object held in the air) the
   displacement is a full one: ``t ~ N(0, position_sigma_m^2 I)`` and that angle about a
   uniformly random axis.  The hand and the table stay where the plan put them in the
   world, so in the object's frame the hand (the gripper frame, a URDF hand's palm frame) is
   at the inverse of the displacement applied to its planned pose (and a table, which the
   displacement maps onto itself, stays);
2. **re-close**: the gripper, open at that pose, closes again onto the object (the pads
   touch where they now meet it:
   :func:`~cagegrasp.planner.hands.gripper_closing.close_gripper`).  Where the moved object
   reaches into one open pad's lines, the finger coming down along the approach pushes it
   aside first when it lands on a flank it slides on, by at most ``approach_push_m``
   (:func:`~cagegrasp.planner.hands.gripper_closing.approach_push`: the flank's inward
   normal outside the friction cone about the approach, the push along the table, the
   object sliding before it tips or rolls); the pads then close on the pushed object.
   Otherwise the pad does not fit.  The collision checks of the plan run on the new
   placement (the approach too; the plan
   passes no safety margin, ``plan --clearance``, here: the perturbation is the positioning
   error the margin is there to absorb, and a placement within it that touches nothing is no
   failure).

   A URDF hand (:meth:`~cagegrasp.planner.hands.UrdfHand.recloser`) re-closes as it was
   planned (:class:`~cagegrasp.planner.hands.urdf_closing.HandPlacer`): in its pre-shape at
   the pre-grasp (``pregrasp`` back along the approach from the moved palm frame), the
   guarded approach towards the moved palm frame until a link touches the moved object or
   the palm is there (the table does not stop it: the palm is as high above it as planned),
   then each finger closing until its links touch, and the checks made while closing (a
   start in the object, a link in it or below the table, fingers colliding: ``rejected``; no
   link touching, or one body only: ``misses``).  The plan's safety margin keeps the table
   raised for the closing as in the plan and rejects nothing.  With no perturbation the
   re-closing is the planned grasp (the planned palm pose, joint values and contacts, to
   the last bit; mimic jaws that centre the palm, the Panda's, centre it again to their
   tolerance, micrometres), so its measure is the nominal one.  The approach stops at the
   first touch: it pushes nothing (``pushed`` is 0);
3. **friction** ``mu (1 - friction_drop u)``, ``u ~ U(0, 1)``: never more than planned;
4. **the measure** of the re-closed grasp (same directions, gravity and force limits).

Per grasp (:class:`RobustStats`): ``p_hold``, the share of the perturbations whose grasp holds
(a pad that closes on nothing, a pad that starts inside the moved object, or a placement the
checks reject, does not hold), and ``min_q``, the ``quantile`` quantile of their ``min`` with
"does not hold" as 0 (the inverted empirical CDF: with ``N = 10`` and the 10 % quantile, the
smallest of the ten).  A grasp **holds robustly** when it holds under at least half of the
perturbations (``p_hold >= ROBUST_HOLD_SHARE``, 0.5).  With uncertainty the plan ranks the
grasps that hold robustly first, then the others, and within each group the grasps whose pads
touch well before those with a pad touching only at its edge or at its tip
(:func:`~cagegrasp.planner.hands.gripper_closing.touches_at_edge`: the object can turn about
that edge in the lift, which no perturbation of the pose shows), each by the nominal ranking
(the measure at the planned pose): the verdicts sort, the measure orders.

Why this rule (measured with the parallel gripper: the execution suite's trials,
``benchmarks/execution_trials.toml`` with seeds 0 and 1, every grasp executed 5 times in
MuJoCo under the same error model, from draws of its own): the perturbed ``min`` values
scatter with the draws, and ordering by their low quantile put grasps with a weaker nominal
measure ahead (its top-5 expected 153.8 successes of 170 against the nominal 156.4).  As a
filter, "holds in most perturbations" is as precise as "holds in all" (0.977 and 0.985 of
the grasps so called succeed under error in most of their trials, against 0.976 and 0.988)
and finds 0.87-0.88 of those that do instead of 0.54-0.56; its top-5 expects 156.4
successes, the nominal ranking's too (README, "Uncertainty").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from cagegrasp.errors import InputError, one_line_error
from cagegrasp.objects.transforms import skew

__all__ = [
    "ROBUST_HOLD_SHARE",
    "ROBUST_RULE",
    "TRIAL_SEED_TAG",
    "UNCERTAINTY",
    "RobustStats",
    "check_uncertainty",
    "displacement",
    "perturbations",
    "robust_stats",
]

#: The uncertainty model's defaults, each with its reason.
UNCERTAINTY = {
    # perturbations per candidate: 10 evaluations of a few ms each, and the 10 % quantile
    # is then the worst of them
    "samples": 10,
    # m: a depth camera's object pose error at arm's length (the robust-grasp literature
    # uses 1-5 mm: Dex-Net's pose noise, Get a Grip's 5 noisy poses)
    "position_sigma_m": 0.002,
    # rad: 2 deg, the same literature's orientation error
    "rotation_sigma_rad": math.radians(2.0),
    # friction between mu and 20 % below it: a coefficient measured on one surface pair is
    # rarely the one of the next (dust, moisture, wear)
    "friction_drop": 0.2,
    # the quantile of min that ranks: 10 % (the worst of 10)
    "quantile": 0.1,
    # m: how far a finger coming down on a sloped flank may push the object aside before the
    # pads close (a tight grasp's pad lands on the flank when the object lies a millimetre
    # off); 0: no push, a pad that starts inside the object does not fit.  Half the
    # simulated approach's tolerance (simulate's LIFT moved_m, 2 mm), because the object
    # moves more than the push: a finger landing off its COM turns it as well, and a finger
    # arriving at speed carries it on.  On the duck's trial draws (benchmarks/
    # execution_trials.toml, both seeds, 200 executions) MuJoCo picked 29 of 33 of those
    # this pushes by at most 1 mm, 8 of 17 of those it pushes by 1-2 mm
    "approach_push_m": 0.001,
}

#: The share of the perturbations a grasp must hold in to **hold robustly**: more often
#: than not under the error model (the simulated trials call a grasp successful under error
#: when it succeeds in at least half of its trials: the same majority).
ROBUST_HOLD_SHARE = 0.5

#: The version of the robust verdict and ranking, in the hash of a bench task planned under
#: uncertainty (a result of another rule is not that task's): 1, ``min_q_N > 0`` and ranked by
#: ``min_q_N`` (before 2026-12-18); 2, ``p_hold >= ROBUST_HOLD_SHARE``, then the nominal order;
#: 3, as 2 with the approach's push (``approach_push_m``) in the re-closing; 4, as 3 with the
#: grasps a pad touches at its edge or tip after the others in each group.
ROBUST_RULE = 4

#: Most perturbations per candidate.
MAX_SAMPLES = 1000

#: The tag in the seeds of the perturbations (a stream of its own beside the sampler's).
_SEED_TAG = 0x0C4_6E5

#: The tag of the draws of ``simulate --trials`` (the object's pose and friction in the
#: simulated executions): a stream of its own, so that a grasp's trials are not the
#: perturbations the plan ranked it by.
TRIAL_SEED_TAG = 0x7E1_A15


def check_uncertainty(settings: dict) -> dict:
    """``UNCERTAINTY`` updated with ``settings``, checked.

    Raises
    ------
    InputError
        An unknown key or a value out of range (one line naming it).
    """
    unknown = sorted(set(settings) - set(UNCERTAINTY))
    if unknown:
        raise InputError(f"unknown uncertainty setting {unknown[0]!r}")
    s = {**UNCERTAINTY, **settings}
    n = s["samples"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
        raise InputError(f"--uncertainty: perturbations 1-{MAX_SAMPLES}, got {n!r}")
    for key, high in (("position_sigma_m", 0.1), ("rotation_sigma_rad", math.pi / 4)):
        v = s[key]
        if not (isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= high):
            raise InputError(f"uncertainty {key}: a number 0-{high:g}, got {v!r}")
    v = s["approach_push_m"]
    if not (isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= 0.05):
        raise InputError(f"uncertainty approach_push_m: a number 0-0.05, got {v!r}")
    for key in ("friction_drop", "quantile"):
        v = s[key]
        if not (isinstance(v, int | float) and math.isfinite(v) and 0 <= v < 1):
            raise InputError(f"uncertainty {key}: a number in [0, 1), got {v!r}")
    return {k: (float(v) if k != "samples" else v) for k, v in s.items()}


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about unit ``axis`` by ``angle`` (rad), Rodrigues with ``(1 - cos)``
    times ``k @ k``: not :func:`~cagegrasp.objects.transforms.rotation_about`, whose product
    is bracketed the other way and rounds 5 % of these poses differently in the last bit
    (the perturbations of a seed are the ones the figures were measured with)."""
    k = skew(axis)
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def perturbations(
    seed: int, index: int, settings: dict, up: np.ndarray | None = None, tag: int = _SEED_TAG
) -> list[tuple[np.ndarray, float]]:
    """The perturbations of candidate ``index`` of a plan of ``seed``: per perturbation the
    hand's pose change (the gripper frame's, a URDF hand's palm frame's) in the object's COM
    frame (a 4 x 4 rigid transform to apply on the
    left of the planned pose) and the friction factor (module docstring).  The object's
    displacement itself is the inverse of that transform (:func:`displacement`).

    Parameters
    ----------
    seed, index : int
    settings : dict
        :data:`UNCERTAINTY` as :func:`check_uncertainty` gives it.
    up : ndarray, shape (3,), optional
        The table's unit normal in the COM frame: displacements along the table and turns
        about it only.  ``None``: without a table, full displacements.
    tag : int
        The stream: the plan's perturbations by default; ``simulate --trials`` draws its own
        (:data:`TRIAL_SEED_TAG`), independent of the plan's for the same seed and index.

    Returns
    -------
    list of (ndarray (4, 4), float)
    """
    out = []
    if up is not None:
        up = np.asarray(up, dtype=float) / float(np.linalg.norm(up))
        ref = np.zeros(3)
        ref[int(np.argmin(np.abs(up)))] = 1.0
        e1 = np.cross(up, ref)
        e1 /= float(np.linalg.norm(e1))
        e2 = np.cross(up, e1)
    for j in range(settings["samples"]):
        rng = np.random.default_rng(np.random.SeedSequence([seed, index, j, tag]))
        if up is None:
            t = rng.normal(0.0, settings["position_sigma_m"], 3)
            axis = rng.normal(size=3)
            axis /= max(float(np.linalg.norm(axis)), 1e-12)
        else:
            a, b = rng.normal(0.0, settings["position_sigma_m"], 2)
            t = a * e1 + b * e2
            axis = up
        angle = float(rng.normal(0.0, settings["rotation_sigma_rad"]))
        factor = 1.0 - settings["friction_drop"] * float(rng.uniform())
        moved = np.eye(4)  # the object's displacement about its COM
        moved[:3, :3] = _rotation(axis, angle)
        moved[:3, 3] = t
        inverse = np.eye(4)  # the gripper relative to the moved object
        inverse[:3, :3] = moved[:3, :3].T
        inverse[:3, 3] = -moved[:3, :3].T @ t
        out.append((inverse, factor))
    return out


def displacement(change: np.ndarray) -> np.ndarray:
    """The object's displacement about its COM (COM frame, 4 x 4) of a perturbation whose
    hand pose change is ``change`` (:func:`perturbations`): its inverse."""
    out = np.eye(4)
    out[:3, :3] = change[:3, :3].T
    out[:3, 3] = -change[:3, :3].T @ change[:3, 3]
    return out


@dataclass(frozen=True)
class RobustStats:
    """A grasp's measure under uncertainty.

    Attributes
    ----------
    samples : int
        Perturbations evaluated.
    p_hold : float
        The share whose re-closed grasp holds.
    min_q_N : float
        The ``quantile`` quantile of their ``min``, N, "does not hold" counted as 0 (``inf``
        when all but fewer than ``quantile`` x ``samples`` of them are blocked in every
        direction: with 10 and the 10 % quantile, all ten).
    outcomes : dict
        Counts by outcome: ``holds``, ``does_not_hold``, ``misses`` (a pad closes on
        nothing; a URDF hand: no link, or the links of one body only, touch), ``does_not_fit``
        (a pad starts inside the moved object: it is as wide as the stroke there; the gripper
        only), ``rejected`` (the plan's collision checks refuse the placement; a URDF hand:
        those made while closing), ``failed`` (closing or the measure raised).  By hand kind
        :attr:`~cagegrasp.planner.hands.HandKind.closure_outcomes`.
    pushed : int
        Perturbations in which the approach pushed the object aside before the pads closed
        (whatever their outcome; 0 for a URDF hand, whose approach stops at the first
        touch).
    """

    samples: int
    p_hold: float
    min_q_N: float
    outcomes: dict
    pushed: int = 0

    @property
    def holds(self) -> bool:
        """Whether it holds robustly: under at least ``ROBUST_HOLD_SHARE`` of the
        perturbations."""
        return self.samples > 0 and self.p_hold >= ROBUST_HOLD_SHARE

    def to_dict(self) -> dict:
        out = asdict(self)
        out["min_q_N"] = None if math.isinf(self.min_q_N) else self.min_q_N
        out["all_blocked_q"] = math.isinf(self.min_q_N)
        out["holds"] = self.holds
        return out


def robust_stats(
    values: list[float], outcomes: dict, quantile: float, pushed: int = 0
) -> RobustStats:
    """:class:`RobustStats` of the perturbations' ``min`` values (0 where the grasp does not
    hold; ``inf`` where every direction is blocked), ``pushed`` of them after a push."""
    n = len(values)
    ordered = sorted(values)
    # the inverted empirical CDF: the smallest value v with #(values <= v) >= quantile * n
    k = max(0, math.ceil(quantile * n - 1e-12) - 1)
    held = outcomes.get("holds", 0)
    q = float(ordered[k]) if n else 0.0
    return RobustStats(n, held / n if n else 0.0, q, outcomes, pushed)


def evaluate_perturbed(job: tuple) -> RobustStats:
    """Worker: the perturbations of one planned grasp (the gripper's or a URDF hand's),
    re-closed and evaluated (module docstring).

    Parameters
    ----------
    job : tuple
        ``(obj, hand, table, pose, friction, gravity, directions, time_limit_s, seed, index,
        settings[, normals[, safety_margin[, closing_margin]]])``: ``pose`` the hand's planned
        frame in the COM
        frame (4 x 4: the gripper frame, a URDF hand's palm frame,
        :meth:`~cagegrasp.planner.hands.HandKind.placement`), ``gravity`` m/s^2 (shape (3,)),
        ``directions`` the measure's (shape (D, 6)), ``settings`` :data:`UNCERTAINTY` as
        :func:`check_uncertainty` gives it, ``normals`` the plan's (``"facet"`` by default),
        ``safety_margin`` the plan's (m, ``plan --clearance``; 0 by default): the re-closed
        placement passes the plan's checks, that margin included, or is ``rejected``;
        ``closing_margin`` the plan's margin where it shapes the re-closing (m, a URDF hand's
        table raised by it, :meth:`~cagegrasp.planner.hands.HandKind.recloser`;
        ``safety_margin`` by default).

    Returns
    -------
    RobustStats
        Of ``settings["samples"]`` perturbations; a re-closing that gives no grasp counts as
        the outcome the hand kind maps its reason to
        (:attr:`~cagegrasp.planner.hands.HandKind.closure_outcomes`).
    """
    from cagegrasp.planner.hands import CollisionChecker, hand_kind
    from cagegrasp.planner.hands.grasp import grasp_of_candidate
    from cagegrasp.planner.sampler import Closure
    from cagegrasp.quality import robustness

    obj, hand, table, pose, friction, gravity, dirs, time_limit, seed, index, s = job[:11]
    normals = job[11] if len(job) > 11 else "facet"
    margin = job[12] if len(job) > 12 else 0.0
    closing_margin = job[13] if len(job) > 13 else margin
    kind = hand_kind(hand)
    checker = CollisionChecker(obj, hand, table=table, safety_margin=margin)
    # built once for all the perturbations (a URDF hand's placer and kinematics, sharing the
    # checker's FCL model of the object)
    reclose = kind.recloser(
        obj, table, normals, closing_margin, s["approach_push_m"], checker.scene
    )
    values: list[float] = []
    outcomes = dict.fromkeys(
        ("holds", "does_not_hold", "misses", "does_not_fit", "rejected", "failed"), 0
    )
    up = None if table is None else table.normal
    pushed = 0
    for change, factor in perturbations(seed, index, s, up):
        moved = change @ pose
        value, outcome = 0.0, "failed"
        try:
            cand, push = reclose(moved, friction * factor)
            pushed += push > 0
            if isinstance(cand, Closure):
                outcome = kind.closure_outcomes.get(cand.reason, "failed")
            elif checker.check(cand) is not None:
                outcome = "rejected"
            else:
                grasp = grasp_of_candidate(obj, hand, cand, friction * factor, gravity)
                res = robustness(grasp, dirs, time_limit_s=time_limit)
                if res.status == "holds":
                    assert res.min is not None  # a grasp that holds has its min
                    outcome, value = "holds", float(res.min)
                else:
                    outcome = "does_not_hold"
        except Exception as exc:  # one perturbation's failure is that perturbation's
            one_line_error(exc)
            outcome = "failed"
        outcomes[outcome] += 1
        values.append(value)
    return robust_stats(values, outcomes, s["quantile"], pushed)
