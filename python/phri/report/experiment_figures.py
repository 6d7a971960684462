"""Figures of the experiments: one per paper figure 5–15, the sensitivity and the detection
figures, and `reproduction_figures` for all of them. Everything is drawn from the results of
`phri.experiments`; nothing is simulated or re-analysed here.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from phri import PhriError

from .animation import animate_experiment_1
from .robustness_figure import robustness_figure
from .style import (
    COLORS,
    JOINT_NAMES,
    PAPER_JOINT_NAMES,
    TRUE_STYLE,
    color,
    figure,
    figure_legend,
    legend,
    measured_force,
    ordered,
    out_dir,
    panel_title,
    save,
    sensor_distance,
    setup_title,
    shade_hold,
    title,
    window,
)

if TYPE_CHECKING:  # pragma: no cover
    from phri.experiments import Experiment1Result, Experiment2Result, Reproduction

__all__ = [
    "detection_figure",
    "experiment1_figures",
    "experiment2_figures",
    "first_figures",
    "reproduction_figures",
    "result_figures",
    "sensitivity_figure",
]


#: Figs. 11–12 name the methods by the paper's equations.
_EQUATION_LABELS = {
    ("direct", "point"): "direct (eq. 18)",
    ("adaptive", "point"): "adaptive (eqs. 20–21)",
    ("direct", "moment"): "direct: moment at joint 2",
    ("adaptive", "moment"): "adaptive: moment at the point",
}


def _direct_vs_adaptive(
    ax, r, estimates, what: str, *, link_length: float, title: str, bottom: bool, labels
) -> None:
    """One panel of Figs. 10–12, 15: the direct and the adaptive estimate of the contact point
    (`what` = "point", m along link 2, with the force sensor's dashed) or of the moment (N·m,
    with the adaptive target 0 dashed). `labels` maps (method, what) to a legend entry (None:
    the method's name)."""
    t = r.time
    shade_hold(ax, t, r.windows)
    for method in ("direct", "adaptive"):
        track = estimates[method]
        y = track.distance if what == "point" else track.moment
        ax.plot(
            t,
            y,
            color=COLORS[method],
            lw=0.8 if method == "direct" else 1.4,
            label=method if labels is None else labels[(method, what)],
        )
    if what == "point":
        ax.plot(t, sensor_distance(r.log), label="true (force sensor)", **TRUE_STYLE)
        ax.set_ylim(0.0, link_length)
        ax.set_ylabel("point along link 2 (m)")
    else:
        ax.axhline(0.0, label="zero (adaptive target)", **TRUE_STYLE)
        ax.set_ylabel("moment (N·m)")
    window(ax, t, r.windows)
    panel_title(ax, title, fontsize=9)
    ax.grid(alpha=0.3)
    if bottom:
        ax.set_xlabel("time (s)")
    legend(ax, loc="lower right")


def experiment1_figures(
    results: Mapping[str, Experiment1Result], out: str | os.PathLike
) -> dict[str, Path]:
    """Figures 5–9, 11 and 12 for Experiment 1 results keyed by setup name (one column per
    setup, e.g. clean | paper-like). Returns {figure id: PNG path}."""
    out_p = out_dir(out)
    if not results:
        raise PhriError("experiment1_figures: no results to plot", arg="experiment1_figures")
    res = list(results.items())
    paths = {}
    for j, (fid, number) in enumerate(
        (("fig05_joint1_torque", "Fig. 5"), ("fig06_joint2_torque", "Fig. 6"))
    ):
        fig, axes = figure(1, len(res))
        for ax, (name, r) in zip(axes[0], res, strict=True):
            t = r.time
            shade_hold(ax, t, r.windows)
            for key in ordered(list(r.residuals)):
                spec = r.spec(key)
                lw, alpha = (0.7, 0.55) if key == "momentum200" else (1.1, 0.9)
                ax.plot(
                    t,
                    r.residuals[key][:, j],
                    color=color(key),
                    lw=lw,
                    alpha=alpha,
                    label=spec.label,
                )
            ax.plot(t, r.log.contact_tau[:, j], label="true J_cᵀF (force sensor)", **TRUE_STYLE)
            window(ax, t, r.windows)
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"tau_ext on {JOINT_NAMES[j]} (N·m)")
            panel_title(ax, setup_title(name), fontsize=10)
            ax.grid(alpha=0.3)
        figure_legend(fig, axes[0, 0])
        title(
            fig,
            number,
            f"Experiment 1: estimated contact torque on {JOINT_NAMES[j]} ({PAPER_JOINT_NAMES[j]}), "
            "momentum vs error-based",
        )
        paths[fid] = save(fig, out_p, fid)

    # Fig. 7: force
    fig, axes = figure(1, len(res))
    for ax, (name, r) in zip(axes[0], res, strict=True):
        t = r.time
        f_meas = measured_force(r.log)
        shade_hold(ax, t, r.windows)
        for key in ordered(list(r.residuals)):
            f = r.estimates[key]["adaptive"].force_magnitude
            lw, alpha = (0.7, 0.55) if key == "momentum200" else (1.1, 0.9)
            ax.plot(t, f, color=color(key), lw=lw, alpha=alpha, label=r.spec(key).label)
        ax.plot(t, f_meas, label="measured (force sensor)", **TRUE_STYLE)
        top = 1.6 * float(np.max(f_meas[r.windows.hold]))
        ax.set_ylim(0.0, top)
        window(ax, t, r.windows)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("contact force |F| (N)")
        panel_title(ax, setup_title(name) + " (touch impact clipped)", fontsize=10)
        ax.grid(alpha=0.3)
        legend(ax, loc="lower center")
    title(fig, "Fig. 7", "Experiment 1: estimated vs measured contact force")
    paths["fig07_force"] = save(fig, out_p, "fig07_force")

    # Fig. 8: adaptive point, every residual
    fig, axes = figure(1, len(res))
    for ax, (name, r) in zip(axes[0], res, strict=True):
        t = r.time
        shade_hold(ax, t, r.windows)
        for key in ordered(list(r.residuals)):
            ax.plot(
                t,
                r.estimates[key]["adaptive"].distance,
                color=color(key),
                lw=1.2,
                label=r.spec(key).label,
            )
        ax.plot(t, sensor_distance(r.log), label="true (force sensor)", **TRUE_STYLE)
        ax.set_ylim(0.0, r.link_length)
        window(ax, t, r.windows)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("contact point along link 2 (m)")
        panel_title(ax, setup_title(name), fontsize=10)
        ax.grid(alpha=0.3)
        legend(ax, loc="lower right")
    title(fig, "Fig. 8", "Experiment 1: adaptive contact-point estimate vs the true point")
    paths["fig08_point"] = save(fig, out_p, "fig08_point")

    # Fig. 9: moment at the adaptive point
    fig, axes = figure(1, len(res))
    for ax, (name, r) in zip(axes[0], res, strict=True):
        t = r.time
        shade_hold(ax, t, r.windows)
        for key in ordered(list(r.residuals)):
            lw, alpha = (0.7, 0.55) if key == "momentum200" else (1.1, 0.9)
            ax.plot(
                t,
                r.estimates[key]["adaptive"].moment,
                color=color(key),
                lw=lw,
                alpha=alpha,
                label=r.spec(key).label,
            )
        ax.axhline(0.0, label="true (0: a pure force at the point)", **TRUE_STYLE)
        window(ax, t, r.windows)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("moment at the estimated point (N·m)")
        panel_title(ax, setup_title(name), fontsize=10)
        ax.grid(alpha=0.3)
        legend(ax, loc="lower right")
    title(fig, "Fig. 9", "Experiment 1: moment at the adaptive contact point")
    paths["fig09_moment"] = save(fig, out_p, "fig09_moment")

    # Figs. 11, 12: direct vs adaptive, one row per residual
    keys = ordered(list(res[0][1].residuals))[::-1]
    for fid, number, what in (
        ("fig11_point_direct_adaptive", "Fig. 11", "point"),
        ("fig12_moment_direct_adaptive", "Fig. 12", "moment"),
    ):
        fig, axes = figure(len(keys), len(res), height=2.7, sharex="col")
        for i, key in enumerate(keys):
            for ax, (name, r) in zip(axes[i], res, strict=True):
                _direct_vs_adaptive(
                    ax,
                    r,
                    r.estimates[key],
                    what,
                    link_length=r.link_length,
                    title=f"{setup_title(name)} — {r.spec(key).label}",
                    bottom=i == len(keys) - 1,
                    labels=_EQUATION_LABELS,
                )
        title(
            fig,
            number,
            f"Experiment 1: contact {what}, direct computation vs the adaptive method",
        )
        paths[fid] = save(fig, out_p, fid)
    return paths


