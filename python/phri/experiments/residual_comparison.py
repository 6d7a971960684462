"""Every residual generator replayed on the same recorded runs, at thresholds calibrated the
same way for each (docs/residuals.md, "Comparison").

The runs are a sweep's (`phri sweep --keep-logs DIR`): its free-motion runs and the free part of its
contact runs for false alarms, its collisions and presses for misses, delays, isolation and force
error. Each residual is replayed over every logged run from the measured q, q̇ and the applied
torque (`phri.replay_observer`, `phri.replay_residual`; the error residual is the controller's own,
as logged; `phri.replay.replay_residuals`). Its thresholds, per sensor/friction setting, are
`phri.calibration.THRESHOLD_FACTOR` × its largest |r_i| over the contact-free part of the runs of
even index (the calibration half: free-motion runs, and every contact run up to 5 ms before its
first contact); false alarms are counted over the contact-free part of the runs of odd index (a
threshold is never tested on the run it was calibrated on). The detector and the contact estimate
are replayed at those thresholds (`phri.replay_contact`), so that every residual sees the same
isolation rule and estimator. The runs' reaction acted on the controller's own residual: what
follows its detection is the same for every residual replayed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import phri
from phri import PhriError

__all__ = [
    "DEFAULT_SCALES",
    "RESIDUALS",
    "ResidualComparison",
    "compare_residuals",
]

#: The residuals compared, by name: the error residual, the momentum observer at the
#: controller's gain, the disturbance observer, the super-twisting observer.
RESIDUALS = phri.RESIDUALS

#: The threshold scales of the ROC (× the calibrated thresholds).
DEFAULT_SCALES = tuple(float(s) for s in np.round(np.geomspace(0.5, 4.0, 13), 3))

#: The free part of a contact run ends this long (s) before its first contact; the first
#: `_SKIP_S` of every run are left out (the velocity estimate settles).
_GUARD_S = 0.005
_SKIP_S = 0.05
#: A contact is detected if its residual crosses within this long (s) of the first contact.
_DETECT_WINDOW_S = 0.2
#: The ROC's detection window (s), as the sweep's.
_ROC_WINDOW_S = 0.05


@dataclass
class ResidualComparison:
    """The result of `compare_residuals`.

    Attributes:
        rows: one dict per residual: residual, free_hours, false_alarms, false_alarms_per_hour,
            false_alarms_95 (the one-sided 95 % upper bound, /h), contacts, missed,
            delay_median_ms, delay_p90_ms, isolation_onset_pct, isolation_confirmed_pct,
            presses, force_error_median_pct, force_error_p90_pct.
        thresholds: per residual, per sensor/friction setting, the thresholds (N·m).
        roc: per residual: scales, detection_rate (within 50 ms), false_alarms_per_hour.
        runs: the number of runs read; seconds: the wall time.
    """

    rows: list[dict[str, Any]]
    thresholds: dict[str, dict[str, list[float]]]
    roc: dict[str, dict[str, list[float]]]
    runs: int
    seconds: float
    notes: list[str] = field(default_factory=list)


def _free_part(x: np.ndarray, dt: float, k0: int) -> np.ndarray:
    """The contact-free ticks of a run: from `_SKIP_S` to `_GUARD_S` before its first contact
    `k0` (the whole run when it has none, k0 < 0)."""
    start = round(_SKIP_S / dt)
    end = max(k0 - round(_GUARD_S / dt), start) if k0 >= 0 else len(x)
    return x[start:end]


def _onsets(flags: np.ndarray) -> int:
    if flags.size == 0:
        return 0
    return int(flags[0]) + int(np.count_nonzero(flags[1:] & ~flags[:-1]))


def _poisson_upper_95(k: int) -> float:
    """One-sided 95 % upper bound on a Poisson mean with k events (chi-square by bisection on
    the Poisson tail: P(X ≤ k; μ) = 0.05)."""
    lo, hi = 0.0, 10.0 + 10.0 * k
    for _ in range(100):
        mu = 0.5 * (lo + hi)
        term, tail = math.exp(-mu), math.exp(-mu)
        for j in range(1, k + 1):
            term *= mu / j
            tail += term
        lo, hi = (mu, hi) if tail > 0.05 else (lo, mu)
    return 0.5 * (lo + hi)


def _pct(x: list[float], q: float) -> float:
    return float(np.percentile(x, q)) if x else math.nan


def compare_residuals(
    db: str | os.PathLike,
    log_dir: str | os.PathLike,
    *,
    residuals: Sequence[str] = RESIDUALS,
    scales: Sequence[float] = DEFAULT_SCALES,
) -> ResidualComparison:
    """Replays every residual of `residuals` on the runs of the sweep database `db` whose logs
    are in `log_dir` (module docs) and returns the comparison."""
    import time

    from phri.calibration import peak_thresholds
    from phri.io import Log
    from phri.replay import ResidualSpec, replay_residuals
    from phri.safety.collisions import CONTACT_FORCE_N
    from phri.safety.sweep import read_rows
    from phri.sim import Scenario

    t_start = time.perf_counter()
    for name in residuals:
        if name not in RESIDUALS:
            raise PhriError(
                f"residuals: unknown residual {name!r}; expected one of {list(RESIDUALS)}"
            )
    log_dir = Path(log_dir)
    if not log_dir.is_dir():
        raise PhriError(f"log_dir: {log_dir} is not a directory")
    rows = [r for r in read_rows(db) if r["status"] == "ok"]
    runs = []
    for r in rows:
        path = log_dir / f"run{int(r['index']):06d}.npz"
        if path.exists():
            runs.append((r, path))
    if not runs:
        raise PhriError(
            f"log_dir: no run log of {db} in {log_dir} (run the sweep with --keep-logs)"
        )
    specs = [ResidualSpec(name, name) for name in residuals]
    arm = None
    # Per run: the setting, the kind, the residuals and what the evaluation needs.
    data = []
    for r, path in runs:
        log = Log.load(path)
        if arm is None:
            # The controller's model (the scenario's robot, without the simulated mismatch).
            arm = Scenario.from_dict(log.meta["scenario"]).robot.build()
        dt = float(log.meta["dt"])
        contact = (np.asarray(log.contact_link) >= 0) & (
            np.asarray(log.contact_normal_force) > CONTACT_FORCE_N
        )
        k0 = int(np.argmax(contact)) if contact.any() else -1
        # The controller's own residuals as logged; the others replayed without friction.
        res = replay_residuals(arm, log, specs, friction=None)
        data.append((r, log, dt, k0, res))
    setting = lambda r: f"{r['sensors']}/{r['friction']}"  # noqa: E731
    thresholds: dict[str, dict[str, list[float]]] = {}
    for name in residuals:
        peaks: dict[str, np.ndarray] = {}
        for r, _, dt, k0, res in data:
            if int(r["index"]) % 2:
                continue
            part = _free_part(res[name], dt, k0)
            if part.shape[0] == 0:
                continue
            p = np.max(np.abs(part), axis=0)
            key = setting(r)
            peaks[key] = p if key not in peaks else np.maximum(peaks[key], p)
        # A setting whose calibration half shows no contact-free residual (or only zeros)
        # has no threshold: its runs are left out of the comparison, and a note says so.
        thresholds[name] = {
            k: peak_thresholds([v]).tolist() for k, v in peaks.items() if np.all(v > 0)
        }
    out_rows = []
    roc: dict[str, dict[str, list[float]]] = {}
    notes: list[str] = []
    uncalibrated = sorted(
        {setting(r) for r, *_ in data} - set.intersection(*(set(t) for t in thresholds.values()))
    )
    if uncalibrated:
        notes.append(f"no calibration run for {', '.join(uncalibrated)}: its runs are left out")
    common = set.intersection(*(set(t) for t in thresholds.values()))
    for name in residuals:
        free_s, alarms = 0.0, 0
        delays, iso_on, iso_conf, force_err = [], [], [], []
        contacts = missed = 0
        fa_at = np.zeros(len(scales))
        det_at = np.zeros(len(scales))
        roc_contacts = 0
        for r, log, dt, k0, res in data:
            if setting(r) not in common:
                continue
            thr_list = thresholds[name][setting(r)]
            thr = np.asarray(thr_list)
            rr = res[name]
            ratio = np.max(np.abs(rr) / thr[None, :], axis=1)
            if int(r["index"]) % 2:
                free = _free_part(ratio, dt, k0)
            else:
                free = ratio[:0]
            free_s += free.size * dt
            alarms += _onsets(free > 1.0)
            fa_at += np.array([_onsets(free > s) for s in scales])
            if r["kind"] == "free" or k0 < 0 or int(r["true_link"]) < 0:
                continue
            contacts += 1
            win = ratio[k0 : k0 + round(_DETECT_WINDOW_S / dt) + 1]
            roc_win = ratio[k0 : k0 + round(_ROC_WINDOW_S / dt) + 1]
            roc_contacts += 1
            det_at += np.array([bool((roc_win > s).any()) for s in scales])
            above = np.flatnonzero(win > 1.0)
            if above.size == 0:
                missed += 1
                continue
            delays.append(1e3 * above[0] * dt)
            ks = max(k0 - round(_GUARD_S / dt), 0)
            rep = phri.replay_contact(
                arm, np.asarray(log.q_meas)[ks:], rr[ks:], threshold=thr, dt=dt
            )
            active = np.asarray(rep["active"], dtype=bool)
            if not active.any():
                missed += 1
                continue
            k_on = int(np.argmax(active))
            iso_on.append(int(rep["onset_link"][k_on]) == int(r["true_link"]))
            conf = np.asarray(rep["confirmed_link"])[k_on:]
            conf = conf[conf >= 0]
            if conf.size:
                iso_conf.append(int(conf[0]) == int(r["true_link"]))
            if r["kind"] == "press":
                phase = np.asarray(log.hand_phase)[ks:]
                ticks = np.flatnonzero((phase == 2) & active)
                ticks = ticks[ticks >= k_on + round(0.3 / dt)]
                valid = np.asarray(rep["est_valid"], dtype=bool)[ticks]
                ticks = ticks[valid]
                if ticks.size >= 10:
                    true = float(np.mean(np.asarray(log.contact_normal_force)[ks:][ticks]))
                    est = abs(float(np.mean(np.asarray(rep["est_normal_force"])[ticks])))
                    if true > 0:
                        force_err.append(100.0 * abs(est - true) / true)
        hours = free_s / 3600.0
        out_rows.append(
            {
                "residual": name,
                "free_hours": hours,
                "false_alarms": alarms,
                "false_alarms_per_hour": alarms / hours if hours > 0 else math.nan,
                "false_alarms_95": _poisson_upper_95(alarms) / hours if hours > 0 else math.nan,
                "contacts": contacts,
                "missed": missed,
                "delay_median_ms": _pct(delays, 50),
                "delay_p90_ms": _pct(delays, 90),
                "isolation_onset_pct": 100.0 * float(np.mean(iso_on)) if iso_on else math.nan,
                "isolation_confirmed_pct": (
                    100.0 * float(np.mean(iso_conf)) if iso_conf else math.nan
                ),
                "presses": len(force_err),
                "force_error_median_pct": _pct(force_err, 50),
                "force_error_p90_pct": _pct(force_err, 90),
            }
        )
        roc[name] = {
            "scales": [float(s) for s in scales],
            "detection_rate": (det_at / max(roc_contacts, 1)).tolist(),
            "false_alarms_per_hour": (fa_at / hours if hours > 0 else fa_at * math.nan).tolist(),
        }
    return ResidualComparison(
        out_rows, thresholds, roc, len(data), time.perf_counter() - t_start, notes
    )
