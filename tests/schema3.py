"""The schema change of issue 24 (``cagegrasp.grasps/3`` -> ``/4``), held: every field a /4
document no longer writes is re-derived from what it does write, as the README's "Grasps
document" says (the grasp's ``spec``, the object's file frame, the per-finger fields left and
the hand), and equals what a /3 document wrote.

``tests/test_golden_documents.py`` holds the re-derived fields to those the /3 writer gave
the same plans (:func:`written_v3`); run as a script, this module compares every golden case
planned now, turned back into /3 (:func:`to_v3`), with the /3 references of a git revision::

    python tests/schema3.py [REVISION]      # default: the last revision with /3 references

Positions and normals are compared to an absolute 1e-12 (a spec's normal is the measure's,
normalised again: its last bits may differ from the sampler's), everything else exactly.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

#: The float tolerance of the comparison (absolute; see the module docstring).
ATOL = 1e-12

#: The last revision whose golden references are /3 documents.
REVISION = "4d5d2bb"


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _tau(value) -> list:
    """A spec finger's ``tau_max`` as a list (one per joint; a prismatic finger's scalar)."""
    return value if isinstance(value, list) else [value]


def contacts_of(g: dict) -> list[dict]:
    """A /4 grasp entry's point contacts, as tests read them: per contact of its spec
    ``{"finger": k, "position_com_m", "normal"}`` (COM frame, m), and ``"link"`` where the
    entry's ``fingers[k].links`` names it (URDF hands)."""
    out = []
    fingers = g.get("fingers") or [{} for _ in g["spec"]["fingers"]]
    for k, (f, extra) in enumerate(zip(g["spec"]["fingers"], fingers, strict=True)):
        for j, c in enumerate(f["contacts"]):
            entry = {"finger": k, "position_com_m": c["position"], "normal": c["normal"]}
            if "links" in extra:
                entry["link"] = extra["links"][j]
            out.append(entry)
    return out


def fingertips_of(g: dict) -> list[tuple[list, list, list]]:
    """A /4 free-fingertips entry's fingers as tests read them: per finger of its spec
    ``(position, normal, joint)`` of its one contact (COM frame, m)."""
    out = []
    for f in g["spec"]["fingers"]:
        (c,) = f["contacts"]
        out.append((c["position"], c["normal"], f["joint"]))
    return out


def v3_fields(record, spec: dict, hand: dict) -> tuple[list[dict], list[dict]]:
    """The ``contacts`` and ``fingers`` of schema 3 of a /4 grasp: its record
    (:class:`~cagegrasp.planner.record.GraspRecord`, read back), its ``spec`` (JSON) and the
    document's ``hand`` (JSON)."""
    urdf = hand.get("kind") == "urdf"
    gripper = hand.get("kind") == "gripper"
    chains = {c["name"]: c["joints"] for c in hand.get("fingers", [])} if urdf else {}
    cand = record.candidate
    contacts, fingers = [], []
    for k, f in enumerate(spec["fingers"]):
        extra = record.fingers[k]
        points = record.finger_contacts(k)
        in_file = record.contacts_in_file(k)
        for j, (p, n) in enumerate(zip(points, record.finger_normals(k), strict=True)):
            c = {
                "finger": k,
                "position": in_file[j].tolist(),
                "normal": n.tolist(),
                "position_com_m": p.tolist(),
            }
            if urdf:
                c["link"] = extra["links"][j]
            contacts.append(c)
        tip = cand.positions[k]  # a pad's first touch (fingers[k]), else the first contact
        entry = {
            "finger": k,
            "position": record.frame.point(tip).tolist(),
            "position_com_m": tip.tolist(),
            "normal": cand.normals[k].tolist(),
            "joint": cand.joints[k].tolist(),
        }
        if urdf:
            tau = [None if t is None else float(t) for t in _tau(f["tau_max"])]
            entry.update(
                name=f["name"],
                joints=list(chains.get(f["name"], [])),
                tau_max=tau,
                tau_min=[float(t) for t in f.get("tau_min", [0.0] * len(tau))],
            )
        else:
            entry["tau_max"] = f["tau_max"]
        if gripper and "patch" in extra:
            entry["patch"] = extra["patch"]
        fingers.append(entry)
    return contacts, fingers