def _exp2_grid(results: Mapping[str, Experiment2Result]) -> tuple[list[str], list[str]]:
    setups: list[str] = []
    reactions: list[str] = []
    for r in results.values():
        if r.setup.name not in setups:
            setups.append(r.setup.name)
        if r.residual not in reactions:
            reactions.append(r.residual)
    return setups, reactions


def _find2(
    results: Mapping[str, Experiment2Result], setup: str, residual: str
) -> Experiment2Result | None:
    for r in results.values():
        if r.setup.name == setup and r.residual == residual:
            return r
    return None


def experiment2_figures(
    results: Mapping[str, Experiment2Result], out: str | os.PathLike
) -> dict[str, Path]:
    """Figures 10, 13, 14 and 15 for Experiment 2 results (any keys; one column per setup, one
    curve or row per reacting residual). Returns {figure id: PNG path}."""
    out_p = out_dir(out)
    if not results:
        raise PhriError("experiment2_figures: no results to plot", arg="experiment2_figures")
    setups, reactions = _exp2_grid(results)
    paths = {}

    # Fig. 13: joint errors vs assigned compliance
    fig, axes = figure(2, len(setups), sharex="col")
    for j in range(2):
        for ax, name in zip(axes[j], setups, strict=True):
            first = None
            lo, hi = 0.0, 0.0
            for residual in reactions:
                r = _find2(results, name, residual)
                if r is None:
                    continue
                first = first or r
                t = r.time
                e = np.asarray(r.log.q_true[:, j]) - np.asarray(r.log.q_d[:, j])
                lo, hi = min(lo, float(e.min())), max(hi, float(e.max()))
                c = color(residual)
                ax.plot(t, e, color=c, lw=1.3, label=f"q − q_d, {r.label}")
                ax.plot(
                    t,
                    r.assigned_smooth[:, j],
                    color=c,
                    ls="--",
                    lw=1.2,
                    label="assigned (M K_P)⁻¹(I + M K_C) J_cᵀF",
                )
            if first is not None:
                shade_hold(ax, first.time, first.windows)
            span = hi - lo
            ax.set_ylim(lo - 0.15 * span, hi + 0.15 * span)
            ax.set_ylabel(f"position error, {JOINT_NAMES[j]} (rad)")
            panel_title(ax, setup_title(name), fontsize=10)
            ax.grid(alpha=0.3)
            if j == 1:
                ax.set_xlabel("time (s)")
            legend(ax, loc="lower right")
    title(
        fig,
        "Fig. 13",
        "Experiment 2: joint position errors (dashed: assigned compliance × measured J_cᵀF)",
    )
    paths["fig13_exp2_joint_errors"] = save(fig, out_p, "fig13_exp2_joint_errors")

    # Fig. 14: force, one row per reaction
    fig, axes = figure(len(reactions), len(setups), height=2.9, sharex="col")
    for i, residual in enumerate(reactions):
        for ax, name in zip(axes[i], setups, strict=True):
            r = _find2(results, name, residual)
            if r is None:
                ax.set_visible(False)
                continue
            f_meas = measured_force(r.log)
            shade_hold(ax, r.time, r.windows)
            m = r.metrics
            if residual == "error":
                reported = (
                    "reported (solved + damping force), "
                    f"lag {m.get('lag_reported_ms', float('nan')):.0f} ms"
                )
            else:  # the momentum reaction acts on the estimate the controller reports
                reported = (
                    "reported = acted on (τ̄, low-passed residual), "
                    f"lag {m.get('lag_reported_ms', float('nan')):.0f} ms"
                )
            ax.plot(
                r.time,
                r.estimates["adaptive"].force_magnitude,
                color=color(residual),
                lw=1.0,
                alpha=0.85,
                label=reported,
            )
            acted = r.acted_estimate
            if residual == "error" and acted is not None and acted is not r.estimates["adaptive"]:
                ax.plot(
                    r.time,
                    acted.force_magnitude,
                    color=color(residual),
                    lw=1.0,
                    ls="--",
                    alpha=0.85,
                    label=(
                        "acted on by the reaction (solved), "
                        f"lag {m.get('lag_acted_ms', float('nan')):.0f} ms"
                    ),
                )
            ax.plot(r.time, f_meas, label="measured (force sensor)", **TRUE_STYLE)
            ax.set_ylim(0.0, 2.2 * float(np.median(f_meas[r.windows.hold])))
            window(ax, r.time, r.windows)
            ax.set_ylabel("contact force |F| (N)")
            panel_title(ax, f"{setup_title(name)} — {r.label}", fontsize=9)
            ax.grid(alpha=0.3)
            if i == len(reactions) - 1:
                ax.set_xlabel("time (s)")
            legend(ax, loc="upper right")
    title(
        fig, "Fig. 14", "Experiment 2: estimated vs measured contact force (touch impact clipped)"
    )
    paths["fig14_exp2_force"] = save(fig, out_p, "fig14_exp2_force")

    # Figs. 10, 15: direct vs adaptive point and moment, one row per reaction
    for fid, number, what in (
        ("fig10_exp2_point", "Fig. 10", "point"),
        ("fig15_exp2_moment", "Fig. 15", "moment"),
    ):
        fig, axes = figure(len(reactions), len(setups), height=2.9, sharex="col")
        for i, residual in enumerate(reactions):
            for ax, name in zip(axes[i], setups, strict=True):
                r = _find2(results, name, residual)
                if r is None:
                    ax.set_visible(False)
                    continue
                _direct_vs_adaptive(
                    ax,
                    r,
                    r.estimates,
                    what,
                    link_length=r.link_length,
                    title=f"{setup_title(name)} — {r.label}",
                    bottom=i == len(reactions) - 1,
                    labels=None,
                )
        title(
            fig,
            number,
            f"Experiment 2: contact {what}, direct computation vs the adaptive method",
        )
        paths[fid] = save(fig, out_p, fid)
    return paths


