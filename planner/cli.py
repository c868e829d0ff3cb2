"""The ``cagegrasp`` command line.

Exit codes: 0 success; 1 a solver failure; 2 bad input (``cagegrasp: error: ...`` on stderr);
130 interrupted.  Heavy modules are imported inside the commands that need them, so that
``cagegrasp evaluate`` starts quickly.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator, Sequence

from cagegrasp import __version__
from cagegrasp.errors import CagegraspError, InputError, SolverError

__all__ = ["main"]

PROG = "cagegrasp"


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Caging-aware grasp planner: the Makita-Makihara robustness measure.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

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

    pl = sub.add_parser(
        "plan",
        help="ranked grasps of an object (mesh file or built-in) for a hand",
        description="Sample finger placements, reject collisions (FCL), rank by robustness; "
        "write a cagegrasp.grasps/1 JSON document (README, 'Grasps document').",
    )
    pl.add_argument(
        "object",
        nargs="?",
        help="mesh file (STL, OBJ, PLY, OFF, GLB, GLTF) or built-in name "
        "(see 'cagegrasp objects'; default: box)",
    )
    pl.add_argument("--hand", default="three", help="parallel | three | four | a hand JSON file")
    pl.add_argument("--samples", type=int, default=100, help="candidate placements (default 100)")
    pl.add_argument("--top", type=int, default=10, help="grasps kept in the output (default 10)")
    pl.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    pl.add_argument("--jobs", type=int, default=1, help="processes evaluating candidates")
    pl.add_argument("--mu", type=float, default=0.5, help="friction coefficient (default 0.5)")
    pl.add_argument("--tau-max", help="finger force limit, N, or 'position' (default: the hand's)")
    pl.add_argument("--gravity", help="m/s^2 in the mesh frame, e.g. '0,0,-9.81' (default)")
    pl.add_argument("--directions", default="paper", help="paper | uniform:N | uniform:N:SEED")
    pl.add_argument(
        "--support-plane",
        type=float,
        metavar="Z",
        help="a support plane at height Z (m, COM frame) no finger may go below",
    )
    pl.add_argument("--units", default="m", choices=("m", "cm", "mm"), help="mesh file units")
    pl.add_argument("--scale", type=float, help="extra scale factor for the mesh")
    pl.add_argument("--mass", type=float, help="object mass, kg")
    pl.add_argument("--density", type=float, help="object density, kg/m^3 (default 1000)")
    pl.add_argument("--repair", action="store_true", help="let trimesh repair the mesh first")
    pl.add_argument("--tip-radius", type=float, help="fingertip radius, m")
    pl.add_argument("--finger-length", type=float, help="finger body length, m")
    pl.add_argument("--finger-radius", type=float, help="finger body radius, m")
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
    pl.add_argument("--escape-runs", type=int, default=3, help="escape runs per grasp")
    pl.add_argument("--escape-time", type=float, default=1.0, help="seconds per escape run")

    es = sub.add_parser(
        "escape",
        help="escape-path search (OMPL) for grasps of a grasps document",
        description="Search escape paths of the object among the fixed fingers (SE(2) or "
        "SE(3), FCL collisions); with --energy, the escape energy under gravity.",
    )
    es.add_argument("grasps", metavar="GRASPS.json", help="a grasps document")
    which = es.add_mutually_exclusive_group()
    which.add_argument("--rank", type=int, default=1, help="the grasp to check (default 1)")
    which.add_argument("--all", action="store_true", help="every grasp of the document")
    es.add_argument("--runs", type=int, default=5, help="planner runs (default 5)")
    es.add_argument("--time", type=float, default=1.0, help="seconds per run (default 1)")
    es.add_argument("--seed", type=int, default=0, help="seed (OMPL and goal sampling)")
    es.add_argument("--energy", action="store_true", help="also find the escape energy (J)")
    es.add_argument(
        "--planner", default="rrtconnect", help="rrtconnect (default), rrt, rrtstar, bitstar"
    )
    es.add_argument("--support-plane", type=float, metavar="Z", help="support plane height, m")
    es.add_argument("--json", action="store_true", help="one JSON object per grasp per line")

    sub.add_parser("objects", help="list the built-in objects")

    sh = sub.add_parser(
        "show",
        help="pictures of a grasps document: PNG and HTML",
        description="Draw the object with the top grasps (contacts, normals, finger bodies) "
        "and their per-direction profiles.",
    )
    sh.add_argument("grasps", metavar="GRASPS.json", help="a document written by 'plan -o'")
    sh.add_argument("--top", type=int, default=3, help="grasps drawn (default 3)")
    sh.add_argument("--png", help="PNG file (default: GRASPS.png beside the document)")
    sh.add_argument("--html", help="HTML file (default: GRASPS.html beside the document)")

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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        if args.command == "evaluate":
            return _cmd_evaluate(args)
        if args.command == "paper":
            return _cmd_paper(args)
        if args.command == "plan":
            return _cmd_plan(args)
        if args.command == "objects":
            return _cmd_objects()
        if args.command == "show":
            return _cmd_show(args)
        if args.command == "escape":
            return _cmd_escape(args)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except SolverError as exc:
        print(f"{PROG}: error: solver: {exc}", file=sys.stderr)
        return 1
    except CagegraspError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        return 0
    parser.error(f"unknown command {args.command!r}")
    return 2


# -- evaluate ---------------------------------------------------------------------------------
def _read_specs(sources: Sequence[str]) -> Iterator[tuple[str, object]]:
    """Yield ``(label, decoded JSON or exception)`` for every spec, in order."""
    for src in sources:
        if src == "-":
            for lineno, line in enumerate(sys.stdin, start=1):
                if not line.strip():
                    continue
                label = f"stdin line {lineno}"
                try:
                    yield label, json.loads(line)
                except json.JSONDecodeError as exc:
                    yield label, InputError(f"not valid JSON: {exc.msg} (column {exc.colno})")
            continue
        try:
            with open(src, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            yield src, InputError(f"cannot read: {exc.strerror}")
            continue
        try:
            yield src, json.loads(text)
        except json.JSONDecodeError as exc:
            yield src, InputError(f"not valid JSON: {exc.msg} (line {exc.lineno})")
        except UnicodeDecodeError:
            yield src, InputError("not valid JSON: not UTF-8 text")


def _cmd_evaluate(args) -> int:
    from cagegrasp.quality import parse_directions, robustness
    from cagegrasp.quality.spec import parse_spec

    status = 0
    for label, obj in _read_specs(args.specs):
        try:
            if isinstance(obj, Exception):
                raise obj
            spec = parse_spec(obj)
            dirs = spec.directions
            if args.directions:
                dirs = parse_directions(args.directions, spec.grasp.dimension)
            result = robustness(spec.grasp, dirs, method=args.method)
        except InputError as exc:
            print(f"{PROG}: error: {label}: {exc}", file=sys.stderr)
            if args.json:
                _print_json({"spec": label, "error": str(exc)})
            status = 2
            continue
        if args.json:
            out = {"spec": label, "name": spec.name}
            out.update(result.to_dict())
            _print_json(out)
        else:
            print(_format_result(label if spec.name is None else f"{label} ({spec.name})", result))
            print()
    return status


def _print_json(obj) -> None:
    sys.stdout.write(json.dumps(obj, allow_nan=False) + "\n")
    sys.stdout.flush()


def _fmt(x: float | None, width: int = 9) -> str:
    if x is None:
        return "-".rjust(width)
    if math.isinf(x):
        return "blocked".rjust(width)
    return f"{x:{width}.3f}"


def _format_result(title: str, result) -> str:
    lines = [f"{title}: {result.dimension}D, method {result.method}"]
    if not result.holds:
        lines.append(
            "  does not hold: no displacement mode balances the known wrench without a "
            "disturbance; no robustness values"
        )
        return "\n".join(lines)
    m = result.min
    w = result.weakest
    weakest = f"{result.profile[w].label}" if w is not None else "none (all blocked)"
    lines.append(
        f"  min z = {_fmt(m, 0).strip()} N   sum of finite z = {result.sum_finite:.3f} N   "
        f"weakest: {weakest}   blocked: {int(result.blocked.sum())}/{len(result.profile)}"
    )
    if result.gaps:
        lines.append(f"  GAPS in directions {result.gaps} (see covered_to)")
    lines.append(f"  {'direction':<16}{'z_i [N]':>9}  {'mode':<24}{'covered to':>11}")
    for d in result.profile:
        lines.append(
            f"  {d.label:<16}{_fmt(d.value)}  {d.mode or '':<24}{_fmt(d.covered_to, 11)}"
            + ("  gap" if d.gap else "")
        )
    st = result.stats
    lines.append(
        f"  {st.lp_force} force LPs, {st.lp_kinematic} kinematic LPs, "
        f"{st.time_total_s * 1e3:.1f} ms"
    )
    return "\n".join(lines)


# -- plan -------------------------------------------------------------------------------------
def _cmd_objects() -> int:
    from cagegrasp.objects.builtin import DEFAULT_OBJECT, describe_builtins

    for name, desc in describe_builtins():
        mark = " (default)" if name == DEFAULT_OBJECT else ""
        print(f"{name:<10}{desc}{mark}")
    return 0


def _escape_entry(doc, rank, args, runs, time_limit, seed, energy) -> dict:
    from cagegrasp.planner.escape import agreement, escape_search

    res = escape_search(
        doc,
        rank=rank,
        runs=runs,
        time_limit=time_limit,
        seed=seed,
        planner=getattr(args, "planner", "rrtconnect"),
        energy=energy,
        support_plane=getattr(args, "support_plane", None),
    )
    out = {"rank": rank}
    out.update(res.to_dict())
    out["agreement"] = agreement(next(g for g in doc["grasps"] if g["rank"] == rank), res)
    return out


def _cmd_escape(args) -> int:
    from cagegrasp.planner.show import load_grasps_document

    doc = load_grasps_document(args.grasps)
    ranks = [g["rank"] for g in doc["grasps"]] if args.all else [args.rank]
    disagreements = []
    for rank in ranks:
        out = _escape_entry(doc, rank, args, args.runs, args.time, args.seed, args.energy)
        if not out["agreement"]["agree"]:
            disagreements.append(rank)
        if args.json:
            _print_json(out)
            continue
        energy = (
            ""
            if out["energy"] is None
            else f"; escape energy {out['energy']:.3f} J "
            + (f"(bracket {out['energy_bracket'][0]:.3f}-{out['energy_bracket'][1]:.3f})")
        )
        med = "" if out["median_time_s"] is None else f", median {out['median_time_s']:.3f} s"
        print(
            f"rank {rank}: {out['verdict']} (success rate {out['success_rate']:.2f}{med})"
            f"{energy}; agreement: {'yes' if out['agreement']['agree'] else 'NO'} - "
            f"{out['agreement']['reason']}"
        )
    if disagreements and not args.json:
        print(f"disagreements at ranks {disagreements}")
    return 0


def _cmd_show(args) -> int:
    import os

    from cagegrasp.planner.show import load_grasps_document, write_html, write_png

    doc = load_grasps_document(args.grasps)
    base = os.path.splitext(args.grasps)[0]
    if args.top < 1:
        raise InputError("--top must be >= 1")
    png = write_png(doc, args.png or base + ".png", top=args.top)
    html = write_html(doc, args.html or base + ".html", top=args.top)
    print(f"wrote {png}")
    print(f"wrote {html}")
    return 0


def _load_object(args):
    import os

    from cagegrasp.objects.builtin import DEFAULT_OBJECT, builtin_object
    from cagegrasp.objects.meshes import load_mesh

    name = args.object or DEFAULT_OBJECT
    if os.path.exists(name) or os.path.splitext(name)[1]:
        return load_mesh(
            name,
            units=args.units,
            scale=args.scale,
            mass=args.mass,
            density=args.density,
            repair=args.repair,
        )
    return builtin_object(name, mass=args.mass, density=args.density)


def _load_hand(args):
    import os

    from cagegrasp.objects.hands import hand_from_file, hand_preset

    hand = hand_from_file(args.hand) if os.path.exists(args.hand) else hand_preset(args.hand)
    tau = None
    if args.tau_max is not None:
        if args.tau_max == "position":
            tau = "position"
        else:
            try:
                tau = float(args.tau_max)
            except ValueError:
                raise InputError(
                    f"--tau-max: a number of N or 'position', got {args.tau_max!r}"
                ) from None
    return hand.with_overrides(
        tip_radius=args.tip_radius,
        body_length=args.finger_length,
        body_radius=args.finger_radius,
        tau_max=tau,
    )


def _progress_bar(stream):
    def show(done: int, total: int) -> None:
        width = 30
        filled = width if total == 0 else int(width * done / total)
        stream.write(f"\r  evaluating [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        if done >= total:
            stream.write("\n")
        stream.flush()

    return show


def _cmd_plan(args) -> int:
    from cagegrasp.planner.plan import plan, write_json_atomic
    from cagegrasp.planner.sampler import edge_midpoints

    obj = _load_object(args)
    hand = _load_hand(args)
    gravity = None
    if args.gravity:
        try:
            gravity = [float(x) for x in args.gravity.split(",")]
        except ValueError:
            raise InputError(f"--gravity: comma-separated numbers, got {args.gravity!r}") from None
    points = None
    if args.midpoints:
        if obj.dimension != 2:
            raise InputError("--midpoints applies to planar objects only")
        points = edge_midpoints(obj)
    interactive = sys.stdout.isatty() and not args.quiet
    result = plan(
        obj,
        hand,
        samples=args.samples,
        seed=args.seed,
        friction=args.mu,
        gravity=gravity,
        directions=args.directions,
        top=args.top,
        jobs=args.jobs,
        support_plane=args.support_plane,
        points=points,
        progress=_progress_bar(sys.stderr) if interactive else None,
    )
    doc = result.document
    if args.escape:
        for g in doc["grasps"]:
            g["escape"] = _escape_entry(
                doc, g["rank"], args, args.escape_runs, args.escape_time, args.seed, False
            )
    if args.output:
        write_json_atomic(args.output, doc)
    if args.output is None and not sys.stdout.isatty():
        sys.stdout.write(json.dumps(doc, indent=1, allow_nan=False) + "\n")
        return 0
    if not args.quiet:
        print(_format_plan(doc, result.timings))
        if args.output:
            print(f"wrote {args.output}")
    return 0


def _format_plan(doc, timings) -> str:
    o = doc["object"]
    rej = ", ".join(f"{k} {v}" for k, v in doc["rejected"].items() if v) or "none"
    lines = [
        f"{o['name']}: {o['dimension']}D, {o['mass_kg']:.4g} kg, {o['faces']} faces; hand "
        f"{doc['hand']['name']}; mu {doc['friction']}; seed {doc['seed']}",
        f"  {doc['candidates']} candidates, rejected: {rej}; {doc['evaluated']} evaluated, "
        f"{doc['holding']} hold; {timings['total_s']:.2f} s (LPs {timings['lp_s']:.2f} s)",
        f"  {'rank':>4} {'min z [N]':>10} {'sum [N]':>10} {'blocked':>8} {'epsilon':>8}  weakest",
    ]
    for g in doc["grasps"]:
        if not g["holds"]:
            lines.append(f"  {g['rank']:>4} {'does not hold':>30}")
            continue
        z = "blocked" if g["all_blocked"] else f"{g['min']:.3f}"
        weak = g["weakest"]["label"] if g["weakest"] else "-"
        lines.append(
            f"  {g['rank']:>4} {z:>10} {g['sum_finite']:>10.2f} {g['num_blocked']:>8} "
            f"{g['epsilon']:>8.4f}  {weak}" + ("  (gaps)" if g["gaps"] else "")
        )
    return "\n".join(lines)


# -- paper ------------------------------------------------------------------------------------
def _cmd_paper(args) -> int:
    from cagegrasp.planner.paper import paper_cases, paper_values
    from cagegrasp.quality import robustness

    printed = paper_values()
    rows = []
    for case in paper_cases():
        method = args.method if case.grasp.dimension == 2 else "fast"
        result = robustness(case.grasp, "paper", method=method)
        rows.append((case, result))
        if args.json:
            out = {
                "case": case.key,
                "title": case.title,
                "object": case.object_note,
                "paper_min": printed["min"].get(case.key),
                "paper_sum_finite": printed["sum_finite"].get(case.key),
                "paper_note": printed["notes"].get(case.key),
            }
            out.update(result.to_dict())
            _print_json(out)
    if not args.json:
        print(_format_paper(rows, printed))
    if args.plots:
        from cagegrasp.planner.plots import write_paper_plots

        paths = write_paper_plots(rows, args.plots)
        stream = sys.stderr if args.json else sys.stdout
        for path in paths:
            print(f"wrote {path}", file=stream)
    return 0


def _format_paper(rows, printed) -> str:
    out = [
        "Makita & Makihara, section 4: recomputed beside the printed values "
        "(mu = 0.3, tau_max = 40 N, Q_known = -9.8 N along y, M0 = 1 kg)",
        "",
        f"{'case':<7}{'title':<51}{'min z':>9}{'paper':>8}{'sum finite':>12}{'paper':>8}  blocked",
    ]
    notes = []
    seen_objects = []
    for case, r in rows:
        pm = printed["min"].get(case.key)
        ps = printed["sum_finite"].get(case.key)
        blocked = ",".join(d.label for d in r.profile if d.blocked) or "-"
        out.append(
            f"{case.key:<7}{case.title[:50]:<51}{_fmt(r.min, 9)}"
            f"{(f'{pm:.2f}' if pm is not None else '-'):>8}"
            f"{(f'{r.sum_finite:.2f}' if r.sum_finite is not None else '-'):>12}"
            f"{(f'{ps:.1f}' if ps is not None else '-'):>8}  {blocked}"
        )
        if case.key in printed["notes"]:
            notes.append(f"  {case.key}: {printed['notes'][case.key]}")
        if case.object_note not in seen_objects:
            seen_objects.append(case.object_note)
    out.append("")
    out.append("Objects:")
    out.extend(f"  {o}" for o in seen_objects)
    out.append("Notes:")
    out.extend(notes)
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
