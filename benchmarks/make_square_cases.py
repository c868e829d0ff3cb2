"""Write the paper's seven planar square cases (Table 1) as grasps documents.

``benchmarks/cases/square_fig1a.grasps.json`` ... ``square_fig2e.grasps.json``: the built-in
``square`` (side 2 m, 1 kg) with point fingers at the edge midpoints of each case, each
pushing along the inward normal (tau_max 40 N, tips of radius 0.05 m on bodies 0.5 m long),
mu 0.3, gravity 9.8 m/s^2 along -y: the paper's section 4.1.1.  Each document is what
``cagegrasp plan square --midpoints`` writes, restricted to that case's fingers.

Usage: ``python benchmarks/make_square_cases.py [--out DIR]``
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from cagegrasp.objects.builtin import builtin_object
from cagegrasp.objects.hands import HandModel
from cagegrasp.planner.paper import SQUARE_CASES, SQUARE_CONTACTS
from cagegrasp.planner.plan import plan, write_json_atomic
from cagegrasp.planner.sampler import edge_midpoints


def case_document(key: str) -> dict:
    """The grasps document of one Table 1 case."""
    obj = builtin_object("square")
    edges = SQUARE_CASES[key]
    mid, normal = edge_midpoints(obj)
    wanted = [np.array(SQUARE_CONTACTS[e][0]) for e in edges]
    idx = [int(np.argmin(np.linalg.norm(mid - w, axis=1))) for w in wanted]
    hand = HandModel(f"paper-{len(edges)}", "spread", len(edges), 0.05, 0.05, 0.5, 40.0)
    res = plan(
        obj,
        hand,
        samples=1,
        friction=0.3,
        gravity=[0.0, -9.8],
        top=1,
        points=(mid[idx], normal[idx]),
    )
    doc = res.document
    doc["case"] = key
    return doc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "cases"))
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for key in SQUARE_CASES:
        path = os.path.join(args.out, f"square_{key}.grasps.json")
        doc = case_document(key)
        write_json_atomic(path, doc)
        print(f"wrote {path}: min z = {doc['grasps'][0]['min']:.2f} N")


if __name__ == "__main__":
    main()
