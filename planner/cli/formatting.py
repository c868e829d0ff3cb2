"""Readable text of the command line's results (tables), apart from the commands."""

from __future__ import annotations

import math

from cagegrasp.planner.uncertainty import ROBUST_HOLD_SHARE

__all__ = [
    "fmt",
    "format_escape",
    "format_paper",
    "format_physics",
    "format_plan",
    "format_result",
    "table",
]


def fmt(x: float | None, width: int = 9) -> str:
    """A value in N: ``-`` when absent, ``blocked`` when infinite."""
    if x is None:
        return "-".rjust(width)
    if math.isinf(x):
        return "blocked".rjust(width)
    return f"{x:{width}.3f}"


def table(header: list[str], rows: list[list[str]], layout: list[tuple], indent="  ") -> list[str]:
    """Lines of a table whose columns are as wide as their contents, so that no two cells
    ever run together (a resistance of 1e12 N, a long direction label).

    Parameters
    ----------
    header : list of str
    rows : list of list of str
        The cells, one list per row, as many as ``layout``; a row may carry one more, a
        free-text tail written after two spaces.
    layout : list of tuple
        Per column ``(align, least)`` or ``(align, least, gap)``: its alignment (``"<"`` left,
        ``">"`` right), its least width, and a literal written before it (``"  "``).  A column
        is one character wider than its widest cell, at least ``least``: a left-aligned cell
        always ends in a space, a right-aligned one always starts with one.
    indent : str

    Returns
    -------
    list of str
        The header line, then one line per row (trailing spaces removed).
    """
    widths = []
    for j, (_, least, *_) in enumerate(layout):
        widest = max(len(r[j]) for r in [header, *rows])
        widths.append(max(least, widest + 1))

    def line(cells: list[str]) -> str:
        out = indent
        for cell, spec, width in zip(cells, layout, widths, strict=False):
            align, gap = spec[0], (spec[2] if len(spec) > 2 else "")
            out += gap + (cell.ljust(width) if align == "<" else cell.rjust(width))
        if len(cells) > len(layout) and cells[-1]:
            out = out.rstrip() + "  " + cells[-1]
        return out.rstrip()

    return [line(header)] + [line(r) for r in rows]


def format_result(title: str, result) -> str:
    """The profile table of one :class:`~cagegrasp.quality.RobustnessResult`."""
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
        f"  min z = {fmt(m, 0).strip()} N   sum of finite z = {result.sum_finite:.3f} N   "
        f"weakest: {weakest}   blocked: {int(result.blocked.sum())}/{len(result.profile)}"
    )
    if result.gaps:
        lines.append(f"  GAPS in directions {result.gaps} (see covered_to)")
    rows = [
        [d.label, fmt(d.value, 0).strip(), d.mode or "", fmt(d.covered_to, 0).strip()]
        + (["gap"] if d.gap else [])
        for d in result.profile
    ]
    layout = [("<", 16), (">", 9), ("<", 24, "  "), (">", 11)]
    lines += table(["direction", "z_i [N]", "mode", "covered to"], rows, layout)
    st = result.stats
    lines.append(
        f"  {st.lp_force} force LPs, {st.lp_kinematic} kinematic LPs, "
        f"{st.time_total_s * 1e3:.1f} ms"
    )
    return "\n".join(lines)


