"""Plain-text renderings of results for people: numbers (`fmt`), the collision comparison
table, the sweep summary and the sensor-quality table. Nothing is computed here."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from phri.experiments import Experiment1Result, Experiment2Result
    from phri.safety.collisions import CaseResult

__all__ = [
    "experiment_summary",
    "fmt",
    "format_comparison",
    "format_quality_table",
    "format_summary",
]


def fmt(v: Any, digits: int = 3) -> str:
    """A number for people: `digits` significant digits, "—" for None, "∞" for inf."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return " / ".join(fmt(x, digits) for x in v)
    if isinstance(v, (int, float)):
        x = float(v)
        if math.isnan(x):
            return "n/a"
        if math.isinf(x):
            return "∞" if x > 0 else "−∞"
        if x == 0.0:
            return "0"
        if abs(x) >= 10**digits or abs(x) < 1e-3:
            return f"{x:.{digits - 1}e}"
        return f"{x:.{digits}g}"
    return str(v)


_COLUMNS = (
    ("reaction", "reaction", "{}"),
    ("detection_delay_ms", "delay ms", "{:.0f}"),
    ("isolation_correct", "iso link", "{}"),
    ("peak_force_n", "peak N", "{:.1f}"),
    ("peak_force_after_n", "peak>20ms N", "{:.1f}"),
    ("mean_force_n", "mean N", "{:.1f}"),
    ("hold_force_n", "hold N", "{:.1f}"),
    ("final_force_n", "final N", "{:.1f}"),
    ("impulse_ns", "impulse N·s", "{:.3f}"),
    ("contact_duration_s", "contact s", "{:.3f}"),
    ("max_penetration_m", "pen. mm", "{:.1f}"),
    ("time_to_separation_s", "separ. s", "{:.3f}"),
    ("iso_passed", "ISO", "{}"),
)


def format_comparison(results: Sequence[CaseResult]) -> str:
    """A plain-text table of `compare_reactions` results (one row per reaction)."""
    head = [title for _, title, _ in _COLUMNS]
    rows = []
    for res in results:
        m = dict(res.metrics, reaction=res.case.reaction)
        row = []
        for key, _, fmt in _COLUMNS:
            v = m.get(key)
            if key == "max_penetration_m" and isinstance(v, float):
                v = v * 1e3
            if key == "isolation_correct":
                v = "yes" if v else ("-" if not m.get("detected") else "no")
            elif key == "iso_passed":
                v = "pass" if v else "FAIL"
            elif isinstance(v, float) and math.isnan(v):
                v = "-"
            else:
                v = fmt.format(v)
            row.append(str(v))
        rows.append(row)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    if results:
        m0 = results[0].metrics
        lim = f"{m0['iso_quasi_static_limit_n']:.0f} N quasi-static"
        if m0["iso_transient_limit_n"] != m0["iso_quasi_static_limit_n"]:
            lim += f", {m0['iso_transient_limit_n']:.0f} N transient"
        lines.append(f"ISO/TS 15066 limits for {m0['iso_region']}: {lim}")
    return "\n".join(lines)


