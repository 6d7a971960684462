"""The report of `phri analyze`: figures, report.md, report.html and metrics.json drawn from a
`phri.analysis.AnalysisResult` (nothing is recomputed here).

Layout of the output directory::

    report.md  report.html  metrics.json
    figures/   residuals.png  contact.png  [identification.png]
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from phri._files import write_text

from .document import Block, Bullets, Heading, Image, Paragraph, Table, render_html, render_markdown
from .style import COLORS, TRUE_STYLE, figure, legend, out_dir, save, title
from .text import fmt

if TYPE_CHECKING:  # pragma: no cover
    from phri.analysis import AnalysisResult

__all__ = ["analysis_blocks", "analysis_figures", "write_analysis_report"]

_MODEL_COLORS = {"nominal": "#7f7f7f", "identified": COLORS["momentum"]}


def _shade(ax, t: np.ndarray, mask: np.ndarray, **kw) -> None:
    """Shades every run of True in `mask` (one legend entry)."""
    a = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(a.astype(np.int8))
    label = kw.pop("label", None)
    for i, j in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True):
        ax.axvspan(t[i], t[j - 1], label=label, **kw)
        label = None


def analysis_figures(res: AnalysisResult, out: str | os.PathLike) -> dict[str, Path]:
    """The figures of an analysis, into `out`: residuals with thresholds and detections, the
    contact estimate, and (when identified) the identification fit. Returns {id: path}."""
    out_p = out_dir(out)
    t = res.log.t
    n = res.log.n
    paths: dict[str, Path] = {}
    contact = res.log.contact
    run = res.run

    fig, axes = figure(n, 1, width=9.5, height=2.6, sharex="col")
    for j in range(n):
        ax = axes[j, 0]
        # Three kinds of interval, told apart by shape as well as colour: detections shade the
        # whole height, the true contact is a dark band along the top edge, the calibration
        # window a blue band along the bottom edge.
        _shade(ax, t, run.replay["active"], color="#f59f00", alpha=0.3, lw=0, label="detected")
        if contact is not None:
            _shade(ax, t, contact, ymin=0.93, ymax=1.0, color="#343a40", lw=0, label="true contact")
        ax.axvspan(
            *res.window, ymin=0.0, ymax=0.07, color="#339af0", lw=0, label="calibration window"
        )
        for key, r in res.runs.items():
            ax.plot(
                t,
                r.residual[:, j],
                color=_MODEL_COLORS.get(key, "#1f77b4"),
                lw=0.7 if key != res.used else 0.9,
                alpha=0.6 if key != res.used else 1.0,
                label=f"momentum residual, {key} model",
            )
        thr = run.calibration.thresholds[j]
        ax.axhline(thr, color="black", lw=0.8, ls=":", label=f"± threshold ({res.used})")
        ax.axhline(-thr, color="black", lw=0.8, ls=":")
        ax.set_ylabel(f"joint {j} (N·m)")
        ax.grid(alpha=0.3)
        lo, hi = ax.get_ylim()  # room for the bands at the edges, clear of the data
        ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6), fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    title(fig, "", "residual minus its bias, thresholds and detections")
    paths["residuals"] = save(fig, out_p, "residuals")

    fig, axes = figure(1, 2, width=5.6)
    ax = axes[0, 0]
    rep = run.replay
    valid = rep["active"] & rep["est_valid"]
    est_f = np.where(valid, np.hypot(rep["est_force"][:, 0], rep["est_force"][:, 1]), np.nan)
    ax.plot(t, est_f, color=COLORS["adaptive"], lw=1.0, label="estimated")
    if res.log.force is not None:
        ax.plot(
            t, np.hypot(res.log.force[:, 0], res.log.force[:, 1]), label="measured", **TRUE_STYLE
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force |F| (N)")
    ax.grid(alpha=0.3)
    legend(ax)
    ax = axes[0, 1]
    est_d = np.where(valid, rep["est_distance"], np.nan)
    ax.plot(t, est_d, color=COLORS["adaptive"], lw=1.2, label="estimated")
    if res.log.contact_link is not None and res.log.contact_distance is not None:
        true_d = np.where(np.asarray(res.log.contact_link) >= 0, res.log.contact_distance, np.nan)
        ax.plot(t, true_d, label="true", **TRUE_STYLE)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact point along the link (m)")
    ax.grid(alpha=0.3)
    legend(ax)
    if not valid.any():
        # Nothing detected, so nothing estimated: say so rather than leave empty axes.
        for ax in axes[0]:
            ax.set_xlim(t[0], t[-1])
            ax.text(
                0.5,
                0.5,
                "no collision detected:\nno contact estimate",
                transform=ax.transAxes,
                ha="center",
                va="center",
                fontsize=12,
                color="0.25",
                bbox={"facecolor": "white", "edgecolor": "0.7", "boxstyle": "round,pad=0.5"},
            )
    title(fig, "", f"contact estimate ({res.settings['estimator']['estimator']})")
    paths["contact"] = save(fig, out_p, "contact")

    if res.identification is not None and res.fit:
        f = res.fit
        fig, axes = figure(n, 1, width=9.5, height=2.6, sharex="col")
        for j in range(n):
            ax = axes[j, 0]
            ax.plot(
                f["t"],
                f["measured"][:, j],
                color="black",
                lw=0.0,
                marker=".",
                ms=2.5,
                label="measured",
            )
            ax.plot(
                f["t"],
                f["nominal"][:, j],
                color=_MODEL_COLORS["nominal"],
                lw=1.0,
                label="nominal model",
            )
            ax.plot(
                f["t"],
                f["identified"][:, j],
                color=_MODEL_COLORS["identified"],
                lw=1.0,
                label="identified model + friction",
            )
            ax.set_ylabel(f"joint {j} torque (N·m)")
            ax.grid(alpha=0.3)
        legend(axes[0, 0], loc="upper left", ncol=3)
        axes[-1, 0].set_xlabel("time (s)")
        title(fig, "", "identification fit on the calibration window")
        paths["identification"] = save(fig, out_p, "identification")
    return paths


def _vec(v) -> str:
    return " / ".join(fmt(float(x)) for x in np.atleast_1d(v))


def analysis_blocks(res: AnalysisResult, figures: dict[str, Path], out: Path) -> list[Block]:
    """The report as blocks (`phri.report.document`)."""
    log, s = res.log, res.settings
    blocks: list[Block] = [Heading(f"phri analyze: {Path(log.source).name}", 1)]
    blocks.append(
        Paragraph(
            f"{len(log)} samples of {log.n} joints over {fmt(log.duration)} s (median period "
            f"{fmt(1e3 * log.period)} ms) from `{log.source}`; robot `{res.robot.source}`."
        )
    )
    blocks.append(Heading("Settings"))
    blocks.append(
        Bullets(
            [
                f"torque samples: **{s['torque']}** (docs/residuals.md: held = a command applied "
                "over each period, sampled = a measured torque)",
                f"momentum observer, K_I = {_vec(s['observer_gain'])} 1/s, velocity "
                f"**{s['velocity']}**"
                + {
                    "zero-phase": " (the zero-phase derivative of q: no lag, offline; a sudden "
                    "change shows a few tens of ms early)",
                    "causal": " (the simulated controller's tracking loop on q: what an online "
                    "observer sees, a few ms late)",
                }.get(s["velocity"], " (the log's own velocity)"),
                f"model: **{res.used}**"
                + (
                    " (identified on the calibration window)"
                    if res.identification is not None
                    else ""
                ),
                f"calibration window: {res.window_how}",
                (
                    "thresholds and release: the recording controller's own (the bag's "
                    "phri.detector), not calibrated"
                    if s.get("levels") == "recorded"
                    else f"thresholds: {fmt(s['factor'])} × the largest |r − bias| in the "
                    f"window (docs/calibration.md); release {fmt(s['release_fraction'])} × "
                    "threshold"
                ),
                f"analysed: {fmt(s['analysed_span_s'][0])}–{fmt(s['analysed_span_s'][1])} s "
                "(the ends are left to the velocity estimate)",
            ]
        )
    )
    blocks.append(Heading("Calibration and false alarms"))
    header = [
        "model",
        "bias (N·m)",
        "thresholds (N·m)",
        "residual RMS (N·m)",
        "above threshold",
        "false detections",
    ]
    rows = []
    for key, r in res.runs.items():
        c = r.calibration
        rate = "—" if math.isnan(c.above_rate) else f"{100 * c.above_rate:.2f} %"
        false = "—" if c.evaluated == 0 else f"{c.false_detections} in {fmt(c.evaluated)} s"
        rows.append([key, _vec(c.bias), _vec(c.thresholds), _vec(r.rms), rate, false])
    blocks.append(Table(header, rows))
    if res.evaluation is None:
        blocks.append(
            Paragraph(
                "The log does not say where its contacts are, so false alarms cannot be told "
                "from detections; the RMS is over the calibration window."
            )
        )
    else:
        blocks.append(
            Paragraph(
                "False alarms are counted on the contact-free samples outside the calibration "
                f"window (at least {fmt(s['contact_margin_s'])} s from any known contact); the "
                "RMS is over the same samples."
            )
        )
    blocks.append(Heading("Detections"))
    if res.detections:
        rows = []
        for d in res.detections:
            truth = {True: "yes", False: "**no**", None: "—"}[d.true_contact]
            rows.append(
                [
                    f"{fmt(d.start)}–{fmt(d.end)}",
                    str(d.link),
                    _vec(d.peak),
                    fmt(d.force),
                    fmt(d.distance),
                    truth,
                ]
            )
        blocks.append(
            Table(
                [
                    "time (s)",
                    "link",
                    "peak |r| (N·m)",
                    "force (N, median)",
                    "point (m, median)",
                    "true contact",
                ],
                rows,
            )
        )
    else:
        blocks.append(Paragraph("No collision detected."))
    if res.truth:
        tr = res.truth
        items = [
            f"contacts: {tr['detected']} detected, {tr['missed']} missed; "
            f"{tr['false_detections']} detection(s) away from any contact"
        ]
        for c in tr["contacts"]:
            delay = "missed" if c["delay"] is None else f"detected after {fmt(1e3 * c['delay'])} ms"
            items.append(
                f"contact {fmt(c['start'])}–{fmt(c['end'])} s on link {c['link']}: {delay}"
            )
        if "force_error_rms" in tr:
            items.append(
                f"force estimate: {fmt(tr['force_error_rms'])} N RMS error against the measured "
                f"force ({fmt(tr['force_measured_rms'])} N RMS) over "
                f"{tr['force_error_samples']} samples"
            )
        if "distance_error_rms" in tr:
            items.append(f"contact point: {fmt(100 * tr['distance_error_rms'])} cm RMS error")
        blocks.append(Bullets(items))
    if res.identification is not None:
        ident = res.identification
        blocks.append(Heading("Identification"))
        rows = []
        import phri

        nominal = phri.base_parameters(res.robot.arm)
        for k, v in ident.base_parameters.items():
            rows.append([k, f"{fmt(v)} ± {fmt(ident.base_standard_errors[k])}", fmt(nominal[k])])
        for k, v in ident.friction_parameters.items():
            rows.append([k, f"{fmt(v)} ± {fmt(ident.friction_standard_errors[k])}", "—"])
        blocks.append(Table(["parameter", "identified ± s.e.", "nominal"], rows))
        nom, ide = res.runs["nominal"], res.runs["identified"]
        blocks.append(
            Paragraph(
                f"Condition number {fmt(ident.condition_number)}; torque residual RMS "
                f"{_vec(ident.residual_rms)} N·m. Momentum residual RMS, nominal / identified: "
                f"{_vec(nom.rms / ide.rms)} times less with the identified model and friction."
            )
        )
        if ident.warnings:
            blocks.append(Bullets(list(ident.warnings)))
    blocks.append(Heading("Figures"))
    captions = {
        "residuals": "Momentum residual minus its bias per joint, ± the calibrated thresholds; "
        "detections shaded orange, the true contact a dark band along the top edge, the "
        "calibration window a blue band along the bottom edge.",
        "contact": "The contact estimate while a collision is detected: force magnitude and "
        "point along the isolated link, with the measured values when the log has them.",
        "identification": "Joint torques on the calibration window: measured, and the inverse "
        "dynamics of the nominal and the identified model (with its friction).",
    }
    for key, path in figures.items():
        blocks.append(Image(str(path.relative_to(out)), captions.get(key, key)))
    return blocks


def write_analysis_report(res: AnalysisResult, out: str | os.PathLike) -> dict[str, Path]:
    """Writes report.md, report.html (self-contained), metrics.json and figures/ into `out`."""
    out_p = out_dir(out)
    figures = analysis_figures(res, out_p / "figures")
    blocks = analysis_blocks(res, figures, out_p)
    written = {f"figure:{k}": v for k, v in figures.items()}
    write_text(out_p / "report.md", render_markdown(blocks))
    write_text(out_p / "report.html", render_html(blocks, out_p))
    write_text(out_p / "metrics.json", json.dumps(res.metrics(), indent=2, allow_nan=False) + "\n")
    written.update(
        report_md=out_p / "report.md",
        report_html=out_p / "report.html",
        metrics=out_p / "metrics.json",
    )
    return written
