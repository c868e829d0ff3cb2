"""Per-direction robustness bar charts (PNG, matplotlib), like the paper's Fig. 4 and Fig. 6."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from cagegrasp.errors import InputError
from cagegrasp.planner.figures import pyplot, save_png

__all__ = ["profile_chart", "write_paper_plots"]


def profile_chart(results: Sequence, labels: Sequence[str], title: str, path: str) -> str:
    """Grouped bars of ``z_i`` per direction for one or more results on the same directions.

    Blocked directions (``z_i = inf``) are drawn as hatched bars reaching the top of the axis
    and marked "inf"; a grasp that does not hold is drawn empty and says so in the legend.

    Parameters
    ----------
    results : sequence of RobustnessResult
        Same direction set each.
    labels : sequence of str
        Legend entries.
    title : str
    path : str
        Output PNG file.

    Returns
    -------
    str
        ``path``.
    """
    plt = pyplot()
    k = len(results[0].profile)
    finite = [v for r in results if r.holds for v in r.values if math.isfinite(v)] or [1.0]
    top = 1.15 * max(finite)
    width = 0.8 / len(results)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * k * len(results) + 2), 3.6), dpi=120)
    x = np.arange(k)
    for j, (r, lab) in enumerate(zip(results, labels, strict=True)):
        offs = x - 0.4 + width * (j + 0.5)
        if not r.holds:
            ax.bar(offs, np.zeros(k), width, label=f"{lab} (does not hold)")
            continue
        vals = r.values
        blocked = ~np.isfinite(vals)
        bars = ax.bar(offs, np.where(blocked, top, vals), width, label=lab)
        for b, is_blocked in zip(bars, blocked, strict=True):
            if is_blocked:
                b.set_hatch("//")
                b.set_alpha(0.45)
                ax.text(
                    b.get_x() + b.get_width() / 2, top, "inf", ha="center", va="bottom", fontsize=7
                )
    names = [d.label for d in results[0].profile]
    if k <= 20:
        ax.set_xticks(x, names, rotation=60, fontsize=7)
    else:
        ax.set_xticks(x, [str(i + 1) for i in range(k)], fontsize=6)
        ax.set_xlabel("direction index i (paper order)")
    ax.set_ylim(0, top * 1.08)
    ax.set_ylabel("robustness z_i [N]")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_png(fig, path, "--plots")


def write_paper_plots(rows, directory: str) -> list[str]:
    """Write ``table1.png`` (square), ``fig4.png`` (2D T) and ``fig6.png`` (3D T) into a folder.

    Parameters
    ----------
    rows : sequence of (PaperCase, RobustnessResult)
    directory : str
        Created if missing.
    """
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--plots {directory}: cannot create: {exc.strerror}") from None
    by_key = {case.key: (case, r) for case, r in rows}
    groups = [
        (
            "table1.png",
            [k for k in by_key if k.startswith(("fig1", "fig2"))],
            "Table 1: square, robustness per direction",
        ),
        ("fig4.png", ["fig3a", "fig3b"], "Fig. 4: planar T, robustness per direction"),
        ("fig6.png", ["fig5a", "fig5b"], "Fig. 6: 3D T, robustness per direction"),
    ]
    paths = []
    for name, keys, title in groups:
        keys = [k for k in keys if k in by_key]
        if not keys:
            continue
        path = os.path.join(directory, name)
        profile_chart([by_key[k][1] for k in keys], keys, title, path)
        paths.append(path)
    return paths
