"""Write the paper's seven planar square cases (Table 1) as grasps documents.

``benchmarks/cases/square_fig1a.grasps.json`` ... ``square_fig2e.grasps.json``: the built-in
``square`` (side 2 m, 1 kg) with point fingers at the edge midpoints of each case
(:func:`cagegrasp.planner.paper.cases.square_case_document`).  ``tests/test_escape.py`` checks
that the shipped files are what the code writes now.

Usage: ``python benchmarks/make_square_cases.py [--out DIR]``
"""

from __future__ import annotations

import argparse
import os

from cagegrasp.planner.document import write_document
from cagegrasp.planner.paper.cases import SQUARE_CASES, square_case_document


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "cases"))
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for key in SQUARE_CASES:
        path = os.path.join(args.out, f"square_{key}.grasps.json")
        doc = square_case_document(key)
        write_document(path, doc)
        print(f"wrote {path}: min z = {doc['grasps'][0]['min']:.2f} N")


if __name__ == "__main__":
    main()
