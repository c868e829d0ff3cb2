"""Contacts, fingers and grasps: the input of the robustness measure.

Frames and units: every position is in metres and relative to the object's centre of mass (the
"COM frame"); forces are in N, torques in N m, mass in kg, inertia in kg m^2.  In 2D the wrench
is ``(fx, fy, mz)``; in 3D it is ``(fx, fy, fz, mx, my, mz)``, torques about the COM.

The classes validate their input at construction (shapes, finiteness, unit vectors) and raise
:class:`cagegrasp.InputError`; everything downstream can trust them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.quality import limits
from cagegrasp.quality import tolerances as tol
from cagegrasp.quality.mechanics import cross3
from cagegrasp.validate import array, direction, unit_vector

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = ["Contact", "Finger", "Grasp", "default_tangent", "unit_vector", "wrench_dimension"]


def wrench_dimension(dimension: int) -> int:
    """Number of wrench components: 3 in 2D ``(fx, fy, mz)``, 6 in 3D."""
    return 3 if dimension == 2 else 6


def default_tangent(n: np.ndarray) -> np.ndarray:
    """A unit tangent for the unit normal ``n``.

    Parameters
    ----------
    n : ndarray, shape (2,) or (3,)
        Unit normal.

    Returns
    -------
    t : ndarray, same shape
        2D: ``n`` turned by +90 degrees.  3D: ``n`` crossed with the coordinate axis least
        aligned with it, normalised.  (In 3D the choice turns the friction pyramid about the
        normal; give tangents explicitly where that matters, e.g. for frame-independence.)
    """
    if n.shape == (2,):
        return np.array([-n[1], n[0]])
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(n)))] = 1.0
    t = cross3(n, axis)
    return t / math.sqrt(float(t.dot(t)))  # np.linalg.norm's own sum, bit for bit


def _dot_floats(a: list[float], b: list[float]) -> float:
    """The float64 dot product of two vectors of 2 or 3 numbers as numpy computes it: the
    products added left to right to 0.0, each rounded (``ndarray.dot`` on so few numbers; the
    0.0 makes a sum of zeros +0.0, as numpy's is)."""
    out = 0.0 + a[0] * b[0] + a[1] * b[1]
    return out + a[2] * b[2] if len(a) == 3 else out


def _unit_floats(values: list[float]) -> list[float]:
    """:func:`~cagegrasp.validate.unit_vector` of finite numbers, not all zero, on floats:
    the same operations (divided by the largest magnitude, then by the norm), the same
    bits."""
    scale = max(map(abs, values))
    scaled = [x / scale for x in values]
    norm = math.sqrt(_dot_floats(scaled, scaled))
    return [x / norm for x in scaled]


def _cross_floats(a: list[float], b: list[float]) -> list[float]:
    """:func:`~cagegrasp.quality.mechanics.cross3` on floats (the same operations)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return [a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0]


def _default_tangent_floats(n: list[float]) -> list[float]:
    """:func:`default_tangent` of a unit normal on floats (the same operations; in 3D the
    first axis of least ``|n_i|``, as ``np.argmin``)."""
    if len(n) == 2:
        return [-n[1], n[0]]
    mags = [abs(x) for x in n]
    axis = [0.0, 0.0, 0.0]
    axis[mags.index(min(mags))] = 1.0
    t = _cross_floats(n, axis)
    norm = math.sqrt(_dot_floats(t, t))
    return [x / norm for x in t]


def _contact_values(
    position: list[float], normal: list[float], tangent: list[float] | None = None
) -> list[float]:
    """The numbers of ``Contact(position, normal, tangent)`` of lists of floats a reader has
    checked as the constructor would (d of them, d 2 or 3, finite; the normal, and the tangent
    if given, not zero: the grasp spec's): position, unit normal and the tangents (``t1``, and
    in 3D ``t2 = n x t1``), d + d + (d - 1) d floats, bit for bit those of
    :meth:`Contact._store`, whose operations are done one by one on Python floats, each rounded
    as numpy rounds it (a float64 dot product of 2 or 3 numbers is their products summed left
    to right): a spec's contacts are read at a fraction of the cost of numpy's calls on arrays
    of 2 or 3 numbers.  :meth:`Contact._from_values` makes the contact.

    Raises
    ------
    InputError
        ``contact tangent: parallel to the normal``.
    """
    n = _unit_floats(normal)
    if tangent is None:
        t = _default_tangent_floats(n)
    else:
        t = _unit_floats(tangent)
        c = _dot_floats(t, n)
        if abs(c) > tol.MAX_TANGENT_NORMAL_COSINE:
            raise InputError("contact tangent: parallel to the normal")
        t = [a - c * b for a, b in zip(t, n, strict=True)]
        norm = math.sqrt(_dot_floats(t, t))
        t = [a / norm for a in t]
    values = position + n + t
    if len(n) == 3:
        values += _cross_floats(n, t)
    return values


@dataclass(frozen=True, eq=False)
class Contact:
    """One point contact between a finger and the object.

    Parameters
    ----------
    position : array_like, shape (d,)
        Contact point ``p`` in the COM frame, m.
    normal : array_like, shape (d,)
        Normal pointing into the object (the direction of a pushing contact force); normalised.
    tangent : array_like, shape (d,), optional
        First tangent ``t1``; made orthogonal to the normal and normalised.  Default:
        :func:`default_tangent`.  In 3D the second tangent is ``t2 = n x t1``.
    """

    position: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray | None = None  # None only before __post_init__, which sets it
    tangents: np.ndarray = field(init=False, repr=False)

    if TYPE_CHECKING:  # what the constructor takes; the fields hold the checked arrays

        def __init__(
            self, position: ArrayLike, normal: ArrayLike, tangent: ArrayLike | None = None
        ) -> None: ...

    def __post_init__(self):
        p = np.asarray(self.position, dtype=float) if self.position is not None else None
        if p is None or p.ndim != 1 or p.shape[0] not in (2, 3):
            raise InputError(f"contact position: expected 2 or 3 numbers, got {self.position!r}")
        d = p.shape[0]
        p = array(p, d, "contact position")
        n = array(self.normal, d, "contact normal")
        t = None if self.tangent is None else array(self.tangent, d, "contact tangent")
        self._store(p, n, t)

    @classmethod
    def _from_values(cls, values: list[float], d: int) -> Contact:
        """The contact of :func:`_contact_values`' numbers (dimension ``d``): its four arrays
        views of one read-only array of them."""
        arr = np.array(values)
        arr.flags.writeable = False
        contact = object.__new__(cls)
        fields = contact.__dict__  # (in their order, as _store sets them)
        fields["position"] = arr[:d]
        fields["normal"] = arr[d : 2 * d]
        fields["tangent"] = arr[2 * d : 3 * d]
        fields["tangents"] = arr[2 * d :].reshape(d - 1, d)
        return contact

    def _store(self, p: np.ndarray, n: np.ndarray, t: np.ndarray | None) -> None:
        """Normalise the checked arrays (``__post_init__``'s) and set the fields."""
        d = p.shape[0]
        n = direction(n, "contact normal")
        if t is None:
            t = default_tangent(n)
        else:
            t = direction(t, "contact tangent")
            if abs(float(t @ n)) > tol.MAX_TANGENT_NORMAL_COSINE:
                raise InputError("contact tangent: parallel to the normal")
            t = t - (t @ n) * n
            t = t / math.sqrt(float(t.dot(t)))  # np.linalg.norm's own sum, bit for bit
        ts = t[None, :] if d == 2 else np.stack([t, cross3(n, t)])
        p.flags.writeable = n.flags.writeable = t.flags.writeable = ts.flags.writeable = False
        # the fields in their order, as object.__setattr__ stores them (the class is frozen)
        fields = self.__dict__
        fields["position"] = p
        fields["normal"] = n
        fields["tangent"] = t
        fields["tangents"] = ts

    @property
    def dimension(self) -> int:
        """2 or 3."""
        return int(self.position.shape[0])


@dataclass(frozen=True, eq=False)
class Finger:
    """A finger: its contacts and its joints.

    The finger's joint forces are ``tau = sum_k J_k^T f_k`` over its contacts (paper eq. 2), with
    ``tau_min_j <= tau_j <= tau_max_j`` for each force-limited joint.  Three kinds of joint:

    * *force-controlled* (hybrid, the paper's): ``tau_min = 0``, ``0 <= tau <= tau_max``; it
      moves freely in the kinematic test of the displacement modes (eq. 9);
    * *held* (position-controlled with a torque limit, a real motor holding a pre-shape):
      ``tau_min < 0``, ``tau_min <= tau <= tau_max``; it does not move in eq. 9;
    * *rigid* (position-controlled without limit): ``tau_max = inf``; no force row, and it does
      not move in eq. 9 (it behaves like the environment).

    Parameters
    ----------
    contacts : sequence of Contact
        The finger's contacts, numbered from the finger's base (paper 2.1).
    jacobians : array_like, shape (M_i, d, L_i)
        ``J_k`` for each contact: the contact point's velocity is ``J_k theta_dot``.  For the
        paper's prismatic finger every ``J_k`` is the joint's unit axis ``m_i`` (use
        :meth:`prismatic`).
    tau_max : array_like, shape (L_i,)
        Joint force limits, N (N m for a revolute joint); ``inf`` for position control.
    name : str, optional
        Label used in output.
    tau_min : array_like, shape (L_i,), optional
        Lower joint force limits, <= 0 (default 0: force-controlled); a negative one makes the
        joint *held* (its ``tau_max`` must then be finite).
    """

    contacts: tuple[Contact, ...]
    jacobians: np.ndarray
    tau_max: np.ndarray
    name: str | None = None
    tau_min: np.ndarray | None = None  # None only before __post_init__, which sets it

    if TYPE_CHECKING:  # what the constructor takes; the fields hold the checked values

        def __init__(
            self,
            contacts: Sequence[Contact],
            jacobians: ArrayLike,
            tau_max: ArrayLike,
            name: str | None = None,
            tau_min: ArrayLike | None = None,
        ) -> None: ...

    def __post_init__(self):
        contacts = tuple(self.contacts)
        if not contacts:
            raise InputError("finger: no contacts")
        if not all(isinstance(c, Contact) for c in contacts):
            raise InputError("finger: contacts must be Contact objects")
        d = contacts[0].dimension
        if any(c.dimension != d for c in contacts):
            raise InputError("finger: contacts of mixed dimension")
        try:
            jac = np.asarray(self.jacobians, dtype=float)
            tau = np.atleast_1d(np.asarray(self.tau_max, dtype=float))
        except (TypeError, ValueError):
            raise InputError("finger: jacobians and tau_max must be numeric") from None
        if jac.ndim != 3 or jac.shape[:2] != (len(contacts), d):
            raise InputError(
                f"finger: jacobians must have shape ({len(contacts)}, {d}, L), got {jac.shape}"
            )
        if tau.shape != (jac.shape[2],):
            raise InputError(f"finger: tau_max must have {jac.shape[2]} entries, got {tau.shape}")
        if not np.isfinite(jac).all():
            raise InputError("finger: jacobians not finite")
        if np.isnan(tau).any() or (tau < 0).any():
            raise InputError(f"finger: tau_max must be >= 0 (inf: position control), got {tau}")
        if self.tau_min is None:
            low = np.zeros_like(tau)
        else:
            try:
                low = np.atleast_1d(np.asarray(self.tau_min, dtype=float))
            except (TypeError, ValueError):
                raise InputError("finger: tau_min must be numeric") from None
            if low.shape != tau.shape:
                raise InputError(f"finger: tau_min must have {tau.size} entries, got {low.shape}")
            if not np.isfinite(low).all() or (low > 0).any():
                raise InputError(f"finger: tau_min must be finite and <= 0, got {low}")
            if ((low < 0) & ~np.isfinite(tau)).any():
                raise InputError("finger: a held joint (tau_min < 0) needs a finite tau_max")
            low = low + 0.0  # no -0.0
        self._store(contacts, jac, tau, self.name, low)

    def _store(
        self,
        contacts: tuple[Contact, ...],
        jac: np.ndarray,
        tau: np.ndarray,
        name: str | None,
        low: np.ndarray,
    ) -> None:
        """Set the fields to the checked values (the arrays become read-only)."""
        jac.setflags(write=False)
        tau.setflags(write=False)
        low.setflags(write=False)
        object.__setattr__(self, "contacts", contacts)
        object.__setattr__(self, "jacobians", jac)
        object.__setattr__(self, "tau_max", tau)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "tau_min", low)

    @classmethod
    def prismatic(
        cls,
        contacts,
        joint,
        tau_max: float | None = math.inf,
        name: str | None = None,
    ) -> Finger:
        """The paper's finger: one prismatic joint along the unit axis ``joint`` (``m_i``).

        Parameters
        ----------
        contacts : sequence of Contact
        joint : array_like, shape (d,)
            Direction in which the joint pushes; normalised.
        tau_max : float or None
            Joint force limit, N; ``None`` or ``inf`` for a position-controlled finger.
        name : str, optional
        """
        contacts = tuple(contacts)
        if not contacts:
            raise InputError("finger: no contacts")
        d = contacts[0].dimension
        m = direction(array(joint, d, "finger joint"), "finger joint")
        tau = math.inf if tau_max is None else float(tau_max)
        return cls(contacts, _along(m, len(contacts)), np.array([tau]), name)

    @classmethod
    def _prismatic_floats(
        cls,
        contacts: tuple[Contact, ...],
        joint: list[float],
        tau_max: float,
        name: str | None,
    ) -> Finger:
        """:meth:`prismatic` of values a reader has checked as the constructor would (the
        grasp spec's): ``contacts`` a non-empty tuple of :class:`Contact` of one dimension
        ``d``, ``joint`` d finite floats not all zero, ``tau_max`` a float ``>= 0`` (``inf``:
        position control).  The same finger, bit for bit, without the checks (the axis
        normalised on floats, as :func:`_contact_values` does)."""
        m = _unit_floats(joint)
        finger = object.__new__(cls)
        jac = np.array(m * len(contacts)).reshape(len(contacts), len(m), 1)
        finger._store(contacts, jac, np.array([tau_max]), name, np.zeros(1))
        return finger

    @property
    def num_joints(self) -> int:
        """``L_i``."""
        return int(self.jacobians.shape[2])


def _along(axis: np.ndarray, count: int) -> np.ndarray:
    """The Jacobians of a prismatic finger of ``count`` contacts: each the unit ``axis`` as
    one column, shape (count, d, 1)."""
    return np.repeat(axis[None, :, None], count, axis=0)


def _check_cone_edges(edges: int) -> None:
    """The friction pyramid's edges within :data:`cagegrasp.quality.limits.MAX_CONE_EDGES`."""
    if edges > limits.MAX_CONE_EDGES:
        raise InputError(
            f"grasp: cone_edges {edges} is above the limit of {limits.MAX_CONE_EDGES} "
            "(more edges only cost time)"
        )


def _check_magnitudes(fingers, mass, inertia, wrench, mu) -> None:
    """The physical inputs within :data:`cagegrasp.quality.limits.RANGES` (units).

    The arrays are checked ones (finite, no NaN in ``tau_max``): their extremes are taken
    over ``tolist()`` by Python's ``max`` and ``min``, the same numbers as numpy's reductions,
    which cost more on a few entries each than the rest of the checks."""
    count = sum(len(f.contacts) for f in fingers)
    if count > limits.MAX_CONTACTS:
        raise InputError(
            f"grasp: {count} contacts is above the limit of {limits.MAX_CONTACTS} per grasp"
        )
    limits.check_range("mass", mass, "grasp: mass")
    moments = np.linalg.eigvalsh(inertia).tolist() if inertia.ndim == 2 else [float(inertia)]
    for j in (min(moments), max(moments)):
        limits.check_range("gyration", math.sqrt(j / mass), "grasp: radius of gyration (m)")
    reach = max(abs(x) for f in fingers for c in f.contacts for x in c.position.tolist())
    limits.check_range("position", reach, "grasp: contact distance from the COM (m)")
    limits.check_range("friction", mu, "grasp: friction")
    limits.check_range("force", max(map(abs, wrench.tolist())), "grasp: known_wrench (N, N m)")
    for f in fingers:
        finite = [t for t in f.tau_max.tolist() if math.isfinite(t)]
        if finite:
            limits.check_range("force", max(finite), "finger: tau_max (N)")
        low = f.tau_min.tolist()
        if low and min(low) < 0:
            limits.check_range("force", -min(low), "finger: tau_min (N)")


@dataclass(frozen=True, eq=False)
class Grasp:
    """A grasp to evaluate: the object's mass properties, the known wrench and the fingers.

    Parameters
    ----------
    fingers : sequence of Finger
    mass : float
        ``M0``, kg; > 0.
    inertia : float or array_like, shape (3, 3)
        ``J0`` about the COM, kg m^2: a scalar in 2D, a symmetric positive-definite tensor in
        3D (in the frame of the positions).
    known_wrench : array_like, shape (3,) or (6,)
        ``Q_known`` about the COM (gravity and other known loads), N and N m.
    friction : float
        Coulomb coefficient ``mu`` >= 0.
    cone_edges : int
        Edges ``E`` of the friction pyramid (3D; >= 3).  Ignored in 2D, where the cone has 2.
    """

    fingers: tuple[Finger, ...]
    mass: float
    inertia: np.ndarray
    known_wrench: np.ndarray
    friction: float
    cone_edges: int = 8

    if TYPE_CHECKING:  # what the constructor takes; the fields hold the checked values

        def __init__(
            self,
            fingers: Sequence[Finger],
            mass: float,
            inertia: ArrayLike,
            known_wrench: ArrayLike,
            friction: float,
            cone_edges: int = 8,
        ) -> None: ...

    def __post_init__(self):
        fingers = tuple(self.fingers)
        if not fingers:
            raise InputError("grasp: no fingers")
        if not all(isinstance(f, Finger) for f in fingers):
            raise InputError("grasp: fingers must be Finger objects")
        d = fingers[0].contacts[0].dimension
        if any(c.dimension != d for f in fingers for c in f.contacts):
            raise InputError("grasp: contacts of mixed dimension")
        mass = float(self.mass)
        if not math.isfinite(mass) or mass <= 0:
            raise InputError(f"grasp: mass must be finite and > 0, got {self.mass!r}")
        inertia = np.asarray(self.inertia, dtype=float)
        if d == 2:
            inertia = inertia.reshape(()) if inertia.size == 1 else inertia
            if inertia.shape != () or not math.isfinite(float(inertia)) or float(inertia) <= 0:
                raise InputError(f"grasp: 2D inertia must be one number > 0, got {self.inertia!r}")
        else:
            if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
                raise InputError(f"grasp: 3D inertia must be a finite 3x3 matrix, got {inertia}")
            scale = float(np.linalg.norm(inertia))
            if (
                scale == 0
                or np.linalg.norm(inertia - inertia.T) > tol.INERTIA_SYMMETRY_RTOL * scale
            ):
                raise InputError("grasp: 3D inertia is not symmetric")
            inertia = 0.5 * (inertia + inertia.T)
            if np.linalg.eigvalsh(inertia)[0] <= 0:
                raise InputError("grasp: 3D inertia is not positive definite")
        q = array(self.known_wrench, wrench_dimension(d), "grasp: known_wrench")
        mu = float(self.friction)
        if not math.isfinite(mu) or mu < 0:
            raise InputError(f"grasp: friction must be finite and >= 0, got {self.friction!r}")
        edges = 2 if d == 2 else int(self.cone_edges)
        if d == 3 and (edges != self.cone_edges or edges < 3):
            raise InputError(f"grasp: cone_edges must be an integer >= 3, got {self.cone_edges!r}")
        _check_cone_edges(edges)
        _check_magnitudes(fingers, mass, inertia, q, mu)
        inertia.setflags(write=False)
        q.setflags(write=False)
        for name, value in (
            ("fingers", fingers),
            ("mass", mass),
            ("inertia", inertia),
            ("known_wrench", q),
            ("friction", mu),
            ("cone_edges", edges),
        ):
            object.__setattr__(self, name, value)

    @classmethod
    def _from_checked(
        cls,
        fingers: tuple[Finger, ...],
        mass: float,
        inertia: float | np.ndarray,
        known_wrench: np.ndarray,
        friction: float,
        cone_edges: int,
    ) -> Grasp:
        """``Grasp(fingers, mass, inertia, known_wrench, friction, cone_edges)`` of values a
        reader has checked as the constructor would (the grasp spec's): ``fingers`` a
        non-empty tuple of :class:`Finger` of one dimension, ``mass`` a finite float > 0,
        ``inertia`` a finite float > 0 (2D) or a finite 3x3 array, symmetric to
        :data:`~cagegrasp.quality.tolerances.INERTIA_SYMMETRY_RTOL` and positive definite once
        symmetrised (3D), ``known_wrench`` a finite float64 array of the wrench's size,
        ``friction`` a finite float >= 0, ``cone_edges`` an int >= 3 (3D).  The same grasp,
        and the same errors for the checks left: the cone's edges and the magnitudes
        (:mod:`~cagegrasp.quality.limits`)."""
        d = fingers[0].contacts[0].dimension
        inertia_arr = np.asarray(inertia, dtype=float)  # (3D: the array itself, no copy)
        if d == 3:
            inertia_arr = 0.5 * (inertia_arr + inertia_arr.T)
        edges = 2 if d == 2 else int(cone_edges)
        _check_cone_edges(edges)
        _check_magnitudes(fingers, mass, inertia_arr, known_wrench, friction)
        inertia_arr.setflags(write=False)
        known_wrench.setflags(write=False)
        grasp = object.__new__(cls)
        fields = grasp.__dict__  # (in their order, as __post_init__ stores them)
        fields["fingers"] = fingers
        fields["mass"] = mass
        fields["inertia"] = inertia_arr
        fields["known_wrench"] = known_wrench
        fields["friction"] = friction
        fields["cone_edges"] = edges
        return grasp

    def _stack_from(self, values: list[list[float]]) -> None:
        """Fill the stacked arrays the compiled measure takes: :attr:`p`, :attr:`n` and
        :attr:`t` from the numbers of the contacts (:func:`_contact_values`, one list per
        contact in the grasp's order), the arrays the properties would stack from the
        contacts, made in one conversion; :attr:`jacobian`, :attr:`tau_max` and
        :attr:`tau_min` by their properties' own functions (the same arrays, without
        ``cached_property``'s lock, which Python 3.11 takes to fill each), and the sizes."""
        fields = self.__dict__  # (where cached_property keeps its values)
        d = fields["dimension"] = self.fingers[0].contacts[0].dimension
        fields["num_contacts"] = len(values)
        fields["num_joints"] = sum(f.num_joints for f in self.fingers)
        rows = np.array(values)
        fields["p"] = np.ascontiguousarray(rows[:, :d])
        fields["n"] = np.ascontiguousarray(rows[:, d : 2 * d])
        fields["t"] = np.ascontiguousarray(rows[:, 2 * d :]).reshape(len(values), d - 1, d)
        cls = type(self)
        for name in ("jacobian", "tau_max", "tau_min"):
            fields[name] = getattr(cls, name).func(self)

    # -- sizes (kept once asked: a grasp does not change, and every evaluation asks) -------
    @cached_property
    def dimension(self) -> int:
        """2 or 3."""
        return self.fingers[0].contacts[0].dimension

    @property
    def wrench_dimension(self) -> int:
        """3 (2D) or 6 (3D)."""
        return wrench_dimension(self.dimension)

    @cached_property
    def num_contacts(self) -> int:
        """``M``."""
        return sum(len(f.contacts) for f in self.fingers)

    @cached_property
    def num_joints(self) -> int:
        """``L``."""
        return sum(f.num_joints for f in self.fingers)

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """All contacts, finger by finger (the paper's numbering ``P_l``)."""
        return tuple(c for f in self.fingers for c in f.contacts)

    # -- stacked arrays ------------------------------------------------------------------
    @cached_property
    def p(self) -> np.ndarray:
        """Contact positions, shape (M, d), m, COM frame."""
        return np.array([c.position for c in self.contacts])

    @cached_property
    def n(self) -> np.ndarray:
        """Inward unit normals, shape (M, d)."""
        return np.array([c.normal for c in self.contacts])

    @cached_property
    def t(self) -> np.ndarray:
        """Unit tangents, shape (M, d - 1, d)."""
        return np.array([c.tangents for c in self.contacts])

    @cached_property
    def finger_index(self) -> np.ndarray:
        """Finger of each contact, shape (M,), int."""
        return np.array([i for i, f in enumerate(self.fingers) for _ in f.contacts], dtype=int)

    @cached_property
    def jacobian(self) -> np.ndarray:
        """Contact Jacobians on the grasp's joint vector, shape (M, d, L).

        ``jacobian[l] @ theta_dot`` is the velocity of the finger point at contact ``l``; the
        blocks of the other fingers are zero (the paper's block-diagonal ``J``).
        """
        jac = np.zeros((self.num_contacts, self.dimension, self.num_joints))
        row = col = 0
        for f in self.fingers:
            m_i, l_i = len(f.contacts), f.num_joints
            jac[row : row + m_i, :, col : col + l_i] = f.jacobians
            row, col = row + m_i, col + l_i
        return jac

    @cached_property
    def tau_max(self) -> np.ndarray:
        """Joint force limits, shape (L,), ``inf`` for position-controlled joints."""
        return np.concatenate([f.tau_max for f in self.fingers])

    @cached_property
    def tau_min(self) -> np.ndarray:
        """Lower joint force limits, shape (L,): 0 for force-controlled joints, negative for
        held ones (see :class:`Finger`)."""
        return np.concatenate([f.tau_min for f in self.fingers])

    @cached_property
    def held(self) -> np.ndarray:
        """Joints that do not move in eq. 9, shape (L,) of bool: the rigid ones (``tau_max =
        inf``) and the held ones (``tau_min < 0``)."""
        return ~np.isfinite(self.tau_max) | (self.tau_min < 0)
