"""Pictures of the physics check (PNG, matplotlib): per-direction bars, predicted beside
simulated (the paper's Fig. 4 style), and a scatter over many grasps."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from cagegrasp.planner.figures import plain_text, pyplot, save_png

__all__ = ["check_chart", "scatter_chart"]


def check_chart(checks: Sequence, path: str, option: str = "--plot", inputs=()) -> str:
    """One panel per :class:`~cagegrasp.planner.physics.PhysicsCheck`: ``z_i`` and the
    simulated break-away per direction.

    A blocked direction is a hatched bar at the top of the axis marked "inf", its simulated
    bar the load it held to (marked "held"); a finite direction that held to the ramp's end
    is marked the same way.

    Returns
    -------
    str
        ``path``.
    """
    plt = pyplot()
    checks = list(checks)
    k_max = max(len(c.directions) for c in checks)
    fig, axes = plt.subplots(
        len(checks), 1, figsize=(max(6.0, 0.3 * k_max + 2) + 1.6, 3.2 * len(checks)), dpi=120
    )
    axes = np.atleast_1d(axes)
    for ax, check in zip(axes, checks, strict=True):
        dirs = check.directions
        k = len(dirs)
        finite = [
            v
            for d in dirs
            for v in (d.predicted, d.simulated, d.held_to)
            if v is not None and math.isfinite(v)
        ] or [1.0]
        top = 1.15 * max(finite)
        x = np.arange(k)
        pred = [top if d.predicted == math.inf else (d.predicted or 0.0) for d in dirs]
        simv = [d.simulated if d.simulated is not None else (d.held_to or 0.0) for d in dirs]
        bars = ax.bar(x - 0.2, pred, 0.4, label="measure z_i")
        ax.bar(x + 0.2, simv, 0.4, label="simulated break-away")
        for b, d in zip(bars, dirs, strict=True):
            if d.predicted == math.inf:
                b.set_hatch("//")
                b.set_alpha(0.45)
                ax.text(b.get_x() + 0.2, top, "inf", ha="center", va="bottom", fontsize=7)
        for xi, d in zip(x, dirs, strict=True):
            if d.simulated is None and d.held_to is not None:
                ax.text(xi + 0.2, d.held_to, "held", ha="center", va="bottom", fontsize=6)
        if k <= 20:
            ax.set_xticks(x, [plain_text(d.label) for d in dirs], rotation=60, fontsize=7)
        else:
            ax.set_xticks(x[::2], [str(i + 1) for i in x[::2]], fontsize=6)
            ax.set_xlabel("direction index i (paper order)")
        s = check.summary()
        err = (
            ""
            if s["median_abs_error"] is None
            else f": median |error| {100 * s['median_abs_error']:.2g} %, "
            f"max {100 * s['max_abs_error']:.2g} %"
        )
        ax.set_title(plain_text(f"{check.name}{err}"), fontsize=9, loc="left")
        ax.set_ylim(0, top * 1.1)
        ax.set_ylabel("load [N]")
        # right of the panel: never over the bars or the title
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    return save_png(fig, path, option, inputs)


def scatter_chart(
    points: Iterable[tuple[float, float]], title: str, path: str, option: str = "--plot"
) -> str:
    """Scatter of the measure's ``min`` (x) against the simulated weakest break-away (y), N,
    over many grasps, with the line ``y = x``."""
    plt = pyplot()
    pts = np.array(list(points), dtype=float).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(4.6, 4.2), dpi=120)
    ax.scatter(pts[:, 0], pts[:, 1], s=14)
    hi = 1.05 * float(pts.max()) if pts.size else 1.0
    ax.plot([0, hi], [0, hi], color="grey", lw=0.8, ls="--", label="y = x")
    ax.set_xlim(0, hi)
    ax.set_ylim(0, hi)
    ax.set_xlabel("measure: min z_i [N]")
    ax.set_ylabel("simulated: weakest break-away [N]")
    ax.set_title(plain_text(title), fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_png(fig, path, option)
