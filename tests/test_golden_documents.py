"""Golden grasps documents (issue 24): a fixed set of plans through the command line, each
held to its stored reference (``tests/data/golden/``).

The set covers every hand kind (free fingertips ``three`` and ``four``, the parallel gripper,
the Panda and Allegro URDF presets and a URDF hand file), built-in objects planar and solid,
on the table and floating, two meshes of the pybullet suite (bunny, duck), and the escape
search on two (SE(2) by default, SE(3) in the slow run).  The cases, what the comparison
leaves out and why, its tolerance and how to regenerate the references (``python
tests/golden.py --update`` or ``CAGEGRASP_UPDATE_GOLDEN=1``) are in :mod:`golden`'s docstring.
The references are schema 4 documents since issue 24's move 2 (one grasp record): the last
tests below hold the fields schema 3 wrote to what schema 4 still writes (:mod:`schema3`).
"""

import copy
import hashlib
import json
import os

import numpy as np
import pytest
from golden import (
    BY_NAME,
    CASES,
    EXCLUDED,
    GOLDEN_DIR,
    HANDS,
    UPDATE_ENV,
    Case,
    differences,
    input_change,
    load_reference,
    missing,
    plan_document,
    reference_path,
    report,
    write_reference,
)

UPDATING = os.environ.get(UPDATE_ENV) == "1"


def _param(case):
    return pytest.param(case, id=case.name, marks=[pytest.mark.slow] if case.slow else [])


def _check(case, *extra):
    absent = missing(case)
    if absent is not None:
        pytest.skip(f"{case.name} needs {absent} (an extra)")
    doc = plan_document(case, *extra)
    if UPDATING:
        write_reference(case, doc)
        pytest.skip(f"{UPDATE_ENV}=1: wrote {reference_path(case)}")
    if not os.path.exists(reference_path(case)):
        pytest.fail(f"no reference for {case.name}: python tests/golden.py --update {case.name}")
    expected = load_reference(case)
    found = list(differences(doc, expected))
    if found:
        why = input_change(doc, expected)
        if why is not None:
            pytest.skip(why)
        pytest.fail(
            f"{case.name}: {len(found)} differences from {reference_path(case)} (if the change "
            f"is meant: python tests/golden.py --update {case.name})\n{report(found)}",
            pytrace=False,
        )


@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_the_document_is_its_reference(case):
    _check(case)


@pytest.mark.slow  # test_planner holds the bytes across --jobs on every default run
@pytest.mark.parametrize("name", ["box_parallel", "cylinder_allegro"])
def test_two_processes_give_the_reference(name):
    if UPDATING:
        pytest.skip("regenerating: the references come from --jobs 1")
    _check(BY_NAME[name], "--jobs", "2")


def test_every_reference_is_a_case_and_normalised():
    """No stale reference; none holds an excluded key or an absolute path."""
    files = sorted(f[: -len(".json")] for f in os.listdir(GOLDEN_DIR) if f.endswith(".json"))
    assert files == sorted(BY_NAME)
    for case in CASES:
        text = open(reference_path(case), encoding="utf-8").read()
        doc = json.loads(text)
        assert not set(EXCLUDED) & set(doc), case.name
        assert '"/' not in text, f"{case.name}: an absolute path"
        assert doc["seed"] >= 0 and doc["sample_time_s"] == 600.0, case.name


# -- the comparison itself -------------------------------------------------------------------
def _reference():
    return load_reference(BY_NAME["box_parallel"])


def test_a_document_equals_itself():
    ref = _reference()
    assert list(differences(copy.deepcopy(ref), ref)) == []


