"""Figures a reader can read at 100 %: the robustness figure is one panel per measure with one
legend (cases along one axis, residuals as series, never-detected runs marked), the analysis
figures keep their legend off the data and say in words when nothing was detected."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")

from matplotlib.image import imread  # noqa: E402
from phri.report import analysis as analysis_report  # noqa: E402
from phri.report import robustness_figure as rf  # noqa: E402


def _rows(delay_missing: bool) -> list[dict]:
    rows = []
    for family, values in (("mismatch", (-0.1, 0.0, 0.1)), ("hand friction", (0.0, 0.5))):
        for v in values:
            for k, residual in enumerate(("error", "momentum200")):
                missing = delay_missing and family == "mismatch" and v == 0.1 and k == 1
                rows.append(
                    {
                        "family": family,
                        "value": v,
                        "residual": residual,
                        "detection_delay_ms": None if missing else 10.0 + 100 * k,
                        "false_alarms_per_hour": 0.0 if v == 0.0 else 3000.0 * (k + 1),
                        "force_error_pct": None if missing else 5.0 + k,
                        "point_max_cm": None if missing else 1.0 + v,
                    }
                )
    return rows


def _capture(monkeypatch, module) -> list:
    """Figures passed to `module.save`, still written (the real save is called)."""
    seen = []
    real = module.save

    def save(fig, out, name):
        seen.append((name, fig))
        return real(fig, out, name)

    monkeypatch.setattr(module, "save", save)
    return seen


def test_robustness_figure_one_panel_per_measure_one_legend(tmp_path, monkeypatch):
    seen = _capture(monkeypatch, rf)
    results = {
        "clean": SimpleNamespace(rows=_rows(delay_missing=True)),
        "paper": SimpleNamespace(rows=_rows(delay_missing=False)),
    }
    path = rf.robustness_figure(results, tmp_path)
    ((name, fig),) = seen
    assert name == "fig_robustness"
    axes = fig.get_axes()
    assert len(axes) == len(rf.METRICS) == 4
    assert all(ax.get_legend() is None for ax in axes)
    assert len(fig.legends) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["error-based (K_P)", "momentum K_I=200", "not detected"]
    # Every case on one axis: 2 setups × (3 + 2) cases, labelled on the bottom panel.
    ticks = [t.get_text() for t in axes[-1].get_xticklabels()]
    assert ticks == ["-10 %", "0 %", "+10 %", "μ 0", "μ 0.5"] * 2
    # The false alarms keep their zeros (symlog, linear near 0), not a broken log line.
    assert axes[1].get_yscale() == "symlog"
    series = [line for line in axes[1].get_lines() if line.get_marker() == "o"]
    assert len(series) == 2
    alarms = np.concatenate([line.get_ydata() for line in series])
    assert np.count_nonzero(alarms == 0.0) == 2 * 2 * 2  # the μ 0 / 0 % cases, 2 residuals
    height, width = imread(path).shape[:2]
    assert width <= 1600 and height <= 1100, (width, height)


def test_contact_figure_says_no_detection_in_words(tmp_path, monkeypatch):
    from phri import PlanarArm, analysis, io, sim

    seen = _capture(monkeypatch, analysis_report)
    log = io.RobotLog.from_sim(sim.run(sim.free_motion()), source="free")
    # Calibrated on the whole contact-free run, the thresholds cover it: nothing is detected.
    res = analysis.analyze(log, PlanarArm.default(), window=(0.0, float(log.t[-1]) - 0.01))
    assert not res.run.replay["active"].any()
    analysis_report.analysis_figures(res, tmp_path)
    figures = dict(seen)
    texts = [t.get_text() for ax in figures["contact"].get_axes() for t in ax.texts]
    assert texts == ["no collision detected:\nno contact estimate"] * 2
    residuals = figures["residuals"]
    assert all(ax.get_legend() is None for ax in residuals.get_axes())
    assert len(residuals.legends) == 1
