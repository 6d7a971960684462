"""One sweep run: its scenario simulated and measured into a table row."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from phri.calibration.sweep import setting_key as _config_key

from .sampling import sample
from .spec import SweepSpec
from .store import _BOOL, _INT, _STR, ROW_FIELDS

__all__ = ["run_index"]


def _durations(quick: bool) -> dict[str, float]:
    return (
        {"dwell": 0.3, "settle": 0.2, "hold": 0.5, "free": 1.5}
        if quick
        else {"dwell": 0.8, "settle": 0.4, "hold": 1.0, "free": 3.0}
    )


def run_index(
    index: int,
    spec_data: dict[str, Any],
    thresholds: dict[str, list[float]],
    log_dir: str | None = None,
) -> dict[str, Any]:
    """Runs sweep run `index` and returns its row (`ROW_FIELDS`). Never raises for a bad run:
    a run that fails (e.g. the physics diverges) gives a row with status "error" and the
    message. `spec_data` is `SweepSpec.to_dict()` (plain data, cheap to send to a worker);
    `log_dir`: save the run's phri.sim log there as run<index>.npz."""
    spec = SweepSpec.from_dict(spec_data)
    s = sample(spec, index)
    thr = thresholds[_config_key(s["sensors"], s["friction"])]
    row: dict[str, Any] = {k: "" for k in ROW_FIELDS}
    row.update({k: math.nan for k in ROW_FIELDS if k not in _STR | _INT | _BOOL})
    row.update(s)
    row.update(
        status="ok",
        threshold_0=float(thr[0]),
        threshold_1=float(thr[1]),
        contact=False,
        detected=False,
        isolation_correct=False,
        iso_passed=False,
        true_link=-1,
        isolated_link=-1,
        isolated_link_confirmed=-1,
        isolation_confirmed_correct=False,
        false_alarms=0,
        contacts=0,
        onsets=0,
        through_noise=False,
    )
    try:
        metrics, log = _simulate(spec, s, thr)
        row.update({k: v for k, v in metrics.items() if k in ROW_FIELDS})
        if log_dir is not None:
            log.save(Path(log_dir) / f"run{index:06d}.npz")
    except Exception as exc:
        row.update(status="error", error=f"{type(exc).__name__}: {exc}".replace("\n", " "))
    return {k: row.get(k, "") for k in ROW_FIELDS}


def _mismatch(s: dict[str, Any], name: str) -> tuple[float, float]:
    return (float(s[f"mismatch_{name}_0"]), float(s[f"mismatch_{name}_1"]))


def _simulate(spec: SweepSpec, s: dict[str, Any], thr: Sequence[float]) -> tuple[dict, Any]:
    from phri import sim
    from phri.safety import collisions as col
    from phri.safety import default_limits

    d = _durations(spec.quick)
    thr_t = (float(thr[0]), float(thr[1]))
    if s["kind"] == "collision":
        case = col.CollisionCase(
            part=s["part"],
            link=s["link"],
            distance_m=s["distance_m"],
            speed_m_s=s["speed_m_s"],
            elbow_rad=s["elbow_rad"],
            depth_m=s["depth_m"],
            clamped=s["clamped"],
            dwell_s=d["dwell"],
            reaction=s["reaction"],
            residual=spec.residual,
            threshold_nm=thr_t,
            sensors=s["sensors"],
            friction=s["friction"],
            mismatch_mass=_mismatch(s, "mass"),
            mismatch_inertia=_mismatch(s, "inertia"),
            mismatch_com=_mismatch(s, "com"),
            controller=tuple(spec.controller),
            seed=s["run_seed"],
        )
        res = col.run_case(case, keep_log=True)
        log, metrics = res.log, dict(res.metrics)
        metrics["duration_s"] = res.built.scenario.duration
        k0 = _first_contact(log)
        arm = res.built.scenario.robot.build()
        metrics.update(_ratios(log, arm, spec.residual, thr_t, k0))
        return metrics, log
    world = {
        "mismatch_mass": _mismatch(s, "mass"),
        "mismatch_inertia": _mismatch(s, "inertia"),
        "mismatch_com": _mismatch(s, "com"),
    }
    if s["kind"] == "press":
        sc = sim.held_contact(
            force=s["press_force_n"],
            distance=s["distance_m"],
            link=1,
            sensors=s["sensors"],
            friction=s["friction"],
            residual=spec.residual,
            reaction=s["reaction"],
            threshold=thr_t,
            hold_time=d["hold"],
            settle=d["settle"],
            seed=s["run_seed"],
        )
    else:
        sc = sim.free_motion(
            d["free"] if spec.free_s is None else spec.free_s,
            sensors=s["sensors"],
            friction=s["friction"],
            residual=spec.residual,
            trajectory="validation",
            seed=s["run_seed"],
            threshold=thr_t,
        )
        sc = sc.replace(controller=replace(sc.controller, reaction=s["reaction"]))
    reference = None
    if s["kind"] == "free" and spec.trajectory == "varied":
        from .endurance import varied_reference

        traj = sc.trajectory
        reference = varied_reference(
            s["run_seed"],
            sc.ticks,
            sc.dt,
            offset=traj.offset or (),
            amplitude=traj.amplitude or (),
            omega=traj.omega or (),
        )
        sc = sc.replace(
            name=f"free_motion varied (run seed {s['run_seed']}; the log's q_d is the motion)",
            initial_q=tuple(reference[0][0].tolist()),
            initial_qd=tuple(reference[1][0].tolist()),
        )
    sc = sc.replace(
        world=replace(sc.world, **world),
        controller=replace(sc.controller, **dict(spec.controller)),
    ).validate()
    log = sim.Simulation(sc).run(progress=False, reference=reference)
    metrics = col.collision_metrics(
        log, region="hand", clamped=False, limits=default_limits(), scenario=sc
    )
    metrics["duration_s"] = sc.duration
    k0 = _first_contact(log)
    metrics.update(_ratios(log, sc.robot.build(), spec.residual, thr_t, k0))
    if s["kind"] == "press":
        metrics.update(_estimation_errors(log))
    return metrics, log