def sensitivity_figure(rows: Sequence[Mapping[str, Any]], out: str | os.PathLike) -> Path:
    """Bar charts of the sensitivity table (`phri.experiments.sensitivity_rows`): hold std on
    joint 1 (log scale), force RMSE, |adaptive point offset| at the end, moment at the point."""
    out_p = out_dir(out)
    if not rows:
        raise PhriError("sensitivity_figure: no rows", arg="sensitivity_figure")
    setups = list(dict.fromkeys(r["setup"] for r in rows))
    keys = ordered(list(dict.fromkeys(r["residual"] for r in rows)))[::-1]
    panels = (
        ("hold_std_nm", "hold std, joint 1 (N·m, log)", lambda v: v[0], True),
        ("force_rmse_pct", "force RMSE (% of peak; n/d: not detected)", float, False),
        ("point_end_offset_cm", "|point − sensor| at end of hold (cm)", lambda v: abs(v), False),
        ("moment_end_pct", "moment at the point (% of |F|·l)", float, True),
    )
    fig, axes = figure(2, 2, width=6.4, height=3.4)
    width = 0.8 / max(1, len(keys))
    x = np.arange(len(setups))
    labels = {}
    for ax, (field_name, ylabel, get, log_scale) in zip(axes.ravel(), panels, strict=True):
        for i, key in enumerate(keys):
            vals = []
            for s in setups:
                row = next((r for r in rows if r["setup"] == s and r["residual"] == key), None)
                v = None if row is None else row[field_name]
                vals.append(np.nan if v is None else get(v))
                if row is not None:
                    labels[key] = row["residual_label"]
            vals_a = np.asarray(vals, dtype=float)
            if log_scale:
                vals_a = np.maximum(vals_a, 1e-4)
            xs = x + (i - (len(keys) - 1) / 2) * width
            ax.bar(xs, np.nan_to_num(vals_a), width, color=color(key), label=labels.get(key, key))
            for xi, v in zip(xs, vals_a, strict=True):
                if not np.isfinite(v):
                    ax.text(
                        xi,
                        0.02,
                        "n/d",
                        transform=ax.get_xaxis_transform(),
                        ha="center",
                        fontsize=7,
                        rotation=90,
                    )
        short = {r["setup"]: r["setup_label"] for r in rows}
        ax.set_xticks(x, [short.get(s, s) for s in setups], rotation=12, fontsize=8)
        ax.set_ylabel(ylabel)
        if log_scale:
            ax.set_yscale("log")
        ax.grid(alpha=0.3, axis="y")
    legend(axes[0, 0], loc="upper left")
    title(fig, "", "Sensitivity: what sensor quality and K_I buy (Experiment 1, 15 N)")
    return save(fig, out_p, "fig_sensitivity")