def format_summary(summary: dict) -> str:
    """The summary as plain text."""
    s = summary
    lines = [f"phri sweep summary: {s['path']}"]
    r = s["runs"]
    lines.append(
        f"runs: {r['total']} ({r['collision']} collisions, {r['press']} presses, "
        f"{r['free']} free motion; {r['errors']} failed)"
    )
    for kind, st in s["detection_delay_ms"].items():
        if st.get("n", 0):
            lines.append(
                f"detection delay, {kind} (ms): median {st['p50']:.1f}, p90 {st['p90']:.1f}, "
                f"p99 {st['p99']:.1f}, max {st['max']:.1f}  ({st['n']} of {st['contacts']} "
                f"contacts detected, {st['missed']} missed)"
            )
            lines.append(
                "    by sensors: "
                + ", ".join(
                    f"{k} median {v['p50']:.1f} / p90 {v['p90']:.1f}"
                    for k, v in st["by_sensors"].items()
                    if v.get("n", 0)
                )
            )
        else:
            lines.append(f"detection delay, {kind}: no detected contacts")
    dc = s.get("detectability")
    if dc:
        for kind in ("collision", "press"):
            e = dc[kind]
            parts = [
                f"{cls} {v['contacts']} ({v['missed']} missed, "
                + (
                    f"{100 * v['within_prompt_rate']:.1f} % within {dc['prompt_ms']:g} ms"
                    if v["contacts"]
                    else "-"
                )
                + (f", median {v['delay_ms']['p50']:.1f} ms" if v["delay_ms"].get("n") else "")
                + ")"
                for cls, v in e.items()
                if isinstance(v, dict)
            ]
            extra = f"; {e['through_noise']} detected through noise"
            if e["unclassified"]:
                extra += f", {e['unclassified']} not classified"
            lines.append(
                f"{kind} contacts by true torque (detectable > {dc['factor']:g}× threshold, "
                f"marginal > 1×): " + ", ".join(parts) + extra
            )
            strong = e["detectable"]
            if strong["contacts"] and "by_sensors" in strong:
                lines.append(
                    f"    detectable, within {dc['prompt_ms']:g} ms of the first contact / of "
                    "the tick it became detectable: "
                    + ", ".join(
                        f"{k} {100 * v['within_prompt_rate']:.1f} / "
                        + (
                            f"{100 * v['within_prompt_of_detectable_rate']:.1f}"
                            if math.isfinite(v["within_prompt_of_detectable_rate"])
                            else "-"
                        )
                        + f" % of {v['contacts']}"
                        for k, v in strong["by_sensors"].items()
                    )
                )
    for kind, st in s.get("onsets_per_contact", {}).items():
        if st.get("n", 0):
            lines.append(
                f"detections per {kind}: median {st['p50']:.0f}, p90 {st['p90']:.0f}, "
                f"max {st['max']:.0f} ({st['n']} detected contacts; 1 = no toggling)"
            )
    fa = s["false_alarms"]
    lines.append(
        f"false alarms in free motion: {fa['count']} in {fa['free_hours'] * 60:.1f} min "
        f"({fa['per_hour']:.2f} per hour, 95 % upper bound {fa['upper_95_per_hour']:.3g} "
        f"per hour; {fa['runs_with_false_alarm']} runs)"
    )
    for key, v in fa.get("by_setting", {}).items():
        peak = v["peak_ratio_free"]
        lines.append(
            f"    {key}: {v['count']} in {v['free_hours']:.2f} h ({v['per_hour']:.3g} per hour, "
            f"95 % upper bound {v['upper_95_per_hour']:.3g}); largest |r|/threshold "
            + (f"{peak['max']:.2f}" if peak.get("n", 0) else "-")
        )
    ia = s["isolation_accuracy"]
    if ia["detected"]:
        links = ", ".join(
            f"link {k}: {100 * v['rate']:.1f} % of {v['detected']}"
            for k, v in ia["per_link"].items()
        )
        lines.append(
            f"isolation accuracy at the detection tick: {100 * ia['rate']:.2f} % "
            f"({ia['correct']} of {ia['detected']}; {links})"
        )
        conf = ia.get("confirmed")
        if conf is not None:
            lines.append(
                "isolation accuracy at the confirmed tick: "
                + (
                    f"{100 * conf['rate']:.2f} % ({conf['correct']} of {conf['detected']}; "
                    f"{conf['detected'] - conf['confirmed']} ended before the confirmation)"
                    if math.isfinite(conf["rate"])
                    else "not measured (a database from before the confirmed link)"
                )
            )
    else:
        lines.append("isolation accuracy: no detected contacts")
    for key, unit in (("force_error_pct", "%"), ("point_error_cm", "cm")):
        st = s[key]
        name = key.split("_error")[0]
        law = st.get("estimator_law")
        if st.get("n", 0):
            lines.append(
                f"{name} estimation error (presses"
                + (f", {law} law" if law else "")
                + f"): median {st['p50']:.2f} {unit}, "
                f"p90 {st['p90']:.2f} {unit}, max {st['max']:.2f} {unit} ({st['n']} runs)"
            )
            lines.append(
                "    by sensors: "
                + ", ".join(
                    f"{k} median {v['p50']:.2f} / p90 {v['p90']:.2f}"
                    for k, v in st.get("by_sensors", {}).items()
                    if v.get("n", 0)
                )
            )
            for label, sub in (
                ("detectable presses of ≥ 5 N", st.get("detectable", {})),
                ("left out (detected through noise)", st.get("through_noise", {})),
            ):
                if sub.get("n", 0):
                    lines.append(
                        f"    {label}: median {sub['p50']:.2f} {unit}, p90 {sub['p90']:.2f} "
                        f"{unit}, max {sub['max']:.2f} {unit} ({sub['n']} runs)"
                    )
                for what, field in (("joint friction", "by_friction"), ("sensors", "by_sensors")):
                    groups = sub.get(field, {})
                    if groups:
                        lines.append(
                            f"        by {what}: "
                            + ", ".join(
                                f"{k} median {v['p50']:.2f} / p90 {v['p90']:.2f} ({v['n']})"
                                for k, v in groups.items()
                                if v.get("n", 0)
                            )
                        )
    lines.append("ISO/TS 15066 pass rate per reaction (collisions with contact):")
    for reaction, e in s["iso_pass_rate"].items():
        parts = []
        for label in ("all", "free", "clamped"):
            x = e[label]
            parts.append(
                f"{label} {100 * x['rate']:.0f} % of {x['runs']}" if x["runs"] else f"{label} -"
            )
        lines.append(f"  {reaction:>9}: " + ", ".join(parts))
    roc = s["roc"]
    i1 = int(np.argmin(np.abs(np.log(np.asarray(roc["scale"])))))
    lines.append(
        f"ROC at the calibrated thresholds (scale {roc['scale'][i1]:.2f}): detection within "
        f"50 ms {100 * roc['detection_rate'][i1]:.1f} %, runs with a false alarm "
        f"{100 * roc['false_alarm_rate'][i1]:.2f} %"
    )
    return "\n".join(lines)


