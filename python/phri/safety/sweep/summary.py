"""The report of a sweep database: distributions and rates (plain data, no figures)."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from typing import Any

import numpy as np

from phri import PhriError
from phri.safety.collisions.metrics import DETECTABILITY, DETECTABLE_FACTOR

from .endurance import poisson_upper_bound
from .store import read_rows, stored_spec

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


#: The presses whose estimation errors the "detectable" figures take: at least this force (N)
#: and a true torque above `DETECTABLE_FACTOR` × the threshold.
DETECTABLE_PRESS_N = 5.0
#: The delay (ms) within which a detectable contact counts as detected promptly.
PROMPT_MS = 20.0


def _class_counts(
    c: np.ndarray, det_all: np.ndarray, delay: np.ndarray, from_detectable: np.ndarray | None
) -> dict[str, Any]:
    """Contacts `c` (a mask): detected, missed, detected within `PROMPT_MS` of the first
    contact and the delays; with `from_detectable` (the detectable class) also within
    `PROMPT_MS` of the tick they became detectable and those delays."""
    d = c & det_all
    prompt = int(np.sum(d & (delay <= PROMPT_MS)))
    k = int(c.sum())
    out: dict[str, Any] = {
        "contacts": k,
        "detected": int(d.sum()),
        "missed": int((c & ~det_all).sum()),
        "within_prompt": prompt,
        "within_prompt_rate": prompt / k if k else math.nan,
        "delay_ms": _stats(delay[d]),
    }
    if from_detectable is not None:
        # a detection before the contact became detectable (a negative delay) is prompt
        early = int(np.sum(d & np.isfinite(from_detectable) & (from_detectable <= PROMPT_MS)))
        # NaN: not measured (a database migrated from before the column)
        measured = k > 0 and (not d.any() or bool(np.isfinite(from_detectable[d]).any()))
        out.update(
            within_prompt_of_detectable=early,
            within_prompt_of_detectable_rate=early / k if measured else math.nan,
            delay_from_detectable_ms=_stats(from_detectable[d]),
        )
    return out


def _estimator_law(path: str | os.PathLike) -> str:
    """The adaptive law the sweep's controllers estimated the contact point with: the spec's
    `estimator_law`, or the controller's own default when the spec sets none."""
    import phri

    law = dict(stored_spec(path).controller).get("estimator_law")
    if law is None:
        law = phri.Controller(phri.PlanarArm.default()).settings["estimator_law"]
    return str(law)


def _detectability(a: dict[str, np.ndarray], ok: np.ndarray) -> dict[str, Any]:
    """Per kind (collision, press) and detectability class of the contacts (also per sensor
    preset, ``by_sensors``): contacts, detected, missed, detected within `PROMPT_MS` of the
    first contact and the delay distribution, and the same counted from the tick the contact
    became detectable (``within_prompt_of_detectable``, ``delay_from_detectable_ms``: the row's
    ``detectable_delay_ms``, defined for the detectable class only); the contacts detected
    through noise (below the threshold until detected) and those not classified (a database
    from before the classification, `store.migrate`)."""
    out: dict[str, Any] = {
        "factor": DETECTABLE_FACTOR,
        "prompt_ms": PROMPT_MS,
    }
    det_all = a["detected"].astype(bool)
    delay = a["detection_delay_ms"].astype(float)
    from_detectable = a["detectable_delay_ms"].astype(float)
    for kind in ("collision", "press"):
        sel = ok & (a["kind"] == kind) & a["contact"].astype(bool)
        entry: dict[str, Any] = {}
        for cls in DETECTABILITY:
            c = sel & (a["detectability"] == cls)
            start = from_detectable if cls == "detectable" else None
            entry[cls] = _class_counts(c, det_all, delay, start)
            entry[cls]["by_sensors"] = {
                str(v): _class_counts(c & (a["sensors"] == v), det_all, delay, start)
                for v in sorted(set(a["sensors"][c].tolist()))
            }
        entry["through_noise"] = int(np.sum(sel & a["through_noise"].astype(bool)))
        entry["unclassified"] = int(np.sum(sel & (a["detectability"] == "")))
        out[kind] = entry
    return out


def _confirmed_isolation(a: dict[str, np.ndarray], det: np.ndarray) -> dict[str, Any]:
    """The isolation at the confirmed tick over the detected contacts `det`: how many were
    confirmed (a detection over before the confirmation delay is not), right, the rate over
    every detected contact (an unconfirmed one counts as wrong), per touched link. The rate
    is NaN ("not measured") when no row has a confirmed link (a database migrated from
    before the column)."""
    conf = a["isolated_link_confirmed"].astype(int)
    right = a["isolation_confirmed_correct"].astype(bool)
    k = int(det.sum())
    measured = bool(np.any(conf[det] >= 0))
    per_link = {}
    for link in sorted(set(a["true_link"][det].astype(int).tolist())):
        sel = det & (a["true_link"].astype(int) == link)
        n_sel, n_ok = int(sel.sum()), int(np.sum(right[sel]))
        per_link[str(link)] = {
            "detected": n_sel,
            "correct": n_ok,
            "rate": n_ok / n_sel if measured else math.nan,
        }
    return {
        "detected": k,
        "confirmed": int(np.sum(det & (conf >= 0))),
        "correct": int(np.sum(right[det])),
        "rate": int(np.sum(right[det])) / k if k and measured else math.nan,
        "per_link": per_link,
    }