def to_v3(raw: dict, doc) -> dict:
    """A /4 document (``raw``, as written; ``doc`` its
    :class:`~cagegrasp.planner.document.GraspsDocument`) as schema 3 wrote it: the schema
    name, and per grasp ``contacts`` and ``fingers`` (:func:`v3_fields`) before ``profile``."""
    out = dict(raw)
    out["schema"] = "cagegrasp.grasps/3"
    grasps = []
    for g in raw["grasps"]:
        contacts, fingers = v3_fields(doc.grasp(g["rank"]), g["spec"], raw["hand"])
        entry = {}
        for key, value in g.items():
            if key == "fingers":
                continue
            if key == "profile":
                entry["contacts"] = contacts
                entry["fingers"] = fingers
            entry[key] = value
        grasps.append(entry)
    out["grasps"] = grasps
    return out


def written_v3(obj, hand, pg) -> tuple[list[dict], list[dict]]:
    """The ``contacts`` and ``fingers`` the /3 writer gave a planned grasp (a
    :class:`~cagegrasp.planner.planning.PlannedGrasp` of ``obj`` and ``hand``): its code,
    kept here as the reference of :func:`v3_fields`."""
    cand = pg.candidate

    def in_file(p):
        return (p / obj.scale + np.asarray(obj.com_in_file, dtype=float)).tolist()

    links = getattr(cand, "contact_links", ())
    contacts = []
    for k in range(len(cand.joints)):
        for j, (p, n) in enumerate(
            zip(cand.finger_contacts(k), cand.finger_normals(k), strict=True)
        ):
            entry = {
                "finger": k,
                "position": in_file(p),
                "normal": n.tolist(),
                "position_com_m": p.tolist(),
            }
            if links:
                entry["link"] = links[k][j]
            contacts.append(entry)
    fingers = []
    for k, finger in enumerate(pg.grasp.fingers):
        entry = {
            "finger": k,
            "position": in_file(cand.positions[k]),
            "position_com_m": cand.positions[k].tolist(),
            "normal": cand.normals[k].tolist(),
            "joint": cand.joints[k].tolist(),
        }
        if hand.kind == "urdf":
            i = cand.finger_ids[k]
            entry.update(
                name="palm" if i < 0 else hand.chains[i].name,
                joints=[] if i < 0 else list(hand.chains[i].joints),
                tau_max=[_finite_or_none(float(t)) for t in finger.tau_max],
                tau_min=[float(t) for t in finger.tau_min],
            )
        else:
            entry["tau_max"] = _finite_or_none(float(finger.tau_max[0]))
            if getattr(cand, "patches", None) is not None:
                entry["patch"] = cand.patches[k].to_dict()
        fingers.append(entry)
    return contacts, fingers


def main(args: list[str]) -> int:
    import golden

    from cagegrasp.planner.cli import main as cli
    from cagegrasp.planner.document import GraspsDocument

    revision = args[0] if args else REVISION
    status = 0
    for case in golden.CASES:
        absent = golden.missing(case)
        if absent is not None:
            print(f"{case.name}: skipped ({absent} is not installed)")
            continue
        rel = os.path.relpath(golden.reference_path(case), os.path.dirname(HERE))
        old = json.loads(
            subprocess.run(
                ["git", "show", f"{revision}:{rel}"],
                cwd=HERE,
                check=True,
                capture_output=True,
                text=True,
            ).stdout
        )
        with tempfile.TemporaryDirectory(prefix="schema3-") as tmp:
            out = os.path.join(tmp, f"{case.name}.json")
            if cli(golden.argv(case, out)) != 0:
                raise AssertionError(f"{case.name}: plan failed")
            with open(out, encoding="utf-8") as fh:
                raw = json.load(fh)
        v3 = golden.normalised(to_v3(raw, GraspsDocument(raw, out)))
        found = list(golden.differences(v3, old, rtol=0.0, atol=ATOL))
        print(f"{case.name}: {'same as /3' if not found else f'{len(found)} differences'}")
        if found:
            print(golden.report(found))
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
