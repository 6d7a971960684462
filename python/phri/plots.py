"""Figures of the experiments (one per paper figure 5–15), the sensitivity and detection figures,
an animation of Experiment 1, and generic figures of any saved log.

Everything draws from results objects (`phri.experiments`) or saved logs and never runs a
simulation. matplotlib is imported here, lazily by whoever imports this module (``import phri``
does not); figures are drawn on the non-interactive Agg canvas without pyplot, so no global
matplotlib state is touched. Conventions: time in s, torques in N·m, forces in N, distances in
m or cm as labelled; the true value (force sensor, J_cᵀF) is a black dashed line; the paper's
joint and link numbers (1, 2) are used in titles, the code's (0, 1) in parentheses.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from phri import PhriError

if TYPE_CHECKING:  # pragma: no cover
    from phri.experiments import Experiment1Result, Experiment2Result, Reproduction
    from phri.sim import Log

__all__ = [
    "COLORS",
    "animate_experiment_1",
    "detection_figure",
    "experiment1_figures",
    "experiment2_figures",
    "log_figures",
    "plot_log_file",
    "reproduction_figures",
    "sensitivity_figure",
]

#: One colour per residual / reaction, the same in every figure.
COLORS = {
    "error": "#1f77b4",
    "momentum200": "#d62728",
    "momentum50": "#2ca02c",
    "momentum": "#d62728",
    "true": "black",
    "direct": "#9467bd",
    "adaptive": "#ff7f0e",
}
#: Draw order: the noisiest first so the others stay visible.
ORDER = ("momentum200", "momentum50", "error")
TRUE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.6}
DPI = 110
JOINT_NAMES = ("joint 1 (code joint 0)", "joint 2 (code joint 1)")
SETUP_TITLES = {
    "clean": "clean (no friction, ×4 encoder)",
    "paper": "paper-like (LuGre stiction, jitter)",
    "ideal": "ideal sensors",
    "x1": "×1 decoding",
    "lpf50": "50 Hz low-pass velocity",
}


# ======================================================================================= helpers
def _figure(rows: int, cols: int, *, width: float = 5.6, height: float = 3.3, **kw: Any):
    fig = Figure(figsize=(width * cols, height * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    return fig, axes


def _save(fig: Figure, out: Path, name: str) -> Path:
    path = out / f"{name}.png"
    try:
        fig.savefig(path, dpi=DPI)
    except OSError as exc:
        raise PhriError(f"{path}: cannot write the figure ({exc})") from exc
    return path


def _out_dir(out: str | os.PathLike) -> Path:
    p = Path(out)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PhriError(f"{p}: cannot create the output directory ({exc})") from exc
    return p


def _title(fig: Figure, number: str, text: str) -> None:
    fig.suptitle(f"{number} — {text}" if number else text, fontsize=12, fontweight="bold")


def _shade_hold(ax: Axes, t: np.ndarray, w: Any) -> None:
    ax.axvspan(t[w.hold_start], t[w.hold_end - 1], color="0.92", zorder=0, label="hand holds")


def _window(ax: Axes, t: np.ndarray, w: Any, before: float = 0.3, after: float = 0.4) -> None:
    ax.set_xlim(max(t[0], t[w.onset] - before), min(t[-1], t[w.contact_end - 1] + after))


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
    _shade_hold(ax, t, r.windows)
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
        ax.plot(t, _sensor_distance(r.log), label="true (force sensor)", **TRUE_STYLE)
        ax.set_ylim(0.0, link_length)
        ax.set_ylabel("point along link 2 (m)")
    else:
        ax.axhline(0.0, label="zero (adaptive target)", **TRUE_STYLE)
        ax.set_ylabel("moment (N·m)")
    _window(ax, t, r.windows)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if bottom:
        ax.set_xlabel("time (s)")
    _legend(ax, loc="lower right")


def _setup_title(name: str) -> str:
    return SETUP_TITLES.get(name, name)


def _legend(ax: Axes, **kw: Any) -> None:
    ax.legend(fontsize=8, loc=kw.pop("loc", "best"), framealpha=0.85, **kw)


def _measured_force(log: Log) -> np.ndarray:
    f = np.hypot(log.contact_force[:, 0], log.contact_force[:, 1])
    return f


def _sensor_distance(log: Log) -> np.ndarray:
    return np.where(np.asarray(log.contact_link) >= 0, log.contact_distance, np.nan)


def _ordered(keys: Sequence[str]) -> list[str]:
    known = [k for k in ORDER if k in keys]
    return known + [k for k in keys if k not in known]


def _color(key: str) -> str:
    return COLORS.get(key, "#8c564b")


# =================================================================================== Experiment 1
def experiment1_figures(
    results: Mapping[str, Experiment1Result], out: str | os.PathLike
) -> dict[str, Path]:
    """Figures 5–9, 11 and 12 for Experiment 1 results keyed by setup name (one column per
    setup, e.g. clean | paper-like). Returns {figure id: PNG path}."""
    out_p = _out_dir(out)
    if not results:
        raise PhriError("experiment1_figures: no results to plot")
    res = list(results.items())
    paths = {}
    for j, (fid, number) in enumerate(
        (("fig05_joint1_torque", "Fig. 5"), ("fig06_joint2_torque", "Fig. 6"))
    ):
        fig, axes = _figure(1, len(res))
        for ax, (name, r) in zip(axes[0], res, strict=True):
            t = r.time
            _shade_hold(ax, t, r.windows)
            for key in _ordered(list(r.residuals)):
                spec = r.spec(key)
                lw, alpha = (0.7, 0.55) if key == "momentum200" else (1.1, 0.9)
                ax.plot(
                    t,
                    r.residuals[key][:, j],
                    color=_color(key),
                    lw=lw,
                    alpha=alpha,
                    label=spec.label,
                )
            ax.plot(t, r.log.contact_tau[:, j], label="true J_cᵀF (force sensor)", **TRUE_STYLE)
            _window(ax, t, r.windows)
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"tau_ext, {JOINT_NAMES[j]} (N·m)")
            ax.set_title(_setup_title(name), fontsize=10)
            ax.grid(alpha=0.3)
            _legend(ax, loc="lower left")
        _title(
            fig,
            number,
            f"Experiment 1: estimated contact torque on {JOINT_NAMES[j]}, momentum vs error-based",
        )
        paths[fid] = _save(fig, out_p, fid)

    # Fig. 7: force
    fig, axes = _figure(1, len(res))
    for ax, (name, r) in zip(axes[0], res, strict=True):
        t = r.time
        f_meas = _measured_force(r.log)
        _shade_hold(ax, t, r.windows)
        for key in _ordered(list(r.residuals)):
            f = r.estimates[key]["adaptive"].force_magnitude
            lw, alpha = (0.7, 0.55) if key == "momentum200" else (1.1, 0.9)
            ax.plot(t, f, color=_color(key), lw=lw, alpha=alpha, label=r.spec(key).label)
        ax.plot(t, f_meas, label="measured (force sensor)", **TRUE_STYLE)
        top = 1.6 * float(np.max(f_meas[r.windows.hold]))
        ax.set_ylim(0.0, top)
        _window(ax, t, r.windows)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("contact force |F| (N)")
        ax.set_title(_setup_title(name) + " (touch impact clipped)", fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, loc="lower center")
    _title(fig, "Fig. 7", "Experiment 1: estimated vs measured contact force")
    paths["fig07_force"] = _save(fig, out_p, "fig07_force")

    # Fig. 8: adaptive point, every residual
    fig, axes = _figure(1, len(res))
    for ax, (name, r) in zip(axes[0], res, strict=True):
        t = r.time
        _shade_hold(ax, t, r.windows)
        for key in _ordered(list(r.residuals)):
            ax.plot(
                t,
                r.estimates[key]["adaptive"].distance,
                color=_color(key),
                lw=1.2,
                label=r.spec(key).label,
            )
        ax.plot(t, _sensor_distance(r.log), label="true (force sensor)", **TRUE_STYLE)
        ax.set_ylim(0.0, r.link_length)
        _window(ax, t, r.windows)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("contact point along link 2 (m)")
        ax.set_title(_setup_title(name), fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, loc="lower right")
    _title(fig, "Fig. 8", "Experiment 1: adaptive contact-point estimate vs the true point")
    paths["fig08_point"] = _save(fig, out_p, "fig08_point")

    # Fig. 9: moment at the adaptive point
    fig, axes = _figure(1, len(res))
    for ax, (name, r) in zip(axes[0], res, strict=True):
        t = r.time
        _shade_hold(ax, t, r.windows)
        for key in _ordered(list(r.residuals)):
            lw, alpha = (0.7, 0.55) if key == "momentum200" else (1.1, 0.9)
            ax.plot(
                t,
                r.estimates[key]["adaptive"].moment,
                color=_color(key),
                lw=lw,
                alpha=alpha,
                label=r.spec(key).label,
            )
        ax.axhline(0.0, label="true (0: a pure force at the point)", **TRUE_STYLE)
        _window(ax, t, r.windows)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("moment at the estimated point (N·m)")
        ax.set_title(_setup_title(name), fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, loc="lower right")
    _title(fig, "Fig. 9", "Experiment 1: moment at the adaptive contact point")
    paths["fig09_moment"] = _save(fig, out_p, "fig09_moment")

    # Figs. 11, 12: direct vs adaptive, one row per residual
    keys = _ordered(list(res[0][1].residuals))[::-1]
    for fid, number, what in (
        ("fig11_point_direct_adaptive", "Fig. 11", "point"),
        ("fig12_moment_direct_adaptive", "Fig. 12", "moment"),
    ):
        fig, axes = _figure(len(keys), len(res), height=2.7, sharex="col")
        for i, key in enumerate(keys):
            for ax, (name, r) in zip(axes[i], res, strict=True):
                _direct_vs_adaptive(
                    ax,
                    r,
                    r.estimates[key],
                    what,
                    link_length=r.link_length,
                    title=f"{_setup_title(name)} — {r.spec(key).label}",
                    bottom=i == len(keys) - 1,
                    labels=_EQUATION_LABELS,
                )
        _title(
            fig,
            number,
            f"Experiment 1: contact {what}, direct computation vs the adaptive method",
        )
        paths[fid] = _save(fig, out_p, fid)
    return paths


# =================================================================================== Experiment 2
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
    out_p = _out_dir(out)
    if not results:
        raise PhriError("experiment2_figures: no results to plot")
    setups, reactions = _exp2_grid(results)
    paths = {}

    # Fig. 13: joint errors vs assigned compliance
    fig, axes = _figure(2, len(setups), sharex="col")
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
                c = _color(residual)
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
                _shade_hold(ax, first.time, first.windows)
            span = hi - lo
            ax.set_ylim(lo - 0.15 * span, hi + 0.15 * span)
            ax.set_ylabel(f"position error, {JOINT_NAMES[j]} (rad)")
            ax.set_title(_setup_title(name), fontsize=10)
            ax.grid(alpha=0.3)
            if j == 1:
                ax.set_xlabel("time (s)")
            _legend(ax, loc="lower right")
    _title(
        fig,
        "Fig. 13",
        "Experiment 2: joint position errors (dashed: assigned compliance × measured J_cᵀF)",
    )
    paths["fig13_exp2_joint_errors"] = _save(fig, out_p, "fig13_exp2_joint_errors")

    # Fig. 14: force, one row per reaction
    fig, axes = _figure(len(reactions), len(setups), height=2.9, sharex="col")
    for i, residual in enumerate(reactions):
        for ax, name in zip(axes[i], setups, strict=True):
            r = _find2(results, name, residual)
            if r is None:
                ax.set_visible(False)
                continue
            f_meas = _measured_force(r.log)
            _shade_hold(ax, r.time, r.windows)
            ax.plot(
                r.time,
                r.estimates["adaptive"].force_magnitude,
                color=_color(residual),
                lw=1.0,
                alpha=0.85,
                label="estimated (the reacting residual)",
            )
            ax.plot(r.time, f_meas, label="measured (force sensor)", **TRUE_STYLE)
            ax.set_ylim(0.0, 2.2 * float(np.median(f_meas[r.windows.hold])))
            _window(ax, r.time, r.windows)
            ax.set_ylabel("contact force |F| (N)")
            ax.set_title(f"{_setup_title(name)} — {r.label}", fontsize=9)
            ax.grid(alpha=0.3)
            if i == len(reactions) - 1:
                ax.set_xlabel("time (s)")
            _legend(ax, loc="upper right")
    _title(
        fig, "Fig. 14", "Experiment 2: estimated vs measured contact force (touch impact clipped)"
    )
    paths["fig14_exp2_force"] = _save(fig, out_p, "fig14_exp2_force")

    # Figs. 10, 15: direct vs adaptive point and moment, one row per reaction
    for fid, number, what in (
        ("fig10_exp2_point", "Fig. 10", "point"),
        ("fig15_exp2_moment", "Fig. 15", "moment"),
    ):
        fig, axes = _figure(len(reactions), len(setups), height=2.9, sharex="col")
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
                    link_length=float(sim_link_length(r.log)),
                    title=f"{_setup_title(name)} — {r.label}",
                    bottom=i == len(reactions) - 1,
                    labels=None,
                )
        _title(
            fig,
            number,
            f"Experiment 2: contact {what}, direct computation vs the adaptive method",
        )
        paths[fid] = _save(fig, out_p, fid)
    return paths


def sim_link_length(log: Log) -> float:
    """Length (m) of the link the hand presses in `log`."""
    lengths = log.meta["scenario"].get("robot", {}).get("lengths") or [0.5, 0.4]
    return float(lengths[int(log.meta["hand"]["link"])])


# ================================================================================ sensitivity etc.
def sensitivity_figure(rows: Sequence[Mapping[str, Any]], out: str | os.PathLike) -> Path:
    """Bar charts of the sensitivity table (`phri.experiments.sensitivity_rows`): hold std on
    joint 1 (log scale), force RMSE, |adaptive point offset| at the end, moment at the point."""
    out_p = _out_dir(out)
    if not rows:
        raise PhriError("sensitivity_figure: no rows")
    setups = list(dict.fromkeys(r["setup"] for r in rows))
    keys = _ordered(list(dict.fromkeys(r["residual"] for r in rows)))[::-1]
    panels = (
        ("hold_std_nm", "hold std, joint 1 (N·m, log)", lambda v: v[0], True),
        ("force_rmse_pct", "force RMSE (% of peak; n/d: not detected)", float, False),
        ("point_end_offset_cm", "|point − sensor| at end of hold (cm)", lambda v: abs(v), False),
        ("moment_end_pct", "moment at the point (% of |F|·l)", float, True),
    )
    fig, axes = _figure(2, 2, width=6.4, height=3.4)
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
            ax.bar(xs, np.nan_to_num(vals_a), width, color=_color(key), label=labels.get(key, key))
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
    _legend(axes[0, 0], loc="upper left")
    _title(fig, "", "Sensitivity: what sensor quality and K_I buy (Experiment 1, 15 N)")
    return _save(fig, out_p, "fig_sensitivity")


def detection_figure(rep: Reproduction, out: str | os.PathLike) -> Path:
    """Detection: max over joints of |r_i| / threshold_i for every residual, in Experiment 1
    (top) and in the validation free-motion run (bottom), per main setup."""
    from phri import sim
    from phri.experiments import replay_residuals, residual_specs

    out_p = _out_dir(out)
    setups = [s for s in ("clean", "paper") if s in rep.experiment1 and s in rep.validations]
    fig, axes = _figure(2, len(setups))
    arm = sim.RobotConfig().build()
    for col, name in enumerate(setups):
        r1 = rep.experiment1[name]
        cal = rep.calibrations[name]
        ax = axes[0, col]
        t = r1.time
        for key in _ordered(list(r1.residuals)):
            ratio = np.max(np.abs(r1.residuals[key]) / cal.thresholds[key], axis=1)
            ax.plot(t, ratio, color=_color(key), lw=0.8, label=r1.spec(key).label)
        ax.axvline(t[r1.windows.onset], color="0.4", ls=":", label="first touch")
        ax.axhline(1.0, label="threshold", **TRUE_STYLE)
        ax.axhline(0.5, color="0.5", ls="--", lw=1.0, label="release")
        ax.set_yscale("log")
        ax.set_ylim(1e-2, 50)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("max_i |r_i| / threshold_i")
        ax.set_title(f"Experiment 1, {_setup_title(name)}", fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, loc="upper right", ncols=2)
        v = rep.validations[name]
        ax = axes[1, col]
        res = replay_residuals(arm, v.log, residual_specs(cal.observer_gains))
        tv = np.asarray(v.log.time)
        for key in _ordered(list(res)):
            ratio = np.max(np.abs(res[key]) / cal.thresholds[key], axis=1)
            ax.plot(
                tv,
                ratio,
                color=_color(key),
                lw=0.5,
                alpha=0.8,
                label=f"{key}: {v.false_detections[key]} false",
            )
        ax.axhline(1.0, label="threshold", **TRUE_STYLE)
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 3)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("max_i |r_i| / threshold_i")
        ax.set_title(f"free motion, validation trajectory, {_setup_title(name)}", fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, loc="lower right", ncols=2)
    _title(fig, "", "Detection at the calibrated thresholds (1.25 × free-motion peak)")
    return _save(fig, out_p, "fig_detection")


# =================================================================================== animation
def animate_experiment_1(
    result: Experiment1Result,
    path: str | os.PathLike,
    *,
    residual: str = "error",
    frame_step: float = 0.04,
    fps: int = 25,
    force_scale: float = 0.01,
) -> Path:
    """A GIF of Experiment 1: the arm, the hand, the true contact point and force (black,
    dashed) and the adaptive estimate from `residual` (point and force arrow, coloured), one
    frame every `frame_step` s of simulated time; arrows `force_scale` m per N."""
    from matplotlib.patches import Circle
    from PIL import Image  # a dependency of matplotlib

    from phri import sim

    log, w = result.log, result.windows
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    dt = float(log.meta["dt"])
    t = result.time
    start = max(0, w.onset - round(0.3 / dt))
    stop = min(len(t) - 1, w.contact_end + round(0.3 / dt))
    frames = list(range(start, stop, max(1, round(frame_step / dt))))
    track = result.estimates[residual]["adaptive"]
    radius = float(log.meta["scenario"]["hand"]["radius"])
    fig = Figure(figsize=(5.6, 5.0), dpi=72)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.12, 0.1, 0.85, 0.82))
    ax.set_aspect("equal")
    ax.set_xlim(-0.1, 1.0)
    ax.set_ylim(-0.35, 0.65)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    c = _color(residual)
    anim = {"animated": True}
    (arm_line,) = ax.plot(
        [], [], "-o", color="0.3", lw=6, ms=8, solid_capstyle="round", label="arm", **anim
    )
    hand = Circle((0.0, 0.0), radius, color="#e7a98b", label="hand", **anim)
    ax.add_patch(hand)
    (true_pt,) = ax.plot([], [], "kx", ms=10, mew=2, label="true point", **anim)
    (true_f,) = ax.plot([], [], **TRUE_STYLE, label="true force", **anim)
    (est_pt,) = ax.plot(
        [], [], "o", color=c, ms=8, label=f"estimate ({result.spec(residual).label})", **anim
    )
    (est_f,) = ax.plot([], [], color=c, lw=2.2, **anim)
    text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9, **anim)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"Experiment 1 ({_setup_title(result.setup.name)}), 1 cm per N", fontsize=10)
    artists = (arm_line, hand, true_pt, true_f, est_pt, est_f, text)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def arrow(line, p: np.ndarray, f: np.ndarray) -> None:
        line.set_data([p[0] - force_scale * f[0], p[0]], [p[1] - force_scale * f[1], p[1]])

    images = []
    for k in frames:
        joints = np.asarray(arm.joint_positions(log.q_true[k]))
        arm_line.set_data(joints[:, 0], joints[:, 1])
        hand.center = tuple(log.hand_position[k])
        if log.contact_link[k] >= 0:
            p = log.contact_point[k]
            true_pt.set_data([p[0]], [p[1]])
            arrow(true_f, p, log.contact_force[k])
        else:
            true_pt.set_data([], [])
            true_f.set_data([], [])
        if np.isfinite(track.distance[k]):
            p = track.point[k]
            est_pt.set_data([p[0]], [p[1]])
            arrow(est_f, p, track.force[k])
        else:
            est_pt.set_data([], [])
            est_f.set_data([], [])
        text.set_text(
            f"t = {t[k]:.2f} s   |F| = {float(np.hypot(*log.contact_force[k])):5.1f} N (sensor)   "
            f"|F̂| = {float(np.hypot(*track.force[k])):5.1f} N"
        )
        canvas.restore_region(background)
        for a in artists:
            ax.draw_artist(a)
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(
            Image.fromarray(rgba[:, :, :3]).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        )
    p_out = Path(path)
    try:
        images[0].save(
            p_out, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0
        )
    except OSError as exc:
        raise PhriError(f"{p_out}: cannot write the animation ({exc})") from exc
    return p_out


# ==================================================================================== everything
def reproduction_figures(
    rep: Reproduction, out: str | os.PathLike, *, animation: bool = True, progress: Any = None
) -> dict[str, Path]:
    """Every figure of a `Reproduction` into `out`: Figs. 5–15 (clean | paper-like), the
    sensitivity and detection figures and (optionally) the Experiment 1 GIF. `progress()` is
    called after each group. Returns {figure id: path}."""

    def tick() -> None:
        if progress is not None:
            progress()

    main1 = {k: rep.experiment1[k] for k in ("clean", "paper") if k in rep.experiment1}
    paths = experiment1_figures(main1, out)
    tick()
    paths.update(experiment2_figures(rep.experiment2, out))
    tick()
    paths["fig_sensitivity"] = sensitivity_figure(rep.sensitivity, out)
    paths["fig_detection"] = detection_figure(rep, out)
    tick()
    if animation and "paper" in rep.experiment1:
        paths["animation_experiment1"] = animate_experiment_1(
            rep.experiment1["paper"],
            Path(out) / "animation_experiment1.gif",
            frame_step=0.08 if rep.quick else 0.04,
        )
    tick()
    return paths


def log_figures(log: Log, out: str | os.PathLike, *, stem: str = "log") -> dict[str, Path]:
    """Generic figures of any `phri.sim.Log` from its own signals: the controller's residuals vs
    the true J_cᵀF per joint, estimated vs measured force and contact point, and the joint
    position errors. Returns {figure id: path}."""
    out_p = _out_dir(out)
    t = np.asarray(log.time)
    n = int(log.meta.get("n", np.asarray(log.q_true).shape[1]))
    paths = {}
    fig, axes = _figure(n, 1, width=9.0, height=2.8, sharex="col")
    for j in range(n):
        ax = axes[j, 0]
        ax.plot(
            t,
            log.r_momentum[:, j],
            color=COLORS["momentum"],
            lw=0.7,
            alpha=0.7,
            label="momentum (controller's K_I)",
        )
        ax.plot(t, log.r_error[:, j], color=COLORS["error"], lw=1.1, label="error-based")
        ax.plot(t, log.contact_tau[:, j], label="true J_cᵀF", **TRUE_STYLE)
        ax.set_ylabel(f"joint {j + 1} (code {j}) (N·m)")
        ax.grid(alpha=0.3)
        _legend(ax, loc="lower left")
    axes[-1, 0].set_xlabel("time (s)")
    _title(fig, "", f"{stem}: residuals vs the true contact torque")
    paths[f"{stem}_residuals"] = _save(fig, out_p, f"{stem}_residuals")

    fig, axes = _figure(1, 2, width=5.6)
    ax = axes[0, 0]
    est_f = np.where(
        np.asarray(log.detected, bool), np.hypot(log.est_force[:, 0], log.est_force[:, 1]), np.nan
    )
    ax.plot(
        t,
        est_f,
        color=COLORS["adaptive"],
        lw=1.0,
        label=f"estimated ({log.meta.get('residual', '?')} residual)",
    )
    ax.plot(t, _measured_force(log), label="measured (force sensor)", **TRUE_STYLE)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force |F| (N)")
    ax.grid(alpha=0.3)
    _legend(ax)
    ax = axes[0, 1]
    est_d = np.where(np.asarray(log.detected, bool), log.est_distance, np.nan)
    ax.plot(t, est_d, color=COLORS["adaptive"], lw=1.2, label="estimated")
    ax.plot(t, _sensor_distance(log), label="true (force sensor)", **TRUE_STYLE)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact point along the link (m)")
    ax.grid(alpha=0.3)
    _legend(ax)
    _title(fig, "", f"{stem}: the controller's contact estimate")
    paths[f"{stem}_contact"] = _save(fig, out_p, f"{stem}_contact")

    fig, axes = _figure(1, 1, width=9.0, height=3.2)
    ax = axes[0, 0]
    for j in range(n):
        ax.plot(
            t,
            np.asarray(log.q_true[:, j]) - np.asarray(log.q_d[:, j]),
            lw=1.2,
            label=f"joint {j + 1} (code {j})",
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("q − q_d (rad)")
    ax.grid(alpha=0.3)
    _legend(ax)
    _title(fig, "", f"{stem}: joint position errors")
    paths[f"{stem}_joint_errors"] = _save(fig, out_p, f"{stem}_joint_errors")
    return paths


def plot_log_file(path: str | os.PathLike, out: str | os.PathLike) -> dict[str, Path]:
    """Figures of a saved log: an Experiment 1 or 2 log (as written by `phri reproduce` or
    `phri experiment`) gets its paper figures, re-analysed from the log; any other log of
    `phri.sim` gets `log_figures`. Raises PhriError for a missing or invalid file."""
    from phri import sim

    log = sim.load(path)
    meta = log.meta.get("phri_experiment")
    stem = Path(path).stem
    number = meta.get("experiment") if isinstance(meta, dict) else None
    if number == 1:
        from phri.experiments import analyse_experiment_1

        res = analyse_experiment_1(log)
        return experiment1_figures({res.setup.name: res}, out)
    if number == 2:
        from phri.experiments import analyse_experiment_2

        res2 = analyse_experiment_2(log)
        return experiment2_figures({stem: res2}, out)
    required = ("time", "q_true", "q_d", "r_momentum", "r_error", "contact_tau", "contact_force")
    missing = [k for k in required if k not in log]
    if missing:
        raise PhriError(f"{path}: not a phri.sim log with contact signals (missing {missing})")
    return log_figures(log, out, stem=stem)
