"""Golden grasps documents: a fixed set of plans, their stored references, and the comparison.

This module holds what ``tests/test_golden_documents.py`` runs, and regenerates the references
(``tests/data/golden/NAME.json``, committed) when run as a script::

    python tests/golden.py --update              # every case
    python tests/golden.py --update box_panda    # one or more cases by name
    python tests/golden.py --check               # compare only, print the differences

or, equivalently, through the tests: ``CAGEGRASP_UPDATE_GOLDEN=1 python -m pytest -q -n 0
-m '' tests/test_golden_documents.py`` (each case then writes its reference and is reported as
skipped, so that a regenerating run is never mistaken for a passing one).  Regenerate only on
purpose (a change of behaviour that is meant, or a schema change, said in the commit), and read
the diff of the references before committing them.

What is compared, and how
-------------------------
Each case plans through the real command line (:func:`cagegrasp.planner.cli.main`, ``plan ...
-o FILE``) with a fixed seed, a small budget and ``--jobs 1``; the written document is parsed
and compared with the reference structurally (:func:`differences`):

* objects: the same keys in the same order (the order is part of the bytes);
* lists: the same length, element by element;
* strings, integers, booleans and ``null``: exactly, and of the same JSON type (``1`` is not
  ``1.0``, ``true`` is not ``1``); a ``null`` standing for an infinite value (a force limit, a
  direction no force resists) is compared as ``null``, so a finite number in its place fails;
* floats: to a relative tolerance of :data:`RTOL` (1e-9) with an absolute floor of
  :data:`ATOL` (1e-12).  The same code on another CPU or BLAS build (OpenBLAS picks its
  kernels by CPU) may round the last bits of a sum or a factorisation differently, and those
  differences (about 1e-16 relative) propagate through the LPs to about 1e-13 relative; a
  change of the planner's behaviour moves values by far more (a contact placed elsewhere, a
  changed limit or tolerance: 1e-6 and up).  The floor is for values that are zero up to
  rounding (a rotation's zero entries, a COM at the origin: 1e-17 on one machine, -3e-18 on
  another); it is below every physical quantity the documents hold (the smallest, inertia
  products of the meshes, are ~1e-9 kg m^2).

What is left out (machine-, installation- or version-dependent), found by planning every case
twice in one process, in a fresh process, from another working directory, with ``--jobs 2``
and with one BLAS thread instead of several (all gave the same bytes), then by reading each
field for what it depends on:

* ``generator`` ("cagegrasp 0.1.0"): the package version, which changes with every release
  and says nothing of the grasps;
* absolute paths: ``object.source`` of a mesh and ``hand.urdf`` of a hand file from
  ``tests/data`` are the files' absolute paths, which depend on where the virtual environment
  and the checkout are; they are not dropped but rewritten to ``<pybullet_data>/...`` and
  ``<tests>/...`` (:func:`normalised`), so the file itself is still compared.

Nothing else is: the document holds no timings or dates by design (the escape search's
``median_time_s`` is left out of it by the planner itself), ``sample_time_s`` is the budget
given, not a time measured, and the budgets given here are generous (``--sample-time`` and
``--time-limit`` 600 s), so that a loaded machine cannot cut the sampling short or fail a
candidate and change the document that way.

Inputs that are not the project's own: the meshes of pybullet's ``pybullet_data`` (the
``meshes`` extra) and the URDFs of ``example-robot-data`` (the ``robots`` extra).  Their
SHA-256 is in the document (``object.sha256``, ``hand.urdf_sha256``); a case whose input file
differs from the one its reference was planned with (another release of those packages) is
skipped with that reason rather than reported as a change of the planner (:func:`input_change`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass

HERE = os.path.dirname(os.path.abspath(__file__))
GOLDEN_DIR = os.path.join(HERE, "data", "golden")
HANDS = os.path.join(HERE, "data", "hands")

#: Relative tolerance of floats (see the module docstring).
RTOL = 1e-9
#: Absolute floor of the float comparison, for values that are zero up to rounding.
ATOL = 1e-12

#: Top-level keys left out of the comparison, with why (see the module docstring).
EXCLUDED = {"generator": "the package version"}

#: The environment variable that turns the golden tests into regenerating the references.
UPDATE_ENV = "CAGEGRASP_UPDATE_GOLDEN"

#: Settings every case shares: one process, budgets no loaded machine reaches.
COMMON = ["--jobs", "1", "--sample-time", "600", "--time-limit", "600", "--quiet"]


@dataclass(frozen=True)
class Case:
    """One planned document.

    Attributes
    ----------
    name : str
        Its reference is ``tests/data/golden/NAME.json``.
    args : str
        The ``plan`` arguments (the object first), separated by spaces; ``<pybullet_data>``
        and ``<tests>`` in them stand for those folders.
    needs : tuple of str
        Distributions the case needs (of an extra): without one it is skipped.
    slow : bool
        Left out of the default run (marker ``slow``).
    what : str
        What it covers.
    """

    name: str
    args: str
    needs: tuple[str, ...] = ()
    slow: bool = False
    what: str = ""


CASES = [
    Case(
        "square_three_escape",
        (
            "square --hand three --samples 6 --top 2 --seed 1 --escape --escape-runs 1 "
            "--escape-time 0.5"
        ),
        what="a planar built-in, free fingertips, the escape search (SE(2))",
    ),
    Case(
        "box_parallel",
        "box --hand parallel --samples 6 --top 3 --seed 1",
        what="a built-in on the table, the parallel gripper (poses, widths, pre-grasps)",
    ),
    Case(
        "box_parallel_no_clearance",
        "box --hand parallel --samples 6 --top 3 --seed 1 --clearance 0",
        what=(
            "--clearance 0: the plan of before the safety margin, byte for byte (its reference "
            "is box_parallel's from before it, issue 26)"
        ),
    ),
    Case(
        "cylinder_four",
        "cylinder --hand four --samples 6 --top 3 --seed 2",
        what="a curved built-in, four free fingertips",
    ),
    Case(
        "box_panda",
        "box --hand panda --samples 4 --top 2 --seed 2",
        needs=("example-robot-data",),
        what="the Panda URDF hand (a mimic joint, pinocchio kinematics)",
    ),
    Case(
        "cylinder_allegro",
        "cylinder --hand allegro --samples 4 --top 2 --seed 1",
        needs=("example-robot-data",),
        what="the Allegro URDF hand (16 joints, links as contacts)",
    ),
    Case(
        "bunny_parallel",
        (
            "<pybullet_data>/bunny.obj --units m --scale 0.03 --hand parallel --samples 6 "
            "--top 3 --seed 0 --pose 1"
        ),
        needs=("pybullet",),
        what="a scanned mesh file (the pybullet suite's bunny) with the gripper",
    ),
    Case(
        "duck_four",
        (
            "<pybullet_data>/duck_vhacd.obj --units m --scale 0.05 --hand four --samples 6 "
            "--top 3 --seed 0"
        ),
        needs=("pybullet",),
        what="a second mesh (the pybullet suite's duck) with free fingertips",
    ),
    Case(
        "t3d_three",
        "t3d --hand three --samples 8 --top 3 --seed 3 --no-table",
        what="the paper's 3D T floating (no table: gravity -z)",
    ),
    Case(
        "box_three_finger_urdf",
        ("box --hand <tests>/data/hands/three_finger.hand.json --samples 6 --top 3 --seed 2"),
        needs=("pin",),
        what="a URDF hand given as a file (tests/data), 2-3 revolute joints per finger",
    ),
    Case(
        "torus_parallel_escape",
        (
            "torus --hand parallel --samples 4 --top 1 --seed 0 --escape --escape-runs 1 "
            "--escape-time 0.5"
        ),
        slow=True,
        what="the escape search in SE(3) of a gripper grasp",
    ),
]

BY_NAME = {c.name: c for c in CASES}


# -- planning --------------------------------------------------------------------------------
def roots() -> dict[str, str]:
    """The folders that the cases' placeholders stand for (those available here)."""
    out = {"<tests>": HERE}
    try:
        import pybullet_data
    except ImportError:
        pass
    else:
        out["<pybullet_data>"] = os.path.abspath(pybullet_data.getDataPath())
    return out