def test_last_bit_differences_pass_and_real_ones_fail():
    ref = _reference()
    doc = copy.deepcopy(ref)
    g = doc["grasps"][0]
    g["min"] *= 1 + 1e-13  # another CPU's rounding
    g["pose_com_m"][0][1] += 1e-17  # a zero up to rounding
    assert list(differences(doc, ref)) == []
    g["min"] *= 1 + 1e-7  # a changed tolerance or limit
    found = list(differences(doc, ref))
    assert len(found) == 1 and found[0].startswith("$.grasps[0].min: ")


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda d: d.update(seed=1.0), "$.seed: float 1.0, the reference has integer"),
        (lambda d: d.update(sampling_stopped=0), "$.sampling_stopped: integer 0"),
        (lambda d: d["grasps"][0].update(min=None), "$.grasps[0].min: null, the reference has"),
        (lambda d: d["grasps"][0].update(error="x"), '$.grasps[0].error: string "x", the ref'),
        (lambda d: d["grasps"][0].update(status="failed"), '$.grasps[0].status: "failed"'),
        (lambda d: d["grasps"].pop(), "$.grasps: 2 items, the reference has 3"),
        (lambda d: d["object"].pop("faces"), "$.object.faces: missing"),
        (lambda d: d["hand"].update(extra=1), "$.hand.extra: not in the reference"),
        (lambda d: d.update(schema=d.pop("schema")), "$: keys in another order"),
    ],
)
def test_every_kind_of_difference_is_named(change, says):
    ref = _reference()
    doc = copy.deepcopy(ref)
    change(doc)
    found = list(differences(doc, ref))
    assert found and found[0].startswith(says), found


def test_an_input_of_another_release_is_named():
    ref = load_reference(BY_NAME["box_panda"])
    doc = copy.deepcopy(ref)
    assert input_change(doc, ref) is None
    doc["hand"]["urdf_sha256"] = "0" * 64
    assert "hand.urdf_sha256" in input_change(doc, ref)


# -- the schema change of issue 24 (/3 -> /4) ------------------------------------------------
def _hand_plan(name):
    """A small plan of each hand kind (Python API): ``(plan, its document, read back)``."""
    from cagegrasp.objects.builtin import builtin_object
    from cagegrasp.objects.hands import load_hand
    from cagegrasp.planner.document import GraspsDocument
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.scene import Scene, table_for

    hands = {  # (object, hand, the distribution of an extra it needs)
        "three": ("square", "three", None),
        "parallel": ("box", "parallel", None),
        "panda": ("box", "panda", "example-robot-data"),
        "urdf_file": ("box", os.path.join(HANDS, "three_finger.hand.json"), "pin"),
    }
    obj_name, hand_name, needs = hands[name]
    absent = missing(Case(name, "", needs=(needs,) if needs else ()))
    if absent is not None:
        pytest.skip(f"needs {absent} (an extra)")
    obj = builtin_object(obj_name)
    hand = load_hand(hand_name)
    scene = Scene(table_for(obj)) if obj.dimension == 3 else Scene()
    res = plan(obj, hand, samples=4, seed=2, top=3, scene=scene)
    raw = json.loads(json.dumps(res.document()))
    return res, raw, GraspsDocument(raw, "the plan", obj=obj)


@pytest.mark.parametrize("name", ["three", "parallel", "panda", "urdf_file"])
def test_the_fields_schema_3_wrote_come_back_from_the_spec(name):
    """Every field /4 no longer writes (``contacts``, most of ``fingers``) is re-derived from
    what it does write (the spec, the file frame, the per-finger fields left, the hand) as
    the README says, equal to what the /3 writer gave (normals and joint axes: the spec's,
    normalised again, to 1e-12)."""
    from schema3 import ATOL, v3_fields, written_v3

    res, raw, doc = _hand_plan(name)
    assert raw["schema"] == "cagegrasp.grasps/4" and raw["grasps"]
    for pg, g in zip(res.top, raw["grasps"], strict=True):
        assert "contacts" not in g
        rebuilt = v3_fields(doc.grasp(pg.rank), g["spec"], raw["hand"])
        expected = written_v3(res.obj, res.hand, pg)
        assert list(differences(list(rebuilt), list(expected), rtol=0.0, atol=ATOL)) == []


