"""The robustness figure of `phri reproduce`: one panel per measure, every case (model mismatch
without and with identification, sliding hand, 3-link arm, for each sensor setup) along one
axis, the residuals as series, one legend (`phri.experiments.robustness`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .style import color, figure, out_dir, save, title

if TYPE_CHECKING:  # pragma: no cover
    from phri.experiments import RobustnessResult

__all__ = ["robustness_figure"]

#: (row key, axis label, symmetric-log scale) of each panel. False alarms span decades and are
#: often zero: a symlog axis is linear below 10 per hour, so a zero stays on the plot.
METRICS = (
    ("detection_delay_ms", "detection delay (ms)", False),
    ("false_alarms_per_hour", "false alarms per hour", True),
    ("force_error_pct", "force error (% of peak)", False),
    ("point_max_cm", "max |point error| (cm)", False),
)

_SETUP_SHORT = {"clean": "clean", "paper": "paper-like"}


def _case_label(family: str, value: float) -> str:
    if family.startswith("mismatch"):  # also "mismatch, identified"
        return f"{100.0 * value:+.0f} %" if value else "0 %"
    return f"μ {value:g}"


def _residual_label(key: str) -> str:
    """The legend's name of a residual key, as in Figs. 5 and 6: "momentum K_I=200"."""
    if key.startswith("momentum") and key[len("momentum") :].isdigit():
        return f"momentum K_I={key[len('momentum') :]}"
    return {"error": "error-based (K_P)"}.get(key, key)


def robustness_figure(results: dict[str, RobustnessResult], out: str | os.PathLike) -> Path:
    """One panel per measure; the cases along x, grouped by setup and family; one marker per
    residual and case. A run that never detected the press has no delay or error: it is marked
    by a cross on the axis."""
    out_p = out_dir(out)
    cases: list[tuple[str, str, float]] = []
    groups: list[tuple[int, int, str]] = []  # (first case, last case, label)
    rows: dict[tuple[str, str, float, str], dict] = {}
    residuals: list[str] = []
    for setup, res in results.items():
        for family in dict.fromkeys(r["family"] for r in res.rows):
            values = sorted({r["value"] for r in res.rows if r["family"] == family})
            start = len(cases)
            cases += [(setup, family, v) for v in values]
            groups.append((start, len(cases) - 1, f"{family}\n{_SETUP_SHORT.get(setup, setup)}"))
        for r in res.rows:
            rows[(setup, r["family"], r["value"], r["residual"])] = r
            if r["residual"] not in residuals:
                residuals.append(r["residual"])
    x = np.arange(len(cases), dtype=float)
    offsets = (np.arange(len(residuals)) - (len(residuals) - 1) / 2) * 0.22
    width = min(14.0, max(7.0, 0.42 * len(cases) + 2.0))
    fig, axes = figure(len(METRICS), 1, width=width, height=2.15, sharex="col")
    for i, (metric, label, symlog) in enumerate(METRICS):
        ax = axes[i, 0]
        for j, key in enumerate(residuals):
            y = np.array(
                [
                    np.nan
                    if (r := rows.get((*case, key))) is None or r[metric] is None
                    else float(r[metric])
                    for case in cases
                ]
            )
            missing = np.array([(*case, key) in rows for case in cases]) & np.isnan(y)
            ax.plot(
                x + offsets[j],
                y,
                "o",
                color=color(key),
                ms=4.5,
                label=_residual_label(key) if i == 0 else None,
            )
            if missing.any():
                ax.plot(
                    x[missing] + offsets[j],
                    np.full(missing.sum(), 0.04),
                    "x",
                    color=color(key),
                    ms=5,
                    mew=1.5,
                    transform=ax.get_xaxis_transform(),
                    label="not detected" if i == 0 and j == len(residuals) - 1 else None,
                )
        if symlog:
            ax.set_yscale("symlog", linthresh=10.0)
            ax.set_ylim(bottom=-1.0)
        for first, _, _ in groups[1:]:
            ax.axvline(first - 0.5, color="0.6", lw=0.8)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    top = axes[0, 0]
    for first, last, text in groups:
        top.annotate(
            text,
            xy=((first + last) / 2, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 4),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=9,
        )
    bottom = axes[-1, 0]
    bottom.set_xticks(x, [_case_label(f, v) for _, f, v in cases], rotation=90, fontsize=8)
    bottom.set_xlim(-0.6, len(cases) - 0.4)
    bottom.set_xlabel("case: model mismatch of mass, inertia and COM (%), or hand friction μ")
    handles, labels = top.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=9)
    title(
        fig,
        "",
        "Robustness of the Experiment 1 press: model mismatch (nominal model, identified model), "
        "sliding hand, 3-link arm",
    )
    return save(fig, out_p, "fig_robustness")
