"""Why a plan found little: one line per reason, each naming the dominant cause and a next step.

Every warning is a claim about this plan, so each is drawn from what the plan saw, not from a
rule of thumb alone:

* **placements** that did not pass: the most frequent rejection (its share of the attempts)
  and what to change for it (:data:`REJECTION_ADVICE`); a hand too small or too large for the
  object (:meth:`~cagegrasp.objects.units.Graspable.misfit`, usually a unit mistake) is named
  only when no placement passed (a dumbbell whose ends are wider than the stroke has a bar
  that fits: sizes alone would say "nothing fits", falsely);
* **the sampler's time budget** (``--sample-time``) when it ended sampling;
* **nothing holds**: one line with the cause (the weight beyond what the grip carries, pads
  touching at single points, an object that does not suit the hand) or, failing one, what the
  contacts lacked;
* **failures**: candidates whose closing or evaluation raised, by stage and class.
"""

from __future__ import annotations

import numpy as np

from cagegrasp import errors
from cagegrasp.planner.hands import hand_kind

__all__ = ["REJECTION_ADVICE", "diagnose", "dominant_rejection"]

#: The project's own error classes: a failure of another class is a bug.
_OUR_ERRORS = frozenset(n for n in errors.__all__ if n[:1].isupper())

#: What each rejection means and what to try: a concrete next step per reason.
REJECTION_ADVICE = {
    "below_table": (
        "the hand would go below the table to reach it in this pose: try another --pose "
        "(1, 2, ...), --pose as-is with --up, or --no-table"
    ),
    "wider_than_stroke": "wider than the stroke where sampled: a wider hand (--hand wide)",
    "pad_misses_object": "the pads miss the object: more --samples or a smaller hand",
    "gripper_hits_object": (
        "the palm or fingers hit the object: more --rolls, or a hand with longer fingers"
    ),
    "approach_blocked": "the way in from the pre-grasp is blocked: a smaller --pregrasp",
    "finger_penetrates_object": (
        "the fingertips are too big for its features: a smaller --tip-radius or --finger-radius"
    ),
    "fingers_collide": "the fingers hit each other: fewer fingers (--hand three) or thinner ones",
    "misses_object": (
        "the fingers close without touching it: the object is small for the hand (check "
        "--units) or try more --rolls"
    ),
    "one_body_touches": (
        "only one finger (or the palm) touches: the object is small for the hand (check "
        "--units) or try more --rolls"
    ),
    "hand_penetrates_object": "the hand starts inside the object: a larger --pregrasp",
    "clearance": (
        "the hand would come within --clearance of the table (or, but for its pads, of the "
        "object): another --pose, more --rolls, or a smaller --clearance if the arm is that "
        "precise"
    ),
}


def dominant_rejection(rejected: dict) -> tuple[str, int] | None:
    """The most frequent rejection reason and its count, or ``None`` if none."""
    counts = [(n, k) for k, n in rejected.items() if n]
    if not counts:
        return None
    n, k = max(counts)
    return k, n


def _sizes(obj) -> np.ndarray:
    """The object's oriented-bounding-box sides, m, ascending (3D) or its extents (2D)."""
    from cagegrasp.objects.hulls import hull_points
    from cagegrasp.objects.units import oriented_extents

    if obj.dimension != 3:
        return np.sort(np.asarray(obj.mesh.extents, dtype=float))
    return oriented_extents(hull_points(obj.mesh.vertices))


def _misfit(result) -> str | None:
    """Why the object does not suit the hand by size or weight, with the hint for units."""
    graspable = getattr(result.hand, "graspable", None)
    if graspable is None or result.obj.dimension != 3:
        return None
    weight = result.obj.mass * float(np.linalg.norm(result.settings.gravity))
    why = graspable(result.settings.friction).misfit(_sizes(result.obj), weight)
    if why is None:
        return None
    if result.obj.units is None:  # a built-in: its size is what it is
        return f"the object is {why}: another hand (--hand)"
    return f"the object is {why}: are the units right? ({_units(result)}; --units)"


