"""Seeded random grasps (tests, benchmarks): planar and spatial point-finger grasps.

Contacts lie around the COM with normals pointing roughly inward; the first one is usually
below the COM (against gravity, -y in 2D, -z in 3D), some fingers are position-controlled,
some hold two contacts, and the known wrench is gravity plus a small random load, so that a
fair share of the grasps hold and a fair share do not.
"""

from __future__ import annotations

import numpy as np

from cagegrasp.quality.grasp import Contact, Finger, Grasp

__all__ = ["random_grasp"]


def _unit(v):
    return v / np.linalg.norm(v)


def random_grasp(rng: np.random.Generator, dimension: int, num_contacts: int) -> Grasp:
    """A random grasp with ``num_contacts`` contacts.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness: the same seed gives the same grasp.
    dimension : int
        2 or 3.
    num_contacts : int
        >= 1.

    Returns
    -------
    Grasp
        Positions within ~1.2 m of the COM, mass 0.5-2 kg, gravity 9.8 m/s^2 along -y (2D) or
        about -z (3D), friction 0.2-1, joint limits 10-60 N (one finger in five
        position-controlled), 4, 6 or 8 pyramid edges in 3D.
    """
    d = dimension
    down = np.zeros(d)
    down[-1] = -1.0
    contacts: list[Contact] = []
    for i in range(num_contacts):
        if i == 0 and rng.random() < 0.75:
            direction = _unit(down + 0.5 * rng.standard_normal(d))
        elif i == 1:  # roughly opposite the first: pinches are common
            direction = _unit(-contacts[0].position + 0.8 * rng.standard_normal(d))
        elif i == 2 and d == 3:  # roughly opposite the first two
            direction = _unit(
                -contacts[0].position - contacts[1].position + 0.5 * rng.standard_normal(d)
            )
        else:
            direction = _unit(rng.standard_normal(d))
        p = direction * rng.uniform(0.5, 1.2)
        n = _unit(-direction + 0.35 * rng.standard_normal(d))
        t = None
        if d == 3:
            t = np.cross(n, _unit(rng.standard_normal(3)))
        contacts.append(Contact(p, n, t))
    fingers = []
    i = 0
    while i < num_contacts:
        take = 2 if (num_contacts - i >= 2 and rng.random() < 0.25) else 1
        group = contacts[i : i + take]
        joint = _unit(group[0].normal + 0.3 * rng.standard_normal(d))
        tau = None if rng.random() < 0.2 else float(rng.uniform(10.0, 60.0))
        fingers.append(Finger.prismatic(group, joint=joint, tau_max=tau))
        i += take
    mass = float(rng.uniform(0.5, 2.0))
    inertia: float | np.ndarray
    if d == 2:
        inertia = float(mass * rng.uniform(0.2, 1.0))
        wrench = np.array([rng.normal(0, 1.0), -9.8 * mass, rng.normal(0, 0.3)])
    else:
        a = rng.standard_normal((3, 3))
        inertia = mass * (a @ a.T / 3.0 + 0.2 * np.eye(3))
        g = -9.8 * mass * _unit(-down + 0.2 * rng.standard_normal(3))
        wrench = np.concatenate([g, np.zeros(3)])
    mu = float(rng.uniform(0.2, 1.0))
    return Grasp(fingers, mass, inertia, wrench, mu, cone_edges=int(rng.choice([4, 6, 8])))