def format_plan(result) -> str:
    """The ranked table of a :class:`~cagegrasp.planner.planning.PlanResult`."""
    o, s, t = result.obj, result.settings, result.timings
    rej = ", ".join(f"{k} {v}" for k, v in result.rejected.items() if v) or "none"
    failed = ""
    if result.failed:
        why = ", ".join(f"{k} {v}" for k, v in result.failures.items())
        failed = f", {result.failed} failed ({why})"
    pruned = f" ({result.pruned} of them below the top: pruned)" if result.pruned else ""
    table = result.scene.table
    where = "floating" if table is None else f"on a table ({table.pose})"
    from cagegrasp.planner.hands import hand_kind

    kind = hand_kind(result.hand)
    extra = kind.table_column  # the opening, or a URDF hand's touching fingers (P: palm)
    lines = [
        f"{o.name}: {o.dimension}D, {o.mass:.4g} kg, {len(o.mesh.faces)} faces, {where}; hand "
        f"{result.hand.name}; mu {s.friction}; seed {s.seed}",
        f"  {result.candidates} candidates, rejected: {rej}; {len(result.grasps)} evaluated, "
        f"{result.holding} hold{pruned}{failed}; {t['total_s']:.2f} s (LPs "
        f"{t['evaluation_s']:.2f} s)",
        f"  {'rank':>4} {'min z [N]':>10} {'sum [N]':>10} {'blocked':>8} {'epsilon':>8} "
        f"{'contacts':>8} {extra:>8}  weakest",
    ]
    if s.uncertainty is not None:
        u = s.uncertainty
        lines.insert(
            2,
            f"  ranked under uncertainty: {u['samples']} perturbations of each of "
            f"{result.perturbed} candidates (object "
            f"{u['position_sigma_m'] * 1e3:g} mm, {math.degrees(u['rotation_sigma_rad']):g} deg "
            f"off; mu up to {u['friction_drop'] * 100:g} % lower): first those that hold in "
            f"at least {ROBUST_HOLD_SHARE * 100:g} % of them; robust: the "
            f"{u['quantile'] * 100:g} % quantile of min ({t.get('uncertainty_s', 0.0):.2f} s)",
        )

    def robust(g) -> str:
        if g.robust is None:
            return ""
        q = g.robust.min_q_N
        held = round(g.robust.p_hold * g.robust.samples)
        value = "blocked" if math.isinf(q) else f"{q:.3f} N"
        return f"  robust {value}, {held}/{g.robust.samples} hold (nominal rank {g.nominal_rank})"

    for g in result.top:
        if g.status == "failed":
            lines.append(f"  {g.rank:>4} {'evaluation failed':>30}  {g.error}")
            continue
        r = g.result
        if not r.holds:
            lines.append(f"  {g.rank:>4} {'does not hold':>30}" + robust(g))
            continue
        z = "blocked" if math.isinf(r.min) else f"{r.min:.3f}"
        weak = r.profile[r.weakest].label if r.weakest is not None else "-"
        esc = ""
        if g.escape is not None:
            esc = f"  escape: {g.escape['verdict']} ({g.escape['agreement']['outcome']})"
        width = kind.table_cell(g.candidate)
        lines.append(
            f"  {g.rank:>4} {z:>10} {r.sum_finite:>10.2f} {int(r.blocked.sum()):>8} "
            f"{g.epsilon:>8.4f} {g.grasp.num_contacts:>8} {width:>8}  {weak}"
            + ("  (gaps)" if r.gaps else "")
            + esc
            + robust(g)
        )
    return "\n".join(lines)


def format_escape(rank: int, out: dict) -> str:
    """One line per escape search (``out``: the JSON form with its ``agreement``)."""
    energy = (
        ""
        if out["energy"] is None
        else f"; escape energy {out['energy']:.3f} J "
        + (f"(bracket {out['energy_bracket'][0]:.3f}-{out['energy_bracket'][1]:.3f})")
    )
    med = "" if out.get("median_time_s") is None else f", median {out['median_time_s']:.3f} s"
    agree = out["agreement"]
    return (
        f"rank {rank}: {out['verdict']} (success rate {out['success_rate']:.2f}{med})"
        f"{energy}; {agree['outcome']} - {agree['reason']}"
    )


def format_paper(rows, values) -> str:
    """The paper's examples recomputed beside the printed values."""
    out = [
        "Makita & Makihara, section 4: recomputed beside the printed values "
        "(mu = 0.3, tau_max = 40 N, Q_known = -9.8 N along y, M0 = 1 kg)",
        "",
        f"{'case':<7}{'title':<51}{'min z':>9}{'paper':>8}{'sum finite':>12}{'paper':>8}  blocked",
    ]
    notes = []
    seen_objects = []
    for case, r in rows:
        v = values["cases"].get(case.key, {})
        pm, ps = v.get("printed_min"), v.get("printed_sum_finite")
        blocked = ",".join(d.label for d in r.profile if d.blocked) or "-"
        out.append(
            f"{case.key:<7}{case.title[:50]:<51}{fmt(r.min, 9)}"
            f"{(f'{pm:.2f}' if pm is not None else '-'):>8}"
            f"{(f'{r.sum_finite:.2f}' if r.sum_finite is not None else '-'):>12}"
            f"{(f'{ps:.1f}' if ps is not None else '-'):>8}  {blocked}"
        )
        if v.get("note"):
            notes.append(f"  {case.key}: {v['note']}")
        if case.object_note not in seen_objects:
            seen_objects.append(case.object_note)
    out.append("")
    out.append("Objects:")
    out.extend(f"  {o}" for o in seen_objects)
    out.append("Notes:")
    out.extend(notes)
    return "\n".join(out)


