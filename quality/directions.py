"""Sets of disturbance directions ``l_i`` (unit vectors in the scaled wrench space)."""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.quality.limits import MAX_DIRECTIONS

__all__ = ["direction_label", "paper_directions", "parse_directions", "uniform_directions"]

_AXIS_NAMES = {3: ("x", "y", "mz"), 6: ("x", "y", "z", "mx", "my", "mz")}


def paper_directions(dimension: int) -> np.ndarray:
    """The paper's direction sets, in the paper's order.

    Parameters
    ----------
    dimension : int
        2 (section 4.1: 14 directions) or 3 (section 4.2: 76 directions).

    Returns
    -------
    l : ndarray, shape (14, 3) or (76, 6)
        First the signed unit axes ``+e1, -e1, +e2, -e2, ...``, then every
        ``(+-1, ..., +-1) / sqrt(nw)`` in ``itertools.product((1, -1), repeat=nw)`` order.
    """
    nw = _nw(dimension)
    axes = []
    for k in range(nw):
        for sign in (1.0, -1.0):
            e = np.zeros(nw)
            e[k] = sign
            axes.append(e)
    corners = np.array(list(itertools.product((1.0, -1.0), repeat=nw))) / np.sqrt(nw)
    return np.vstack([np.array(axes), corners])


def uniform_directions(count: int, dimension: int, seed: int = 0) -> np.ndarray:
    """``count`` directions spread uniformly over the unit sphere of the wrench space.

    Parameters
    ----------
    count : int
        Number of directions, >= 1.
    dimension : int
        2 (directions in R^3: a Fibonacci lattice, deterministic) or 3 (directions in R^6:
        normalised Gaussian samples from ``numpy.random.default_rng(seed)``).
    seed : int
        Seed of the 6D set; the same seed gives the same set.

    Returns
    -------
    l : ndarray, shape (count, nw)
    """
    nw = _nw(dimension)
    if isinstance(count, bool) or int(count) != count or not 1 <= count <= MAX_DIRECTIONS:
        raise InputError(
            f"uniform directions: count must be an integer 1-{MAX_DIRECTIONS}, got {count!r}"
        )
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise InputError(f"uniform directions: seed must be an integer >= 0, got {seed!r}")
    count = int(count)
    if nw == 3:
        i = np.arange(count) + 0.5
        z = 1.0 - 2.0 * i / count
        r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
        phi = np.pi * (1.0 + np.sqrt(5.0)) * i
        return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    g = np.random.default_rng(seed).standard_normal((count, nw))
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def parse_directions(value, dimension: int) -> np.ndarray:
    """Directions from ``"paper"``, ``"uniform:N"``, ``"uniform:N:SEED"`` or an array.

    Parameters
    ----------
    value : str or array_like, shape (K, nw)
        Given vectors are normalised; a zero or non-finite vector is an error.
    dimension : int
        2 or 3.

    Returns
    -------
    l : ndarray, shape (K, nw)
    """
    nw = _nw(dimension)
    if isinstance(value, str):
        if value == "paper":
            return _paper_read_only(dimension)
        parts = value.split(":")
        if parts[0] == "uniform" and len(parts) in (2, 3):
            try:
                nums = [int(x) for x in parts[1:]]
            except ValueError:
                nums = None
            if nums:
                return uniform_directions(nums[0], dimension, *(nums[1:]))
        raise InputError(
            f"directions: expected 'paper', 'uniform:N', 'uniform:N:SEED' or a list of "
            f"{nw}-vectors, got {value!r}"
        )
    if isinstance(value, list | tuple) and any(
        isinstance(x, bool) for row in value if isinstance(row, list | tuple) for x in row
    ):
        raise InputError("directions: expected numbers, got true/false")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"directions: expected a list of {nw}-vectors") from None
    if arr.ndim != 2 or arr.shape[1] != nw or arr.shape[0] == 0:
        raise InputError(f"directions: expected a non-empty list of {nw}-vectors, got {arr.shape}")
    if arr.shape[0] > MAX_DIRECTIONS:
        raise InputError(f"directions: {arr.shape[0]} is more than the limit of {MAX_DIRECTIONS}")
    if not np.all(np.isfinite(arr)):
        raise InputError("directions: not finite")
    scale = np.abs(arr).max(axis=1)  # divide out the largest component: no over- or underflow
    bad = np.flatnonzero(~(scale > 0))  # a direction however short is one; zeros are none
    if bad.size:
        raise InputError(f"directions[{int(bad[0])}]: zero vector")
    arr = arr / scale[:, None]
    return arr / np.linalg.norm(arr, axis=1, keepdims=True)


@lru_cache(maxsize=2)
def _paper_read_only(dimension: int) -> np.ndarray:
    """:func:`paper_directions`, computed once per dimension and read-only (every grasp of
    a plan asks for them)."""
    out = paper_directions(dimension)
    out.flags.writeable = False
    return out


def direction_label(l_i: np.ndarray) -> str:
    """A short readable name: ``+x``, ``-mz``, or the rounded components."""
    l_i = np.asarray(l_i, dtype=float)
    return _label(l_i.tobytes(), l_i.shape[0])


@lru_cache(maxsize=4096)
def _label(raw: bytes, n: int) -> str:
    """:func:`direction_label` of a direction given by its bytes (cached: the same few
    directions are labelled for every grasp)."""
    l_i = np.frombuffer(raw, dtype=float, count=n)
    names = _AXIS_NAMES[l_i.shape[0]]
    nz = np.flatnonzero(np.abs(l_i) > 1e-12)
    if nz.size == 1 and abs(abs(l_i[nz[0]]) - 1.0) < 1e-12:
        return ("+" if l_i[nz[0]] > 0 else "-") + names[nz[0]]
    if np.allclose(np.abs(l_i), np.abs(l_i[0])) and abs(l_i[0]) > 0:
        return "(" + "".join("+" if x > 0 else "-" for x in l_i) + ")/sqrt" + str(l_i.shape[0])
    return "(" + ", ".join(f"{x:+.2f}" for x in l_i) + ")"


def _nw(dimension: int) -> int:
    if dimension not in (2, 3):
        raise InputError(f"dimension must be 2 or 3, got {dimension!r}")
    return 3 if dimension == 2 else 6
