"""The report of a suite's results: an HTML page with PNGs (one question per plot) and a
summary table (also as CSV).

Plots: holding rate per object and hand; best ``min`` per object and hand; the distribution of
``min`` and of the Ferrari-Canny epsilon over the top grasps that hold; their rank correlation
(Spearman); escape agreement counts (when the suite searched escapes); time per evaluated
candidate, per phase and hand; failures by class.
"""

from __future__ import annotations

import csv
import html
import io
import math
import os
from collections.abc import Callable

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.fileio import write_text
from cagegrasp.planner.bench.execution import SIMULATION_FIELDS, simulation_rows
from cagegrasp.planner.bench.store import ResultStore
from cagegrasp.planner.figures import plain_text, pyplot, save_png

__all__ = ["csv_cell", "summary_rows", "write_report"]

SUMMARY_FIELDS = (
    "object",
    "hand",
    "seed",
    "status",
    "error_class",
    "requested",
    "evaluated",
    "holding",
    "holding_rate",
    "best_min_N",
    "best_epsilon",
    "rejected",
    "warnings",
    "wall_s",
    "task",
)

#: First characters that make a spreadsheet take a cell for a formula (OWASP, "CSV
#: Injection"): ``=HYPERLINK(...)`` in a mesh's name would run when summary.csv is opened.
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(value):
    """A summary cell as summary.csv holds it: text that starts like a formula gets a single
    quote in front (the spreadsheet shows the text and runs nothing); numbers are written as
    numbers, negative ones too (``-1.5`` is a number to a spreadsheet, not a formula)."""
    if isinstance(value, str) and value.startswith(FORMULA_STARTS):
        return "'" + value
    return value


#: Rejection reasons a task's row names, most frequent first.
TOP_REJECTIONS = 3


def _rejections(counts: dict) -> str:
    """``"below_table 81 %, wider_than_stroke 12 %"``: the most frequent rejections, as shares
    of the placements drawn."""
    drawn = counts.get("candidates") or 0
    rejected = sorted(
        ((n, k) for k, n in (counts.get("rejected") or {}).items() if n), reverse=True
    )[:TOP_REJECTIONS]
    if not drawn or not rejected:
        return ""

    def share(n: int) -> str:
        pct = 100.0 * n / drawn
        return "<1 %" if pct < 1.0 else f"{pct:.0f} %"

    return ", ".join(f"{k} {share(n)}" for n, k in rejected)


def _held_of(rows: list[dict]) -> str:
    """``"3/5 of 20"``: grasps that hold / evaluated, of the placements requested (summed over
    the cell's seeds)."""
    done = [r for r in rows if r["evaluated"] != ""]
    if not done:
        return "-"
    held = sum(int(r["holding"] or 0) for r in done)
    evaluated = sum(int(r["evaluated"]) for r in done)
    asked = sum(int(r["requested"] or 0) for r in done)
    return f"{held}/{evaluated} of {asked}"


def _figure(x, digits: int = 3) -> str:
    """A number for the page: 3 significant digits, ``inf`` as such, blanks kept."""
    if x == "" or x is None:
        return ""
    if isinstance(x, float):
        return "inf" if math.isinf(x) else f"{x:.{digits}g}"
    return str(x)


def summary_rows(results: list[dict]) -> list[dict]:
    """One row per task (the summary table), in a stable order."""
    rows = []
    for r in results:
        spec = r["spec"]
        counts = r.get("counts") or {}
        holds = [g for g in r.get("top", []) if g["status"] == "holds"]
        mins = [math.inf if g["all_blocked"] else g["min"] for g in holds]
        evaluated = counts.get("evaluated")
        rows.append(
            {
                "object": spec["label"],
                "hand": os.path.basename(spec["hand"]),
                "seed": spec["seed"],
                "status": r["status"],
                "error_class": r.get("error_class") or "",
                "requested": spec.get("samples", ""),
                "evaluated": evaluated if evaluated is not None else "",
                "holding": counts.get("holding", ""),
                "holding_rate": (round(counts["holding"] / evaluated, 4) if evaluated else ""),
                "best_min_N": max(mins) if mins else "",
                "best_epsilon": max((g["epsilon"] for g in holds), default=""),
                "rejected": _rejections(counts),
                "warnings": " | ".join(r.get("warnings") or []),
                "wall_s": round(r.get("timings", {}).get("wall_s", 0.0), 3),
                "task": r["task"],
            }
        )
    rows.sort(key=lambda x: (x["object"], x["hand"], x["seed"]))
    return rows


