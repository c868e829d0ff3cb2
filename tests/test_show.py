"""Pictures in the table's frame, fitted to the object (issue 22, item 6)."""

import json

import numpy as np
import pytest

from cagegrasp.planner.cli import main
from cagegrasp.planner.document import GraspsDocument
from cagegrasp.planner.show import _clipped, _view_box, view_transform


@pytest.fixture(scope="module")
def docs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("show")
    out = {}
    for name, extra in (
        ("table", ["cylinder"]),
        ("float", ["torus", "--hand", "three", "--no-table"]),
    ):
        path = tmp / f"{name}.json"
        assert main(["plan", *extra, "--samples", "3", "-o", str(path), "--quiet"]) == 0
        out[name] = (path, GraspsDocument(json.loads(path.read_text()), where=str(path)))
    return out


def test_the_view_frame_puts_the_object_on_a_horizontal_table(docs):
    _, doc = docs["table"]
    t = view_transform(doc)
    v = doc.object.mesh.vertices @ t[:3, :3].T + t[:3, 3]
    assert v[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # resting on z = 0
    up = t[:3, :3] @ doc.scene.table.normal
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)


def test_without_a_table_gravity_points_down(docs):
    _, doc = docs["float"]
    t = view_transform(doc)
    g = t[:3, :3] @ np.asarray(doc.gravity)
    np.testing.assert_allclose(g / np.linalg.norm(g), [0, 0, -1], atol=1e-12)


def test_a_panel_is_fitted_to_the_object_not_the_hand(docs):
    _, doc = docs["table"]
    obj, g = doc.object, doc.grasps[0]
    contacts = np.vstack([g.candidate.finger_contacts(k) for k in range(len(g.candidate.joints))])
    lo, hi = _view_box(obj, contacts, view_transform(doc))
    assert float(np.max(hi - lo)) < 2.0 * obj.size  # the 20 cm palm is not in it


def test_clipping_keeps_what_is_inside_the_box():
    big = np.array([[[-1.0, -1.0, 0.5], [3.0, -1.0, 0.5], [-1.0, 3.0, 0.5]]])
    polys = _clipped(big, np.zeros(3), np.ones(3))
    assert len(polys) == 1
    p = polys[0]
    assert np.all(p >= -1e-12) and np.all(p <= 1 + 1e-12)
    assert len(p) >= 3
    assert _clipped(big + 10.0, np.zeros(3), np.ones(3)) == []
    inside = np.array([[[0.1, 0.1, 0.1], [0.2, 0.1, 0.1], [0.1, 0.2, 0.1]]])
    assert np.array_equal(_clipped(inside, np.zeros(3), np.ones(3))[0], inside[0])


def test_the_html_page_opens_on_the_object(docs, tmp_path):
    path, _ = docs["table"]
    html, png = tmp_path / "g.html", tmp_path / "g.png"
    assert main(["show", str(path), "--html", str(html), "--png", str(png), "--quiet"]) == 0
    page = html.read_text()
    # the viewer aims at the object's node, not the scene's centre
    assert "centerControls(scene.getObjectByName('object')" in page
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