def _false_alarms_by_setting(a: dict[str, np.ndarray], ok: np.ndarray) -> dict[str, Any]:
    """Per "sensors/friction": false alarms, hours of free motion, the rate and its exact
    95 % Poisson upper bound, and the largest free-motion residual over its threshold."""
    out: dict[str, Any] = {}
    keys = np.char.add(np.char.add(a["sensors"].astype(str), "/"), a["friction"].astype(str))
    for key in sorted(set(keys[ok].tolist())):
        sel = ok & (keys == key)
        count = int(a["false_alarms"][sel].astype(int).sum())
        hours = float(np.nansum(a["free_time_s"][sel].astype(float)) / 3600.0)
        ratio = a["peak_ratio_free"][sel].astype(float)
        ratio = ratio[np.isfinite(ratio)]
        out[key] = {
            "runs": int(sel.sum()),
            "count": count,
            "free_hours": hours,
            "per_hour": count / hours if hours > 0 else math.nan,
            "upper_95_per_hour": poisson_upper_bound(count, hours),
            "peak_ratio_free": _stats(ratio),
        }
    return out


def summarize(path: str | os.PathLike, *, roc_scales: Iterable[float] | None = None) -> dict:
    """The report of a sweep database (JSON-ready dict):

    - ``runs``: rows per kind and status;
    - ``detection_delay_ms``: distribution (n, mean, p50, p90, p99, max) for collisions and
      presses, with the number of contacts never detected and a histogram;
    - ``false_alarms``: count, hours of free motion (free runs plus the time before contact
      of the others), per hour, its exact 95 % Poisson upper bound
      (`endurance.poisson_upper_bound`), and the same per "sensors/friction" setting
      (``by_setting``, with the largest residual over threshold of the free parts);
    - ``isolation_accuracy``: detected contacts whose isolated link (at the detection tick)
      is the touched one, overall and per touched link; ``confirmed``: the same for the link
      the controller confirmed after the confirmation delay (`_confirmed_isolation`);
    - ``detectability``: per kind and class of the true contact torque against the
      thresholds (detectable: above 2× on some joint, marginal: above 1×, below), contacts,
      misses, detections within 20 ms and the delays, counted from the first contact and
      from the tick the contact became detectable, also per sensor preset; the contacts
      detected through noise and those not classified;
    - ``force_error_pct``, ``point_error_cm``: estimation errors of the presses, leaving out
      those detected through noise (also per sensor preset: the momentum residual's noise
      grows with the velocity noise, docs/residuals.md; ``detectable``: the presses of
      at least 5 N whose true torque is detectable, with their errors per friction model,
      ``by_friction``, and per sensor preset, ``by_sensors``; ``through_noise``: the ones left out;
      ``point_error_cm["estimator_law"]``: the adaptive law of the point estimates);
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
        "friction",
        "onsets",
        "detectability",
        "through_noise",
        "press_force_n",
        "detectable_delay_ms",
        "isolated_link_confirmed",
        "isolation_confirmed_correct",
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
        "upper_95_per_hour": poisson_upper_bound(fa, hours),
        "by_setting": _false_alarms_by_setting(a, ok),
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
        "confirmed": _confirmed_isolation(a, det),
    }
    out["detectability"] = _detectability(a, ok)
    noise = a["through_noise"].astype(bool)
    press_all = ok & (a["kind"] == "press")
    press = press_all & ~noise  # a press detected through noise measures no estimator
    strong = (
        press
        & (a["detectability"] == "detectable")
        & (a["press_force_n"].astype(float) >= DETECTABLE_PRESS_N)
    )
    for key in ("force_error_pct", "point_error_cm"):
        st = _stats(a[key][press].astype(float))
        st["by_sensors"] = {
            str(v): _stats(a[key][press & (a["sensors"] == v)].astype(float))
            for v in sorted(set(a["sensors"][press].tolist()))
        }
        detectable: dict[str, Any] = dict(_stats(a[key][strong].astype(float)))
        # joint friction the residual cannot see (a sticking joint) dominates these errors
        detectable["by_friction"] = {
            str(v): _stats(a[key][strong & (a["friction"] == v)].astype(float))
            for v in sorted(set(a["friction"][strong].tolist()))
        }
        # the acceptance figures are per sensor preset (paper-like sensors)
        detectable["by_sensors"] = {
            str(v): _stats(a[key][strong & (a["sensors"] == v)].astype(float))
            for v in sorted(set(a["sensors"][strong].tolist()))
        }
        st["detectable"] = detectable
        st["through_noise"] = _stats(a[key][press_all & noise].astype(float))
        out[key] = st
    out["point_error_cm"]["estimator_law"] = _estimator_law(path)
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
