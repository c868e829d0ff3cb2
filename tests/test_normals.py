"""Contact normals of the smooth surface (``plan --normals surface``): corner normals averaged
within the crease angle, interpolated across each face; real edges stay edges.

The known answer: on the built-in cylinder (a 32-section mesh) the surface normals of the
pads' side contacts are within 1.5 deg of the cylinder's radial normal (the facets' are up to
3.5 deg off), and the measure gives the same verdicts, within a few percent the same ``min``,
as with the exact normals of the smooth cylinder at the same points.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from cagegrasp.errors import InputError
from cagegrasp.objects.hands import load_hand
from cagegrasp.objects.loading import load_object
from cagegrasp.objects.meshes import Intake
from cagegrasp.objects.normals import CREASE_RAD, corner_normals, interpolate_normals
from cagegrasp.planner.cli import main
from cagegrasp.planner.planning import plan
from cagegrasp.planner.scene import Scene, table_for
from cagegrasp.quality import Contact, Finger, Grasp, parse_directions, robustness


def test_a_box_keeps_its_edges():
    box = trimesh.creation.box((0.1, 0.06, 0.04))
    corners = corner_normals(box.vertices, box.faces, box.face_normals)
    for f in range(len(box.faces)):
        np.testing.assert_allclose(corners[f], np.repeat(box.face_normals[f][None], 3, 0))


def test_a_cylinder_is_smooth_around_and_sharp_at_its_rims():
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    corners = corner_normals(cyl.vertices, cyl.faces, cyl.face_normals)
    side = np.abs(cyl.face_normals[:, 2]) < 1e-9
    for f in np.flatnonzero(side):
        for c in range(3):
            p = cyl.vertices[cyl.faces[f, c]]
            radial = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
            np.testing.assert_allclose(corners[f, c], radial, atol=1e-9)  # the exact normal
    for f in np.flatnonzero(~side):  # the caps: flat, their rim a 90 deg edge
        np.testing.assert_allclose(corners[f], np.repeat(cyl.face_normals[f][None], 3, 0))
    # across a side face the normal turns within its corners' (half a section, 5.6 deg, of
    # the facet's), horizontal and of unit length
    rng = np.random.default_rng(0)
    faces = np.flatnonzero(side)
    bary = rng.dirichlet(np.ones(3), size=len(faces))
    inside = interpolate_normals(corners[faces], bary)
    np.testing.assert_allclose(np.linalg.norm(inside, axis=1), 1.0)
    np.testing.assert_allclose(inside[:, 2], 0.0, atol=1e-12)
    cos = np.einsum("fk,fk->f", inside, cyl.face_normals[faces])
    assert cos.min() > math.cos(math.radians(360 / 32 / 2) + 1e-9)
    assert math.degrees(CREASE_RAD) == 40.0


def _side_errors(res) -> list[float]:
    """Angles between the side contacts' normals and the cylinder's radial one, deg."""
    errs = []
    for pg in res.grasps:
        c = pg.candidate
        for k in range(2):
            for p, n in zip(c.finger_contacts(k), c.finger_normals(k), strict=True):
                if abs(n[2]) < 0.99 and abs(p[2]) < 0.045:
                    radial = -np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
                    errs.append(math.degrees(math.acos(min(1.0, float(n @ radial)))))
    return errs


def _exact(grasp: Grasp) -> Grasp:
    """The same grasp with the smooth cylinder's normals at its contacts (radial on the
    side, +-z on the caps)."""
    fingers = []
    for f in grasp.fingers:
        contacts = []
        for c in f.contacts:
            p, n = c.position, c.normal
            if abs(n[2]) < 0.99:
                n = -np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
            else:
                n = np.array([0.0, 0.0, math.copysign(1.0, n[2])])
            contacts.append(Contact(p, n))
        joint = f.jacobians[0, :, 0]  # a prismatic finger: every contact moves along it
        fingers.append(Finger.prismatic(contacts, joint=joint, tau_max=70.0))
    return Grasp(fingers, grasp.mass, grasp.inertia, grasp.known_wrench, grasp.friction)


def test_surface_normals_on_the_faceted_cylinder_are_its_smooth_ones():
    obj = load_object("cylinder", Intake())
    hand = load_hand("parallel")
    scene = Scene(table_for(obj, "stable"))
    facet = plan(obj, hand, samples=12, top=12, scene=scene, exhaustive=True)
    smooth = plan(obj, hand, samples=12, top=12, scene=scene, exhaustive=True, normals="surface")
    assert max(_side_errors(facet)) > 2.5
    assert max(_side_errors(smooth)) < 1.5
    dirs = parse_directions("paper", 3)
    for pg in smooth.top[:4]:
        exact = robustness(_exact(pg.grasp), dirs)
        assert pg.result.holds == exact.holds
        assert pg.z == pytest.approx(exact.min, rel=0.05)


def test_the_document_records_surface_normals(tmp_path):
    path = tmp_path / "c.json"
    argv = ["plan", "cylinder", "--samples", "3", "--top", "2", "--normals", "surface"]
    assert main([*argv, "--jobs", "1", "--quiet", "-o", str(path)]) == 0
    assert json.loads(path.read_text())["normals"] == "surface"
    plain = tmp_path / "p.json"
    assert main([*argv[:-2], "--jobs", "1", "--quiet", "-o", str(plain)]) == 0
    assert "normals" not in json.loads(plain.read_text())  # the default: as it was


def test_surface_normals_with_fingertips_are_refused():
    obj = load_object("box", Intake())
    with pytest.raises(InputError, match="--normals surface applies to the parallel gripper"):
        plan(obj, load_hand("three"), samples=2, normals="surface")
    with pytest.raises(InputError, match="--normals: one of facet, surface"):
        plan(obj, load_hand("parallel"), samples=2, normals="vertex")
