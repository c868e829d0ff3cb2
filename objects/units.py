"""The unit of a mesh file's coordinates: given, said by the file, or read off the hand.

Mesh files rarely say their unit, and a wrong one is a silent disaster (a 20 mm cube read as
20 cm gives no grasp; a part drawn in inches comes out 2.54 times too small).  ``--units
auto`` decides, in this order, and says which rule decided (:class:`UnitReading`):

1. **The file.**  glTF and GLB are in metres by their specification; a unit written in the
   file's header or comments (``# units: mm`` in an OBJ, ``comment units mm`` in a PLY,
   ``UNITS=in`` in an STL header) is taken as written.
2. **The hand.**  Each reading of the file (mm, cm, m, in) gives an object of some size and
   weight; the readings in which the object is a plausible one for the hand in use
   (:class:`Graspable`: it fits between the fingers, it is not a speck beside them, the grip can
   carry it) are kept.  One left: that one.
3. **The format's convention**, among the readings kept (or all of them when none is): STL
   files come from CAD, which writes millimetres; an OBJ or PLY written by Blender is in
   metres.
4. **The size**: of several readings that fit, the one whose size is nearest the hand's
   typical object (:attr:`Graspable.typical_m`); when none fits and the format has no
   convention, the old rule (up to 1 unit across: m, up to 100: cm, beyond: mm).

Without a hand (the API's ``load_mesh`` called alone) a hand-sized object
(:data:`HAND_SIZED`) stands in for the hand's test.

Sizes are those of the mesh's oriented bounding box (a rod lying diagonally in its file is as
thin as it is); weights use the convex hull's volume (an upper bound: the file may not be a
closed solid yet) at the density given (1000 kg/m^3 by default) or the mass given.  Both come
from a hull of bounded size (:mod:`cagegrasp.objects.hulls`).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

import numpy as np

from cagegrasp.errors import InputError

__all__ = [
    "GRAVITY_M_S2",
    "UNITS",
    "UNIT_NAMES",
    "Graspable",
    "UnitReading",
    "declared_unit",
    "oriented_extents",
    "read_units",
    "size_rule",
]

#: Length of one file unit, m.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}

#: How a unit is said in messages.
UNIT_NAMES = {"m": "m", "cm": "cm", "mm": "mm", "in": "in"}

#: The readings ``--units auto`` weighs against the hand, smallest unit first.
CANDIDATE_UNITS = ("mm", "cm", "in", "m")

#: Standard gravity, m/s^2 (the weight of a reading).
GRAVITY_M_S2 = 9.81

#: ``--units auto`` without a hand (and when no reading fits one and the format has no
#: convention): a file whose extent is at most 1 unit is read as metres, up to 100 as
#: centimetres, beyond as millimetres.  Hand-graspable objects are a few cm to a few dm
#: across: a 2 "m" mug is centimetres, a 150 "m" one millimetres.
AUTO_UNIT_LIMITS = ((1.0, "m"), (100.0, "cm"), (float("inf"), "mm"))

#: Bytes of a file's beginning searched for a unit (headers and leading comments).
HEADER_BYTES = 65536

_UNIT_WORDS = {
    "mm": "mm",
    "millimeter": "mm",
    "millimeters": "mm",
    "millimetre": "mm",
    "millimetres": "mm",
    "cm": "cm",
    "centimeter": "cm",
    "centimeters": "cm",
    "centimetre": "cm",
    "centimetres": "cm",
    "m": "m",
    "meter": "m",
    "meters": "m",
    "metre": "m",
    "metres": "m",
    "in": "in",
    "inch": "in",
    "inches": "in",
}

#: ``unit: mm``, ``units = inches``, ``UNITS=mm``, ``units in mm``, ``unit "millimeter"``.
_UNIT_PATTERN = re.compile(
    r"\bunits?\s*(?:[:=]\s*|(?:in|are|is)\s+)?[\"']?("
    + "|".join(sorted(_UNIT_WORDS, key=len, reverse=True))
    + r")\b",
    re.IGNORECASE,
)

#: The comment or header lines of each text format where a unit may be written.
_COMMENT_PREFIXES = {
    "obj": ("#",),
    "off": ("#",),
    "ply": ("comment", "obj_info"),
    "stl": ("solid",),
}


@dataclass(frozen=True)
class Graspable:
    """What a hand can plausibly grasp: the test a reading of a file's units must pass.

    Attributes
    ----------
    what : str
        The hand's limit in words, for messages (``"the franka's 80 mm stroke"``).
    max_width_m : float
        The object's narrowest extent must be at most this, m (it fits between the fingers).
    min_size_m : float
        Its largest extent must be at least this, m (not a speck beside the fingers).
    typical_m : float
        A typical object's largest extent for this hand, m (of several readings that fit, the
        nearest to it wins).
    max_weight_n : float or None
        What the grip can carry, N (``None``: no simple bound).
    """

    what: str
    max_width_m: float
    min_size_m: float
    typical_m: float
    max_weight_n: float | None = None

    def misfit(self, extents_m: np.ndarray, weight_n: float | None) -> str | None:
        """Why an object of these sizes does not suit the hand, or ``None`` if it does.

        Parameters
        ----------
        extents_m : ndarray, shape (3,)
            Oriented-bounding-box sides, m, ascending.
        weight_n : float or None
            Its weight, N.
        """
        narrow, large = float(extents_m[0]), float(extents_m[-1])
        if narrow > self.max_width_m:
            return f"{_length(narrow)} at its narrowest, wider than {self.what}"
        if large < self.min_size_m:
            return f"{_length(large)} across, a speck beside {self.what}"
        if self.max_weight_n is not None and weight_n is not None and weight_n > self.max_weight_n:
            return (
                f"{weight_n / GRAVITY_M_S2:.3g} kg, more than the grip carries "
                f"({self.max_weight_n:.3g} N)"
            )
        return None


#: What a hand can grasp when no hand is known (the API without one): an object of 5 mm to
#: 0.5 m across its narrowest side, 0.1 m typical.
HAND_SIZED = Graspable(
    what="a hand-sized object (5 mm to 0.5 m)",
    max_width_m=0.5,
    min_size_m=0.005,
    typical_m=0.1,
)


@dataclass(frozen=True)
class UnitReading:
    """How a mesh file's coordinates were read.

    Attributes
    ----------
    unit : {"m", "cm", "mm", "in"}
    basis : {"given", "file", "hand", "format", "size"}
        Which rule decided (the module docstring's order); ``given``: ``--units``.
    reason : str
        The rule's words (``"STL; the only reading that fits the franka's 80 mm stroke"``).
    extents : tuple of 3 floats
        The oriented bounding box's sides in file units (times ``--scale``), ascending.
    """

    unit: str
    basis: str
    reason: str
    extents: tuple[float, float, float]

    @property
    def guessed(self) -> bool:
        """Whether ``--units auto`` decided (not ``--units``)."""
        return self.basis != "given"

    def message(self) -> str:
        """The one line a run that guessed prints on stderr, e.g. ``read as mm: 20 x 20 x 20
        units -> 20 x 20 x 20 mm (STL; the only reading that fits the franka's 80 mm
        stroke); --units to override``."""
        units = " x ".join(_figure(x) for x in self.extents)
        metres = [x * UNITS[self.unit] for x in self.extents]
        return (
            f"read as {UNIT_NAMES[self.unit]}: {units} units -> {_lengths(metres)} "
            f"({self.reason}); --units to override"
        )

    def to_dict(self) -> dict:
        """JSON form (the grasps document's ``object.units``)."""
        return {
            "unit": self.unit,
            "basis": self.basis,
            "reason": self.reason,
            "extents_in_units": list(self.extents),
        }

    @classmethod
    def from_dict(cls, data, where: str = "units") -> UnitReading:
        """The inverse of :meth:`to_dict`, checking every field."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected an object")
        unit, basis, reason = data.get("unit"), data.get("basis"), data.get("reason")
        if unit not in UNITS:
            raise InputError(f"{where}.unit: one of {', '.join(UNITS)}, got {unit!r}")
        if basis not in ("given", "file", "hand", "format", "size"):
            raise InputError(f"{where}.basis: given, file, hand, format or size, got {basis!r}")
        if not isinstance(reason, str):
            raise InputError(f"{where}.reason: expected a string")
        ext = data.get("extents_in_units")
        if not (
            isinstance(ext, list)
            and len(ext) == 3
            and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in ext
            )
        ):
            raise InputError(f"{where}.extents_in_units: expected 3 finite numbers")
        x, y, z = (float(v) for v in ext)
        return cls(unit, basis, reason, (x, y, z))


def size_rule(extent: float) -> str:
    """The unit of :data:`AUTO_UNIT_LIMITS` for a file of this extent (file units)."""
    for limit, unit in AUTO_UNIT_LIMITS:
        if extent <= limit:
            return unit
    return "mm"  # pragma: no cover - the last limit is infinite


def declared_unit(path: str) -> tuple[str, str] | None:
    """The unit a file says it is in, and how it says it, or ``None``.

    glTF and GLB are metres by their specification; STL, OBJ, PLY and OFF files are searched
    for a unit in their header and comment lines (the first :data:`HEADER_BYTES`)."""
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext in ("gltf", "glb"):
        return "m", f"{ext.upper()}: metres by the glTF specification"
    prefixes = _COMMENT_PREFIXES.get(ext)
    if prefixes is None:
        return None
    try:
        with open(path, "rb") as fh:
            head = fh.read(HEADER_BYTES)
    except OSError:
        return None
    if ext == "stl" and not head[:5].lower() == b"solid":
        lines = [head[:80]]  # a binary STL's 80-byte header
    else:
        lines = [ln.strip() for ln in head.splitlines()]
        lines = [ln for ln in lines if ln.lower().startswith(tuple(p.encode() for p in prefixes))]
    for raw in lines:
        text = raw.decode("latin-1", errors="replace")
        found = _UNIT_PATTERN.search(text)
        if found:
            unit = _UNIT_WORDS[found.group(1).lower()]
            said = " ".join(text.split())
            said = said if len(said) <= 60 else said[:57] + "..."
            return unit, f"{ext.upper()}: the file says {said!r}"
    return None


def _writer_convention(path: str, ext: str) -> tuple[str, str] | None:
    """The unit of the format's convention, or ``None``: STL (CAD) millimetres, an OBJ or
    PLY written by Blender metres."""
    if ext == "stl":
        return "mm", "STL, by CAD's convention in mm"
    if ext in ("obj", "ply"):
        try:
            with open(path, "rb") as fh:
                head = fh.read(4096)
        except OSError:
            return None
        if b"blender" in head.lower():
            return "m", f"{ext.upper()} written by Blender, whose unit is the metre"
    return None


def oriented_extents(hull: np.ndarray) -> np.ndarray:
    """Sides of the minimum-volume oriented bounding box of points (e.g. of
    :func:`~cagegrasp.objects.hulls.hull_points`), ascending, in their units."""
    import trimesh

    try:
        _, ext = trimesh.bounds.oriented_bounds(hull)
    except Exception:  # flat or degenerate point sets: the axis-aligned box says enough
        ext = np.ptp(hull, axis=0)
    return np.sort(np.asarray(ext, dtype=float))


def _hull_volume(hull: np.ndarray) -> float | None:
    """Volume of the convex hull of points, ``None`` if it has none."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(hull).volume)
    except (QhullError, ValueError):
        return None


def read_units(
    path: str,
    vertices: np.ndarray,
    given: str = "auto",
    scale=1.0,
    graspable: Graspable | None = None,
    mass: float | None = None,
    density: float | None = None,
) -> UnitReading:
    """Decide the unit of a mesh file's coordinates (the module docstring's rules).

    Parameters
    ----------
    path : str
        The file (its format and header are read).
    vertices : ndarray, shape (V, 3)
        Its vertices, file units.
    given : {"auto", "m", "cm", "mm", "in"}
        ``--units``.
    scale : float or ndarray, shape (3,)
        ``--scale``, applied after the unit.
    graspable : Graspable, optional
        The hand in use (rule 2); ``None``: :data:`HAND_SIZED` stands in (basis ``size``).
    mass : float, optional
        kg, as given (the weight of every reading).
    density : float, optional
        kg/m^3, as given (default 1000).

    Returns
    -------
    UnitReading
    """
    from cagegrasp.objects.hulls import hull_points

    hull = hull_points(np.asarray(vertices, dtype=float) * np.asarray(scale, dtype=float))
    ex, ey, ez = (float(x) for x in oriented_extents(hull))
    extents = (ex, ey, ez)
    if given != "auto":
        return UnitReading(given, "given", "--units", extents)
    said = declared_unit(path)
    if said is not None:
        return UnitReading(said[0], "file", said[1], extents)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    convention = _writer_convention(path, ext)
    basis = "hand"
    if graspable is None:
        graspable, basis = HAND_SIZED, "size"
    volume = _hull_volume(hull)
    rho = 1000.0 if density is None else float(density)

    def weight(u: str) -> float | None:
        if mass is not None:
            return float(mass) * GRAVITY_M_S2
        return None if volume is None else volume * UNITS[u] ** 3 * rho * GRAVITY_M_S2

    sizes = np.asarray(extents)
    fits = [u for u in CANDIDATE_UNITS if graspable.misfit(sizes * UNITS[u], weight(u)) is None]
    what = graspable.what
    if len(fits) == 1:
        return UnitReading(
            fits[0], basis, f"{ext.upper()}; the only reading that fits {what}", extents
        )
    if fits:
        if convention is not None and convention[0] in fits:
            return UnitReading(convention[0], "format", f"{convention[1]}; fits {what}", extents)
        best = min(fits, key=lambda u: abs(math.log(sizes[-1] * UNITS[u] / graspable.typical_m)))
        others = ", ".join(u for u in fits if u != best)
        return UnitReading(
            best, basis, f"{ext.upper()}; fits {what} best (so would {others})", extents
        )
    nothing = f"; no reading fits {what}"
    if convention is not None:
        return UnitReading(convention[0], "format", convention[1] + nothing, extents)
    unit = size_rule(extents[-1]) if math.isfinite(extents[-1]) else "m"
    rule = {"m": "at most 1", "cm": "1 to 100", "mm": "over 100"}[unit]
    return UnitReading(unit, "size", f"{ext.upper()}, {rule} units across{nothing}", extents)


def _figure(x: float) -> str:
    return f"{x:.3g}"


def _length(x_m: float) -> str:
    """A length in the unit that reads best (mm below 10 cm, cm below 1 m, else m)."""
    if x_m < 0.1:
        return f"{x_m * 1e3:.3g} mm"
    if x_m < 1.0:
        return f"{x_m * 1e2:.3g} cm"
    return f"{x_m:.3g} m"


def _lengths(xs_m) -> str:
    """Several lengths in one unit (that of the largest)."""
    big = max(xs_m)
    unit, f = ("mm", 1e3) if big < 0.1 else ("cm", 1e2) if big < 1.0 else ("m", 1.0)
    return " x ".join(f"{x * f:.3g}" for x in xs_m) + f" {unit}"