def _units(result) -> str:
    u = result.obj.units
    return "a built-in, in metres" if u is None else f"read as {u.unit} ({u.basis})"


def diagnose(result) -> list[str]:
    """Warnings about a :class:`~cagegrasp.planner.planning.PlanResult` (may be empty), each
    true of this plan and naming its dominant cause with a next step."""
    s = result.settings
    out = []
    passed = len(result.grasps) + sum(
        n for k, n in result.failures.items() if k.startswith(("grasp", "evaluation"))
    )
    short = passed < s.samples and s.points is None
    dom = dominant_rejection(result.rejected)
    if short or result.sampling_stopped:
        head = (
            f"sampling stopped at --sample-time {s.sample_time_s:g} s: "
            if result.sampling_stopped
            else ""
        )
        line = (
            f"{head}only {passed} of {s.samples} placements passed the checks in "
            f"{result.candidates} attempts"
        )
        if dom is not None:
            reason, n = dom
            share = 100.0 * n / max(result.candidates, 1)
            line += f"; {share:.0f} % rejected as {reason}: {REJECTION_ADVICE.get(reason, '')}"
        misfit = _misfit(result) if passed == 0 else None  # else some part of it fits
        if misfit is not None:
            line += f"; {misfit}"
        if result.sampling_stopped:
            line += " (or a larger --sample-time)"
        out.append(line)
    if result.grasps and result.holding == 0:
        out.append(_nothing_holds(result))
    edge = _edge_only_share(result)
    if edge is not None:
        out.append(edge)
    if result.failures:
        why = ", ".join(f"{k} {v}" for k, v in result.failures.items())
        classes = {k.split(": ", 1)[-1] for k in result.failures}
        if classes - _OUR_ERRORS:
            what = "an internal error: please report it with the command line"
        elif "SolverError" in classes:
            what = "a solver failed or ran past --time-limit (a larger one may let them finish)"
        else:
            what = "see each grasp's error"
        out.append(f"{result.failed} candidates failed ({why}), the others are ranked: {what}")
    return out


#: The share of the kept grasps with a pad touching on its edge only above which the plan
#: warns: most of them then touch where the object can roll about a pad's edge.
EDGE_ONLY_WARN_SHARE = 0.5


def _edge_only_share(result) -> str | None:
    """A warning when most of the kept gripper grasps have a pad that touches on its edge or
    corner only (:class:`~cagegrasp.planner.hands.gripper_closing.PatchQuality`), else ``None``."""
    kind = hand_kind(result.hand)
    kept = [p for p in (kind.patches(pg.candidate) for pg in result.top) if p is not None]
    if not kept:
        return None
    edgy = sum(1 for patches in kept if any(p.edge_only for p in patches))
    if edgy <= EDGE_ONLY_WARN_SHARE * len(kept):
        return None
    return (
        f"{edgy} of the {len(kept)} grasps kept have a pad touching on its edge or corner "
        "only (fingers[].patch.edge_only): the object can roll about that edge when lifted; "
        "more --samples, or another --pose, may find flatter contacts"
    )


def _nothing_holds(result) -> str:
    """The one line of a plan where no evaluated grasp holds: why, and what to try."""
    obj, hand, s = result.obj, result.hand, result.settings
    head = f"no grasp holds among the {len(result.grasps)} evaluated: "
    weight = obj.mass * float(np.linalg.norm(s.gravity))
    kind = hand_kind(hand)
    carry = kind.carry(s.friction)
    if carry is not None and weight > carry[0]:
        return (
            head + f"a {weight:.3g} N object, the grip carries at most {carry[1]} = "
            f"{carry[0]:.3g} N: a stronger hand (--tau-max), a lighter object (--mass, "
            f"--density), or check the units ({_units(result)})"
        )
    misfit = _misfit(result)
    if misfit is not None:
        return head + misfit
    pinch = kind.pinch_note([g.candidate for g in result.grasps])
    if pinch is not None:
        return head + pinch
    return (
        head + f"the contacts found cannot balance its {weight:.3g} N weight with mu "
        f"{s.friction:g}: more --samples, another hand, or --mu if the surfaces allow it"
    )
