"""The report layer: figures, texts and report files drawn from the results of
`phri.experiments`, `phri.safety` and saved `phri.sim` logs. Nothing here simulates or
re-analyses: a result carries everything its figures need.

Modules: `style` (what every figure shares), `experiment_figures` (paper Figs. 5–15, the
sensitivity and detection figures), `animation` (Experiment 1 as a GIF), `log_figures` (any
saved run), `analysis` (the report of `phri analyze`), `safety` (collision forces, the sweep
report), `text` (tables and numbers as text), `document` (Markdown and HTML from one list of
blocks) and `reproduction` (the main job's report.md, report.html and metrics.json).

The names below are loaded on first use, so that importing the package imports no figure
module: the text helpers (`format_summary`, `fmt`, …) need no matplotlib; the figures import
matplotlib (the Agg canvas, never pyplot) when first used.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .analysis import analysis_figures, write_analysis_report
    from .animation import animate_experiment_1
    from .experiment_figures import (
        detection_figure,
        experiment1_figures,
        experiment2_figures,
        reproduction_figures,
        result_figures,
        sensitivity_figure,
    )
    from .log_figures import log_figures, validation_figures
    from .reproduction import ensure_writable, report_blocks, write_experiment, write_report
    from .safety import (
        benchmark_figure,
        collision_force_figure,
        format_benchmark,
        format_first_impacts,
        stable_gain_figure,
        sweep_figures,
        write_sweep_report,
    )
    from .text import (
        experiment_summary,
        fmt,
        format_comparison,
        format_quality_table,
        format_summary,
    )

#: The module of each public name.
_MODULES = {
    "analysis_figures": "analysis",
    "write_analysis_report": "analysis",
    "animate_experiment_1": "animation",
    "detection_figure": "experiment_figures",
    "experiment1_figures": "experiment_figures",
    "experiment2_figures": "experiment_figures",
    "reproduction_figures": "experiment_figures",
    "result_figures": "experiment_figures",
    "sensitivity_figure": "experiment_figures",
    "log_figures": "log_figures",
    "validation_figures": "log_figures",
    "ensure_writable": "reproduction",
    "report_blocks": "reproduction",
    "write_experiment": "reproduction",
    "write_report": "reproduction",
    "benchmark_figure": "safety",
    "collision_force_figure": "safety",
    "format_benchmark": "safety",
    "format_first_impacts": "safety",
    "stable_gain_figure": "safety",
    "sweep_figures": "safety",
    "write_sweep_report": "safety",
    "experiment_summary": "text",
    "fmt": "text",
    "format_comparison": "text",
    "format_quality_table": "text",
    "format_summary": "text",
}


def __getattr__(name: str) -> Any:
    module = _MODULES.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value  # the next access is a plain attribute (and wins over a submodule)
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "analysis_figures",
    "animate_experiment_1",
    "benchmark_figure",
    "collision_force_figure",
    "detection_figure",
    "ensure_writable",
    "experiment1_figures",
    "experiment2_figures",
    "experiment_summary",
    "fmt",
    "format_benchmark",
    "format_comparison",
    "format_first_impacts",
    "format_quality_table",
    "format_summary",
    "log_figures",
    "report_blocks",
    "reproduction_figures",
    "result_figures",
    "sensitivity_figure",
    "stable_gain_figure",
    "sweep_figures",
    "validation_figures",
    "write_analysis_report",
    "write_experiment",
    "write_report",
    "write_sweep_report",
]
