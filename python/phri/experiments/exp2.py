"""Experiment 2 of the paper (§5.2; docs/simulation.md): the same press (~10 N) with the reaction
strategy on (docs/reaction.md: after a detection the arm tracks q_r = q_d + K_P⁻¹ K_C tau_ext_hat).
Shown: the joint position errors (paper Fig. 13), the estimated force (Fig. 14), direct vs adaptive
contact point and moment (Figs. 10, 15), and the measured compliance against the assigned one, `(M
K_P)⁻¹ (I + M K_C)`.

Here the residual acts on the run (it drives the reaction), so each residual needs its own world
run; the contact estimates are re-run offline on that run's residual and detected link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

import phri
from phri import PhriError, sim
from phri.calibration import Calibration, calibrate
from phri.replay import RELEASE_FRACTION, ContactTrack, estimate_contact

from .exp1 import _corr, _experiment_meta, _link_length, _setup_of, check_press
from .setups import PAPER_GAIN, Setup, residual_specs
from .setups import setup as get_setup
from .windows import PressWindows, press_windows

__all__ = [
    "RETURN_TOLERANCE",
    "Experiment2Result",
    "analyse_experiment_2",
    "assigned_deflection",
    "experiment_2",
    "experiment_2_scenario",
    "reaction_estimate",
    "reaction_gain",
]

#: "Back at q_d": every joint within this of the reference (rad).
RETURN_TOLERANCE = 1e-3
#: Simulated time kept after the hold so that the arm can return (s).
TAIL = 5.0


def reaction_gain(residual: str, observer_gain: float = PAPER_GAIN, dt: float = 0.001) -> float:
    """The `phri.Controller`'s default reaction gain K_C (docs/reaction.md): the paper's 5, or
    with the momentum residual 80 % of the discrete stability bound at K_I = `observer_gain`
    (1/s), period `dt` (s) and the default reaction filter where that is lower."""
    if residual not in ("error", "momentum"):
        raise PhriError(
            f"residual: expected 'error' or 'momentum', got {residual!r}", arg="residual"
        )
    ctl = phri.Controller(
        phri.PlanarArm.default(),
        dt=dt,
        residual=residual,
        observer_gain=observer_gain,
        reaction="strategy",
    )
    return float(ctl.kc[0])


def experiment_2_scenario(
    setup: str | Setup = "clean",
    *,
    residual: str = "error",
    observer_gain: float = PAPER_GAIN,
    kc: float | None = None,
    threshold: Sequence[float],
    force: float = 10.0,
    distance: float = 0.30,
    hold_time: float = 8.0,
    seed: int = 0,
) -> sim.Scenario:
    """The world of Experiment 2: a `force` (N) press at `distance` (m) on the second link held
    for `hold_time` (s), the controller reacting with `residual` ("error" or "momentum" at
    K_I = `observer_gain`, 1/s), gain `kc` (None: `reaction_gain`), detection `threshold`
    (N·m, release at half). The hand's line is normal to the link at the mid-deflection pose
    (halfway between the deflection without and with the reaction), so the contact slides little
    on the link whichever way the arm yields."""
    st = get_setup(setup)
    arm = phri.PlanarArm.default()
    check_press(force, distance, float(arm.lengths[1]))
    if kc is None:
        kc = reaction_gain(residual, observer_gain)
    if not (math.isfinite(kc) and kc >= 0.0):
        raise PhriError(f"kc: must be finite and ≥ 0, got {kc}", arg="kc")
    thr = np.asarray(threshold, dtype=np.float64)
    base = sim.held_contact(
        force=force,
        distance=distance,
        sensors=st.sensors,
        friction=st.friction,
        residual=residual,
        observer_gain=observer_gain,
        reaction="strategy",
        kc=float(kc),
        threshold=tuple(thr.tolist()),
        hold_time=hold_time,
        duration=0.3 + 2.0 + hold_time + TAIL,
        seed=seed,
    )
    assert base.hand is not None
    q_d = np.asarray(base.trajectory.hold_position(2), dtype=np.float64)
    kp = base.controller.kp
    poses = [
        sim.deflected_pose(arm, q_d, 1, distance, force, kp=kp, kc=k) for k in (0.0, float(kc))
    ]
    mid = tuple((0.5 * (poses[0] + poses[1])).tolist())
    # (The controller tests the error-based reaction's release on the raw residual until its
    # solved estimate has risen above release, so one press is one detection.)
    release = RELEASE_FRACTION * thr
    return base.replace(
        name=f"experiment2 {st.name} {residual}",
        controller=replace(base.controller, release=tuple(release.tolist())),
        hand=replace(base.hand, pose=mid),
    ).validate()


@dataclass
class Experiment2Result:
    """Everything one Experiment 2 run produced (no figures: see `phri.report`).

    Attributes:
        setup: the sensor/friction configuration.
        residual: "error" or "momentum" (the residual that drives the reaction).
        observer_gain: K_I (1/s) of the momentum observer.
        kc: the reaction gain K_C in use.
        log: the world run.
        thresholds: the detection thresholds of the reacting residual (N·m).
        windows: tick indices of the press.
        estimate_residual: the (T, n) tau_ext estimate the controller reports (N·m): the
            error-based estimate with the damping force under its reaction, or the momentum
            residual low-passed by the reaction filter (`reaction_estimate`).
        estimates: {"adaptive": ContactTrack, "direct": ContactTrack} on that estimate.
        acted_estimate: the adaptive estimate on the tau_ext estimate the reaction acted on
            (the log's ``r_reaction``: the solved error-based estimate, without the damping
            force, or τ̄ itself; the same track as ``estimates["adaptive"]`` where the two
            are one, or where the log predates ``r_reaction``).
        assigned_smooth: (T, n) the deflection the reaction assigns to the measured J_cᵀF,
            (M K_P)⁻¹ (I + M K_C) tau_ext (rad), with tau_ext averaged over 100 ms (the measured
            force chatters when the reaction shakes the arm); NaN without contact.
        raw_estimate: the adaptive estimate on the residual itself (the momentum residual
            before the reaction filter; the same track as ``estimates["adaptive"]`` for the
            error residual).
        metrics: the claim 5 numbers, JSON-ready (see `_metrics`).
    """

    setup: Setup
    residual: str
    observer_gain: float
    kc: float
    log: sim.Log
    thresholds: np.ndarray
    windows: PressWindows
    estimate_residual: np.ndarray
    estimates: dict[str, ContactTrack]
    assigned_smooth: np.ndarray
    raw_estimate: ContactTrack
    acted_estimate: ContactTrack | None = None
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """Legend text, e.g. "error-based, K_C=5"."""
        if self.residual == "error":
            return f"error-based reaction, K_C={self.kc:.3g}"
        return f"momentum K_I={self.observer_gain:g} reaction, K_C={self.kc:.3g}"

    @property
    def time(self) -> np.ndarray:
        """Tick times (s)."""
        return np.asarray(self.log.time)

    @property
    def link_length(self) -> float:
        """Length of the pressed link (m)."""
        return _link_length(self.log)


def experiment_2(
    setup: str | Setup = "clean",
    *,
    residual: str = "error",
    observer_gain: float = PAPER_GAIN,
    kc: float | None = None,
    force: float = 10.0,
    distance: float = 0.30,
    hold_time: float = 8.0,
    calibration: Calibration | None = None,
    calibration_duration: float = 60.0,
    estimator_gain: float = 10.0,
    min_force: float = 0.5,
    seed: int = 0,
) -> Experiment2Result:
    """Runs Experiment 2 in `setup` with the reaction driven by `residual` and analyses it.

    Args:
        setup: a `Setup` or its name.
        residual: "error" or "momentum".
        observer_gain: K_I (1/s) of the momentum observer.
        kc: reaction gain (None: the controller's default).
        force: the press (N).
        distance: its point on the second link (m).
        hold_time: how long the hand holds (s).
        calibration: thresholds of this setup (None: calibrate, `calibration_duration` s).
        calibration_duration: free-motion length of that calibration (s).
        estimator_gain: k_a (1/s) of the offline adaptive estimate.
        min_force: F_min (N).
        seed: seed of the sensor noise.
    """
    st = get_setup(setup)
    if residual not in ("error", "momentum"):
        raise PhriError(
            f"residual: expected 'error' or 'momentum', got {residual!r}", arg="residual"
        )
    key = "error" if residual == "error" else residual_specs((observer_gain,))[1].key
    if calibration is None or key not in calibration.thresholds:
        calibration = calibrate(
            st, duration=calibration_duration, observer_gains=(observer_gain,), seed=seed
        )
    thr = calibration.thresholds[key]
    if kc is None:
        kc = reaction_gain(residual, observer_gain)
    sc = experiment_2_scenario(
        st,
        residual=residual,
        observer_gain=observer_gain,
        kc=kc,
        threshold=thr.tolist(),
        force=force,
        distance=distance,
        hold_time=hold_time,
        seed=seed,
    )
    log = sim.run(sc, progress=False)
    arm = sc.robot.build()
    settings = phri.Controller(arm, dt=sc.dt, **sc.controller.kwargs(arm.n)).settings
    meta = {
        "experiment": 2,
        "reaction_filter": float(settings["reaction_filter"]),
        "setup": st.name,
        "residual": residual,
        "observer_gain": float(observer_gain),
        "kc": float(kc),
        "force": float(force),
        "distance": float(distance),
        "thresholds": {key: thr.tolist()},
        "estimator_gain": float(estimator_gain),
        "min_force": float(min_force),
    }
    log = sim.Log(log.signals, {**log.meta, "phri_experiment": meta})
    return analyse_experiment_2(log, setup=st)


def analyse_experiment_2(log: sim.Log, *, setup: Setup | None = None) -> Experiment2Result:
    """Rebuilds an `Experiment2Result` from a run's log (settings from
    `log.meta["phri_experiment"]`)."""
    meta = _experiment_meta(log, 2)
    st = setup if setup is not None else _setup_of(meta)
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    residual = str(meta["residual"])
    detected = np.asarray(log.detected, dtype=bool)
    raw = np.asarray(log.r_error if residual == "error" else log.r_momentum, dtype=np.float64)
    link = np.where(detected, np.asarray(log.detected_link), -1)
    dt = float(log.meta["dt"])
    r = reaction_estimate(raw, detected, residual, float(meta["reaction_filter"]), dt)

    def track(x: np.ndarray, method: str) -> ContactTrack:
        return estimate_contact(
            arm,
            log.q_meas,
            x,
            link,
            method=method,
            gain=float(meta["estimator_gain"]),
            dt=dt,
            min_force=float(meta["min_force"]),
        )

    estimates = {m: track(r, m) for m in ("adaptive", "direct")}
    # The adaptive estimate on the residual itself (the same as above for the error residual).
    raw_track = estimates["adaptive"] if r is raw else track(raw, "adaptive")
    # The estimate the reaction acted on, as the controller logged it (logs before it: none).
    acted_track = estimates["adaptive"]
    if "r_reaction" in log and residual == "error":
        acted_track = track(np.asarray(log.r_reaction, dtype=np.float64), "adaptive")
    (thr,) = (np.asarray(v, dtype=np.float64) for v in meta["thresholds"].values())
    kp = np.broadcast_to(
        np.asarray(sim.Scenario.from_dict(log.meta["scenario"]).controller.kp, dtype=np.float64),
        (arm.n,),
    )
    tau = _moving_mean(np.asarray(log.contact_tau, dtype=np.float64), round(0.1 / dt))
    assigned = np.full_like(tau, np.nan)
    touching = np.flatnonzero(np.asarray(log.contact_link) >= 0)
    if touching.size:
        assigned[touching] = assigned_deflection(
            arm, np.asarray(log.q_true)[touching], tau[touching], kp, float(meta["kc"])
        )
    result = Experiment2Result(
        st,
        residual,
        float(meta["observer_gain"]),
        float(meta["kc"]),
        log,
        thr,
        press_windows(log),
        r,
        estimates,
        assigned,
        raw_track,
        acted_track,
    )
    result.metrics = _metrics(result, arm)
    return result


def reaction_estimate(
    residual_values: np.ndarray,
    detected: np.ndarray,
    residual: str,
    reaction_filter: float,
    dt: float,
) -> np.ndarray:
    """The tau_ext estimate (T, n) the reaction acted on, from a log (docs/reaction.md): with the
    momentum residual and a reaction filter (`reaction_filter` > 0, 1/s) the residual low-passed
    while a collision is in progress, τ̄ (`phri._core.replay_reaction_estimate`); else
    `residual_values` itself (the logged error residual is the controller's estimate, damping
    force included)."""
    if residual == "momentum" and reaction_filter > 0.0:
        return np.asarray(
            phri._core.replay_reaction_estimate(residual_values, detected, reaction_filter, dt)
        )
    return residual_values


def assigned_deflection(
    arm: phri.PlanarArm, q: np.ndarray, tau_ext: np.ndarray, kp: np.ndarray, kc: float
) -> np.ndarray:
    """The static deflection q − q_d (rad) the reaction assigns (docs/reaction.md):
    (M(q) K_P)⁻¹ (I + M(q) K_C) tau_ext, for tau_ext (N·m) at pose q (rad), gains K_P (1/s²,
    per joint) and a uniform K_C; (T, n) inputs give one row each (phri.assigned_deflection)."""
    return phri.assigned_deflection(arm, q, tau_ext, kp, kc)


#: How far (s) an estimate may lead the force sensor in `lag_ms`.
MAX_LEAD_S = 0.1
#: The moving mean (s) over which `lag_ms` reads both signals: sensor ripple and residual noise
#: of a few ms would otherwise decide the crossing.
LAG_SMOOTHING_S = 0.02


def lag_ms(est: np.ndarray, meas: np.ndarray, settled: int, level: float, dt: float) -> float:
    """How long (ms) the estimated |F| `est` lags the measured |F| `meas` on the rise into the
    hold of a press: from the sensor's last upward crossing of `level` (N; half the hold's
    force) before the tick `settled` (the touch's impact spike before the ramp does not count)
    to the estimate's first tick at or above `level` from `MAX_LEAD_S` before that on (a noisy
    estimate's later dips do not count either), both read through a `LAG_SMOOTHING_S` moving
    mean. NaN if either never gets there."""
    width = max(1, round(LAG_SMOOTHING_S / dt))
    meas = _moving_mean(np.asarray(meas, dtype=np.float64)[:, None], width)[:, 0]
    est = _moving_mean(np.nan_to_num(np.asarray(est, dtype=np.float64))[:, None], width)[:, 0]
    head = np.asarray(meas[: settled + 1], dtype=np.float64)
    if head.size == 0 or head[-1] < level:
        return math.nan
    below = np.flatnonzero(head < level)
    if below.size == 0:
        return math.nan
    t_m = int(below[-1]) + 1
    start = max(t_m - round(MAX_LEAD_S / dt), 0)
    above = np.flatnonzero(np.nan_to_num(np.asarray(est[start:]), nan=-np.inf) >= level)
    if above.size == 0:
        return math.nan
    return float((start + int(above[0]) - t_m) * dt * 1e3)


def _rmse_pct(est: np.ndarray, meas: np.ndarray, mask: np.ndarray, peak: float) -> float:
    """RMS of est − meas over `mask`, % of `peak` (NaN over an empty mask)."""
    if not mask.any():
        return math.nan
    return float(100.0 * np.sqrt(np.mean((est[mask] - meas[mask]) ** 2)) / peak)


def _moving_mean(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving mean over `width` rows of a (T, n) array (edges use the rows available)."""
    width = max(1, int(width))
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    t = x.shape[0]
    lo = np.clip(np.arange(t) - width // 2, 0, t)
    hi = np.clip(np.arange(t) + (width - width // 2), 0, t)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def _point(arm: phri.PlanarArm, q: np.ndarray, link: int, distance: float) -> np.ndarray:
    """Base-frame position (m) of the point at `distance` (m) on `link` at pose `q` (rad)."""
    joints = np.asarray(arm.joint_positions(q), dtype=np.float64)
    a, b = joints[link], joints[link + 1]
    return a + (distance / float(arm.lengths[link])) * (b - a)


def _metrics(res: Experiment2Result, arm: phri.PlanarArm) -> dict[str, Any]:
    """Claim 5 numbers.

    * ``deflection_rad``: q − q_d, mean of the last 100 ms of the hold (per joint, rad).
    * ``predicted_rad``: (M K_P)⁻¹ (I + M K_C) tau_ext with the measured J_cᵀF and M at the
      deflected pose; ``ratio_pct``: 100 × deflection / predicted.
    * ``ratio_incl_friction_pct``: the same with tau_ext + the joint friction torque (what
      any residual sees at rest).
    * ``yield_cos``: cosine between the contact point's displacement from its pre-contact
      position and the measured force.
    * ``return_time_s``: from the end of the contact until every joint stays within
      RETURN_TOLERANCE of q_d (inf: never); ``final_offset_mrad``: |q − q_d| at the end.
    * ``detections``: detections during the run (one press: the engagements per press);
      ``hold_detections``: those that start inside the steady hold; ``engaged``: whether the
      reaction engaged.
    * ``force_n``, ``force_std_n``: mean and std of the measured |F| over the steady hold (N);
      the std is the force ripple the reaction leaves.
    * ``force_rmse_reaction_pct``, ``force_corr_reaction`` (paper Fig. 14): the adaptive
      estimate's |F| on the estimate the reaction acted on against the force sensor's |F|, RMS
      error in % of the peak measured |F| over the steady hold and correlation, over every tick
      of the contact with the reaction engaged (the instants both are defined at; the same
      tick, no shift). ``force_rmse_residual_pct`` the RMS error of the estimate on the
      residual itself (the momentum residual before the reaction filter).
    * ``force_rmse_pct``, ``force_corr``: the RMS error over the steady hold and the
      correlation over the contact, of the same estimate.
    * ``force_rmse_acted_pct``, ``force_corr_acted``: the same as the ``_reaction`` pair on the
      estimate the reaction acted on (the solved error-based estimate, without the damping
      force; for the momentum residual the same estimate).
    * ``lag_reported_ms``, ``lag_acted_ms``, ``lag_residual_ms``: how long the adaptive estimate
      on the reported estimate, on the acted-on one and on the residual itself lags the force
      sensor on the press's rise into the hold (`lag_ms`: half the hold's force reached by the
      sensor, then by the estimate; negative: the estimate leads).
    """
    log, w = res.log, res.windows
    dt = float(log.meta["dt"])
    fin = w.final
    link = int(log.meta["hand"]["link"])
    q = np.asarray(log.q_true[fin]).mean(axis=0)
    q_d = np.asarray(log.q_d[fin]).mean(axis=0)
    tau = np.asarray(log.contact_tau[fin]).mean(axis=0)
    tau_f = np.asarray(log.tau_friction[fin]).mean(axis=0)
    sc = sim.Scenario.from_dict(log.meta["scenario"])
    kp = np.broadcast_to(np.asarray(sc.controller.kp, dtype=np.float64), q.shape)
    kc = res.kc
    dq = q - q_d
    pred = assigned_deflection(arm, q, tau, kp, kc)
    pred_f = assigned_deflection(arm, q, tau + tau_f, kp, kc)
    d_true = float(np.mean(log.contact_distance[fin]))
    f = np.asarray(log.contact_force[fin]).mean(axis=0)
    disp = _point(arm, q, link, d_true) - _point(arm, q_d, link, d_true)
    cos = float(disp @ f / (np.linalg.norm(disp) * np.linalg.norm(f)))
    err = np.abs(np.asarray(log.q_true) - np.asarray(log.q_d)).max(axis=1)
    tail = err[w.contact_end :]
    outside = np.flatnonzero(tail > RETURN_TOLERANCE)
    if tail.size == 0 or (outside.size and outside[-1] == tail.size - 1):
        ret = math.inf
    else:
        ret = (0 if outside.size == 0 else int(outside[-1]) + 1) * dt
    n_end = max(1, round(0.1 / dt))
    final = np.abs(np.asarray(log.q_true[-n_end:]) - np.asarray(log.q_d[-n_end:])).mean(axis=0)
    detected = np.asarray(log.detected, dtype=bool)
    onsets = np.flatnonzero(detected & ~np.concatenate(([False], detected[:-1])))
    f_meas = np.hypot(log.contact_force[:, 0], log.contact_force[:, 1])
    hold = w.hold
    est_f = res.estimates["adaptive"].force_magnitude
    peak = float(f_meas[hold].max())
    first = onsets[onsets >= w.onset]
    reacting = detected & (np.asarray(log.contact_link) >= 0)
    raw_f = res.raw_estimate.force_magnitude
    acted = res.acted_estimate if res.acted_estimate is not None else res.estimates["adaptive"]
    acted_f = acted.force_magnitude
    half = 0.5 * float(f_meas[hold].mean())
    ad, di = res.estimates["adaptive"], res.estimates["direct"]
    d_meas = np.where(np.asarray(log.contact_link) >= 0, log.contact_distance, np.nan)
    return {
        "setup": res.setup.name,
        "residual": res.residual,
        "observer_gain": res.observer_gain,
        "kc": kc,
        "label": res.label,
        "threshold_nm": res.thresholds.tolist(),
        "force_n": float(f_meas[hold].mean()),
        "force_std_n": float(f_meas[hold].std()),
        "true_distance_m": d_true,
        "deflection_rad": dq.tolist(),
        "predicted_rad": pred.tolist(),
        "ratio_pct": (100.0 * dq / pred).tolist(),
        "ratio_incl_friction_pct": (100.0 * dq / pred_f).tolist(),
        "friction_torque_nm": tau_f.tolist(),
        "yield_cos": cos,
        "return_time_s": ret,
        "final_offset_mrad": (1000.0 * final).tolist(),
        "detections": len(onsets),
        "hold_detections": int(np.count_nonzero((onsets >= w.settled) & (onsets < w.hold_end))),
        "reaction_filter": float(log.meta["phri_experiment"]["reaction_filter"]),
        "force_rmse_reaction_pct": _rmse_pct(est_f, f_meas, reacting, peak),
        "force_corr_reaction": _corr(est_f[reacting], f_meas[reacting])
        if reacting.any()
        else math.nan,
        "force_rmse_residual_pct": _rmse_pct(raw_f, f_meas, reacting, peak),
        "force_rmse_acted_pct": _rmse_pct(acted_f, f_meas, reacting, peak),
        "force_corr_acted": _corr(acted_f[reacting], f_meas[reacting])
        if reacting.any()
        else math.nan,
        "lag_reported_ms": lag_ms(est_f, f_meas, w.settled, half, dt),
        "lag_acted_ms": lag_ms(acted_f, f_meas, w.settled, half, dt),
        "lag_residual_ms": lag_ms(raw_f, f_meas, w.settled, half, dt),
        "engaged": bool(first.size),
        "detection_delay_ms": float(1000.0 * (first[0] - w.onset) * dt) if first.size else None,
        "force_rmse_pct": float(100.0 * np.sqrt(np.mean((est_f[hold] - f_meas[hold]) ** 2)) / peak),
        "force_corr": _corr(est_f[w.contact], f_meas[w.contact]),
        "point_adaptive_end_offset_cm": float(100.0 * np.mean(ad.distance[fin] - d_meas[fin])),
        "point_direct_end_offset_cm": float(100.0 * np.mean(di.distance[fin] - d_meas[fin])),
        "point_direct_std_cm": float(100.0 * np.nanstd(di.distance[hold])),
        "point_adaptive_std_cm": float(100.0 * np.nanstd(ad.distance[hold])),
    }
