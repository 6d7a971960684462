"""Figures and files of the safety studies: the contact force of a collision per reaction
against the ISO/TS 15066 limits, and the report of a sweep (ROC, detection delays,
summary.json, summary.txt). Drawn from results; nothing is simulated here."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from phri import PhriError
from phri._files import save_figure, write_text
from phri.safety.limits import LimitTable, default_limits

from .text import format_summary

if TYPE_CHECKING:  # pragma: no cover
    from phri.safety.collisions import CaseResult

__all__ = ["collision_force_figure", "sweep_figures", "write_sweep_report"]


def _new_figure(width: float, height: float, **subplots) -> tuple[Figure, object]:
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig, fig.subplots(**subplots)


def _write(fig: Figure, path: Path, dpi: int = 120) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    return save_figure(fig, path, dpi=dpi)


def collision_force_figure(
    results: Sequence[CaseResult],
    path: str | os.PathLike,
    *,
    limits: LimitTable | None = None,
    before_s: float = 0.05,
) -> Path:
    """The contact force (N) over time from `before_s` (s) before the first contact, one line
    per reaction, with the region's ISO/TS 15066 limits; needs results with logs
    (`keep_log=True`). Writes a PNG to `path` and returns it."""
    from phri.safety.collisions import BODY_PARTS

    with_logs = [r for r in results if r.log is not None]
    if not with_logs:
        raise PhriError("results: no logs to plot (run with keep_log=True)")
    limits = limits or default_limits()
    starts = [r.metrics["first_contact_s"] for r in with_logs]
    t0 = min(s for s in starts if math.isfinite(s)) if any(map(math.isfinite, starts)) else 0.0
    fig, (ax, ax2) = _new_figure(11, 4, nrows=1, ncols=2, gridspec_kw={"width_ratios": [1, 2]})
    for r in with_logs:
        t = (np.asarray(r.log.time) - t0) * 1e3
        f = np.asarray(r.log.contact_normal_force)
        ax.plot(t, f, label=r.case.reaction, lw=1)
        ax2.plot(t / 1e3, f, label=r.case.reaction, lw=1)
    case = with_logs[0].case
    lim = limits[BODY_PARTS[case.part].region]
    qs = lim.quasi_static_force_n
    for a in (ax, ax2):
        a.axhline(qs, color="k", ls="--", lw=0.8, label=f"quasi-static {qs:.0f} N")
        if lim.transient_force_n is not None and not case.clamped:
            a.axhline(
                lim.transient_force_n,
                color="k",
                ls=":",
                lw=0.8,
                label=f"transient {lim.transient_force_n:.0f} N",
            )
        a.set_ylabel("contact force (N)")
        a.grid(True, alpha=0.3)
    ax.set_xlim(-before_s * 1e3, 60.0)
    ax.set_xlabel("time from first contact (ms)")
    ax.set_title("impact (first 60 ms)")
    ax2.set_xlim(-before_s, None)
    ax2.set_xlabel("time from first contact (s)")
    ax2.set_title(f"{case.part} {'clamped' if case.clamped else 'free'}, link {case.link}")
    ax2.legend(fontsize=8)
    return _write(fig, Path(path))


def sweep_figures(summary: dict, out_dir: str | os.PathLike) -> list[Path]:
    """The ROC (detection within 50 ms vs false alarms over the threshold scale) and the
    detection-delay histogram of a sweep summary (`phri.safety.sweep.summarize`) into `out_dir`
    (roc.png, detection_delay.png); returns the paths."""
    out = Path(out_dir)
    paths = []
    roc = summary["roc"]
    fig, ax = _new_figure(5, 4.5)
    ax.plot(roc["false_alarm_rate"], roc["detection_rate"], ".-")
    scale = np.asarray(roc["scale"])
    for s_mark in (0.5, 1.0, 2.0):
        i = int(np.argmin(np.abs(scale - s_mark)))
        ax.annotate(
            f"×{scale[i]:.1f}", (roc["false_alarm_rate"][i], roc["detection_rate"][i]), fontsize=8
        )
    ax.set_xlabel("runs with a false alarm in free motion")
    ax.set_ylabel("contacts detected within 50 ms")
    ax.set_title("Detection over threshold scale (× calibrated)")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, alpha=0.3)
    paths.append(_write(fig, out / "roc.png"))
    fig, ax = _new_figure(6, 3.5)
    for kind, st in summary["detection_delay_ms"].items():
        h = st.get("histogram")
        if h:
            edges = np.asarray(h["edges_ms"])
            labels = [f"{edges[i]:g}–{edges[i + 1]:g}" for i in range(len(edges) - 1)]
            ax.bar(
                np.arange(len(labels)) + (0.2 if kind == "press" else -0.2),
                h["counts"],
                width=0.4,
                label={"collision": "collisions", "press": "presses"}.get(kind, kind),
            )
            ax.set_xticks(np.arange(len(labels)), labels, rotation=45, fontsize=7)
    ax.set_xlabel("detection delay after first contact (ms; bins [a, b))")
    ax.set_ylabel("runs")
    ax.legend()
    paths.append(_write(fig, out / "detection_delay.png"))
    return paths


def write_sweep_report(
    summary: dict, out_dir: str | os.PathLike, *, figures: bool = True
) -> list[Path]:
    """Writes summary.json and summary.txt of a sweep summary (and its figures,
    `sweep_figures`) into `out_dir`; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "summary.json", out / "summary.txt"]
    write_text(paths[0], json.dumps(summary, indent=2) + "\n")
    write_text(paths[1], format_summary(summary) + "\n")
    if figures:
        paths += sweep_figures(summary, out)
    return paths