def format_quality_table(rows: Sequence[dict], *, digits: int = 3) -> str:
    """The rows of `sensor_quality_table` as a Markdown table (N·m, `digits` significant)."""

    def cell(v: Sequence[float]) -> str:
        return " / ".join(f"{x:.{digits}g}" for x in v)

    n = len(rows[0]["momentum_std_nm"]) if rows else 0
    joints = " / ".join(f"j{j}" for j in range(n))
    lines = [
        f"| sensors | K_I (1/s) | r_momentum std ({joints}) | r_momentum peak | "
        f"r_error std ({joints}) | r_error peak |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['sensors']} | {r['observer_gain']:g} | {cell(r['momentum_std_nm'])} | "
            f"{cell(r['momentum_peak_nm'])} | {cell(r['error_std_nm'])} | "
            f"{cell(r['error_peak_nm'])} |"
        )
    return "\n".join(lines)


def experiment_summary(result: Experiment1Result | Experiment2Result) -> str:
    """A few lines on one experiment's result: per residual the hold noise, the force and point
    errors, the moment and the detection delay (Experiment 1), or the compliance, yield,
    return and detections of the reaction (Experiment 2)."""
    from phri.experiments import Experiment1Result

    m = result.metrics
    if not isinstance(result, Experiment1Result):
        return (
            f"  {m['label']}: deflection / assigned compliance {fmt(m['ratio_pct'])} %, yield cos "
            f"{fmt(m['yield_cos'], 4)}, back within 1 mrad {fmt(m['return_time_s'])} s after the "
            f"contact, final offset {fmt(m['final_offset_mrad'])} mrad, "
            f"{m['detections']} detection(s)"
        )
    lines = [
        f"  measured |F| in the hold {fmt(m['hold_force_n'])} N at "
        f"{fmt(m['true_distance_m'])} m on link 2"
    ]
    for r in m["residuals"].values():
        lines.append(
            f"  {r['label']:<22} hold std {fmt(r['hold_std_nm'])} N·m, force RMSE "
            f"{fmt(r['force_rmse_pct'])} %, point at end "
            f"{fmt(r['point_adaptive_end_offset_cm'])} cm off, moment "
            f"{fmt(r['moment_adaptive_end_pct'])} % of |F|·l, detected after "
            f"{fmt(r['detection_delay_ms'])} ms"
        )
    return "\n".join(lines)
