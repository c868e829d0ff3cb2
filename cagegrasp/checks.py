"""Checks of values read from users' files, safe for any Python value.

``math.isfinite(10**400)`` raises ``OverflowError``; these answer ``False`` instead, so that a
check refuses such a value with its own one-line message.
"""

from __future__ import annotations

import math
import sys

__all__ = ["is_finite_number", "is_integer", "short_repr"]


def is_finite_number(value) -> bool:
    """A finite ``int`` or ``float`` (not a ``bool``) within the floating-point range."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    if isinstance(value, int):
        return abs(value) <= sys.float_info.max
    return math.isfinite(value)


def is_integer(value, low: int | None = None, high: int | None = None) -> bool:
    """An ``int`` (not a ``bool``) with ``low <= value <= high`` (``None``: no bound)."""
    if isinstance(value, bool) or not isinstance(value, int):
        return False
    return (low is None or value >= low) and (high is None or value <= high)


def short_repr(value, limit: int = 40) -> str:
    """``repr(value)`` for a message, at most ``limit`` characters (an integer of 400 digits
    would fill the screen)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
