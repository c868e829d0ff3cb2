"""The commands: thin layers that read arguments, call the library and write results.

Heavy modules are imported inside the commands that need them, so that ``cagegrasp evaluate``
starts quickly (numpy and HiGHS only).
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import nullcontext
from typing import Any

from cagegrasp.errors import CagegraspError, InputError
from cagegrasp.fileio import json_text, parse_json_text, read_input_bytes, write_stdout
from cagegrasp.planner.cli.formatting import (
    format_escape,
    format_paper,
    format_physics,
    format_plan,
    format_result,
    format_simulation,
)
from cagegrasp.planner.cli.parsers import PROG

__all__ = ["COMMANDS"]


def _out(text: str = "") -> None:
    write_stdout(text + "\n")


def _err(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _json_line(obj) -> None:
    write_stdout(_JSON_LINE.encode(obj) + "\n")


#: ``json.dumps(obj, allow_nan=False)``'s encoder, made once (``json.dumps`` makes one per call
#: for any argument but the defaults: a tenth of a line of ``evaluate --json``).
_JSON_LINE = json.JSONEncoder(allow_nan=False)


# -- evaluate ---------------------------------------------------------------------------------
def _fd_lines(fd: int) -> Iterator[bytes]:
    """The lines of a file descriptor, read with ``os.read``: no lock of Python's buffered
    reader is held while it waits, so a reader thread blocked here (evaluate's, which reads
    ahead) cannot stop the interpreter from exiting."""
    rest = b""
    while True:
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            break
        rest += chunk
        *lines, rest = rest.split(b"\n")
        for line in lines:
            yield line + b"\n"
    if rest:
        yield rest


def _stdin_lines() -> Iterator[tuple[int, str | Exception]]:
    stream = sys.stdin
    if stream is None:
        raise InputError("standard input is closed (give SPEC files, or pipe specs into '-')")
    binary = getattr(stream, "buffer", None)
    try:
        source = binary if binary is not None else stream
        try:  # the real standard input, by its descriptor (nothing has read from it yet)
            source = _fd_lines(source.fileno())
        except (AttributeError, OSError, ValueError):  # a stream without one (io.StringIO)
            pass
        for lineno, raw in enumerate(source, start=1):
            if isinstance(raw, bytes):
                try:
                    raw = raw.decode("utf-8")
                except UnicodeDecodeError:
                    yield lineno, InputError("not valid JSON: not UTF-8 text")
                    continue
            yield lineno, raw
    except OSError as exc:  # e.g. stdin closed with <&-
        raise InputError(f"cannot read standard input: {exc.strerror or exc}") from None
    except ValueError:  # a closed file object
        raise InputError("standard input is closed") from None


def read_specs(sources: Sequence[str]) -> Iterator[tuple[str, object]]:
    """Yield ``(label, decoded JSON or the InputError of reading it)`` per spec, in order."""
    for src in sources:
        if src == "-":
            for lineno, line in _stdin_lines():
                label = f"stdin line {lineno}"
                if isinstance(line, Exception):
                    yield label, line
                    continue
                if not line.strip():
                    continue
                try:
                    yield label, parse_json_text(line, label)
                except InputError as exc:
                    yield label, InputError(str(exc).removeprefix(f"{label}: "))
            continue
        try:  # a regular file: a pipe is read through '-', never opened by name (it blocks)
            data = read_input_bytes(src, hint=" (pipe specs into '-')")
        except InputError as exc:
            yield src, InputError(str(exc).removeprefix(f"{src}: "))
            continue
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            yield src, InputError("not valid JSON: not UTF-8 text")
            continue
        try:
            yield src, parse_json_text(text, src)
        except InputError as exc:
            yield src, InputError(str(exc).removeprefix(f"{src}: "))


#: Most specs evaluated in one call of the compiled core (``robustness_batch``): enough that
#: the call's crossing and the threads' start are paid once per many specs, few enough that the
#: first results of a long file are written soon (a batch of Table 1 specs takes ~10 ms).
EVALUATE_BATCH = 64


def _arrived(items: Iterator, most: int) -> Iterator[list]:
    """``items`` in lists of what has arrived: each list waits for one item, then takes those
    already read, up to ``most``.  A daemon thread reads ``items`` ahead, so that a pipe's
    specs are evaluated as they come (one at a time when they come one at a time) and a file's
    in batches; an error of reading is raised where it happened in the order."""
    import queue
    import threading

    done = object()
    box: queue.Queue = queue.Queue(maxsize=4 * most)

    def read() -> None:
        try:
            for item in items:
                box.put((True, item))
        except BaseException as exc:  # handed over to the consumer, raised there
            box.put((False, exc))
        box.put((True, done))

    threading.Thread(target=read, name="cagegrasp-evaluate-reader", daemon=True).start()
    while True:
        batch: list = []
        ok, item = box.get()
        while True:
            if not ok:
                if batch:
                    yield batch
                raise item
            if item is done:
                if batch:
                    yield batch
                return
            batch.append(item)
            if len(batch) >= most:
                break
            try:
                ok, item = box.get_nowait()
            except queue.Empty:
                break
        yield batch


def cmd_evaluate(args) -> int:
    from cagegrasp.planner.workers import default_jobs

    threads = args.jobs or default_jobs()
    status = 0
    # a batch's JSON lines, written together (one write and flush for the batch's results,
    # which are all known at once), and before any error message, so that the two streams
    # are written in the order of the specs as one line at a time would
    lines: list[str] = []

    def write_lines() -> None:
        if lines:
            write_stdout("".join(lines))
            lines.clear()

    def failed(label: str, exc: CagegraspError) -> None:
        nonlocal status
        write_lines()
        _err(f"{PROG}: error: {label}: {exc}")
        if args.json:
            lines.append(_JSON_LINE.encode({"spec": label, "error": str(exc)}) + "\n")
        status = max(status, exc.exit_code)

    for batch in _arrived(read_specs(args.specs), EVALUATE_BATCH):
        try:
            _evaluate_batch(batch, args, threads, lines, failed)
        finally:
            write_lines()
    return status


def _evaluate_batch(batch: list, args, threads: int, lines: list[str], failed) -> None:
    """``cmd_evaluate`` on one batch of ``(label, decoded spec or error)``: each spec parsed
    in order, those that parse evaluated together; ``--json`` lines appended to ``lines``,
    the text form written, a failure given to ``failed(label, error)``."""
    from cagegrasp.quality import parse_directions, robustness_batch
    from cagegrasp.quality.spec import parse_spec

    # each spec parsed in order; those that parse are evaluated together
    parsed: list = []
    for label, obj in batch:
        try:
            if isinstance(obj, Exception):
                raise obj
            spec = parse_spec(obj)
            dirs = spec.directions
            if args.directions:
                dirs = parse_directions(args.directions, spec.grasp.dimension)
            parsed.append((label, spec, dirs))
        except CagegraspError as exc:
            parsed.append((label, exc, None))
    good = [(spec, dirs) for _, spec, dirs in parsed if dirs is not None]
    results = iter(
        robustness_batch(
            [spec.grasp for spec, _ in good],
            [dirs for _, dirs in good],
            method=args.method,
            time_limit_s=args.time_limit,
            threads=threads,
            errors="return",
        )
        if good
        else []
    )
    for label, spec, dirs in parsed:
        if dirs is None:
            failed(label, spec)
            continue
        result = next(results)
        if isinstance(result, CagegraspError):
            failed(label, result)
            continue
        if args.json:  # json.dumps of {"spec", "name", **result.to_dict()}
            lines.append(result.to_json({"spec": label, "name": spec.name}) + "\n")
        else:
            _out(format_result(label if spec.name is None else f"{label} ({spec.name})", result))
            _out()


# -- objects ----------------------------------------------------------------------------------
def cmd_objects(args) -> int:
    from cagegrasp.objects.builtin import DEFAULT_OBJECT, describe_builtins

    for name, desc in describe_builtins():
        mark = " (default)" if name == DEFAULT_OBJECT else ""
        _out(f"{name:<10}{desc}{mark}")
    return 0


# -- plan -------------------------------------------------------------------------------------
def _load_hand(args):
    from cagegrasp.objects.hands import load_hand
    from cagegrasp.planner.hands import hand_kind

    hand = load_hand(args.hand)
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
    fingertip = {
        "tip_radius": args.tip_radius,
        "body_length": args.finger_length,
        "body_radius": args.finger_radius,
    }
    gripper = {"compliance": args.compliance, "pregrasp": args.pregrasp}
    return hand_kind(hand).with_options(tau, fingertip, gripper)


def _gravity(text: str | None):
    if not text:
        return None
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise InputError(f"--gravity: comma-separated numbers, got {text!r}") from None


def _missing_inputs(args) -> None:
    """Refuse a mesh or hand file that is not there, or is not a regular file (a named pipe, a
    device), before the heavy imports (trimesh, pinocchio: seconds on a cold start)."""
    from cagegrasp.fileio import check_input_file

    obj = args.object
    if obj and (os.path.splitext(obj)[1] or os.path.lexists(obj)):  # a file, not a built-in
        check_input_file(obj)
    hand = args.hand
    if hand and (hand.lower().endswith((".json", ".urdf")) or os.path.lexists(hand)):
        check_input_file(hand, f"--hand {hand}")


def cmd_plan(args) -> int:
    from cagegrasp.planner.collision import SAFETY_MARGIN_M, check_safety_margin

    margin = SAFETY_MARGIN_M if args.clearance is None else check_safety_margin(args.clearance)
    _missing_inputs(args)
    from cagegrasp.fileio import check_output_path
    from cagegrasp.objects.hands import hand_files
    from cagegrasp.objects.loading import load_object
    from cagegrasp.objects.meshes import Intake
    from cagegrasp.planner.cli.progress import progress_for
    from cagegrasp.planner.document import write_document
    from cagegrasp.planner.escape import escape_plan
    from cagegrasp.planner.escape.search import check_settings
    from cagegrasp.planner.planning import plan
    from cagegrasp.planner.sampler import edge_midpoints
    from cagegrasp.planner.scene import scene_for
    from cagegrasp.planner.workers import default_jobs

    inputs = [p for p in (args.object, args.hand) if p and os.path.exists(p)]
    if args.output is not None:
        check_output_path(args.output, "-o", inputs)
    if args.escape:
        check_settings(args.escape_runs, args.escape_time, "rrtconnect")
    intake = Intake(
        args.units, args.scale, args.mass, args.density, args.repair, args.body, args.remesh
    )
    progress = progress_for(args.quiet)
    try:
        with progress.step(f"loading the hand {args.hand}"):
            hand = _load_hand(args)
            graspable = hand.graspable(args.mu)
        inputs += hand_files(hand, args.hand)  # a URDF and its meshes are inputs too
        if args.output is not None:
            check_output_path(args.output, "-o", inputs)
        with progress.step(f"reading {args.object or 'the default object'}"):
            obj = load_object(
                args.object,
                intake,
                max_faces=args.max_faces,
                graspable=graspable,
                time_limit_s=args.intake_time,
            )
        if obj.units is not None and obj.units.guessed:
            _err(f"{PROG}: {obj.units.message()}")
        points = note = None
        if args.midpoints:
            points, note = edge_midpoints(obj), "edge midpoints"
        rests = obj.dimension == 3 and not args.no_table
        given = _gravity(args.gravity)
        with progress.step("finding its resting pose on the table") if rests else nullcontext():
            scene, gravity = scene_for(obj, rests, args.pose, args.up, given)
        result = plan(
            obj,
            hand,
            samples=args.samples,
            seed=args.seed,
            friction=args.mu,
            gravity=gravity,
            directions=args.directions,
            top=args.top,
            jobs=args.jobs or default_jobs(),
            scene=scene,
            points=points,
            points_note=note,
            progress=progress,
            time_limit_s=args.time_limit,
            rolls=args.rolls,
            sample_time_s=args.sample_time,
            exhaustive=args.exhaustive,
            uncertainty=None if args.uncertainty is None else {"samples": args.uncertainty},
            normals=args.normals,
            safety_margin_m=margin,
        )
        progress.end()
        if args.escape:
            escape_plan(result, args.escape_runs, args.escape_time, args.seed, progress.step)
        doc = result.document()
        if args.output:
            write_document(args.output, doc, inputs)
        if args.output is None and not sys.stdout.isatty():
            write_stdout(json_text(doc))
        elif not args.quiet:
            _out(format_plan(result))
            if args.output:
                _out(f"wrote {args.output}")
        for line in result.warnings:  # after the table, on stderr: also when piped or quiet
            _err(f"{PROG}: warning: {line}")
        return 0
    finally:
        progress.close()


# -- escape -----------------------------------------------------------------------------------
def cmd_escape(args) -> int:
    from cagegrasp.planner.document import load_document
    from cagegrasp.planner.escape import EscapeProblem, escape_report
    from cagegrasp.planner.escape.search import check_settings

    check_settings(args.runs, args.time, args.planner)
    doc = load_document(args.grasps)
    ranks = doc.ranks if args.all else [args.rank]
    entries = [doc.grasp(r) for r in ranks]  # every rank checked before any search
    if not entries:
        raise InputError(f"{args.grasps}: the document holds no grasps")
    contradictions = []
    from cagegrasp.planner.cli.progress import progress_for

    progress = progress_for(args.quiet)
    for g in entries:
        out: dict[str, Any] = {"rank": g.rank}
        with progress.step(f"escape search of rank {g.rank}"):
            out.update(
                escape_report(
                    EscapeProblem.of(doc, g),
                    g.grasp,
                    g.directions,
                    args.runs,
                    args.time,
                    args.seed,
                    args.planner,
                    args.energy,
                    timings=True,
                )
            )
        if out["agreement"]["outcome"] == "contradiction":
            contradictions.append(g.rank)
        if args.json:
            _json_line(out)
        else:
            _out(format_escape(g.rank, out))
    progress.close()
    if contradictions:
        _err(
            f"{PROG}: warning: the measure and the escape search contradict each other at "
            f"ranks {contradictions} (a bug in one of the two: please report it)"
        )
    return 0


# -- show -------------------------------------------------------------------------------------
def cmd_show(args) -> int:
    from cagegrasp.fileio import check_output_path
    from cagegrasp.planner.cli.progress import progress_for
    from cagegrasp.planner.document import load_document
    from cagegrasp.planner.show import MAX_SHOW_TOP, write_html, write_png

    if args.top > MAX_SHOW_TOP:
        raise InputError(f"--top: at most {MAX_SHOW_TOP} grasps in one picture, got {args.top}")
    base = os.path.splitext(args.grasps)[0]
    png = args.png if args.png is not None else base + ".png"
    html = args.html if args.html is not None else base + ".html"
    if not png.lower().endswith(".png"):
        raise InputError(f"--png {png}: the file name must end in .png")
    if not html.lower().endswith((".html", ".htm")):
        raise InputError(f"--html {html}: the file name must end in .html")
    if os.path.abspath(png) == os.path.abspath(html):
        raise InputError("--png and --html name the same file")
    inputs = [args.grasps]
    check_output_path(png, "--png", inputs)
    check_output_path(html, "--html", inputs)
    doc = load_document(args.grasps)
    inputs += doc.input_files()
    check_output_path(png, "--png", inputs)
    check_output_path(html, "--html", inputs)
    with progress_for(args.quiet) as progress:
        with progress.step("rebuilding the object"):
            doc.object  # noqa: B018 - the mesh intake, timed as its own step
        with progress.step(f"drawing {png}"):
            write_png(doc, png, top=args.top, inputs=inputs)
        with progress.step(f"writing {html}"):
            write_html(doc, html, top=args.top, inputs=inputs)
    _out(f"wrote {png}")
    _out(f"wrote {html}")
    return 0


# -- export -----------------------------------------------------------------------------------
def cmd_export(args) -> int:
    from cagegrasp.fileio import check_output_path
    from cagegrasp.planner.document import load_document
    from cagegrasp.planner.export import export_grasps

    inputs = [args.grasps]
    check_output_path(args.output, "-o", inputs)
    doc = load_document(args.grasps)
    inputs += doc.input_files()  # its mesh and hand files: the document is rebuilt from them
    check_output_path(args.output, "-o", inputs)
    count = export_grasps(doc, args.output, args.format, args.all, args.object_id, inputs)
    _out(f"wrote {count} grasps to {args.output} ({args.format})")
    return 0


# -- bench and report -------------------------------------------------------------------------
def _bench_progress(progress):
    def show(p: dict) -> None:
        eta = "-" if p["eta_s"] is None else f"{p['eta_s']:.0f} s"
        progress(
            "tasks",
            p["done"],
            p["total"],
            f"({p['skipped']} done before), {p['failed']} failed, "
            f"{p['rate_per_s'] * 60:.1f}/min, ETA {eta}",
        )

    return show


def cmd_bench(args) -> int:
    from cagegrasp.planner.bench import load_suite
    from cagegrasp.planner.bench.run import check_scheduler, run_suite
    from cagegrasp.planner.cli.progress import progress_for

    if args.scheduler is not None:  # before the suite is read, before any work
        check_scheduler(args.scheduler)
    suite = load_suite(args.suite)
    with progress_for(args.quiet) as progress:
        summary = run_suite(
            suite,
            args.out,
            args.workers,
            args.scheduler,
            _bench_progress(progress),
            warn=lambda line: _err(f"{PROG}: warning: {line}"),
        )
    rate = summary["tasks_per_min"]
    _out(
        f"suite {suite.name}: {summary['total']} tasks, {summary['skipped']} done before, "
        f"{summary['ran']} ran ({summary['ok']} ok, {summary['failed']} failed) in "
        f"{summary['wall_s']:.1f} s" + ("" if rate is None else f" ({rate:.1f} tasks/min)")
    )
    return 0


def cmd_report(args) -> int:
    from cagegrasp.planner.bench.report import write_report

    warn = lambda line: _err(f"{PROG}: warning: {line}")  # noqa: E731
    for path in write_report(args.results, args.output, warn):
        _out(f"wrote {path}")
    return 0


# -- paper ------------------------------------------------------------------------------------
def cmd_paper(args) -> int:
    from cagegrasp.planner.paper import paper_cases, paper_values
    from cagegrasp.quality import robustness

    values = paper_values()
    rows = []
    for case in paper_cases():
        method = args.method if case.grasp.dimension == 2 else "fast"
        result = robustness(case.grasp, "paper", method=method)
        rows.append((case, result))
        if args.json:
            v = values["cases"].get(case.key, {})
            out = {
                "case": case.key,
                "title": case.title,
                "object": case.object_note,
                "paper_min": v.get("printed_min"),
                "paper_sum_finite": v.get("printed_sum_finite"),
                "verified_min": v.get("verified_min"),
                "verified_sum_finite": v.get("verified_sum_finite"),
                "paper_note": v.get("note"),
            }
            out.update(result.to_dict())
            _json_line(out)
    if not args.json:
        _out(format_paper(rows, values))
    if args.plots:
        from cagegrasp.planner.paper.plots import write_paper_plots

        for path in write_paper_plots(rows, args.plots):
            if args.json:
                _err(f"wrote {path}")
            else:
                _out(f"wrote {path}")
    return 0


# -- validate ---------------------------------------------------------------------------------
def _validate_targets(source: str, rank: int, every: bool):
    """``([(title, grasp, directions)], inputs)`` of a spec, a document's grasps or a paper
    case; ``inputs``: the files a document was made from (its mesh, a URDF hand's files)."""
    if source.startswith("paper:"):
        from cagegrasp.planner.paper import paper_cases

        cases = {c.key: c for c in paper_cases()}
        key = source.removeprefix("paper:")
        if key not in cases:
            raise InputError(f"{source}: no such paper case (one of {', '.join(cases)})")
        return [(f"{key} ({cases[key].title})", cases[key].grasp, "paper")], []
    from cagegrasp.fileio import read_json_object

    data = read_json_object(source, "grasp spec or grasps document")
    if "schema" in data:
        from cagegrasp.planner.document import GraspsDocument

        doc = GraspsDocument(data, where=source)
        ranks = doc.ranks if every else [rank]
        entries = [doc.grasp(r) for r in ranks]
        if not entries:
            raise InputError(f"{source}: the document holds no grasps")
        targets = [(f"{source} rank {g.rank}", g.grasp, g.directions) for g in entries]
        return targets, doc.input_files()
    from cagegrasp.quality.spec import parse_spec

    spec = parse_spec(data)
    title = source if spec.name is None else f"{source} ({spec.name})"
    return [(title, spec.grasp, spec.directions)], []


def cmd_validate(args) -> int:
    from cagegrasp.alarms import time_limit
    from cagegrasp.fileio import check_output_path, write_json
    from cagegrasp.planner.cli.progress import progress_for
    from cagegrasp.planner.physics import check_grasp

    inputs = [] if args.source.startswith("paper:") else [args.source]
    if args.plot is not None:
        if not args.plot.lower().endswith(".png"):
            raise InputError(f"--plot {args.plot}: the file name must end in .png")
        check_output_path(args.plot, "--plot", inputs)
    if args.output is not None:
        check_output_path(args.output, "-o", inputs)
    targets, more = _validate_targets(args.source, args.rank, args.all)
    inputs += more  # a document's mesh and hand files: no output may replace them
    for path, option in ((args.plot, "--plot"), (args.output, "-o")):
        if path is not None:
            check_output_path(path, option, inputs)
    checks, out_docs = [], []
    limit = time_limit(
        args.time_limit,
        f"validate ran past its limit of {args.time_limit:g} s (--time-limit): check fewer "
        "grasps or directions, or raise the limit",
    )
    with progress_for(args.quiet) as reporter, limit:
        for title, grasp, dirs in targets:
            check = check_grasp(
                grasp,
                args.directions or dirs,
                name=title,
                cone_edges=args.cone_edges,
                progress=lambda done, total, t=title: reporter(
                    f"simulating {t}", done, total, "directions"
                ),
            )
            reporter.end()
            checks.append(check)
            doc = {"source": args.source, "title": title}
            doc.update(check.to_dict())
            out_docs.append(doc)
            if args.json:
                _json_line(doc)
            else:
                _out(format_physics(title, check))
                _out()
    if args.output is not None:
        write_json(args.output, {"schema": "cagegrasp.physics/1", "checks": out_docs}, "-o", inputs)
        (_err if args.json else _out)(f"wrote {args.output}")
    if args.plot is not None:
        from cagegrasp.planner.physics.plots import check_chart

        check_chart([c for c in checks if c.holds] or checks, args.plot, "--plot", inputs)
        (_err if args.json else _out)(f"wrote {args.plot}")
    return 0


# -- simulate ---------------------------------------------------------------------------------
def cmd_simulate(args) -> int:
    from cagegrasp.fileio import check_input_file, check_output_path
    from cagegrasp.planner.cli.progress import progress_for
    from cagegrasp.planner.document import load_document, write_document
    from cagegrasp.planner.physics.gripper_scene import object_geometry
    from cagegrasp.planner.physics.model import _mujoco
    from cagegrasp.planner.physics.simulate import (
        check_simulatable,
        check_trials,
        simulate_document,
        simulation_section,
    )
    from cagegrasp.planner.workers import default_jobs

    check_input_file(args.grasps)
    inputs = [args.grasps]
    if args.output is not None:
        check_output_path(args.output, "-o", inputs)
    check_trials(args.trials, args.trial_seed)
    doc = load_document(args.grasps)
    check_simulatable(doc)
    inputs += doc.input_files()
    if args.output is not None:
        check_output_path(args.output, "-o", inputs)
    if args.all:
        ranks = doc.ranks
    elif args.top is not None:
        ranks = doc.ranks[: args.top]
        if len(ranks) < args.top:
            have = len(doc.ranks)
            raise InputError(
                f"--top {args.top}: {args.grasps} holds {have} grasp{'s' if have != 1 else ''}"
            )
    else:
        ranks = [args.rank or 1]
        doc.grasp(ranks[0])  # a rank it does not have: the one-line error before any work
    if not ranks:
        raise InputError(f"{args.grasps}: the document holds no grasps")
    _mujoco()  # the physics extra, before any work
    jobs = min(args.jobs or default_jobs(), len(ranks) * (1 + args.trials))
    unit = "runs" if args.trials else "grasps"  # with trials: each grasp's and its trials
    with progress_for(args.quiet) as progress:
        with progress.step("rebuilding the object"):
            doc.object  # noqa: B018 - the mesh intake, timed as its own step
        with progress.step("making its collision geometry"):
            geometry = object_geometry(doc)
        outcomes = simulate_document(
            doc,
            ranks,
            args.protocol,
            jobs,
            progress=lambda done, total: progress("simulating", done, total, unit),
            geometry=geometry,
            trials=args.trials,
            trial_seed=args.trial_seed,
        )
    rows = [(doc.grasp(o.rank), o.to_dict()) for o in outcomes]
    if args.trials:
        for (_, o), outcome in zip(rows, outcomes, strict=True):
            o["trials"] = outcome.trials
    if args.json:
        for _, o in rows:
            _json_line({"protocol": args.protocol, **o})
    else:
        _out(format_simulation(f"{args.grasps} ({doc.name}, {args.protocol})", rows))
    if args.output is not None:
        data = json.loads(json.dumps(doc.data))
        by_rank = {o.rank: o for o in outcomes}
        for entry in data["grasps"]:
            if entry["rank"] in by_rank:
                entry["simulation"] = simulation_section(
                    by_rank[entry["rank"]], args.protocol, doc=doc
                )
        write_document(args.output, data, inputs)
        (_err if args.json else _out)(f"wrote {args.output}")
    return 0


COMMANDS = {
    "evaluate": cmd_evaluate,
    "plan": cmd_plan,
    "escape": cmd_escape,
    "objects": cmd_objects,
    "show": cmd_show,
    "export": cmd_export,
    "bench": cmd_bench,
    "report": cmd_report,
    "paper": cmd_paper,
    "validate": cmd_validate,
    "simulate": cmd_simulate,
}