@pytest.mark.parametrize("name", ["three", "parallel", "panda", "urdf_file"])
def test_a_record_reads_back_as_it_was_written(name):
    """``GraspRecord.from_dict(to_dict())``: the same entry, byte for byte; the read-back
    record and the planned grasp share the interface the readers use."""
    from cagegrasp.planner.document import grasp_records

    res, raw, doc = _hand_plan(name)
    for record, pg, g in zip(grasp_records(res), res.top, raw["grasps"], strict=True):
        back = doc.grasp(pg.rank)
        assert json.dumps(back.to_dict()) == json.dumps(g) == json.dumps(record.to_dict())
        for key in ("rank", "candidate_index", "status", "holds", "all_blocked", "min", "z"):
            assert getattr(back, key) == getattr(pg, key), key
        assert back.sum_finite == pg.sum_finite and back.epsilon == pg.epsilon
        assert back.grasp.num_contacts == pg.grasp.num_contacts
        np.testing.assert_allclose(back.candidate.positions, pg.candidate.positions, atol=1e-15)
        file_frame = back.contacts_in_file(0)
        com = np.asarray(raw["object"]["com_in_file"])
        scale = raw["object"]["scale_m_per_unit"]
        np.testing.assert_array_equal(file_frame, back.finger_contacts(0) / scale + com)


def _distances_to_triangles(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Per point its distance to the nearest of the triangles ``tri`` (T, 3, 3), brute force
    (Ericson's closest point on a triangle, every region)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac = b - a, c - a
    out = []
    for p in points:
        ap, bp, cp = p - a, p - b, p - c
        d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
        d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
        d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
        va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = va + vb + vc
            v, w = vb / denom, vc / denom
            q = a + ab * v[:, None] + ac * w[:, None]  # inside the face
            edges = [
                ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * (d1 / (d1 - d3))[:, None]),
                ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * (d2 / (d2 - d6))[:, None]),
                (
                    (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
                    b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None],
                ),
            ]
        for mask, at in edges:  # then the corners: those regions come first
            q = np.where(mask[:, None], at, q)
        corners = [
            ((d1 <= 0) & (d2 <= 0), a),
            ((d3 >= 0) & (d4 <= d3), b),
            ((d6 >= 0) & (d5 <= d6), c),
        ]
        for mask, at in corners:
            q = np.where(mask[:, None], at, q)
        out.append(float(np.nanmin(np.linalg.norm(q - p, axis=1))))
    return np.array(out)


def test_the_distance_to_triangles_is_right():
    tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    points = np.array([[0.2, 0.2, 0.5], [-1, -1, 0], [2, 0, 0], [0.5, 0.5, 0], [0.5, -1, 0]])
    expected = [0.5, np.sqrt(2), 1.0, 0.0, 1.0]
    np.testing.assert_allclose(_distances_to_triangles(points, tri), expected, atol=1e-15)


@pytest.mark.parametrize(
    ("name", "tolerance"),
    [
        ("bunny_parallel", 1e-9),  # the file's triangles themselves (1e-16 found)
        ("duck_four", 1e-7),  # five bodies merged by a boolean union: its new vertices, 1e-8
    ],
)
def test_contacts_in_file_lie_on_the_file_mesh(name, tolerance):
    """A scaled mesh, its COM away from the file's origin: every contact of the reference,
    taken to the file's frame and units (``contacts_in_file``), lies on the raw file's
    triangles (to ``tolerance`` of the mesh's size), as schema 3's ``contacts[].position``
    did."""
    trimesh = pytest.importorskip("trimesh")
    from golden import roots

    from cagegrasp.planner.document import GraspsDocument

    case = BY_NAME[name]
    ref = load_reference(case)
    source = ref["object"]["source"]
    folders = roots()
    mark = source.split("/")[0]
    if mark not in folders:
        pytest.skip(f"{name} needs {case.needs} (an extra)")
    path = folders[mark] + source[len(mark) :]
    with open(path, "rb") as fh:
        if hashlib.sha256(fh.read()).hexdigest() != ref["object"]["sha256"]:
            pytest.skip(f"{name}: another release of its input file")
    mesh = trimesh.load(path, force="mesh", process=False)
    tri = np.asarray(mesh.triangles, dtype=float)
    size = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    scale = ref["object"]["scale_m_per_unit"]
    assert scale != 1.0 and np.linalg.norm(ref["object"]["com_in_file"]) > 1e-3 * size
    doc = GraspsDocument(ref, f"{name}.json")
    for rank in doc.ranks:
        g = doc.grasp(rank)
        for k in range(len(g.grasp.fingers)):
            points = g.contacts_in_file(k)
            assert np.max(_distances_to_triangles(points, tri)) < tolerance * size, (rank, k)
