"""The command line's argument parsers (``cagegrasp COMMAND --help``)."""

from __future__ import annotations

import argparse
import math
import sys

from cagegrasp.limits import INTAKE_TIME_S, VALIDATE_TIME_S
from cagegrasp.objects.meshes import DEFAULT_MAX_FACES
from cagegrasp.planner.budgets import DEFAULT_SAMPLE_TIME_S
from cagegrasp.quality.limits import DEFAULT_TIME_LIMIT_S

__all__ = ["PROG", "build_parser"]

PROG = "cagegrasp"


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``cagegrasp: error: ...``, exit code 2)."""

    def error(self, message: str):
        sys.stderr.write(f"{PROG}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


class _Version(argparse.Action):
    """``--version``: ``cagegrasp VERSION`` on stdout, and exit.  The version is read when asked
    for (:data:`cagegrasp.__version__`, from the package's metadata), not by every command's
    start-up."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from cagegrasp import __version__

        sys.stdout.write(f"{parser.prog} {__version__}\n")
        parser.exit()


def _number(text: str, integer: bool = False) -> float | int:
    try:
        return int(text) if integer else float(text)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None


def _bounded(low: float | None, strict: bool = False, integer: bool = False):
    """An argparse type: a finite number (an integer), ``> low`` (``strict``) or ``>= low``."""

    def convert(text: str):
        x = _number(text, integer)
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if low is not None and (x <= low if strict else x < low):
            kind = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(
                f"expected {kind} {'>' if strict else '>='} {low:g}, got {text!r}"
            )
        return x

    return convert


def _scales(text: str):
    """``F`` or ``SX,SY,SZ``, each > 0."""
    parts = text.split(",")
    if len(parts) not in (1, 3):
        raise argparse.ArgumentTypeError(f"expected F or SX,SY,SZ, got {text!r}")
    values = tuple(_bounded(0.0, strict=True)(p) for p in parts)
    return values[0] if len(values) == 1 else values


_finite = _bounded(None)
_positive = _bounded(0.0, strict=True)
_nonnegative = _bounded(0.0)
_count = _bounded(1, integer=True)
_seed = _bounded(0, integer=True)


def _seconds(text: str) -> float:
    """A time limit: a number of seconds in (0, 1e6]."""
    x = _positive(text)
    if x > 1e6:
        raise argparse.ArgumentTypeError(f"expected at most 1e6 s (11 days), got {text!r}")
    return x


def _processes(text: str) -> int:
    """A count of worker processes: at most :func:`~cagegrasp.planner.workers.max_jobs`."""
    from cagegrasp.planner.workers import max_jobs

    n = _count(text)
    if n > max_jobs():
        raise argparse.ArgumentTypeError(
            f"{n} is more than the {max_jobs()} processes this machine runs at once "
            "(its CPUs, at least 4)"
        )
    return n


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``cagegrasp`` and its commands."""
    parser = _Parser(
        prog=PROG,
        description="Caging-aware grasp planner: the Makita-Makihara robustness measure.",
    )
    parser.add_argument("--version", action=_Version, help="show program's version number and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _evaluate(sub)
    _plan(sub)
    _escape(sub)
    sub.add_parser("objects", help="list the built-in objects")
    _show(sub)
    _export(sub)
    _bench(sub)
    _validate(sub)
    _simulate(sub)
    _paper(sub)
    return parser


def _evaluate(sub) -> None:
    ev = sub.add_parser(
        "evaluate",
        help="robustness profile of given grasps (JSON specs)",
        description="Robustness profile of each grasp spec (format: README, 'Grasp spec').",
    )
    ev.add_argument(
        "specs",
        nargs="+",
        metavar="SPEC",
        help="a JSON file holding one spec, or '-' for JSON Lines on stdin (one spec per line)",
    )
    ev.add_argument("--json", action="store_true", help="one JSON object per spec per line")
    ev.add_argument(
        "--method",
        choices=("fast", "enumerate"),
        default="fast",
        help="fast (default) or the literal reference enumeration (slow)",
    )
    ev.add_argument(
        "--directions",
        metavar="D",
        help="override the specs' directions: 'paper', 'uniform:N' or 'uniform:N:SEED'",
    )
    ev.add_argument(
        "--jobs",
        type=_processes,
        help="threads sharing the specs that have arrived (default: the CPUs, at most 8; the "
        "output, in the order of the input, does not depend on it)",
    )
    _time_limit(ev, "per spec, from the start of its evaluation")


def _time_limit(parser, what: str) -> None:
    parser.add_argument(
        "--time-limit",
        type=_positive,
        default=DEFAULT_TIME_LIMIT_S,
        metavar="S",
        help=f"seconds for the measure {what} (default {DEFAULT_TIME_LIMIT_S:g})",
    )


def _plan(sub) -> None:
    pl = sub.add_parser(
        "plan",
        help="ranked grasps of an object (mesh file or built-in) for a hand",
        description="Sample finger placements, reject collisions (FCL), rank by robustness; "
        "write a grasps document (README, 'Grasps document').",
    )
    pl.add_argument(
        "object",
        nargs="?",
        help="mesh file (STL, OBJ, PLY, OFF, GLB, GLTF) or built-in name "
        "(see 'cagegrasp objects'; default: box)",
    )
    pl.add_argument(
        "--hand",
        default="parallel",
        help="parallel (= franka, default) | franka | wide | three | four | allegro | panda "
        "(URDF hands, the robots extra) | a hand JSON file | a URDF with NAME.hand.json beside it",
    )
    pl.add_argument(
        "--samples", type=_count, default=100, help="candidate placements (default 100)"
    )
    pl.add_argument("--top", type=_count, default=10, help="grasps kept in the output (default 10)")
    pl.add_argument("--seed", type=_seed, default=0, help="seed of every random choice")
    pl.add_argument(
        "--exhaustive",
        action="store_true",
        help="evaluate every candidate in full (default: a candidate's evaluation stops once "
        "it is below the top; the same top grasps); with --uncertainty, perturb every "
        "candidate too (default: until --top hold robustly; the same top grasps)",
    )
    pl.add_argument(
        "--normals",
        choices=("facet", "surface"),
        default="facet",
        help="the contacts' normals: facet (of the face each lies on, default) or surface (of "
        "the smooth surface the mesh approximates, real edges kept; the parallel gripper)",
    )
    pl.add_argument(
        "--clearance",
        metavar="M",
        help="safety margin, m (default 0.002): no part of the hand within it of the table, no "
        "part but the pads (contact links) within it of the object, at the grasp, along the "
        "approach and at the pre-grasp; 0: none (README 'Clearance')",
    )
    pl.add_argument(
        "--uncertainty",
        type=_count,
        metavar="N",
        help="evaluate the candidates again at N perturbed poses each (the object 2 mm and "
        "2 deg off along the table, friction up to 20 %% lower; the gripper's pads, or a "
        "URDF hand's approach and fingers, close again, a gripper finger landing on a "
        "sloped flank pushing the object up to 1 mm aside), in nominal order until --top of "
        "them hold in at least half (all with --exhaustive), and rank those first (the "
        "parallel gripper and URDF hands; README 'Uncertainty')",
    )
    pl.add_argument(
        "--jobs",
        type=_processes,
        help="processes evaluating candidates (default: the CPUs, at most 8; the output does "
        "not depend on it)",
    )
    pl.add_argument(
        "--mu", type=_nonnegative, default=0.5, help="friction coefficient (default 0.5)"
    )
    pl.add_argument(
        "--tau-max",
        help="finger force limit, N (a URDF hand: every joint, N m or N), or 'position' "
        "(default: the hand's)",
    )
    pl.add_argument("--gravity", help="m/s^2 in the mesh frame, e.g. '0,0,-9.81' (default)")
    pl.add_argument("--directions", default="paper", help="paper | uniform:N | uniform:N:SEED")
    pl.add_argument(
        "--pose",
        default="stable",
        help="3D objects rest on a table: 'stable' (default: the most probable stable pose), "
        "K (the K-th most probable) or 'as-is' (the file's +z up)",
    )
    pl.add_argument(
        "--no-table", action="store_true", help="no table: the object floats (gravity -z)"
    )
    pl.add_argument(
        "--rolls", type=_count, default=4, help="gripper: approaches per antipodal pair (4)"
    )
    pl.add_argument(
        "--compliance",
        type=_positive,
        help="gripper and URDF hands: compliance depth, m (default 0.001): pad or link points "
        "this close to the surface touch it",
    )
    pl.add_argument(
        "--pregrasp",
        type=_positive,
        help="gripper and URDF hands: pre-grasp back-off along the approach, m (default 0.05)",
    )
    pl.add_argument(
        "--units",
        default="auto",
        choices=("auto", "m", "cm", "mm", "in"),
        help=(
            "mesh file units (default auto: what the file says, else the reading that suits "
            "the hand, else the format's convention; said on stderr)"
        ),
    )
    pl.add_argument(
        "--scale",
        type=_scales,
        help="extra scale factor for the mesh: F, or SX,SY,SZ per file axis",
    )
    pl.add_argument(
        "--up",
        choices=("x", "y", "z", "-x", "-y", "-z"),
        default="z",
        help="the file's up axis, for --pose as-is and --no-table gravity (default z; a "
        "negative one as --up=-y)",
    )
    pl.add_argument("--mass", type=_positive, help="object mass, kg")
    pl.add_argument("--density", type=_positive, help="object density, kg/m^3 (default 1000)")
    pl.add_argument(
        "--repair",
        action="store_true",
        help="repair the mesh first: degenerate and duplicate faces, winding, small holes",
    )
    pl.add_argument(
        "--remesh",
        action="store_true",
        help="make a solid of a mesh repair cannot close: voxels (64 across), else the "
        "convex hull (the 'remesh' extra)",
    )
    pl.add_argument(
        "--body",
        type=_seed,
        metavar="K",
        help="of a mesh of separate pieces, take piece K (0 the largest)",
    )
    pl.add_argument(
        "--intake-time",
        type=_seconds,
        default=INTAKE_TIME_S,
        metavar="S",
        help=f"seconds reading and preparing the mesh may take (default {INTAKE_TIME_S:g})",
    )
    pl.add_argument(
        "--max-faces",
        type=_count,
        default=DEFAULT_MAX_FACES,
        help=f"refuse meshes with more faces (default {DEFAULT_MAX_FACES})",
    )
    _time_limit(pl, "per candidate (one past it is recorded as failed)")
    pl.add_argument(
        "--sample-time",
        type=_positive,
        default=DEFAULT_SAMPLE_TIME_S,
        metavar="S",
        help=(
            f"seconds the sampler may take (default {DEFAULT_SAMPLE_TIME_S:g}); past it the "
            "plan goes on with the placements found, and says why there were few"
        ),
    )
    pl.add_argument("--tip-radius", type=_nonnegative, help="free fingertips: fingertip radius, m")
    pl.add_argument(
        "--finger-length", type=_nonnegative, help="free fingertips: finger body length, m"
    )
    pl.add_argument(
        "--finger-radius", type=_nonnegative, help="free fingertips: finger body radius, m"
    )
    pl.add_argument(
        "--midpoints",
        action="store_true",
        help="planar objects: contacts only at edge midpoints (the paper's placements)",
    )
    pl.add_argument("-o", "--output", help="write the grasps document here (atomically)")
    pl.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    pl.add_argument(
        "--escape",
        action="store_true",
        help="add the escape search result to each of the top grasps",
    )
    pl.add_argument("--escape-runs", type=_count, default=3, help="escape runs per grasp")
    pl.add_argument("--escape-time", type=_positive, default=1.0, help="seconds per escape run")


def _escape(sub) -> None:
    es = sub.add_parser(
        "escape",
        help="escape-path search (OMPL) for grasps of a grasps document",
        description="Search escape paths of the object among the fixed fingers (SE(2) or "
        "SE(3), FCL collisions) in the document's scene; with --energy, the escape energy "
        "under gravity.",
    )
    es.add_argument("grasps", metavar="GRASPS.json", help="a grasps document")
    which = es.add_mutually_exclusive_group()
    which.add_argument("--rank", type=_count, default=1, help="the grasp to check (default 1)")
    which.add_argument("--all", action="store_true", help="every grasp of the document")
    es.add_argument("--runs", type=_count, default=5, help="planner runs (default 5)")
    es.add_argument("--time", type=_positive, default=1.0, help="seconds per run (default 1)")
    es.add_argument("--seed", type=_seed, default=0, help="seed (OMPL and goal sampling)")
    es.add_argument("--energy", action="store_true", help="also find the escape energy (J)")
    es.add_argument(
        "--planner", default="rrtconnect", help="rrtconnect (default), rrt, rrtstar, bitstar"
    )
    es.add_argument("--json", action="store_true", help="one JSON object per grasp per line")
    es.add_argument("--quiet", action="store_true", help="no progress lines")


def _show(sub) -> None:
    sh = sub.add_parser(
        "show",
        help="pictures of a grasps document: PNG and HTML",
        description="Draw the object with the top grasps (contacts, normals, finger bodies) "
        "and their per-direction profiles.",
    )
    sh.add_argument("grasps", metavar="GRASPS.json", help="a document written by 'plan -o'")
    sh.add_argument("--top", type=_count, default=3, help="grasps drawn (default 3)")
    sh.add_argument("--png", help="PNG file (default: GRASPS.png beside the document)")
    sh.add_argument("--html", help="HTML file (default: GRASPS.html beside the document)")
    sh.add_argument("--quiet", action="store_true", help="no progress lines")


def _export(sub) -> None:
    ex = sub.add_parser(
        "export",
        help="gripper grasps of a document for other tools (graspnet .npy, acronym .h5)",
        description="Write a document's gripper grasps as graspnetAPI's GraspGroup array "
        "(.npy) or in ACRONYM's HDF5 layout (README, 'Export').",
    )
    ex.add_argument("grasps", metavar="GRASPS.json", help="a grasps document of a gripper")
    ex.add_argument("--format", required=True, choices=("graspnet", "acronym"))
    ex.add_argument("-o", "--output", required=True, help="the file to write")
    ex.add_argument("--all", action="store_true", help="also grasps that do not hold")
    ex.add_argument("--object-id", type=_seed, default=0, help="graspnet object id (0)")


def _bench(sub) -> None:
    be = sub.add_parser(
        "bench",
        help="run a benchmark suite (TOML) on Dask, resumable",
        description="Expand a suite into tasks (object x hand x seed) and run them on a local "
        "Dask cluster or an existing one; each finished task's result is stored at once, and "
        "a new run skips what is done (README, 'Benchmark suites').",
    )
    be.add_argument("suite", help="a suite file, or a shipped suite: builtin, pybullet")
    be.add_argument("--out", required=True, metavar="DIR", help="the results folder")
    where = be.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=_processes, default=2, help="local worker processes (default 2)"
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, tcp://host:8786"
    )
    be.add_argument("--quiet", action="store_true", help="no progress line")
    rp = sub.add_parser(
        "report",
        help="HTML page, plots and summary CSV of a suite's results",
        description="Write index.html, PNGs and summary.csv of the results in DIR.",
    )
    rp.add_argument("results", metavar="DIR", help="a folder written by 'cagegrasp bench'")
    rp.add_argument("-o", "--output", metavar="OUTDIR", help="where to write (default DIR)")


def _validate(sub) -> None:
    va = sub.add_parser(
        "validate",
        help="physics check of the measure: break-away per direction in MuJoCo",
        description="Simulate each direction's break-away wrench (MuJoCo, the 'physics' "
        "extra) and report it beside the measure's z_i (README, 'Physics check').",
    )
    va.add_argument(
        "source",
        metavar="SOURCE",
        help="a grasp spec (JSON), a grasps document, or paper:KEY (fig1a ... fig5b)",
    )
    which = va.add_mutually_exclusive_group()
    which.add_argument("--rank", type=_count, default=1, help="document: the grasp (default 1)")
    which.add_argument("--all", action="store_true", help="document: every grasp")
    va.add_argument(
        "--directions",
        metavar="D",
        help="override the directions: 'paper', 'uniform:N' or 'uniform:N:SEED'",
    )
    va.add_argument(
        "--time-limit",
        type=_seconds,
        default=VALIDATE_TIME_S,
        metavar="S",
        help=f"seconds the whole check may take (default {VALIDATE_TIME_S:g})",
    )
    va.add_argument(
        "--cone-edges",
        type=_bounded(3, integer=True),
        default=64,
        help="3D: friction pyramid edges of the measure compared (default 64: the circular "
        "cone MuJoCo simulates, to 0.12 %%)",
    )
    va.add_argument("--plot", metavar="PNG", help="bars per direction: measure and simulation")
    va.add_argument("-o", "--output", metavar="JSON", help="write the checks here (JSON)")
    va.add_argument("--json", action="store_true", help="one JSON object per grasp per line")
    va.add_argument("--quiet", action="store_true", help="no progress bar")


def _simulate(sub) -> None:
    si = sub.add_parser(
        "simulate",
        help="execute planned gripper and URDF-hand grasps in MuJoCo: approach, close, lift, hold",
        description="Simulate each grasp of a parallel-gripper or URDF-hand document as a "
        "robot executes it (MuJoCo, the 'physics' extra): approach from the pre-grasp, close "
        "at the force limit, lift 20 cm, hold 1 s (protocol lift); then pull on the object "
        "along +-x, +-y, +-z up to 10 g x mass (tug: the largest pull held in every direction) "
        "or shake it +-2 cm at 2 Hz along x, y, z (shake); success, the phase and cause of a "
        "failure, "
        "slip and rotation in the grip (README, 'Simulated execution').",
    )
    si.add_argument("grasps", metavar="GRASPS.json", help="a document written by 'plan -o'")
    which = si.add_mutually_exclusive_group()
    which.add_argument("--rank", type=_count, help="the grasp of this rank (default 1)")
    which.add_argument("--top", type=_count, metavar="K", help="the first K grasps")
    which.add_argument("--all", action="store_true", help="every grasp of the document")
    si.add_argument(
        "--protocol",
        choices=("lift", "tug", "shake"),
        default="lift",
        help="what is simulated: lift (pick and hold), tug (then pulls of up to 10 g x mass "
        "along +-x, +-y, +-z; success at 1 g), shake (then +-2 cm at 2 Hz along x, y, z)",
    )
    si.add_argument(
        "--trials",
        type=_seed,
        default=0,
        metavar="N",
        help="also execute each grasp N times (protocol lift) with the hand at its planned "
        "pose and the object displaced by plan --uncertainty's error model (2 mm, 2 deg on "
        "the table; friction up to 20 %% lower): the success rate under error (default 0)",
    )
    si.add_argument(
        "--trial-seed",
        type=_seed,
        metavar="S",
        help="seed of the trials' draws (default: the document's plan seed)",
    )
    si.add_argument(
        "--jobs",
        type=_processes,
        help="worker processes (default: the CPUs, at most 8; they end with simulate)",
    )
    si.add_argument(
        "-o",
        "--output",
        metavar="OUT.json",
        help="write the document with a simulation section per simulated grasp",
    )
    si.add_argument("--json", action="store_true", help="one JSON object per grasp per line")
    si.add_argument("--quiet", action="store_true", help="no progress lines")


def _paper(sub) -> None:
    pp = sub.add_parser(
        "paper",
        help="recompute the paper's numerical examples beside the printed values",
        description="Table 1, the 2D T of section 4.1.2 and the 3D T of section 4.2.",
    )
    pp.add_argument("--plots", metavar="DIR", help="write per-direction bar charts (PNG) here")
    pp.add_argument("--json", action="store_true", help="one JSON object per case per line")
    pp.add_argument(
        "--method",
        choices=("fast", "enumerate"),
        default="fast",
        help="solution path for the planar cases (the 3D T always uses fast)",
    )
