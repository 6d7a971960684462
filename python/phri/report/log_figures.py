"""Generic figures of any saved `phri.sim` run: residuals against the true contact torque, the
controller's contact estimate, and the joint position errors."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from phri import PhriError

from .style import (
    COLORS,
    TRUE_STYLE,
    figure,
    legend,
    measured_force,
    out_dir,
    save,
    sensor_distance,
    title,
)

if TYPE_CHECKING:  # pragma: no cover
    from phri.io import Log

__all__ = ["log_figures", "validation_figures"]


def log_figures(log: Log, out: str | os.PathLike, *, stem: str = "log") -> dict[str, Path]:
    """Generic figures of any `phri.sim.Log` from its own signals: the controller's residuals vs
    the true J_cᵀF per joint, estimated vs measured force and contact point, and the joint
    position errors. Returns {figure id: path}; a log without those signals raises
    `phri.PhriError`."""
    required = ("time", "q_true", "q_d", "r_momentum", "r_error", "contact_tau", "contact_force")
    missing = [k for k in required if k not in log]
    if missing:
        raise PhriError(f"{stem}: not a phri.sim log with contact signals (missing {missing})")
    out_p = out_dir(out)
    t = np.asarray(log.time)
    n = int(log.meta.get("n", np.asarray(log.q_true).shape[1]))
    paths = {}
    fig, axes = figure(n, 1, width=9.0, height=2.8, sharex="col")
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
        legend(ax, loc="lower left")
    axes[-1, 0].set_xlabel("time (s)")
    title(fig, "", f"{stem}: residuals vs the true contact torque")
    paths[f"{stem}_residuals"] = save(fig, out_p, f"{stem}_residuals")

    fig, axes = figure(1, 2, width=5.6)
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
    ax.plot(t, measured_force(log), label="measured (force sensor)", **TRUE_STYLE)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact force |F| (N)")
    ax.grid(alpha=0.3)
    legend(ax)
    ax = axes[0, 1]
    est_d = np.where(np.asarray(log.detected, bool), log.est_distance, np.nan)
    ax.plot(t, est_d, color=COLORS["adaptive"], lw=1.2, label="estimated")
    ax.plot(t, sensor_distance(log), label="true (force sensor)", **TRUE_STYLE)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact point along the link (m)")
    ax.grid(alpha=0.3)
    legend(ax)
    title(fig, "", f"{stem}: the controller's contact estimate")
    paths[f"{stem}_contact"] = save(fig, out_p, f"{stem}_contact")

    fig, axes = figure(1, 1, width=9.0, height=3.2)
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
    legend(ax)
    title(fig, "", f"{stem}: joint position errors")
    paths[f"{stem}_joint_errors"] = save(fig, out_p, f"{stem}_joint_errors")
    return paths


def validation_figures(log: Log, out: str | os.PathLike, *, stem: str = "log") -> dict[str, Path]:
    """The figure of a robustness validation log (`phri reproduce`'s ``validation_*.npz``: free
    motion, no time signal, the thresholds in ``meta["phri_robustness"]``): per joint, each
    residual replayed from the log against its detection threshold, with the false alarms
    counted after the start-up. Returns {figure id: path}."""
    from phri import sim
    from phri.replay import detect, replay_residuals, residual_specs

    vm = log.meta.get("phri_robustness")
    if not isinstance(vm, dict) or vm.get("role") != "validation":
        raise PhriError(f"{stem}: not a robustness validation log")
    try:
        arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
        gains = tuple(float(g) for g in vm["observer_gains"])
        specs = tuple(s for s in residual_specs(gains) if s.key in vm["residuals"])
        residuals = replay_residuals(arm, log, specs)
        thresholds = {k: np.asarray(vm["thresholds"][k], dtype=np.float64) for k in residuals}
        release = {k: np.asarray(vm["release"][k], dtype=np.float64) for k in residuals}
        dt = float(log.meta["dt"])
        skip = round(float(vm["startup_s"]) / dt)
    except KeyError as exc:
        raise PhriError(
            f"{stem}: metadata 'phri_robustness' lacks the entry {exc.args[0]!r}"
        ) from None
    n = int(arm.n)
    for k, thr in thresholds.items():
        if thr.shape != (n,) or release[k].shape != (n,):
            raise PhriError(
                f"{stem}: metadata 'phri_robustness.thresholds.{k}': expected {n} values"
            )
    out_p = out_dir(out)
    ticks = next(iter(residuals.values())).shape[0] if residuals else 0
    t = np.arange(ticks) * dt
    fig, axes = figure(n, 1, width=9.0, height=2.6, sharex="col")
    alarms = []
    for key, r in residuals.items():
        det = detect(r, thresholds[key], release[key])
        alarms.append(f"{key} {det.count(skip)}")
        for j in range(n):
            ax = axes[j, 0]
            (line,) = ax.plot(t, r[:, j], lw=0.8, label=key)
            ax.axhline(thresholds[key][j], color=line.get_color(), ls="--", lw=0.8)
            ax.axhline(-thresholds[key][j], color=line.get_color(), ls="--", lw=0.8)
    for j in range(n):
        ax = axes[j, 0]
        ax.axvspan(0.0, skip * dt, color="0.92", zorder=0)
        ax.set_ylabel(f"joint {j + 1} (code {j}) (N·m)")
        ax.grid(alpha=0.3)
        legend(ax, loc="lower left")
    axes[-1, 0].set_xlabel("time (s); grey: start-up, not counted; dashed: ± threshold")
    title(
        fig, "", f"{stem}: free-motion residuals vs thresholds\nfalse alarms: {', '.join(alarms)}"
    )
    return {f"{stem}_validation": save(fig, out_p, f"{stem}_validation")}