def missing(case: Case) -> str | None:
    """The distribution a case needs and is not installed here, or ``None``."""
    from importlib.metadata import PackageNotFoundError, distribution

    for name in case.needs:
        try:
            distribution(name)
        except PackageNotFoundError:
            return name
    return None


def argv(case: Case, output: str, *extra: str) -> list[str]:
    """The command line of a case, placeholders replaced."""
    folders = roots()

    def real(arg: str) -> str:
        for mark, path in folders.items():
            if arg.startswith(mark + "/"):
                return path + arg[len(mark) :]
        return arg

    return ["plan", *(real(a) for a in case.args.split()), *COMMON, *extra, "-o", output]


def plan_document(case: Case, *extra: str) -> dict:
    """Plan a case through the command line; its document, parsed and normalised."""
    from cagegrasp.planner.cli import main

    with tempfile.TemporaryDirectory(prefix="golden-") as tmp:
        out = os.path.join(tmp, f"{case.name}.json")
        status = main(argv(case, out, *extra))
        if status != 0:
            raise AssertionError(f"{case.name}: cagegrasp plan exited {status}")
        with open(out, encoding="utf-8") as fh:
            return normalised(json.load(fh))


def normalised(document: dict) -> dict:
    """The document as compared: :data:`EXCLUDED` keys removed, absolute paths under the
    known folders (:func:`roots`) rewritten to their placeholders."""
    folders = sorted(roots().items(), key=lambda kv: -len(kv[1]))  # the longest first

    def walk(value):
        if isinstance(value, dict):
            return {k: walk(v) for k, v in value.items()}
        if isinstance(value, list):
            return [walk(v) for v in value]
        if isinstance(value, str):
            for mark, path in folders:
                if value == path or value.startswith(path + os.sep):
                    return mark + value[len(path) :]
        return value

    return {k: walk(v) for k, v in document.items() if k not in EXCLUDED}


