"""Matplotlib without a screen, and figures saved by the project's safe-writing rules."""

from __future__ import annotations

import io
from collections.abc import Iterable

from cagegrasp.fileio import write_bytes

__all__ = ["plain_text", "pyplot", "save_png"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain_text(text) -> str:
    """``text`` as matplotlib shows it, character for character: every ``$`` escaped, so
    that a label made of users' data (a file name ``a$b$.stl``, a hand's name) is not read
    as mathtext, which renders ``$b$`` as a formula and fails on ``$^$``."""
    return str(text).replace("$", r"\$")


def save_png(fig, path: str, option: str = "--png", inputs: Iterable[str] = ()) -> str:
    """Render ``fig`` as PNG and write it safely (:func:`cagegrasp.fileio.write_bytes`); the
    figure is closed either way.  Returns ``path``."""
    plt = pyplot()
    try:
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
    finally:
        plt.close(fig)
    return write_bytes(path, buf.getvalue(), option, inputs)