def _grid(rows, value):
    objects = sorted({r["object"] for r in rows})
    hands = sorted({r["hand"] for r in rows})
    grid = np.full((len(objects), len(hands)), np.nan)
    for r in rows:
        v = value(r)
        if v is not None:
            i, j = objects.index(r["object"]), hands.index(r["hand"])
            grid[i, j] = v if np.isnan(grid[i, j]) else max(grid[i, j], v)
    return objects, hands, grid


def _heatmap(plt, rows, value, title, label, path, text=None):
    """A grid of objects x hands coloured by ``value(row)`` (the largest over a cell's seeds);
    each cell says ``text(rows of the cell)`` (default the value, 3 significant digits)."""
    import textwrap

    objects, hands, grid = _grid(rows, value)
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["object"], r["hand"]), []).append(r)
    cells = {} if text is None else {key: text(rs) for key, rs in groups.items()}
    fig, ax = plt.subplots(figsize=(2.6 + 1.3 * len(hands), 1.4 + 0.4 * len(objects)), dpi=100)
    shown = np.where(np.isfinite(grid), grid, np.nan)
    im = ax.imshow(shown, aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(hands)), [plain_text(h) for h in hands], fontsize=8)
    ax.set_yticks(range(len(objects)), [plain_text(o) for o in objects], fontsize=8)
    for i in range(len(objects)):
        for j in range(len(hands)):
            v = grid[i, j]
            shown_text = cells.get((objects[i], hands[j]))
            if shown_text is None:
                shown_text = "-" if np.isnan(v) else ("inf" if np.isinf(v) else f"{v:.3g}")
            colour = "k" if np.isnan(v) else "w"
            ax.text(
                j, i, plain_text(shown_text), ha="center", va="center", fontsize=7, color=colour
            )
    fig.colorbar(im, ax=ax, label=label)
    width = max(30, int(12 * (2.6 + 1.3 * len(hands))))  # characters that fit at 9 pt
    ax.set_title("\n".join(textwrap.wrap(title, width)), fontsize=9)
    ax.set_xlabel("hand")
    ax.set_ylabel("object")
    fig.tight_layout()
    return save_png(fig, path, "-o")