def detection_figure(rep: Reproduction, out: str | os.PathLike) -> Path:
    """Detection: max over joints of |r_i| / threshold_i for every residual, in Experiment 1
    (top) and in the validation free-motion run (bottom), per main setup."""
    out_p = out_dir(out)
    setups = [s for s in ("clean", "paper") if s in rep.experiment1 and s in rep.validations]
    fig, axes = figure(2, len(setups))
    for col, name in enumerate(setups):
        r1 = rep.experiment1[name]
        cal = rep.calibrations[name]
        ax = axes[0, col]
        t = r1.time
        for key in ordered(list(r1.residuals)):
            ratio = np.max(np.abs(r1.residuals[key]) / cal.thresholds[key], axis=1)
            ax.plot(t, ratio, color=color(key), lw=0.8, label=r1.spec(key).label)
        ax.axvline(t[r1.windows.onset], color="0.4", ls=":", label="first touch")
        ax.axhline(1.0, label="threshold", **TRUE_STYLE)
        ax.axhline(0.5, color="0.5", ls="--", lw=1.0, label="release")
        ax.set_yscale("log")
        ax.set_ylim(1e-2, 50)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("max_i |r_i| / threshold_i")
        panel_title(ax, f"Experiment 1, {setup_title(name)}", fontsize=10)
        ax.grid(alpha=0.3)
        legend(ax, loc="upper right", ncols=2)
        v = rep.validations[name]
        ax = axes[1, col]
        res = v.residuals
        tv = np.asarray(v.log.time)
        for key in ordered(list(res)):
            ratio = np.max(np.abs(res[key]) / cal.thresholds[key], axis=1)
            ax.plot(
                tv,
                ratio,
                color=color(key),
                lw=0.5,
                alpha=0.8,
                label=f"{key}: {v.false_detections[key]} false",
            )
        ax.axhline(1.0, label="threshold", **TRUE_STYLE)
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 3)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("max_i |r_i| / threshold_i")
        panel_title(ax, f"free motion, validation trajectory, {setup_title(name)}", fontsize=10)
        ax.grid(alpha=0.3)
        legend(ax, loc="lower right", ncols=2)
    title(fig, "", "Detection at the calibrated thresholds (1.25 × free-motion peak)")
    return save(fig, out_p, "fig_detection")


