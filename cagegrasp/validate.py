"""Validators of the values read from users' files: one vocabulary for every reader.

The readers of JSON and TOML input (grasp specs, grasps documents, hand descriptions, bench
suites) and the constructors of :mod:`cagegrasp.quality` check each field with these.  A
validator is given the value, its place ``where`` (a path such as
``grasps[2].contacts[0].normal``; empty for the top level) and, for a reader with its own class
of error, ``error`` (:class:`~cagegrasp.errors.SpecError` for grasp specs).  It returns the value
converted (a ``float``, an ``int``, a float64 array) or raises ``error`` with one line that
names the place, ``where: message`` (:meth:`~cagegrasp.errors.InputError.at`).

The predicates behind them, safe for any Python value (an integer of 400 digits, ``nan``), are
in :mod:`cagegrasp.checks`.

>>> vector([0, 1.5, 2], 3, "hand.centre")
array([0. , 1.5, 2. ])
>>> vector([0, "1"], 2, "fingers[0].joint")
Traceback (most recent call last):
...
cagegrasp.errors.InputError: fingers[0].joint[1]: expected a number, got '1'
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from cagegrasp.checks import short_repr
from cagegrasp.errors import InputError

if TYPE_CHECKING:
    from collections.abc import Set

    from numpy.typing import ArrayLike

__all__ = [
    "array",
    "check_keys",
    "direction",
    "fail",
    "floats",
    "integer",
    "matrix",
    "nonzero",
    "number",
    "optional_number",
    "required",
    "unit",
    "unit_vector",
    "vector",
]

#: Integers the fast path of :func:`vector` converts itself: those of at most 53 bits, which
#: float64 holds exactly (a larger one goes through ``float()`` and its range check).
_EXACT_INT = 2**53


def fail(where: str | None, message: str, error: type[InputError] = InputError) -> NoReturn:
    """Raise ``error`` for ``message`` about the value at ``where``.

    Parameters
    ----------
    where : str or None
        The place, e.g. ``hand.fingers[1].closing``; empty or ``None``: the input as a whole.
    message : str
        What is wrong, e.g. ``expected a number, got 'x'``.
    error : type of InputError
        The class to raise (its :meth:`~cagegrasp.errors.InputError.at` builds the line).

    Raises
    ------
    InputError
        Always: ``"where: message"`` (the message alone without a place).
    """
    raise error.at(where, message)


def required(obj: dict, key: str, where: str, error: type[InputError] = InputError) -> Any:
    """``obj[key]``, or ``missing key 'key'`` at ``where`` (the object's place).

    Parameters
    ----------
    obj : dict
    key : str
    where : str
        The place of ``obj``.
    error : type of InputError

    Returns
    -------
    object
        The value, unchecked.
    """
    if key not in obj:
        fail(where, f"missing key {key!r}", error)
    return obj[key]


def check_keys(
    obj: Any,
    allowed: Set[str],
    where: str,
    error: type[InputError] = InputError,
    *,
    name_key: bool = False,
) -> None:
    """Check that ``obj`` is a dict with no key outside ``allowed`` (a typo must not fall back
    to a default silently).

    Parameters
    ----------
    obj : object
    allowed : set of str
    where : str
        The place of ``obj``.
    error : type of InputError
    name_key : bool
        The place of an unknown key is its own (``where.key``, or ``key`` at the top level)
        rather than the object's.

    Raises
    ------
    InputError
        ``expected an object, got ...``; ``unknown key 'k' (allowed: a, b)`` for the first
        unknown key in sorted order.
    """
    if not isinstance(obj, dict):
        fail(where, f"expected an object, got {short_repr(obj)}", error)
    if obj.keys() <= allowed:  # (the common case, without building the set of unknowns)
        return
    unknown = sorted(set(obj) - allowed)
    if unknown:
        key = unknown[0]
        place = (f"{where}.{key}" if where else key) if name_key else where
        fail(place, f"unknown key {key!r} (allowed: {', '.join(sorted(allowed))})", error)


def number(value: Any, where: str, error: type[InputError] = InputError) -> float:
    """A finite number (an ``int`` or a ``float``, not a ``bool``) as a float.

    Parameters
    ----------
    value : object
    where : str
    error : type of InputError

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``expected a number, got ...``; ``number out of range`` (an integer beyond the float
        range); ``not finite: nan``.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        fail(where, f"expected a number, got {short_repr(value)}", error)
    try:
        x = float(value)
    except OverflowError:
        fail(where, "number out of range", error)
    if not math.isfinite(x):
        fail(where, f"not finite: {value!r}", error)
    return x


def optional_number(value: Any, where: str, error: type[InputError] = InputError) -> float | None:
    """``None``, or a finite number as :func:`number` checks it."""
    return None if value is None else number(value, where, error)


def integer(
    value: Any,
    where: str,
    low: int = 0,
    high: int | None = None,
    error: type[InputError] = InputError,
) -> int:
    """An ``int`` (not a ``bool``) with ``low <= value <= high``.

    Parameters
    ----------
    value : object
    where : str
    low : int
    high : int, optional
        No upper bound by default.
    error : type of InputError

    Returns
    -------
    int

    Raises
    ------
    InputError
        ``expected an integer >= low, got ...`` (with ``high``: ``an integer low-high``).
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, int)
        or value < low
        or (high is not None and value > high)
    ):
        want = f">= {low}" if high is None else f"{low}-{high}"
        fail(where, f"expected an integer {want}, got {short_repr(value)}", error)
    return value


def vector(value: Any, n: int, where: str, error: type[InputError] = InputError) -> np.ndarray:
    """A list (or tuple) of ``n`` finite numbers as a float64 array.

    A list of what JSON gives (floats, and integers float64 holds exactly) is converted at
    once, to the same values as ``float()`` of each, bit for bit (a spec's thousands of
    vectors are read at the speed of numpy); anything else is checked number by number, so
    that the message names the bad one.

    Parameters
    ----------
    value : object
    n : int
    where : str
        The vector's place; a number's is ``where[i]``.
    error : type of InputError

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    InputError
        ``expected a list of n numbers, got ...``; ``expected n numbers, got m``; a number's
        error of :func:`number`.
    """
    if not isinstance(value, list | tuple):
        fail(where, f"expected a list of {n} numbers, got {short_repr(value)}", error)
    if len(value) != n:
        fail(where, f"expected {n} numbers, got {len(value)}", error)
    for x in value:
        if type(x) is float:
            if not math.isfinite(x):
                break
        elif type(x) is not int or not -_EXACT_INT <= x <= _EXACT_INT:
            break
    else:
        return np.array(value, dtype=float)
    return np.array([number(x, f"{where}[{i}]", error) for i, x in enumerate(value)])


def floats(value: Any, n: int, where: str, error: type[InputError] = InputError) -> list[float]:
    """:func:`vector` as a list of Python floats: the same checks, errors and numbers (an
    integer's ``float()``, as numpy converts one float64 holds exactly), for a reader that
    computes on a few numbers in Python rather than on a small array.

    Raises
    ------
    InputError
        As :func:`vector`.
    """
    if not isinstance(value, list | tuple):
        fail(where, f"expected a list of {n} numbers, got {short_repr(value)}", error)
    if len(value) != n:
        fail(where, f"expected {n} numbers, got {len(value)}", error)
    out = []
    for x in value:
        if type(x) is float:
            if not math.isfinite(x):
                break
        elif type(x) is not int or not -_EXACT_INT <= x <= _EXACT_INT:
            break
        out.append(float(x))
    else:
        return out
    return [number(x, f"{where}[{i}]", error) for i, x in enumerate(value)]


def matrix(value: Any, n: int, where: str, error: type[InputError] = InputError) -> np.ndarray:
    """An ``n`` x ``n`` matrix (a list of ``n`` rows of :func:`vector`) as a float64 array.

    Raises
    ------
    InputError
        ``expected a nxn matrix, got ...``; a row's error (its place ``where[i]``).
    """
    if not isinstance(value, list) or len(value) != n:
        fail(where, f"expected a {n}x{n} matrix, got {short_repr(value)}", error)
    return np.array([vector(row, n, f"{where}[{i}]", error) for i, row in enumerate(value)])


def array(value: ArrayLike, n: int, where: str, error: type[InputError] = InputError) -> np.ndarray:
    """An array_like of ``n`` finite numbers (what a Python caller gives the constructors of
    :mod:`cagegrasp.quality`) as a float64 array.

    Raises
    ------
    InputError
        ``expected n numbers, got ...`` (not numeric, or of another shape); ``not finite: [...]``.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        fail(where, f"expected {n} numbers, got {value!r}", error)
    if arr.shape != (n,):
        fail(where, f"expected {n} numbers, got shape {arr.shape}", error)
    if not np.isfinite(arr).all():  # (the method: np.all's wrapper costs more on 3 numbers)
        fail(where, f"not finite: {arr.tolist()}", error)
    return arr


def nonzero(vec: np.ndarray, where: str, error: type[InputError] = InputError) -> np.ndarray:
    """``vec`` (finite, as :func:`vector` or :func:`array` made it) unless it is the zero
    vector: ``zero vector``, the one vector that has no direction (see :func:`unit_vector`)."""
    # (a 1-D vector's numbers by Python's truth: what ndarray.any says, without its reduction)
    if not (any(vec.tolist()) if vec.ndim == 1 else vec.any()):
        fail(where, "zero vector", error)
    return vec


def direction(vec: np.ndarray, where: str, error: type[InputError] = InputError) -> np.ndarray:
    """The unit vector along ``vec`` (finite, as :func:`vector` or :func:`array` made it), by
    :func:`unit_vector`; ``zero vector`` for the zero vector."""
    out = unit_vector(vec)
    if out is None:
        fail(where, "zero vector", error)
    return out


def unit(value: Any, n: int, where: str, error: type[InputError] = InputError) -> np.ndarray:
    """A direction: a list of ``n`` finite numbers (:func:`vector`), not all zero, as its unit
    vector (:func:`direction`)."""
    return direction(vector(value, n, where, error), where, error)


def unit_vector(arr: np.ndarray) -> np.ndarray | None:
    """``arr / |arr|`` of a 1-D array, computed without overflow or underflow (the largest
    component is divided out first), or ``None`` for the zero vector.

    A direction is a direction however short: ``[1e-160, 1e-160]``, whose squared norm
    underflows to 0, is ``[0.7071, 0.7071]``, exact to rounding, since dividing by the largest
    component is exact in the exponent and leaves components in ``[-1, 1]``.  Only a vector of
    zeros (or a non-finite one, refused before) has none."""
    # (the ndarray methods and math.sqrt of the dot product: what np.max and np.linalg.norm
    # compute for a 1-D float array, bit for bit, without their Python wrappers; the largest
    # magnitude of finite numbers by Python's max, the same number without numpy's reduction)
    values = arr.tolist() if arr.ndim == 1 else None
    if values and all(map(math.isfinite, values)):
        scale = max(map(abs, values))
    else:  # (NaN, which np.max propagates and max does not, an empty or a 2-D array)
        scale = float(np.abs(arr).max())
    if not scale > 0:
        return None
    scaled = arr / scale
    return scaled / math.sqrt(float(scaled.dot(scaled)))