def _hist(plt, values, title, xlabel, path):
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    if values:
        ax.hist(values, bins=min(30, max(5, len(values) // 3)), color="tab:blue")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("grasps")
    fig.tight_layout()
    return save_png(fig, path, "-o")


def write_report(
    directory: str, outdir: str | None = None, warn: Callable[[str], None] | None = None
) -> list[str]:
    """Write ``index.html``, the PNGs and ``summary.csv`` of the results in ``directory``
    (into ``outdir``, default ``directory``); returns the files written.

    A damaged result (:func:`~cagegrasp.planner.bench.store.read_result`) is left out of the
    report: ``warn`` is told, one line per file, and the page says how many.

    Raises
    ------
    InputError
        No results in the folder, or none that reads back whole.
    """
    if not os.path.isdir(os.path.join(directory, "results")):
        raise InputError(f"{directory}: no results folder (run 'cagegrasp bench' first)")
    results, damaged = ResultStore(directory).scan()
    if damaged and not results:
        raise InputError(
            f"{directory}: no result reads back whole ({len(damaged)} damaged; the first: "
            f"{damaged[0]})"
        )
    if not results:
        raise InputError(f"{directory}: no results yet")
    for line in damaged:
        if warn is not None:
            warn(f"{line} (left out; 'cagegrasp bench' runs its task again)")
    outdir = outdir or directory
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as exc:
        raise InputError(f"-o {outdir}: cannot create the folder: {exc.strerror}") from None
    plt = pyplot()
    rows = summary_rows(results)
    written = []

    def out(name):
        return os.path.join(outdir, name)

    written.append(
        _heatmap(
            plt,
            rows,
            lambda r: r["holding_rate"] if r["holding_rate"] != "" else None,
            "How often does a placement hold? (cells: holding / evaluated, of requested)",
            "holding / evaluated",
            out("holding_rate.png"),
            text=_held_of,
        )
    )
    written.append(
        _heatmap(
            plt,
            rows,
            lambda r: r["best_min_N"] if r["best_min_N"] != "" else None,
            "How robust is the best grasp? (best min z_i)",
            "min z [N]",
            out("best_min.png"),
        )
    )
    holds = [g for r in results for g in r.get("top", []) if g["status"] == "holds"]
    finite = [g for g in holds if not g["all_blocked"] and g["min"] is not None]
    written.append(
        _hist(
            plt,
            [g["min"] for g in finite],
            "Robustness of the top grasps that hold",
            "min z_i [N]",
            out("min_hist.png"),
        )
    )
    written.append(
        _hist(
            plt,
            [g["epsilon"] for g in holds],
            "Ferrari-Canny epsilon of the top grasps that hold",
            "epsilon (L1, torque / object radius) [1]",
            out("epsilon_hist.png"),
        )
    )
    rho = None
    fig, ax = plt.subplots(figsize=(5, 4), dpi=100)
    if len(finite) >= 3:
        from scipy.stats import spearmanr

        rho = float(spearmanr([g["min"] for g in finite], [g["epsilon"] for g in finite])[0])
        ax.scatter([g["epsilon"] for g in finite], [g["min"] for g in finite], s=10)
    ax.set_xlabel("Ferrari-Canny epsilon [1]")
    ax.set_ylabel("min z_i [N]")
    title = "Do the measure and epsilon rank alike?"
    ax.set_title(title + ("" if rho is None else f" Spearman rho = {rho:.2f}"), fontsize=9)
    fig.tight_layout()
    written.append(save_png(fig, out("rank_correlation.png"), "-o"))
    outcomes = {}
    for g in holds:
        if g.get("escape"):
            outcomes[g["escape"]["outcome"]] = outcomes.get(g["escape"]["outcome"], 0) + 1
    if outcomes:
        fig, ax = plt.subplots(figsize=(5, 3.4), dpi=100)
        ax.bar([plain_text(k) for k in outcomes], list(outcomes.values()), color="tab:green")
        ax.set_title("Does the escape search agree with the measure?", fontsize=10)
        ax.set_ylabel("grasps")
        fig.tight_layout()
        written.append(save_png(fig, out("escape_agreement.png"), "-o"))
    phases = ("sampling_s", "fcl_s", "evaluation_s")
    per_hand: dict[str, np.ndarray] = {}
    for r in results:
        ev = (r.get("counts") or {}).get("evaluated")
        if r["status"] != "ok" or not ev:
            continue
        hand = os.path.basename(r["spec"]["hand"])
        t = np.array([r["timings"].get(p, 0.0) / ev for p in phases])
        per_hand[hand] = per_hand.get(hand, np.zeros(3)) + t
    counts = {
        h: sum(1 for r in results if os.path.basename(r["spec"]["hand"]) == h) for h in per_hand
    }
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    bottom = np.zeros(len(per_hand))
    names = sorted(per_hand)
    for k, p in enumerate(phases):
        vals = np.array([1e3 * per_hand[h][k] / counts[h] for h in names])
        ax.bar([plain_text(h) for h in names], vals, bottom=bottom, label=p.removesuffix("_s"))
        bottom += vals
    ax.set_ylabel("ms per evaluated candidate")
    ax.set_title("Where does the time go? (mean over tasks)", fontsize=10)
    if names:
        ax.legend(fontsize=8)
    fig.tight_layout()
    written.append(save_png(fig, out("time_per_candidate.png"), "-o"))
    failures = {}
    for r in results:
        if r["status"] != "ok":
            failures[r.get("error_class") or "?"] = failures.get(r.get("error_class") or "?", 0) + 1
    if failures:  # no empty plot when nothing failed
        fig, ax = plt.subplots(figsize=(5, 3.4), dpi=100)
        ax.bar([plain_text(k) for k in failures], list(failures.values()), color="tab:red")
        ax.set_title("Why did tasks fail?", fontsize=10)
        ax.set_ylabel("tasks")
        fig.tight_layout()
        written.append(save_png(fig, out("failures.png"), "-o"))
    sim_rows, sim_totals = simulation_rows(results)
    if sim_rows:
        written.append(_execution_plot(plt, sim_totals, out("simulated_top5.png")))
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=SIMULATION_FIELDS)
        w.writeheader()
        w.writerows({k: csv_cell(v) for k, v in r.items()} for r in [*sim_rows, *sim_totals])
        written.append(write_text(out("simulation.csv"), buf.getvalue(), "-o"))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS)
    w.writeheader()
    w.writerows({k: csv_cell(v) for k, v in r.items()} for r in rows)
    written.append(write_text(out("summary.csv"), buf.getvalue(), "-o"))
    skipped = sorted(
        {
            (os.path.basename(r["spec"]["hand"]), r["simulation"]["skipped"])
            for r in results
            if (r.get("simulation") or {}).get("skipped")
        }
    )
    page = _page(rows, written, rho, failures, len(damaged), [*sim_rows, *sim_totals], skipped)
    written.append(write_text(out("index.html"), page, "-o"))
    return written


def _execution_plot(plt, totals: list[dict], path: str) -> str:
    """Per hand, the simulated successes of the top-5 of each task by the measure, by
    epsilon and at random (expected), as shares of the top-5 grasps."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=100)
    hands = [t["hand"] for t in totals]
    series = [("measure", "tab:green"), ("epsilon", "tab:blue"), ("random", "tab:gray")]
    if all(t["top5_robust"] != "" for t in totals):
        series.insert(1, ("robust", "tab:olive"))
    width = 0.8 / len(series)
    for j, (by, color) in enumerate(series):
        shares = []
        for t in totals:
            asked = t["top5_of"]  # the grasps in the tasks' top-5s (a pool may be smaller)
            shares.append(100.0 * t[f"top5_{by}"] / asked if asked else 0.0)
        xs = [i + (j - 0.5 * (len(series) - 1)) * width for i in range(len(hands))]
        ax.bar(
            xs,
            shares,
            width,
            label={"random": "5 at random (expected)", "robust": "top-5 robust"}.get(
                by, f"top-5 by {by}"
            ),
            color=color,
        )
        for x, share, t in zip(xs, shares, totals, strict=True):
            ax.text(
                x, share + 1.5, f"{t[f'top5_{by}']:.4g}/{t['top5_of']}", ha="center", fontsize=7
            )
    ax.set_xticks(range(len(hands)), [plain_text(h) for h in hands])
    ax.set_xlim(-0.6, len(hands) - 0.4)
    ax.set_ylabel("succeed when executed [%]")
    ax.set_ylim(0, 125)
    ax.set_yticks(range(0, 101, 20))
    ax.set_title("Do the top grasps work when executed? (MuJoCo)", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", ncol=len(series))
    fig.tight_layout()
    return save_png(fig, path, "-o")


def _page(rows, files, rho, failures, damaged: int = 0, sim_rows=(), skipped=()) -> str:
    images = "".join(
        f'<figure><img src="{html.escape(os.path.basename(f))}"></figure>'
        for f in files
        if f.endswith(".png")
    )
    head = "".join(f"<th>{html.escape(k)}</th>" for k in SUMMARY_FIELDS)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_figure(r[k]))}</td>" for k in SUMMARY_FIELDS) + "</tr>"
        for r in rows
    )
    ok = sum(1 for r in rows if r["status"] == "ok")
    corr = "" if rho is None else f"; Spearman rho (min z vs epsilon) {rho:.2f}"
    fails = ", ".join(f"{k} {v}" for k, v in failures.items()) or "none"
    left_out = (
        f" {damaged} damaged result file{'s' if damaged != 1 else ''} left out (run "
        "'cagegrasp bench' on the suite again to redo their tasks)."
        if damaged
        else ""
    )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>cagegrasp bench</title>"
        "<style>body{font:14px sans-serif;margin:2em}figure{display:inline-block;margin:1em}"
        "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;"
        "padding:2px 6px}</style></head><body>"
        f"<h1>cagegrasp bench: {len(rows)} tasks</h1>"
        f"<p>{ok} ok, {len(rows) - ok} failed ({html.escape(fails)}){corr}. "
        f"summary.csv holds this table.{html.escape(left_out)}</p>"
        f"{images}{_execution_table(sim_rows, skipped)}"
        f"<h2>Tasks</h2><table><tr>{head}</tr>{body}</table></body></html>"
    )


def _execution_table(sim_rows, skipped=()) -> str:
    """The page's table of simulated execution (empty when nothing was simulated), and the
    hands a suite asked to simulate that ``simulate`` does not model."""
    notes = "".join(
        f"<p>not simulated: {html.escape(hand)} ({html.escape(why)})</p>" for hand, why in skipped
    )
    if not sim_rows:
        return f"<h2>Simulated execution</h2>{notes}" if notes else ""
    fields = [f for f in SIMULATION_FIELDS if f != "protocol"]
    head = "".join(f"<th>{html.escape(k)}</th>" for k in fields)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_figure(r[k], 4))}</td>" for k in fields) + "</tr>"
        for r in sim_rows
    )
    protocol = sim_rows[0]["protocol"]
    return (
        f"<h2>Simulated execution ({html.escape(protocol)}, MuJoCo)</h2><p>Per task, the "
        "grasps it kept, simulated: successes of the top-5 and top-10 by the measure, by "
        "epsilon and at random (expected), the precision and recall of 'holds', rank "
        "correlations with the largest pull held (tug), failure causes; with trials under "
        "pose and friction error (settings.simulate_trials), the err_ columns: each "
        "ranking's top-k by the sum of its grasps' success rates under error, and the "
        "precision and recall of 'holds' and 'holds robustly' against a success rate of at "
        "least 0.5. simulation.csv holds this table.</p>"
        f"<table><tr>{head}</tr>{body}</table>{notes}"
    )
