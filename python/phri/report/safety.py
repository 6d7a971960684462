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

__all__ = [
    "benchmark_figure",
    "collision_force_figure",
    "format_benchmark",
    "format_first_impacts",
    "stable_gain_figure",
    "sweep_figures",
    "write_sweep_report",
]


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
        raise PhriError("results: no logs to plot (run with keep_log=True)", arg="results")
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


def format_benchmark(summary: dict) -> str:
    """The collision benchmark's summary (`phri.safety.collisions.benchmark_summary`) as a
    fixed-width table: per reaction, free and clamped, the pass rate (over the cases where the
    arm met the part, their count in parentheses), the cases worse than
    "none" after the first 20 ms, the most separate contacts with one part, and the median
    peak force after the first 20 ms (N)."""
    reactions = list(dict.fromkeys(k.rsplit("_", 1)[0] for k in summary))
    head = (
        f"{'reaction':>10}  {'pass free':>9}  {'pass clamped':>12}  {'worse than none':>15}  "
        f"{'contacts (max)':>14}  {'peak>20ms free / clamped N':>26}"
    )
    lines = [head]
    for r in reactions:
        free, clamp = summary.get(f"{r}_free"), summary.get(f"{r}_clamped")

        def rate(s: dict | None) -> str:
            if not s:
                return "-"
            met = s["cases"] - s.get("no_contact", 0)
            return f"{100 * s['pass_rate']:.0f} % ({met})"

        worse = sum(s["worse_than_none"] for s in (free, clamp) if s)
        contacts = max(s["max_contacts"] for s in (free, clamp) if s)
        peaks = " / ".join(f"{s['median_peak_after_n']:.0f}" if s else "-" for s in (free, clamp))
        lines.append(
            f"{r:>10}  {rate(free):>9}  {rate(clamp):>12}  {worse:>15}  {contacts:>14}  {peaks:>26}"
        )
    return "\n".join(lines)


def format_first_impacts(limits: dict) -> str:
    """`phri.safety.collisions.first_impact_limits` as a table: per part and case, the arm's
    effective mass, the computed speed limit of a free impact and the measured one."""
    lines = [
        f"{'part':>17}  {'robot mass kg':>13}  {'ISO speed limit m/s':>19}  "
        f"{'measured within limit up to m/s':>31}"
    ]
    for key, e in limits.items():
        measured = e["measured_ok_up_to_m_s"]
        lines.append(
            f"{key:>17}  {e['robot_mass_kg']:>13.2f}  {e['permissible_speed_m_s']:>19.2f}  "
            f"{'-' if measured is None else f'{measured:g}':>31}"
        )
    return "\n".join(lines)


def benchmark_figure(rows: Sequence[dict], summary: dict, path: str | os.PathLike) -> Path:
    """Two panels from the benchmark's rows and their summary
    (`phri.safety.collisions.benchmark_summary`): the pass rate per reaction (free and clamped
    side by side), and per case the peak force after the first 20 ms of every reaction against
    "none"'s (N; the diagonal is "as much as no reaction"). Writes a PNG to `path`."""
    reactions = list(dict.fromkeys(r["reaction"] for r in rows))
    fig, (ax, ax2) = _new_figure(12, 4.6, nrows=1, ncols=2)
    x = np.arange(len(reactions))
    for j, label in enumerate(("free", "clamped")):
        rates = [100.0 * summary.get(f"{r}_{label}", {}).get("pass_rate", 0.0) for r in reactions]
        ax.bar(x + (j - 0.5) * 0.38, rates, width=0.38, label=label)
    ax.set_xticks(x, reactions, rotation=20)
    ax.set_ylabel("cases passed (%)")
    ax.set_ylim(0, 105)
    ax.set_title("pass rate (force after 20 ms, and after 0.5 s)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    none = {
        (w["part"], w["speed_m_s"], w["clamped_case"]): w["peak_force_after_n"]
        for w in rows
        if w["reaction"] == "none"
    }
    top = 1.0
    for r in reactions:
        if r == "none":
            continue
        pts = [
            (none[(w["part"], w["speed_m_s"], w["clamped_case"])], w["peak_force_after_n"])
            for w in rows
            if w["reaction"] == r and (w["part"], w["speed_m_s"], w["clamped_case"]) in none
        ]
        if pts:
            a = np.asarray(pts)
            top = max(top, float(a.max()))
            ax2.plot(a[:, 0], a[:, 1], "o", ms=4, label=r)
    ax2.plot([0, top], [0, top], "k--", lw=0.8, label='as much as "none"')
    ax2.set_xlabel('peak force after 20 ms with "none" (N)')
    ax2.set_ylabel("peak force after 20 ms with the reaction (N)")
    ax2.set_title("what each reaction does after the impact")
    ax2.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax2.grid(True, alpha=0.3)
    return _write(fig, Path(path))


def stable_gain_figure(region: dict, path: str | os.PathLike, *, label: str = "K_C") -> Path:
    """The largest stable reaction gain against contact stiffness, one line per damping ratio,
    from `phri.safety.stability.stable_gain_region`, with the controller's own gain dashed.
    Writes a PNG to `path` and returns it."""
    fig, ax = _new_figure(6.5, 4.2)
    ks = np.asarray(region["stiffness_n_per_mm"])
    for zeta, row in zip(region["damping_ratios"], region["stable_gain"], strict=True):
        ax.plot(ks, row, "o-", ms=3, label=f"ζ = {zeta:g}")
    ax.axhline(region["gain"], color="k", ls="--", lw=0.8, label=f"{label} = {region['gain']:g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("contact stiffness (N/mm)")
    ax.set_ylabel(f"largest stable {label}")
    ax.set_title("stable below the lines (worst pose and point)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return _write(fig, Path(path))