def _first_contact(log: Any) -> int:
    from phri.safety.collisions import CONTACT_FORCE_N

    c = (np.asarray(log.contact_link) >= 0) & (
        np.asarray(log.contact_normal_force) > CONTACT_FORCE_N
    )
    return int(np.argmax(c)) if c.any() else -1


def _ratios(
    log: Any,
    arm: Any,
    residual: str,
    thr: Sequence[float],
    k0: int,
    window_s: float = 0.05,
) -> dict[str, float]:
    """For the ROC: the largest max_i |r_i| / threshold_i in the free part of the run (before
    the first contact, less 5 ms) and in the first `window_s` (s) of the contact. A detector
    with thresholds scaled by s alarms in the free part iff ratio_free > s and detects the
    contact within `window_s` iff ratio_contact > s (the reaction of the actual run may shape
    the residual after its own detection)."""
    # The residual in use: logged (momentum, error) or replayed over the run's signals with
    # `arm`, the controller's model (the disturbance and super-twisting observers, at the
    # gains the run's controller was given), as the sweep's calibration reads it.
    from phri.replay import ResidualSpec, replay_residuals

    r = replay_residuals(arm, log, (ResidualSpec(residual, residual),))[residual]
    ratio = np.max(np.abs(r) / np.asarray(thr, dtype=np.float64)[None, :], axis=1)
    dt = float(log.meta["dt"])
    guard = round(0.005 / dt)
    if k0 < 0:
        return {"peak_ratio_free": float(ratio.max()), "peak_ratio_contact": math.nan}
    free = ratio[: max(k0 - guard, 0)]
    win = ratio[k0 : k0 + round(window_s / dt) + 1]
    return {
        "peak_ratio_free": float(free.max()) if free.size else math.nan,
        "peak_ratio_contact": float(win.max()) if win.size else math.nan,
    }


def _estimation_errors(log: Any, settle_s: float = 0.3) -> dict[str, float]:
    """Force error (%) and contact-point error (cm) of the estimator during a press: the
    error of the mean estimate against the mean measured value over the hold phase from
    `settle_s` (s) after the detection (the adaptive point converges at k_a = 10 1/s), on
    the ticks where the estimate is valid."""
    phase = np.asarray(log.hand_phase)
    det = np.asarray(log.detected, dtype=bool)
    out = {"force_error_pct": math.nan, "point_error_cm": math.nan}
    if not det.any():
        return out
    start = int(np.argmax(det)) + round(settle_s / float(log.meta["dt"]))
    ticks = np.flatnonzero(phase == 2)
    ticks = ticks[ticks >= start]
    if ticks.size < 10:
        return out
    valid = np.asarray(log.est_valid, dtype=bool)[ticks] & (
        np.asarray(log.contact_link)[ticks] >= 0
    )
    ticks = ticks[valid]
    if ticks.size == 0:
        return out
    mean_true = float(np.mean(np.asarray(log.contact_normal_force)[ticks]))
    # The mean of the signed estimate: averaging |F̂| would turn noise into a bias.
    mean_est = abs(float(np.mean(np.asarray(log.est_normal_force)[ticks])))
    if mean_true > 0:
        out["force_error_pct"] = float(100.0 * abs(mean_est - mean_true) / mean_true)
    d_true = float(np.mean(np.asarray(log.contact_distance)[ticks]))
    d_est = float(np.mean(np.asarray(log.est_distance)[ticks]))
    out["point_error_cm"] = float(100.0 * abs(d_est - d_true))
    return out
