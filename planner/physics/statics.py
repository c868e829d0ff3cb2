"""The statics of a simulated break-away: what the contact pattern seen in the simulation
could hold with exact Coulomb friction and the best force distribution.

It separates the two principled reasons why a spatial simulation breaks away below the
measure's ``z_i``:

* **friction, sign-wise** (the paper's eq. 7): the measure bounds each tangential force by
  the sign of the slip along that tangent, so a slip along ``t1`` leaves the friction along
  ``t2`` free and a slip between the tangents may be resisted anywhere in the opposite
  quadrant of the cone; Coulomb's law puts the friction exactly against the slip.  (In 2D a
  contact has one tangent and the two agree.)
* **load sharing**: the measure takes the most favourable distribution of the finger forces
  among the contacts (an LP); a statically indeterminate grasp in physics gets one
  distribution, set by the compliance of the contacts and the finger servos.

If this LP's value is close to the simulated break-away, the first reason accounts for the
difference; if it is close to ``z_i``, the second does.
"""

from __future__ import annotations

import math

import numpy as np

from cagegrasp.quality.lp import LPStatus, solve_dense
from cagegrasp.quality.mechanics import disturbance_scaling, friction_edges, wrench_of_forces

__all__ = ["STATES", "classify_contacts", "coulomb_statics"]

#: Contact states read from the simulation.
STATES = ("stick", "slide", "free")

#: A contact slides when its tangential slip is above this fraction of the largest relative
#: motion of a contact between the two readings; it is free (separating) when it moves away
#: from its finger by more than ``FREE_FRACTION`` of it.  (Compliance moves a sticking contact
#: a few per cent of the slip of a sliding one.)
SLIDE_FRACTION = 0.1
FREE_FRACTION = 0.2

#: Edges of the friction pyramid at sticking contacts: 0.12 % from the circular cone.
CONE_EDGES = 64


def classify_contacts(
    normals: np.ndarray, relative_motion: np.ndarray
) -> tuple[list[str], list[np.ndarray | None]]:
    """The state of each contact from its motion relative to its finger.

    Parameters
    ----------
    normals : ndarray, shape (M, d)
        Inward unit normals.
    relative_motion : ndarray, shape (M, d)
        Motion of the object's contact point minus the finger's, between two instants, m.

    Returns
    -------
    states : list of str
        One of :data:`STATES` per contact.
    slips : list of ndarray or None
        The unit slip direction of a sliding contact, shape (d,).
    """
    normals = np.asarray(normals, dtype=float)
    motion = np.asarray(relative_motion, dtype=float)
    scale = float(np.max(np.linalg.norm(motion, axis=1)))
    states, slips = [], []
    for n, v in zip(normals, motion, strict=True):
        vn = float(v @ n)
        vt = v - vn * n
        if scale > 0 and vn > FREE_FRACTION * scale:
            states.append("free")
            slips.append(None)
        elif scale > 0 and np.linalg.norm(vt) > SLIDE_FRACTION * scale:
            states.append("slide")
            slips.append(vt / np.linalg.norm(vt))
        else:
            states.append("stick")
            slips.append(None)
    return states, slips


def coulomb_statics(grasp, l_i: np.ndarray, states, slips) -> float | None:
    """The largest disturbance ``zeta`` along ``l_i`` the contact pattern holds in statics.

    The LP (``f_l`` the force on the object at contact ``l``, ``W_l`` its wrench map about
    the COM, ``C_l`` the edges of its friction pyramid, ``s_l`` its unit slip)::

        maximise    zeta
        subject to  sum_l W_l f_l + Q_known + zeta (R^(1/2))^-1 l_i = 0
                    f_l = C_l k_l,  k_l >= 0                    (stick: inside the cone)
                    f_l = a_l (n_l - mu s_l),  a_l >= 0          (slide: Coulomb, on the cone)
                    f_l = 0                                     (free)
                    tau_min_j <= tau_j = sum_l J_jl^T f_l <= tau_max_j   (each joint)

    Parameters
    ----------
    grasp : Grasp
    l_i : ndarray, shape (nw,)
        The disturbance direction (unit).
    states : sequence of str
        Per contact, as from :func:`classify_contacts`.
    slips : sequence of ndarray or None
        Per contact, the unit slip of a sliding one.

    Returns
    -------
    float or None
        ``zeta``, N; ``inf`` if unbounded; ``None`` if the pattern cannot hold even the known
        wrench.
    """
    contacts = list(grasp.contacts)
    d = grasp.dimension
    cols, owner = [], []
    for k, c in enumerate(contacts):
        if states[k] == "stick":
            edges = 2 if d == 2 else CONE_EDGES
            cone = friction_edges(c.normal[None], c.tangents[None], grasp.friction, edges)[0]
            cols.extend(cone)
            owner.extend([k] * len(cone))
        elif states[k] == "slide":
            cols.append(c.normal - grasp.friction * np.asarray(slips[k], dtype=float))
            owner.append(k)
    p = np.array([c.position for c in contacts])
    nv = len(cols) + 1
    nw = grasp.known_wrench.size
    a_eq = np.zeros((nw, nv))
    for v, (f, k) in enumerate(zip(cols, owner, strict=True)):
        a_eq[:, v] = wrench_of_forces(p[k][None], np.asarray(f)[None])[0]
    a_eq[:, -1] = disturbance_scaling(grasp.mass, grasp.inertia, d) @ np.asarray(l_i, float)
    rows = [a_eq]
    lower = [-grasp.known_wrench]
    upper = [-grasp.known_wrench]
    start = 0
    for f in grasp.fingers:
        for j in range(f.num_joints):
            row = np.zeros(nv)
            for m in range(len(f.contacts)):
                for v, k in enumerate(owner):
                    if k == start + m:
                        row[v] = f.jacobians[m, :, j] @ cols[v]
            rows.append(row[None])
            lower.append([float(f.tau_min[j])])
            upper.append([float(f.tau_max[j])])
        start += len(f.contacts)
    c = np.zeros(nv)
    c[-1] = 1.0
    res = solve_dense(
        c,
        np.vstack(rows),
        np.concatenate(lower),
        np.concatenate(upper),
        np.zeros(nv),
        np.full(nv, np.inf),
        maximize=True,
    )
    if res.status == LPStatus.UNBOUNDED:
        return math.inf
    if res.status != LPStatus.OPTIMAL:
        return None
    return float(res.value)