def format_physics(title: str, check) -> str:
    """The table of one :class:`~cagegrasp.planner.physics.PhysicsCheck`."""
    lines = [f"{title}: {check.dimension}D physics check (MuJoCo), {check.wall_s:.1f} s"]
    if not check.holds:
        lines.append("  does not hold (the measure): nothing to simulate")
        return "\n".join(lines)
    s = check.summary()
    if s["median_abs_error"] is not None:
        lines.append(
            f"  median |error| {100 * s['median_abs_error']:.2f} %, "
            f"max {100 * s['max_abs_error']:.2f} % over {len(check.errors)} finite directions"
        )
    if s["blocked"]:
        lines.append(f"  blocked: {s['blocked_held']}/{s['blocked']} held to 3x the largest z_i")
    if check.cone_edges is not None:
        lines.append(f"  measure on a {check.cone_edges}-edge pyramid (MuJoCo's cone is circular)")
    notes: dict[str, int] = {}
    rows = []
    for d in check.directions:
        if d.simulated is not None:
            sim = fmt(d.simulated, 0)
        elif d.held_to is not None:
            sim = ">" + format(d.held_to, ".3f")
        else:
            sim = fmt(None, 0)
        err = "" if d.error is None else f"{100 * d.error:+.1f}%"
        states = " ".join(d.contact_states) if d.contact_states else ""
        mark = ""
        if d.note:
            mark = f" [{notes.setdefault(d.note, len(notes) + 1)}]"
        rows.append([d.label, fmt(d.predicted, 0).strip(), sim.strip(), err, states + mark])
    layout = [("<", 16), (">", 9), (">", 9), (">", 8), ("<", 0, "  ")]
    lines += table(["direction", "z_i [N]", "sim [N]", "error", "contacts / note"], rows, layout)
    for note, k in notes.items():
        lines.append(f"  [{k}] {note}")
    return "\n".join(lines)


def format_simulation(title: str, rows: list[tuple]) -> str:
    """The table of ``simulate``: per grasp its record
    (:class:`~cagegrasp.planner.record.GraspRecord`) and its outcome (a
    :meth:`~cagegrasp.planner.physics.simulate.SimulationOutcome.to_dict`)."""
    ok = sum(1 for _, o in rows if o["success"])
    tug = any(o.get("disturbance_N") is not None for _, o in rows)
    shake = any(o.get("shake_survived_s") is not None for _, o in rows)
    trials = any(o.get("trials") for _, o in rows)
    done = "lifted and held" + (", held 1 g pulls" if tug else "") + (", shaken" if shake else "")
    lines = [f"{title}: {ok} of {len(rows)} grasps {done} (MuJoCo)"]
    if trials:
        runs = sum(o["trials"]["count"] for _, o in rows)
        won = sum(o["trials"]["successes"] for _, o in rows)
        n = rows[0][1]["trials"]["count"]
        per = f"{n} trial{'s' if n != 1 else ''} per grasp"
        lines.append(
            f"  under pose and friction error ({per}, lift): {won} of {runs} "
            "executions lifted and held"
        )
    cells = []
    for g, o in rows:
        mm = "-" if o["slip_m"] is None else f"{o['slip_m'] * 1e3:.2f}"
        deg = "-" if o["rotation_rad"] is None else f"{math.degrees(o['rotation_rad']):.2f}"
        won = "success" if tug or shake else "lifted"
        verdict = won if o["success"] else f"{o['cause']} ({o['phase']})"
        row = [
            str(g.rank),
            "yes" if g.holds else "no",
            fmt(g.min, 0).strip() if g.holds else "-",
            verdict,
            mm,
            deg,
        ]
        if tug:
            f = o.get("disturbance_N")
            row.append(
                "-" if f is None else (">=" if o.get("disturbance_capped") else "") + f"{f:.2f}"
            )
        if trials:
            t = o["trials"]
            row.append(f"{t['successes']}/{t['count']}")
        row += [f"{o['cpu_time_s']:.2f}", o["reason"] or ""]
        cells.append(row)
    header = ["rank", "holds", "min z [N]", "outcome", "slip [mm]", "turn [deg]"]
    layout = [(">", 5), ("<", 6, "  "), (">", 10), ("<", 8, "  "), (">", 10), (">", 11)]
    if tug:
        header.append("pull held [N]")
        layout.append((">", 14))
    if trials:
        header.append("trials ok")
        layout.append((">", 10))
    header.append("cpu [s]")
    layout.append((">", 8))
    lines += table(header, cells, layout)
    notes = sorted({o["geometry"] for _, o in rows})
    lines += [f"  object: {n}" for n in notes]
    return "\n".join(lines)
