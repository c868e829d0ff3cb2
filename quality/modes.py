"""Displacement modes ``(B, S)`` (paper eqs. 7-9): encoding, force constraints, dominance.

A mode gives each contact a *state*: ``b = 0`` (no displacement) or ``b = 1`` with one sign
``s_m in {-1, 0, +1}`` per tangent, not all zero.  2D has 3 states per contact, 3D has 9.

For the force LP a state is a constraint on each tangential force ``t_m . f``, written as a
*code*:

========  =========================  ===========================================
code      state of the tangent        constraint on ``t_m . f``
========  =========================  ===========================================
ZERO      ``b = 0``                   ``= 0`` (eq. 8: no friction without slip)
PLUS      ``b = 1, s = +1``           ``<= 0`` (eq. 7: friction opposes the slip)
MINUS     ``b = 1, s = -1``           ``>= 0``
FREE      ``b = 1, s = 0``            none
========  =========================  ===========================================

Mode ``A`` is *dominated* by mode ``B`` when, tangent by tangent, ``A`` is ZERO, or equal to
``B``, or ``B`` is FREE: then ``B``'s force set contains ``A``'s, and if ``B`` is feasible ``A``
can never give a larger robustness value.  The fast path's search
(:mod:`cagegrasp.quality.search`) applies this to whole sets of modes: the join of their codes
(ZERO < PLUS, MINUS < FREE) bounds them all.

Modes print as one token per contact: ``.`` for ``b = 0``, otherwise one of ``+ - 0`` per
tangent, e.g. ``"+ . -"`` (2D) or ``". +0 -+"`` (3D).
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np

__all__ = [
    "CODE_LOWER",
    "CODE_UPPER",
    "FREE",
    "MINUS",
    "PLUS",
    "ZERO",
    "code_bounds",
    "contact_states",
    "mode_codes",
    "mode_string",
    "mode_vectors",
    "parse_mode",
]

ZERO, PLUS, MINUS, FREE = 0, 1, 2, 3


@cache
def contact_states(dimension: int) -> tuple[tuple[bool, tuple[int, ...]], ...]:
    """The states of one contact, ``(displaced, signs)``; state 0 is ``b = 0``.

    2D: ``b = 0``, ``s = +1``, ``s = -1``.  3D: ``b = 0`` then the 8 sign pairs of
    ``product((1, -1, 0), repeat=2)`` without ``(0, 0)``.
    """
    nt = dimension - 1
    states: list[tuple[bool, tuple[int, ...]]] = [(False, (0,) * nt)]
    for signs in itertools.product((1, -1, 0), repeat=nt):
        if any(signs):
            states.append((True, signs))
    return tuple(states)


@cache
def _state_codes(dimension: int) -> np.ndarray:
    codes = []
    for displaced, signs in contact_states(dimension):
        if not displaced:
            codes.append([ZERO] * len(signs))
        else:
            codes.append([{1: PLUS, -1: MINUS, 0: FREE}[s] for s in signs])
    arr = np.array(codes, dtype=np.int8)
    arr.setflags(write=False)
    return arr


def mode_codes(states: np.ndarray, dimension: int) -> np.ndarray:
    """Force codes of modes.

    Parameters
    ----------
    states : ndarray of int, shape (..., M)
        State index of each contact (into :func:`contact_states`).
    dimension : int

    Returns
    -------
    codes : ndarray of int8, shape (..., M, d - 1)
    """
    return _state_codes(dimension)[np.asarray(states, dtype=int)]


#: Bounds on a tangential force ``t . f`` per code ZERO, PLUS, MINUS, FREE.
CODE_LOWER = np.array([0.0, -np.inf, 0.0, -np.inf])
CODE_UPPER = np.array([0.0, 0.0, np.inf, np.inf])


def code_bounds(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds on the tangential forces ``t_m . f`` for the given codes.

    Parameters
    ----------
    codes : ndarray of int, any shape

    Returns
    -------
    lower, upper : ndarray of float, same shape (``-inf`` / ``inf`` where unbounded)
    """
    codes = np.asarray(codes, dtype=int)
    return CODE_LOWER[codes], CODE_UPPER[codes]


def mode_vectors(states, dimension: int) -> tuple[np.ndarray, np.ndarray]:
    """The paper's ``B`` and ``S`` of a mode as vectors.

    Returns
    -------
    b : ndarray, shape (M,)
        1.0 where the contact is displaced.
    s : ndarray, shape (M (d-1),)
        Slip signs per tangent (0 where ``b = 0``).
    """
    table = contact_states(dimension)
    states = np.asarray(states, dtype=int)
    b = np.array([float(table[st][0]) for st in states.tolist()])
    s = np.array([x for st in states.tolist() for x in table[st][1]], dtype=float)
    return b, s


def mode_string(states, dimension: int) -> str:
    """Readable mode: one token per contact, ``.`` for no displacement (see module doc)."""
    table = contact_states(dimension)
    tokens = []
    for s in np.asarray(states, dtype=int).tolist():
        displaced, signs = table[s]
        tokens.append("".join("+-0"[(1, -1, 0).index(x)] for x in signs) if displaced else ".")
    return " ".join(tokens)


def parse_mode(text: str, dimension: int) -> np.ndarray:
    """Inverse of :func:`mode_string`: state indices, shape (M,)."""
    table = contact_states(dimension)
    lookup = {mode_string([i], dimension): i for i in range(len(table))}
    try:
        return np.array([lookup[tok] for tok in text.split()], dtype=int)
    except KeyError as exc:
        raise ValueError(f"not a {dimension}D mode token: {exc.args[0]!r}") from None
