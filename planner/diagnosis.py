"""Why a plan found little: one line per reason, for the table and the document.

The checks look for the usual causes: an object too big for the gripper or too heavy for the
hand (most often a unit mistake: centimetres read as metres), pads that touch at single points
(two point contacts cannot resist a torque about the line through them), and a sampler that
could not find the placements asked for.
"""

from __future__ import annotations

import numpy as np

from cagegrasp import errors
from cagegrasp.objects.gripper import GripperModel

__all__ = ["diagnose"]

#: The project's own error classes: a failure of another class is a bug.
_OUR_ERRORS = frozenset(n for n in errors.__all__ if n[:1].isupper())


def diagnose(result) -> list[str]:
    """Warnings about a :class:`~cagegrasp.planner.planning.PlanResult` (may be empty)."""
    obj, hand, s = result.obj, result.hand, result.settings
    out = []
    weight = obj.mass * float(np.linalg.norm(s.gravity))
    units = f"{obj.mass:.4g} kg, {max(obj.mesh.extents):.3g} m across - are the units right?"
    if isinstance(hand, GripperModel):
        narrow = float(np.min(obj.mesh.extents))
        if narrow > hand.stroke:
            out.append(
                f"the object is {narrow:.3g} m across at its narrowest, the gripper opens "
                f"{hand.stroke:.3g} m: nothing fits between the fingers ({units})"
            )
        if hand.tau_max is not None:
            grip = 2.0 * s.friction * hand.tau_max
            if weight > grip:
                out.append(
                    f"the pinch cannot carry the weight: a {weight:.3g} N object, at most 2 x "
                    f"mu {s.friction:g} x {hand.tau_max:g} N = {grip:.3g} N by friction "
                    f"({units})"
                )
    elif getattr(hand, "kind", None) == "urdf":
        pass  # joint torques: no simple bound on the grip from the limits alone
    elif hand.tau_max is not None and weight > hand.fingers * hand.tau_max:
        out.append(
            f"the grip cannot balance the weight: a {weight:.3g} N object, {hand.fingers} "
            f"fingers x {hand.tau_max:g} N ({units})"
        )
    if len(result.grasps) < s.samples and s.points is None:
        rej = ", ".join(f"{k} {v}" for k, v in result.rejected.items() if v) or "none"
        out.append(
            f"only {len(result.grasps)} of {s.samples} placements passed the collision checks "
            f"in {result.candidates} attempts (rejected: {rej})"
        )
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
    if result.grasps and result.holding == 0:
        pinch = isinstance(hand, GripperModel) and all(
            all(len(g.candidate.finger_contacts(k)) == 1 for k in range(2)) for g in result.grasps
        )
        if pinch:
            out.append(
                "no grasp holds: every pinch touched at one point per pad, and two point "
                "contacts cannot resist a torque about the jaw axis (try a larger --compliance)"
            )
        else:
            out.append(f"no grasp holds among the {len(result.grasps)} evaluated")
    return out
