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
    from phri._parallel import JobPool
    from phri.experiments import Experiment1Result, Experiment2Result, Reproduction

__all__ = [
    "detection_figure",
    "experiment1_figures",
    "experiment2_figures",
    "figure_jobs",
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


def _torque_figure(
    res: Sequence[tuple[str, Experiment1Result]], out: Path, fid: str, number: str, j: int
) -> Path:
    """Figs. 5, 6: the estimated contact torque on joint `j` of every residual."""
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
    return save(fig, out, fid)


def _force_figure(res: Sequence[tuple[str, Experiment1Result]], out: Path) -> Path:
    """Fig. 7: the estimated contact force of every residual against the measured."""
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
    return save(fig, out, "fig07_force")


def _point_figure(res: Sequence[tuple[str, Experiment1Result]], out: Path) -> Path:
    """Fig. 8: the adaptive contact point of every residual against the true point."""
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
    return save(fig, out, "fig08_point")


def _moment_figure(res: Sequence[tuple[str, Experiment1Result]], out: Path) -> Path:
    """Fig. 9: the moment at the adaptive point of every residual."""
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
    return save(fig, out, "fig09_moment")


def _direct_adaptive_figure(
    res: Sequence[tuple[str, Experiment1Result]], out: Path, fid: str, number: str, what: str
) -> Path:
    """Figs. 11, 12: direct vs adaptive point or moment, one row per residual."""
    keys = ordered(list(res[0][1].residuals))[::-1]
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
    return save(fig, out, fid)


#: The figures of `experiment1_figures` by id, in order: each draws from the results (as a
#: list of (setup name, result)) into a directory.
EXPERIMENT1_FIGURES: dict[str, Callable[[Sequence[tuple[str, Any]], Path], Path]] = {
    "fig05_joint1_torque": partial(_torque_figure, fid="fig05_joint1_torque", number="Fig. 5", j=0),
    "fig06_joint2_torque": partial(_torque_figure, fid="fig06_joint2_torque", number="Fig. 6", j=1),
    "fig07_force": _force_figure,
    "fig08_point": _point_figure,
    "fig09_moment": _moment_figure,
    "fig11_point_direct_adaptive": partial(
        _direct_adaptive_figure, fid="fig11_point_direct_adaptive", number="Fig. 11", what="point"
    ),
    "fig12_moment_direct_adaptive": partial(
        _direct_adaptive_figure,
        fid="fig12_moment_direct_adaptive",
        number="Fig. 12",
        what="moment",
    ),
}


def experiment1_figures(
    results: Mapping[str, Experiment1Result],
    out: str | os.PathLike,
    *,
    only: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Figures 5–9, 11 and 12 for Experiment 1 results keyed by setup name (one column per
    setup, e.g. clean | paper-like); `only`: those of these figure ids (`EXPERIMENT1_FIGURES`).
    Returns {figure id: PNG path}."""
    out_p = out_dir(out)
    if not results:
        raise PhriError("experiment1_figures: no results to plot", arg="experiment1_figures")
    res = list(results.items())
    return {fid: draw(res, out_p) for fid, draw in _chosen(EXPERIMENT1_FIGURES, only).items()}


def _chosen(figures: dict[str, Any], only: Sequence[str] | None) -> dict[str, Any]:
    """The entries of `figures` named in `only` (all when None), in `figures`' order."""
    if only is None:
        return figures
    unknown = [f for f in only if f not in figures]
    if unknown:
        raise PhriError(
            f"only: unknown figure ids {unknown} (known: {', '.join(figures)})", arg="only"
        )
    return {fid: draw for fid, draw in figures.items() if fid in only}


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


def _joint_errors_figure(results: Mapping[str, Experiment2Result], out: Path) -> Path:
    """Fig. 13: joint errors against the assigned compliance."""
    setups, reactions = _exp2_grid(results)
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
    return save(fig, out, "fig13_exp2_joint_errors")


def _exp2_force_figure(results: Mapping[str, Experiment2Result], out: Path) -> Path:
    """Fig. 14: the estimated against the measured force, one row per reaction."""
    setups, reactions = _exp2_grid(results)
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
    return save(fig, out, "fig14_exp2_force")


def _exp2_direct_adaptive_figure(
    results: Mapping[str, Experiment2Result], out: Path, fid: str, number: str, what: str
) -> Path:
    """Figs. 10, 15: direct vs adaptive point or moment, one row per reaction."""
    setups, reactions = _exp2_grid(results)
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
    return save(fig, out, fid)


#: The figures of `experiment2_figures` by id, in order: each draws from the results into a
#: directory.
EXPERIMENT2_FIGURES: dict[str, Callable[[Mapping[str, Any], Path], Path]] = {
    "fig13_exp2_joint_errors": _joint_errors_figure,
    "fig14_exp2_force": _exp2_force_figure,
    "fig10_exp2_point": partial(
        _exp2_direct_adaptive_figure, fid="fig10_exp2_point", number="Fig. 10", what="point"
    ),
    "fig15_exp2_moment": partial(
        _exp2_direct_adaptive_figure, fid="fig15_exp2_moment", number="Fig. 15", what="moment"
    ),
}


def experiment2_figures(
    results: Mapping[str, Experiment2Result],
    out: str | os.PathLike,
    *,
    only: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Figures 10, 13, 14 and 15 for Experiment 2 results (any keys; one column per setup, one
    curve or row per reacting residual); `only`: those of these figure ids
    (`EXPERIMENT2_FIGURES`). Returns {figure id: PNG path}."""
    out_p = out_dir(out)
    if not results:
        raise PhriError("experiment2_figures: no results to plot", arg="experiment2_figures")
    return {fid: draw(results, out_p) for fid, draw in _chosen(EXPERIMENT2_FIGURES, only).items()}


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


def _robustness_rows(rep: Reproduction) -> dict[str, Any]:
    """The robustness results of `rep` with the rows and breaks `robustness_figure` plots, and
    without the logs (small to pickle)."""
    from dataclasses import replace

    return {k: replace(v, logs={}) for k, v in rep.robustness.items()}


def _detection_data(rep: Reproduction) -> Reproduction:
    """What `detection_figure` reads of `rep`: the main setups' calibrations, validations and
    Experiment 1 results."""
    from phri.experiments.reproduce import MAIN_SETUPS, Reproduction

    return Reproduction(
        rep.quick,
        {k: v.without_log() for k, v in rep.calibrations.items() if k in MAIN_SETUPS},
        {k: v for k, v in rep.validations.items() if k in MAIN_SETUPS},
        main_experiment1(rep),
        {},
    )


def _one(fid: str, draw: Callable[..., Path], *args: Any, **kw: Any) -> dict[str, Path]:
    return {fid: draw(*args, **kw)}


#: How `figure_jobs` groups the figures of Experiments 1 and 2 into jobs (a few tenths of a
#: second of drawing each), the longest first.
_EXPERIMENT1_JOBS = (
    ("fig12_moment_direct_adaptive",),
    ("fig11_point_direct_adaptive",),
    ("fig07_force", "fig09_moment"),
    ("fig05_joint1_torque", "fig06_joint2_torque"),
    ("fig08_point",),
)
_EXPERIMENT2_JOBS = (
    ("fig13_exp2_joint_errors",),
    ("fig14_exp2_force",),
    ("fig10_exp2_point",),
    ("fig15_exp2_moment",),
)


def figure_jobs(
    rep: Reproduction, out: str | os.PathLike, *, animation: bool = True
) -> dict[str, Callable[[], dict[str, Path]]]:
    """Every figure of `reproduction_figures` as jobs (zero-argument callables that pickle;
    each returns {figure id: path}), in an order for `phri._parallel.JobPool.run` with
    ``share`` (the workers take jobs from the front, the calling process from the back): the
    detection, sensitivity and Experiment 1 figures from the longest, the robustness figure,
    then Experiment 2's (which read the largest results to send to another process) to the
    longest and the animation, so that the shortest are run last, where the two sides meet.
    Each job carries only what it plots."""
    main = main_experiment1(rep)
    jobs: dict[str, Callable[[], dict[str, Path]]] = {}
    if main:
        jobs["fig_detection"] = partial(
            _one, "fig_detection", detection_figure, _detection_data(rep), out
        )
    if rep.sensitivity:
        jobs["fig_sensitivity"] = partial(
            _one, "fig_sensitivity", sensitivity_figure, rep.sensitivity, out
        )
    if main:
        for ids in _EXPERIMENT1_JOBS:
            jobs[", ".join(ids)] = partial(experiment1_figures, main, out, only=ids)
    if rep.robustness:
        jobs["fig_robustness"] = partial(
            _one, "fig_robustness", robustness_figure, _robustness_rows(rep), out
        )
    if rep.experiment2:
        for ids in _EXPERIMENT2_JOBS[::-1]:
            jobs[", ".join(ids)] = partial(experiment2_figures, rep.experiment2, out, only=ids)
    if animation and "paper" in rep.experiment1:
        jobs["animation_experiment1"] = partial(
            _one,
            "animation_experiment1",
            animate_experiment_1,
            rep.experiment1["paper"],
            Path(out) / "animation_experiment1.gif",
            frame_step=0.08 if rep.quick else 0.04,
        )
    return jobs


def reproduction_figures(
    rep: Reproduction,
    out: str | os.PathLike,
    *,
    animation: bool = True,
    progress: Callable[[], None] | None = None,
    pool: JobPool | None = None,
) -> dict[str, Path]:
    """Every figure of a `Reproduction` into `out`: Figs. 5–15 (clean | paper-like), the
    sensitivity, detection and robustness figures and (optionally) the Experiment 1 GIF, as
    the jobs of `figure_jobs`, on `pool` (shared with this process) or here. `progress()` is
    called after each job. The files are the same either way. Returns {figure id: path}."""

    def tick(_: str) -> None:
        if progress is not None:
            progress()

    jobs = figure_jobs(rep, out, animation=animation)
    out_dir(out)
    if pool is None:
        done = {}
        for name, job in jobs.items():
            done[name] = job()
            tick(name)
    else:
        done = pool.run(jobs, progress=tick, share=True)
    paths: dict[str, Path] = {}
    for part in done.values():
        paths.update(part)
    return paths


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
