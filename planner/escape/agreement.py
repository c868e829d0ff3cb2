"""Whether the robustness measure and the escape search tell the same story.

The search is geometric, so it is compared with the measure's geometric verdict: the grasp
evaluated with every finger position-controlled (rigid, ``tau_max = inf``) and without friction
(with friction, rigid fingers squeezing without bound would block everything), where
``z_i = inf`` means the fingers block direction ``i`` outright.  The measure is first order
(it looks at the first instant of a motion), the search is exact (it moves the object along
whole paths), so three outcomes are possible:

``agree``
    Blocked in every direction and no escape found; or some direction free (or the rigid
    grasp does not hold) and an escape found.
``consistent``
    Some direction free to first order, yet no escape found: the object may be caged at
    second order (the paper's complete cage, Fig. 2(e): a small rotation of the square is free
    to first order, and the corners block it at second order), or the search budget was too
    small.  Not a contradiction.
``contradiction``
    Blocked in every direction, yet an escape path found.  A first-order block cannot be left
    along any path, so only a bug in one of the two can cause this.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from cagegrasp.quality import Finger, Grasp, robustness

__all__ = ["OUTCOMES", "Agreement", "agreement", "rigid_frictionless"]

OUTCOMES = ("agree", "consistent", "contradiction")


@dataclass(frozen=True)
class Agreement:
    """The comparison of one grasp's escape search with the measure.

    Attributes
    ----------
    outcome : {"agree", "consistent", "contradiction"}
    reason : str
    rigid_holds : bool
        Whether the rigid, frictionless grasp holds the object.
    rigid_blocked_directions, directions : int
        Directions blocked outright by the rigid, frictionless fingers, of all directions.
    """

    outcome: str
    reason: str
    rigid_holds: bool
    rigid_blocked_directions: int
    directions: int

    def to_dict(self) -> dict:
        """JSON form."""
        return asdict(self)


def rigid_frictionless(grasp: Grasp) -> Grasp:
    """The same contacts and joints with every joint position-controlled and ``mu = 0``."""
    fingers = [
        Finger(f.contacts, f.jacobians, [float("inf")] * f.num_joints, f.name)
        for f in grasp.fingers
    ]
    return Grasp(fingers, grasp.mass, grasp.inertia, grasp.known_wrench, 0.0, grasp.cone_edges)


def agreement(grasp: Grasp, escaped: bool, directions="paper") -> Agreement:
    """Compare an escape search's outcome with the measure's geometric verdict.

    Parameters
    ----------
    grasp : Grasp
        The grasp as evaluated (its finger limits and friction are replaced).
    escaped : bool
        Whether the search found an escape path.
    directions : str or array_like
        The disturbance directions of the comparison.
    """
    rigid = robustness(rigid_frictionless(grasp), directions)
    total = len(rigid.profile)
    blocked = int(rigid.blocked.sum()) if rigid.holds else 0
    if rigid.holds and blocked == total:
        if escaped:
            return Agreement(
                "contradiction",
                "rigid frictionless fingers block every direction, yet an escape path was "
                "found: one of the two is wrong",
                True,
                blocked,
                total,
            )
        return Agreement(
            "agree",
            "rigid frictionless fingers block every direction and no escape was found",
            True,
            blocked,
            total,
        )
    free = (
        f"rigid frictionless fingers leave {total - blocked} of {total} directions free"
        if rigid.holds
        else "rigid frictionless fingers do not hold the object"
    )
    if escaped:
        return Agreement("agree", f"{free} and an escape exists", rigid.holds, blocked, total)
    return Agreement(
        "consistent",
        f"{free} to first order, and no escape was found: possibly caged at second order, "
        "or the search budget was too small",
        rigid.holds,
        blocked,
        total,
    )