def main_experiment1(rep: Reproduction) -> dict[str, Any]:
    """The Experiment 1 results of the paper figures' two columns (the main setups: clean |
    paper-like)."""
    from phri.experiments.reproduce import MAIN_SETUPS

    return {k: rep.experiment1[k] for k in MAIN_SETUPS if k in rep.experiment1}


def _first_figures(
    experiment1: Mapping[str, Experiment1Result],
    sensitivity: Sequence[Mapping[str, Any]],
    detection: Reproduction,
    out: str | os.PathLike,
) -> dict[str, Path]:
    paths = experiment1_figures(experiment1, out)
    paths["fig_sensitivity"] = sensitivity_figure(sensitivity, out)
    paths["fig_detection"] = detection_figure(detection, out)
    return paths


def first_figures(rep: Reproduction, out: str | os.PathLike) -> Callable[[], dict[str, Path]]:
    """About half of `reproduction_figures` by drawing time (Figs. 5–9, 11, 12, the
    sensitivity and detection figures; the other half goes with compressing the logs), as a job
    that reads only what they plot, so that it pickles small enough to be drawn by another
    process: the main setups' Experiment 1 results, calibrations and validations, and the
    sensitivity rows."""
    from phri.experiments.reproduce import MAIN_SETUPS, Reproduction

    main = main_experiment1(rep)
    detection = Reproduction(
        rep.quick,
        {k: v for k, v in rep.calibrations.items() if k in MAIN_SETUPS},
        {k: v for k, v in rep.validations.items() if k in MAIN_SETUPS},
        main,
        {},
    )
    return partial(_first_figures, main, rep.sensitivity, detection, out)


