"""What every figure of the report shares: colours, the line for the true value, the paper's
joint names, and the small helpers that make, title, annotate and save a figure.

Figures are drawn on the non-interactive Agg canvas without pyplot, so no global matplotlib
state is touched. Conventions: time in s, torques in N·m, forces in N, distances in m or cm as
labelled; the true value (force sensor, J_cᵀF) is a black dashed line; joints and links are
numbered from 0 as in the code, and a title that reproduces a paper figure adds the paper's
number ("joint 0, the paper's joint 1").
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from phri import PhriError
from phri._files import save_figure

if TYPE_CHECKING:  # pragma: no cover
    from phri.io import Log

__all__ = [
    "COLORS",
    "DPI",
    "JOINT_NAMES",
    "ORDER",
    "PAPER_JOINT_NAMES",
    "PNG_COMPRESS_LEVEL",
    "SETUP_TITLES",
    "TRUE_STYLE",
    "color",
    "figure",
    "figure_legend",
    "legend",
    "measured_force",
    "ordered",
    "out_dir",
    "panel_title",
    "save",
    "sensor_distance",
    "setup_title",
    "shade_hold",
    "title",
    "window",
]


#: One colour per residual / reaction, the same in every figure.
COLORS = {
    "error": "#1f77b4",
    "momentum200": "#d62728",
    "momentum50": "#2ca02c",
    "momentum10": "#8c564b",
    "momentum": "#d62728",
    "true": "black",
    "direct": "#9467bd",
    "adaptive": "#ff7f0e",
}


#: Draw order: the noisiest first so the others stay visible.
ORDER = ("momentum200", "momentum50", "momentum10", "error")


TRUE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.6}


DPI = 110

#: zlib level of the figures' PNG files: the fastest, about 5 % larger than the default 6 (the
#: pixels are the same) and a third of the encoding time.
PNG_COMPRESS_LEVEL = 1


#: Joints as the code numbers them (from 0), for axis labels; `PAPER_JOINT_NAMES` for titles
#: that cite a figure of the paper, which numbers them from 1.
JOINT_NAMES = ("joint 0", "joint 1")
PAPER_JOINT_NAMES = ("the paper's joint 1", "the paper's joint 2")


SETUP_TITLES = {
    "clean": "clean (no friction, ×4 encoder)",
    "paper": "paper-like (LuGre stiction, jitter)",
    "ideal": "ideal sensors",
    "x1": "×1 decoding",
    "lpf50": "50 Hz low-pass velocity",
}


def figure(rows: int, cols: int, *, width: float = 5.6, height: float = 3.3, **kw: Any):
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def save(fig: Figure, out: Path, name: str) -> Path:
    """Saves `fig` as ``out/name.png`` at `DPI`. The figure's layout (constrained) is computed
    once at that resolution and then fixed, so that `savefig` draws the figure once instead of
    twice (a layout pass, then the picture); the file is the same. The PNG is compressed at
    `PNG_COMPRESS_LEVEL`."""
    path = out / f"{name}.png"
    engine = fig.get_layout_engine()
    if engine is not None and fig.axes:
        fig.set_dpi(DPI)
        engine.execute(fig)
        fig.set_layout_engine(None)
    return save_figure(fig, path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})


def out_dir(out: str | os.PathLike) -> Path:
    p = Path(out)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PhriError(f"{p}: cannot create the output directory ({exc})") from exc
    return p


def title(fig: Figure, number: str, text: str) -> None:
    fig.suptitle(f"{number} — {text}" if number else text, fontsize=12, fontweight="bold")


def panel_title(ax: Axes, text: str, *, fontsize: float = 10) -> None:
    """`text` as the title of panel `ax`, fixed just above the axes. Matplotlib otherwise
    searches, at every layout pass and draw, for ticks at the top or a y offset text under the
    title to lift it over them; these panels have neither (the x ticks are at the bottom and the
    y tick labels are plain numbers, with no offset or ×10ⁿ above the axis), so the picture is
    the same without the search."""
    if isinstance(ax.yaxis.get_major_formatter(), ScalarFormatter):
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    ax.set_title(text, fontsize=fontsize, y=1.0)


def shade_hold(ax: Axes, t: np.ndarray, w: Any) -> None:
    ax.axvspan(t[w.hold_start], t[w.hold_end - 1], color="0.92", zorder=0, label="hand holds")


def window(ax: Axes, t: np.ndarray, w: Any, before: float = 0.3, after: float = 0.4) -> None:
    ax.set_xlim(max(t[0], t[w.onset] - before), min(t[-1], t[w.contact_end - 1] + after))


def setup_title(name: str) -> str:
    return SETUP_TITLES.get(name, name)


def legend(ax: Axes, **kw: Any) -> None:
    ax.legend(fontsize=8, loc=kw.pop("loc", "best"), framealpha=0.85, **kw)


def figure_legend(fig: Figure, ax: Axes, *, ncol: int | None = None) -> None:
    """One legend for the whole figure, below the panels (off the data), from `ax`'s lines."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside lower center", ncol=ncol or min(len(labels), 6), fontsize=8
    )


def measured_force(log: Log) -> np.ndarray:
    f = np.hypot(log.contact_force[:, 0], log.contact_force[:, 1])
    return f


def sensor_distance(log: Log) -> np.ndarray:
    return np.where(np.asarray(log.contact_link) >= 0, log.contact_distance, np.nan)


def ordered(keys: Sequence[str]) -> list[str]:
    known = [k for k in ORDER if k in keys]
    return known + [k for k in keys if k not in known]


def color(key: str) -> str:
    return COLORS.get(key, "#8c564b")
