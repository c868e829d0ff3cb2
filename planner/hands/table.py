"""The table of hand kinds: which :class:`~cagegrasp.planner.hands.base.HandKind` implements
a hand model, by its ``kind``.  The one place the code tells hand kinds apart."""

from __future__ import annotations

from cagegrasp.errors import InputError
from cagegrasp.planner.hands.base import HandKind
from cagegrasp.planner.hands.fingertips import Fingertips
from cagegrasp.planner.hands.gripper import ParallelGripper
from cagegrasp.planner.hands.urdf import UrdfHand

__all__ = ["HAND_KINDS", "hand_kind"]

#: The implementation of each hand model ``kind``.
HAND_KINDS: dict[str, type[HandKind]] = {
    Fingertips.kind: Fingertips,
    ParallelGripper.kind: ParallelGripper,
    UrdfHand.kind: UrdfHand,
}


def hand_kind(hand) -> HandKind:
    """The hand kind of a hand model, bound to it.

    Raises
    ------
    InputError
        A model whose ``kind`` no implementation has.
    """
    cls = HAND_KINDS.get(getattr(hand, "kind", None))  # type: ignore[arg-type]
    if cls is None:
        kinds = ", ".join(HAND_KINDS)
        raise InputError(
            f"hand {getattr(hand, 'name', hand)!r}: kind {getattr(hand, 'kind', None)!r} is "
            f"not a hand kind ({kinds})"
        )
    return cls(hand)
