"""The report of a sweep database: distributions and rates (plain data, no figures)."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from typing import Any

import numpy as np

from phri import PhriError

from .store import read_rows

__all__ = ["summarize"]


def _stats(x: np.ndarray) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0}
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "p50": float(np.percentile(x, 50)),
        "p90": float(np.percentile(x, 90)),
        "p99": float(np.percentile(x, 99)),
        "max": float(x.max()),
    }


def summarize(path: str | os.PathLike, *, roc_scales: Iterable[float] | None = None) -> dict:
    """The report of a sweep database (JSON-ready dict):

    - ``runs``: rows per kind and status;
    - ``detection_delay_ms``: distribution (n, mean, p50, p90, p99, max) for collisions and
      presses, with the number of contacts never detected and a histogram;
    - ``false_alarms``: count, hours of free motion (free runs plus the time before contact
      of the others), per hour;
    - ``isolation_accuracy``: detected contacts whose isolated link (at the detection tick)
      is the touched one, overall and per touched link;
    - ``force_error_pct``, ``point_error_cm``: estimation errors of the presses (also per
      sensor preset: the momentum residual's noise grows with the velocity noise,
      docs/residuals.md);
    - ``onsets_per_contact``: per kind (collision, press), the distribution of detections that
      started during one contact (1: one detection per press), over detected contacts;
    - ``iso_pass_rate``: per reaction, over collisions with contact (and free/clamped);
    - ``roc``: threshold scale s (× the calibrated thresholds), detection rate within 50 ms of
      contact and false-alarm rate (runs whose free part would alarm), per s.
    """
    keys = (
        "kind",
        "status",
        "reaction",
        "clamped",
        "contact",
        "detected",
        "detection_delay_ms",
        "isolation_correct",
        "true_link",
        "false_alarms",
        "free_time_s",
        "force_error_pct",
        "point_error_cm",
        "iso_passed",
        "peak_ratio_free",
        "peak_ratio_contact",
        "peak_force_n",
        "sensors",
        "onsets",
    )
    cols: dict[str, list] = {k: [] for k in keys}
    for row in read_rows(path):
        for k in keys:
            cols[k].append(row[k])
    a = {k: np.asarray(v) for k, v in cols.items()}
    n = a["kind"].size
    if n == 0:
        raise PhriError(f"{path}: no rows to summarize")
    ok = a["status"] == "ok"
    kinds = {str(k): int(np.sum(a["kind"] == k)) for k in ("collision", "press", "free")}
    out: dict[str, Any] = {
        "path": str(path),
        "runs": {"total": int(n), "errors": int(np.sum(~ok)), **kinds},
    }
    delays: dict[str, Any] = {}
    for kind in ("collision", "press"):
        sel = ok & (a["kind"] == kind) & a["contact"].astype(bool)
        det = sel & a["detected"].astype(bool)
        d = a["detection_delay_ms"][det].astype(float)
        st = _stats(d)
        st["by_sensors"] = {
            str(v): _stats(a["detection_delay_ms"][det & (a["sensors"] == v)].astype(float))
            for v in sorted(set(a["sensors"][det].tolist()))
        }
        st["contacts"] = int(sel.sum())
        st["missed"] = int((sel & ~a["detected"].astype(bool)).sum())
        if d.size:
            edges = np.array([0, 1, 2, 3, 5, 10, 20, 50, 100, 200, 500, 1000, 5000], float)
            hist, _ = np.histogram(np.clip(d, 0, edges[-1]), bins=edges)
            st["histogram"] = {"edges_ms": edges.tolist(), "counts": hist.tolist()}
        delays[kind] = st
    out["detection_delay_ms"] = delays
    out["onsets_per_contact"] = {
        kind: _stats(
            a["onsets"][
                ok & (a["kind"] == kind) & a["contact"].astype(bool) & a["detected"].astype(bool)
            ].astype(float)
        )
        for kind in ("collision", "press")
    }
    fa = int(a["false_alarms"][ok].astype(int).sum())
    hours = float(np.nansum(a["free_time_s"][ok].astype(float)) / 3600.0)
    out["false_alarms"] = {
        "count": fa,
        "free_hours": hours,
        "per_hour": fa / hours if hours > 0 else math.nan,
        "runs_with_false_alarm": int(np.sum(a["false_alarms"][ok].astype(int) > 0)),
    }
    det = ok & a["contact"].astype(bool) & a["detected"].astype(bool)
    correct = int(np.sum(a["isolation_correct"][det].astype(bool)))
    per_link = {}
    for link in sorted(set(a["true_link"][det].astype(int).tolist())):
        sel = det & (a["true_link"].astype(int) == link)
        k = int(np.sum(a["isolation_correct"][sel].astype(bool)))
        per_link[str(link)] = {"detected": int(sel.sum()), "correct": k, "rate": k / int(sel.sum())}
    out["isolation_accuracy"] = {
        "detected": int(det.sum()),
        "correct": correct,
        "rate": correct / int(det.sum()) if det.any() else math.nan,
        "per_link": per_link,
    }
    press = ok & (a["kind"] == "press")
    for key in ("force_error_pct", "point_error_cm"):
        st = _stats(a[key][press].astype(float))
        st["by_sensors"] = {
            str(v): _stats(a[key][press & (a["sensors"] == v)].astype(float))
            for v in sorted(set(a["sensors"][press].tolist()))
        }
        out[key] = st
    iso: dict[str, Any] = {}
    coll = ok & (a["kind"] == "collision") & a["contact"].astype(bool)
    for r in sorted(set(a["reaction"][coll].tolist())):
        entry = {}
        for label, sel in (
            ("all", coll & (a["reaction"] == r)),
            ("free", coll & (a["reaction"] == r) & ~a["clamped"].astype(bool)),
            ("clamped", coll & (a["reaction"] == r) & a["clamped"].astype(bool)),
        ):
            k = int(sel.sum())
            passed = int(np.sum(a["iso_passed"][sel].astype(bool)))
            entry[label] = {"runs": k, "passed": passed, "rate": passed / k if k else math.nan}
        entry["peak_force_n"] = _stats(a["peak_force_n"][coll & (a["reaction"] == r)].astype(float))
        iso[r] = entry
    out["iso_pass_rate"] = iso
    scales = np.asarray(
        list(roc_scales) if roc_scales is not None else np.geomspace(0.1, 10.0, 41), float
    )
    rc = a["peak_ratio_contact"][ok & a["contact"].astype(bool)].astype(float)
    rc = rc[np.isfinite(rc)]
    rf = a["peak_ratio_free"][ok].astype(float)
    rf = rf[np.isfinite(rf)]
    out["roc"] = {
        "scale": scales.tolist(),
        "detection_rate": [float(np.mean(rc > s)) if rc.size else math.nan for s in scales],
        "false_alarm_rate": [float(np.mean(rf > s)) if rf.size else math.nan for s in scales],
        "contacts": int(rc.size),
        "free_parts": int(rf.size),
    }
    return out
