"""The residual comparison's table and ROC-style figure (`phri.experiments.residual_comparison`):
draws what `compare_residuals` returned, never recomputes it."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from .style import figure, out_dir, save

if TYPE_CHECKING:  # pragma: no cover
    from pathlib import Path

    from phri.experiments.residual_comparison import ResidualComparison

__all__ = ["comparison_table", "roc_figure"]

#: (row key, column header, format) of the table.
COLUMNS = (
    ("residual", "residual", "{}"),
    ("free_hours", "free h", "{:.3f}"),
    ("false_alarms", "FA", "{:d}"),
    ("false_alarms_95", "FA/h 95%", "{:.1f}"),
    ("contacts", "contacts", "{:d}"),
    ("missed", "missed", "{:d}"),
    ("delay_median_ms", "delay p50 ms", "{:.1f}"),
    ("delay_p90_ms", "delay p90 ms", "{:.1f}"),
    ("isolation_onset_pct", "iso first %", "{:.1f}"),
    ("isolation_confirmed_pct", "iso conf %", "{:.1f}"),
    ("force_error_median_pct", "F err p50 %", "{:.1f}"),
    ("force_error_p90_pct", "F err p90 %", "{:.1f}"),
)


def comparison_table(cmp: ResidualComparison) -> str:
    """The comparison as a plain-text table, one line per residual."""
    head = [h for _, h, _ in COLUMNS]
    body = [[fmt.format(row[k]) for k, _, fmt in COLUMNS] for row in cmp.rows]
    widths = [max(len(c) for c in col) for col in zip(head, *body, strict=True)]
    lines = [
        "  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in [head, *body]
    ]
    lines.append(f"({cmp.runs} runs, {cmp.seconds:.0f} s)")
    lines.extend(cmp.notes)
    return "\n".join(lines)


def roc_figure(cmp: ResidualComparison, out: str | os.PathLike) -> Path:
    """Detection rate (within 50 ms of the first contact) against false alarms per hour over
    the threshold scale, one curve per residual; written to `out`/residual_roc.png."""
    fig, axes = figure(1, 1)
    ax = axes[0, 0]
    for name, c in cmp.roc.items():
        ax.plot(c["false_alarms_per_hour"], c["detection_rate"], marker="o", ms=3, label=name)
    ax.set_xscale("symlog", linthresh=10.0)
    ax.set_xlabel("false alarms per hour (threshold scale 0.5–4)")
    ax.set_ylabel("contacts detected within 50 ms")
    ax.legend(fontsize="small")
    return save(fig, out_dir(out), "residual_roc")