def reproduction_figures(
    rep: Reproduction,
    out: str | os.PathLike,
    *,
    animation: bool = True,
    progress: Any = None,
    first: Callable[[], dict[str, Path]] | None = None,
) -> dict[str, Path]:
    """Every figure of a `Reproduction` into `out`: Figs. 5–15 (clean | paper-like), the
    sensitivity, detection and robustness figures and (optionally) the Experiment 1 GIF.
    `progress()` is called after each group. `first`, when given, returns the figures of
    `first_figures` (into `out`) drawn elsewhere, e.g. by another process meanwhile; the rest
    are drawn here. Returns {figure id: path}."""

    def tick() -> None:
        if progress is not None:
            progress()

    if first is None:
        first = first_figures(rep, out)
    rest = experiment2_figures(rep.experiment2, out)
    tick()
    if animation and "paper" in rep.experiment1:
        rest["animation_experiment1"] = animate_experiment_1(
            rep.experiment1["paper"],
            Path(out) / "animation_experiment1.gif",
            frame_step=0.08 if rep.quick else 0.04,
        )
    if rep.robustness:
        rest["fig_robustness"] = robustness_figure(dict(rep.robustness), out)
    tick()
    paths = first()
    tick()
    return {**paths, **rest}


def result_figures(
    result: Experiment1Result | Experiment2Result, out: str | os.PathLike, *, name: str
) -> dict[str, Path]:
    """The paper figures of one experiment's result (`phri.experiments.analyse_log`):
    Figs. 5–9, 11 and 12 for Experiment 1, Figs. 10 and 13–15 for Experiment 2; `name` keys
    the result (a setup name, or a log's file name)."""
    from phri.experiments import Experiment1Result

    if isinstance(result, Experiment1Result):
        return experiment1_figures({result.setup.name: result}, out)
    return experiment2_figures({name: result}, out)
