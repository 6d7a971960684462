"""The robustness figure of `phri reproduce`: per metric, each residual's value across the
model-mismatch cases and the sliding-hand cases (`phri.experiments.robustness`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .style import color, figure, legend, out_dir, save, setup_title, title

if TYPE_CHECKING:  # pragma: no cover
    from phri.experiments import RobustnessResult

__all__ = ["robustness_figure"]

#: (row key, axis label, log scale) of each panel row.
METRICS = (
    ("detection_delay_ms", "detection delay (ms)", False),
    ("false_alarms_per_hour", "false alarms per hour", True),
    ("force_error_pct", "force error (% of peak)", False),
    ("point_max_cm", "max |point error| (cm)", False),
)


def robustness_figure(results: dict[str, RobustnessResult], out: str | os.PathLike) -> Path:
    """One column per family (mismatch, sliding hand) and setup, one row per metric; a missing
    value (never detected) is left out of its line."""
    out_p = out_dir(out)
    columns = [
        (setup, family)
        for setup, res in results.items()
        for family in dict.fromkeys(r["family"] for r in res.rows)
    ]
    fig, axes = figure(len(METRICS), len(columns), width=3.4, height=2.4)
    for col, (setup, family) in enumerate(columns):
        res = results[setup]
        rows = [r for r in res.rows if r["family"] == family]
        for key in dict.fromkeys(r["residual"] for r in rows):
            mine = sorted((r for r in rows if r["residual"] == key), key=lambda r: r["value"])
            x = np.array([r["value"] * (100.0 if family == "mismatch" else 1.0) for r in mine])
            for row, (metric, label, log) in enumerate(METRICS):
                ax = axes[row, col]
                y = np.array([np.nan if r[metric] is None else r[metric] for r in mine], float)
                if log:
                    y = np.where(y > 0.0, y, np.nan)
                ax.plot(x, y, "o-", color=color(key), lw=1.2, ms=3.5, label=key)
                ax.set_ylabel(label, fontsize=8)
                if log:
                    ax.set_yscale("log")
                ax.grid(alpha=0.3)
        for row, (metric, _, log) in enumerate(METRICS):
            if log and not any((r[metric] or 0.0) > 0.0 for r in rows):
                axes[row, col].text(
                    0.5, 0.5, "none", transform=axes[row, col].transAxes, ha="center"
                )
        axes[0, col].set_title(f"{family}, {setup_title(setup)}", fontsize=9)
        axes[-1, col].set_xlabel(
            "mismatch of mass, inertia, COM (%)"
            if family == "mismatch"
            else "hand friction μ (sliding)"
        )
        legend(axes[0, col], loc="upper right")
    title(
        fig,
        "",
        "Robustness: the Experiment 1 press with a model mismatch and a sliding hand with friction "
        "(false alarms: only non-zero counts are drawn)",
    )
    return save(fig, out_p, "fig_robustness")