# -- references ------------------------------------------------------------------------------
def reference_path(case: Case) -> str:
    return os.path.join(GOLDEN_DIR, f"{case.name}.json")


def load_reference(case: Case) -> dict:
    with open(reference_path(case), encoding="utf-8") as fh:
        return json.load(fh)


def write_reference(case: Case, document: dict) -> str:
    """Store a normalised document as the case's reference; returns its path."""
    os.makedirs(GOLDEN_DIR, exist_ok=True)
    path = reference_path(case)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(document, indent=1, allow_nan=False) + "\n")
    return path


def input_change(actual: dict, expected: dict) -> str | None:
    """Why a difference would be the inputs' and not the planner's: a mesh or URDF of another
    package release (its SHA-256 differs from the reference's), or ``None``."""
    for where, key in (("object", "sha256"), ("hand", "urdf_sha256")):
        a = actual.get(where, {}).get(key)
        b = expected.get(where, {}).get(key)
        if a != b:
            name = actual.get(where, {}).get("source") or actual.get(where, {}).get("urdf")
            return f"{where}.{key}: {name} is not the file the reference was planned with"
    return None


# -- comparison ------------------------------------------------------------------------------
def _kind(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "list"
    if isinstance(value, dict):
        return "object"
    return type(value).__name__


def close(a: float, b: float, rtol: float = RTOL, atol: float = ATOL) -> bool:
    """Two floats equal to the tolerance; non-finite values (never written by the project,
    read by Python's JSON reader) only equal to themselves."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return a == b or (math.isnan(a) and math.isnan(b))
    return abs(a - b) <= atol + rtol * max(abs(a), abs(b))


def differences(
    actual, expected, where: str = "$", rtol: float = RTOL, atol: float = ATOL
) -> Iterator[str]:
    """The differences between two parsed JSON values, one line each, named by their path
    (``$.grasps[0].profile[3].value``); nothing when they agree (see the module docstring)."""
    ka, kb = _kind(actual), _kind(expected)
    if ka != kb:
        yield f"{where}: {_typed(actual)}, the reference has {_typed(expected)}"
    elif ka == "object":
        missing_keys = [k for k in expected if k not in actual]
        extra_keys = [k for k in actual if k not in expected]
        for k in missing_keys:
            yield f"{where}.{k}: missing (the reference has {_show(expected[k])})"
        for k in extra_keys:
            yield f"{where}.{k}: not in the reference ({_show(actual[k])})"
        if not missing_keys and not extra_keys and list(actual) != list(expected):
            yield f"{where}: keys in another order: {list(actual)}, reference {list(expected)}"
        for k in expected:
            if k in actual:
                yield from differences(actual[k], expected[k], f"{where}.{k}", rtol, atol)
    elif ka == "list":
        if len(actual) != len(expected):
            yield f"{where}: {len(actual)} items, the reference has {len(expected)}"
        for i, (a, b) in enumerate(zip(actual, expected, strict=False)):
            yield from differences(a, b, f"{where}[{i}]", rtol, atol)
    elif ka == "float":
        if not close(actual, expected, rtol, atol):
            yield f"{where}: {actual!r}, the reference has {expected!r}"
    elif actual != expected:
        yield f"{where}: {_show(actual)}, the reference has {_show(expected)}"


def _typed(value) -> str:
    return "null" if value is None else f"{_kind(value)} {_show(value)}"


def _show(value) -> str:
    text = json.dumps(value, allow_nan=True)
    return text if len(text) <= 60 else text[:57] + "..."


def report(found: list[str], limit: int = 25) -> str:
    """The first ``limit`` differences, one a line, and how many more."""
    lines = found[:limit]
    if len(found) > limit:
        lines.append(f"... and {len(found) - limit} more")
    return "\n".join(lines)


# -- the script ------------------------------------------------------------------------------
def main(args: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python tests/golden.py", description="Golden grasps documents: regenerate or check"
    )
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--update", action="store_true", help="rewrite the references")
    what.add_argument("--check", action="store_true", help="compare with the references")
    parser.add_argument("names", nargs="*", metavar="NAME", help="cases (default: all)")
    opts = parser.parse_args(args)
    unknown = [n for n in opts.names if n not in BY_NAME]
    if unknown:
        parser.error(f"unknown case {unknown[0]!r}; the cases: {', '.join(BY_NAME)}")
    status = 0
    for case in [BY_NAME[n] for n in opts.names] or CASES:
        absent = missing(case)
        if absent is not None:
            print(f"{case.name}: skipped ({absent} is not installed)")
            continue
        doc = plan_document(case)
        if opts.update:
            print(f"{case.name}: wrote {os.path.relpath(write_reference(case, doc))}")
            continue
        found = list(differences(doc, load_reference(case)))
        print(f"{case.name}: {'same' if not found else f'{len(found)} differences'}")
        if found:
            print(report(found))
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
