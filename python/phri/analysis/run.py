"""`analyze`: a recorded log from residual to detections, estimates and their evaluation.

In order: the log in the robot's joint angles; the joint velocity the observer uses (by
default the zero-phase derivative of q: no lag, offline only); optionally the identification
of the model and the friction on the calibration window (`phri.identify`); the momentum
observer replayed over the whole log with the nominal model and, if identified, with the
identified model and friction (`phri.replay_observer`, with the log's own time stamps and
torque convention); the calibration of the thresholds on the window (`calibration.py`);
detection, isolation and the contact estimate over the log (`phri.replay_contact`); and, when
the log knows its contacts, the hits, misses, delays, false detections and force errors.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import phri
from phri import PhriError
from phri.io import PlanarRobot, RobotLog

from .calibration import (
    CONTACT_MARGIN,
    LogCalibration,
    calibrate_window,
    choose_window,
    contact_free,
)

__all__ = ["DEFAULT_GAIN", "VELOCITIES", "AnalysisResult", "Detection", "ResidualRun", "analyze"]

#: The observer gain K_I (1/s) of an analysis. Offline, with the zero-phase velocity, the
#: observer's residual is left with the velocity estimate's error times K_I M: on the simulated
#: arm with paper-like sensors, after identification, 0.26 / 0.05 N·m RMS at the controller's
#: 200 1/s and 0.10 / 0.02 at 50 1/s, where the nominal model gives 1.3 / 0.37 at both. 50 1/s
#: (a 20 ms time constant) keeps what identification buys (13–18× less residual instead of
#: 5–9×) at the price of a 15 ms later detection.
DEFAULT_GAIN = 50.0

#: Where the observer takes the joint velocity from: the zero-phase derivative of q
#: (`phri.zero_phase_velocity`: no lag, non-causal) or the log's own velocity.
VELOCITIES = ("zero-phase", "logged")
#: Left out at both ends of every segment (s): the velocity estimate settling, the zero-phase
#: filter's ends.
SETTLE = 0.5
#: A detection this long (s) after a contact ends still belongs to it (the release lags).
RELEASE_LAG = 0.3
#: A detection this long (s) before a contact starts belongs to it: the zero-phase velocity
#: shows a sudden change up to ~1/cutoff (0.1 s at 10 Hz) early.
EARLY = 0.1


@dataclass
class ResidualRun:
    """The momentum residual of one model over the log and its calibration.

    Attributes:
        model: "nominal" or "identified".
        arm: the model's arm; friction: its friction model (None: none).
        r: the residual (N·m), (T, n), before the bias is removed.
        calibration: bias, thresholds and false alarms (`LogCalibration`).
        rms: the RMS of r − bias per joint over the evaluation samples (N·m).
        replay: `phri.replay_contact`'s arrays for r − bias at the calibrated levels.
    """

    model: str
    arm: phri.PlanarArm
    friction: phri.JointFriction | None
    r: np.ndarray
    calibration: LogCalibration
    rms: np.ndarray
    replay: dict[str, np.ndarray]

    @property
    def residual(self) -> np.ndarray:
        """r − bias (N·m), what the detector sees."""
        return self.r - self.calibration.bias


@dataclass
class Detection:
    """One detected collision.

    Attributes:
        start, end: detection and release times (s; end = the log's end if still active).
        link: the link isolated for most of it.
        peak: the largest |r_i − bias_i| per joint during it (N·m).
        force: the median estimated contact force |F| while the estimate is valid (N; NaN if
            never valid); distance: the median estimated point along the link (m).
        true_contact: whether a known contact overlaps it (None: contacts unknown).
    """

    start: float
    end: float
    link: int
    peak: np.ndarray
    force: float
    distance: float
    true_contact: bool | None


@dataclass
class AnalysisResult:
    """Everything `analyze` found (the report layer draws from it, nothing is recomputed).

    Attributes:
        log: the log in the robot's joint angles; robot: the robot.
        settings: the settings used (JSON-ready).
        window, window_how: the calibration (and identification) window (s) and how it was
            chosen.
        evaluation: (T,) bool, the contact-free samples outside the window the false alarms
            are counted on; None when the log does not say where its contacts are.
        span: (T,) bool, the samples analysed: all but the first and last `SETTLE` s (the
            velocity estimate settling, the zero-phase filter's ends).
        velocity: the joint velocity the observer used (rad/s), (T, n).
        runs: the residual of each model ("nominal", and "identified" with `identify`).
        used: the key of the run that drives detection ("identified" when identified).
        detections: the detected collisions of the run used.
        identification: the `phri.Identification` (None without `identify`), with the fit:
            `fit` = {"t", "measured", "identified", "nominal"} at the identification's rows.
        truth: the comparison with the known contacts (empty when unknown).
        timing: wall time of each stage (s).
    """

    log: RobotLog
    robot: PlanarRobot
    settings: dict[str, Any]
    window: tuple[float, float]
    window_how: str
    evaluation: np.ndarray | None
    span: np.ndarray
    velocity: np.ndarray
    runs: dict[str, ResidualRun]
    used: str
    detections: list[Detection]
    identification: phri.Identification | None = None
    fit: dict[str, np.ndarray] = field(default_factory=dict)
    truth: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def run(self) -> ResidualRun:
        """The run that drives detection."""
        return self.runs[self.used]

    def metrics(self) -> dict[str, Any]:
        """The numbers of the analysis, JSON-ready (`metrics.json`)."""
        from phri.io import jsonable

        def calib(c: LogCalibration) -> dict[str, Any]:
            return {
                "bias": c.bias,
                "peaks": c.peaks,
                "thresholds": c.thresholds,
                "release": c.release,
                "evaluated_seconds": c.evaluated,
                "above_threshold_rate": c.above_rate,
                "false_detections": c.false_detections,
                "false_detections_per_minute": c.false_detections_per_minute,
            }

        out: dict[str, Any] = {
            "log": {
                "source": self.log.source,
                "samples": len(self.log),
                "joints": self.log.n,
                "duration_s": self.log.duration,
                "median_period_s": self.log.period,
                "torque": self.settings["torque"],
            },
            "robot": {"source": self.robot.source, "joint_names": list(self.robot.joint_names)},
            "settings": self.settings,
            "calibration_window": {
                "start": self.window[0],
                "end": self.window[1],
                "how": self.window_how,
            },
            "model_used": self.used,
            "runs": {
                k: {"residual_rms": r.rms, "calibration": calib(r.calibration)}
                for k, r in self.runs.items()
            },
            "detections": [
                {
                    "start": d.start,
                    "end": d.end,
                    "link": d.link,
                    "peak": d.peak,
                    "force": d.force,
                    "distance": d.distance,
                    "true_contact": d.true_contact,
                }
                for d in self.detections
            ],
            "truth": self.truth,
            "timing_s": self.timing,
        }
        if "identified" in self.runs:
            nom, ide = self.runs["nominal"], self.runs["identified"]
            out["identification_gain"] = {
                "residual_rms_ratio": nom.rms / ide.rms,
                "above_threshold_rate": {
                    "nominal": nom.calibration.above_rate,
                    "identified": ide.calibration.above_rate,
                },
                "false_detections": {
                    "nominal": nom.calibration.false_detections,
                    "identified": ide.calibration.false_detections,
                },
            }
        if self.identification is not None:
            ident = self.identification
            out["identification"] = {
                "base_parameters": ident.base_parameters,
                "base_standard_errors": ident.base_standard_errors,
                "nominal_base_parameters": phri.base_parameters(self.robot.arm),
                "friction_parameters": ident.friction_parameters,
                "friction_standard_errors": ident.friction_standard_errors,
                "condition_number": ident.condition_number,
                "residual_rms": ident.residual_rms,
                "mass_scale": ident.mass_scale,
                "warnings": list(ident.warnings),
            }
        return jsonable(out)


def _edges(active: np.ndarray) -> list[tuple[int, int]]:
    """[(first, last + 1)] of every run of True."""
    a = np.concatenate([[False], np.asarray(active, dtype=bool), [False]])
    d = np.diff(a.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _replay(
    arm: phri.PlanarArm,
    q: np.ndarray,
    r: np.ndarray,
    cal: LogCalibration,
    period: float,
    estimator: dict[str, Any],
    span: np.ndarray,
) -> dict[str, np.ndarray]:
    """Detection and estimate on r − bias; outside `span` the detector sees zero."""
    return phri.replay_contact(
        arm,
        q,
        np.where(span[:, None], r - cal.bias, 0.0),
        threshold=cal.thresholds,
        release=cal.release,
        dt=period,
        **estimator,
    )


def _false_alarms(
    cal: LogCalibration,
    t: np.ndarray,
    r: np.ndarray,
    active: np.ndarray,
    evaluation: np.ndarray | None,
) -> None:
    """Fills the false-alarm figures of `cal` over the evaluation samples."""
    if evaluation is None or not evaluation.any():
        return
    above = np.any(np.abs(r - cal.bias) > cal.thresholds, axis=1)
    cal.above_rate = float(above[evaluation].mean())
    onsets = np.flatnonzero(np.diff(np.concatenate([[False], active]).astype(np.int8)) == 1)
    cal.false_detections = int(np.count_nonzero(evaluation[onsets]))
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    cal.evaluated = float(dt[evaluation].sum())


def analyze(
    log: RobotLog,
    robot: PlanarRobot | phri.PlanarArm,
    *,
    identify: bool = False,
    window: tuple[float, float] | None = None,
    gain: float | None = None,
    velocity: str = "zero-phase",
    torque: str | None = None,
    factor: float | None = None,
    release_fraction: float | None = None,
) -> AnalysisResult:
    """Replays, calibrates, detects and estimates on a recorded log (see the module).

    Args:
        log: the recorded run (`phri.io.read_log`).
        robot: the robot (`phri.io.load_robot`) or a `phri.PlanarArm` whose joints are the
            log's as they are.
        identify: identify the model and the friction on the calibration window first, and
            detect with them (the nominal model's residual is kept for the comparison).
        window: the contact-free calibration window (start, end) in s; default: chosen
            (`phri.analysis.choose_window`).
        gain: the observer gain K_I (1/s); default `DEFAULT_GAIN`.
        velocity: "zero-phase" (default: `phri.zero_phase_velocity` of q, no lag, offline) or
            "logged" (the log's qd, as an online observer would have it).
        torque: "held" or "sampled" when the log does not say (overrides it when it does).
        factor: the calibration rule's margin (default `phri.sim.THRESHOLD_FACTOR`);
            release_fraction: release = this × threshold (default the experiments').
    """
    from phri.experiments.analysis import RELEASE_FRACTION
    from phri.sim import THRESHOLD_FACTOR

    timing: dict[str, float] = {}
    clock = time.perf_counter()
    if isinstance(robot, phri.PlanarArm):
        robot = PlanarRobot(arm=robot, source="arm")
    log = robot.adapt(log)
    arm = robot.arm
    convention = torque or log.torque
    if convention is None:
        raise PhriError(
            f"{log.source}: the log does not say what its torque samples mean: give torque "
            '"held" (a commanded torque, applied over each period) or "sampled" (a measured '
            "torque)"
        )
    if convention not in ("held", "sampled"):
        raise PhriError(f'torque: expected "held" or "sampled", got {convention!r}', arg="torque")
    if velocity not in VELOCITIES:
        raise PhriError(
            f"velocity: expected one of {list(VELOCITIES)}, got {velocity!r}", arg="velocity"
        )
    factor = THRESHOLD_FACTOR if factor is None else float(factor)
    release_fraction = RELEASE_FRACTION if release_fraction is None else float(release_fraction)
    if not (0.0 < release_fraction <= 1.0):
        raise PhriError(
            f"release_fraction: must be in (0, 1], got {release_fraction}", arg="release_fraction"
        )
    defaults = phri.Controller(arm).settings
    k_i = np.asarray(DEFAULT_GAIN if gain is None else gain, dtype=np.float64)
    if not (k_i.ndim == 0 and math.isfinite(float(k_i)) and float(k_i) > 0.0):
        raise PhriError(f"gain: must be one finite number > 0 (1/s), got {gain!r}", arg="gain")
    estimator = {
        "estimator": defaults["estimator"],
        "estimator_gain": defaults["estimator_gain"],
        "min_force": defaults["min_force"],
    }
    t, q, tau = log.t, log.q, log.tau
    if velocity == "logged":
        if log.qd is None:
            raise PhriError(f'{log.source}: velocity="logged" but the log has no velocity')
        qd = log.qd
    else:
        qd = phri.zero_phase_velocity(t, q)
    contact = log.contact
    (start, end), how = choose_window(t, contact, window)
    inside = (t >= start) & (t < end)
    # The analysed span: the velocity estimate settles, the zero-phase filter's ends are poor.
    settle = min(SETTLE, 0.1 * (t[-1] - t[0]))
    span = (t >= t[0] + settle) & (t <= t[-1] - settle)
    free = contact_free(t, contact, CONTACT_MARGIN)
    evaluation = None if free is None else free & ~inside & span
    timing["prepare"] = time.perf_counter() - clock

    models: list[tuple[str, phri.PlanarArm, phri.JointFriction | None]] = [("nominal", arm, None)]
    ident = None
    fit: dict[str, np.ndarray] = {}
    if identify:
        clock = time.perf_counter()
        ident = phri.identify(
            arm,
            t[inside],
            q[inside],
            None if log.qd is None else log.qd[inside],
            tau[inside],
            torque=convention,
        )
        models.append(("identified", ident.arm, ident.friction))
        fit = _fit(arm, ident, t[inside], q[inside], tau[inside])
        timing["identify"] = time.perf_counter() - clock

    runs: dict[str, ResidualRun] = {}
    for name, model_arm, friction in models:
        clock = time.perf_counter()
        r = np.asarray(
            phri.replay_observer(
                model_arm, q, qd, tau, k_i, time=t, torque=convention, friction=friction
            )
        )
        skip = max(0.0, min(t[0] + settle - start, 0.5 * (end - start)))
        cal = calibrate_window(
            t, r, (start, end), factor=factor, release_fraction=release_fraction, skip=skip
        )
        replay = _replay(model_arm, q, r, cal, log.period, estimator, span)
        _false_alarms(cal, t, r, replay["active"], evaluation)
        rms_mask = evaluation if evaluation is not None and evaluation.any() else inside
        rms = np.sqrt(np.mean((r[rms_mask] - cal.bias) ** 2, axis=0))
        runs[name] = ResidualRun(name, model_arm, friction, r, cal, rms, replay)
        timing[f"replay_{name}"] = time.perf_counter() - clock

    used = "identified" if identify else "nominal"
    run = runs[used]
    detections = []
    for a, b in _edges(run.replay["active"]):
        valid = run.replay["est_valid"][a:b]
        f = np.hypot(run.replay["est_force"][a:b, 0], run.replay["est_force"][a:b, 1])
        overlap = None
        if contact is not None:
            lo, hi = t[a] - RELEASE_LAG, t[b - 1] + EARLY
            overlap = bool(np.any(contact[(t >= lo) & (t <= hi)]))
        links = run.replay["link"][a:b]
        links = links[links >= 0]
        detections.append(
            Detection(
                start=float(t[a]),
                end=float(t[b - 1]),
                link=int(np.bincount(links).argmax()) if len(links) else -1,
                peak=np.abs(run.residual[a:b]).max(axis=0),
                force=float(np.median(f[valid])) if valid.any() else math.nan,
                distance=float(np.median(run.replay["est_distance"][a:b][valid]))
                if valid.any()
                else math.nan,
                true_contact=overlap,
            )
        )
    truth = _truth(log, run, detections) if contact is not None else {}
    settings = {
        "torque": convention,
        "velocity": velocity,
        "observer_gain": float(k_i),
        "identify": identify,
        "factor": factor,
        "release_fraction": release_fraction,
        "estimator": estimator,
        "analysed_span_s": [float(t[0] + settle), float(t[-1] - settle)],
        "contact_margin_s": CONTACT_MARGIN,
    }
    return AnalysisResult(
        log=log,
        robot=robot,
        settings=settings,
        window=(start, end),
        window_how=how,
        evaluation=evaluation,
        span=span,
        velocity=np.asarray(qd),
        runs=runs,
        used=used,
        detections=detections,
        identification=ident,
        fit=fit,
        truth=truth,
        timing=timing,
    )


def _fit(
    arm: phri.PlanarArm, ident: phri.Identification, t: np.ndarray, q: np.ndarray, tau: np.ndarray
) -> dict[str, np.ndarray]:
    """Measured and modelled joint torques at the identification's rows (one every
    `decimation` samples of its grid): the models' inverse dynamics on the zero-phase q, qd,
    qdd (the identified one with its friction)."""
    v = np.asarray(phri.zero_phase_velocity(t, q))
    a = np.asarray(phri.zero_phase_velocity(t, v))
    step = max(int(ident.decimation), 1)
    trim = min(len(t) // 4, round(SETTLE / max(ident.dt, 1e-12)))
    rows = np.arange(trim, len(t) - trim, step)
    measured = tau[rows]
    model = np.array([ident.arm.inverse_dynamics(q[k], v[k], a[k]) for k in rows])
    model = model + np.asarray(ident.friction.torque(v[rows]))
    nominal = np.array([arm.inverse_dynamics(q[k], v[k], a[k]) for k in rows])
    return {"t": t[rows], "measured": measured, "identified": model, "nominal": nominal}


def _truth(log: RobotLog, run: ResidualRun, detections: list[Detection]) -> dict[str, Any]:
    """Hits, misses, delays and false detections against the known contacts; force errors
    against the measured force."""
    t = log.t
    contact = np.asarray(log.contact, dtype=bool)
    contacts = []
    onsets = np.array([d.start for d in detections])
    for a, b in _edges(contact):
        t0, t1 = float(t[a]), float(t[b - 1])
        hits = onsets[(onsets >= t0 - EARLY) & (onsets <= t1)]
        link = int(log.contact_link[a]) if log.contact_link is not None else None
        contacts.append(
            {
                "start": t0,
                "end": t1,
                "link": link,
                "detected": bool(len(hits)),
                "delay": float(hits[0] - t0) if len(hits) else None,
                "isolated_link": next(
                    (d.link for d in detections if len(hits) and d.start == hits[0]), None
                ),
            }
        )
    out: dict[str, Any] = {
        "contacts": contacts,
        "detected": sum(c["detected"] for c in contacts),
        "missed": sum(not c["detected"] for c in contacts),
        "false_detections": sum(1 for d in detections if d.true_contact is False),
    }
    if log.force is not None:
        rep = run.replay
        ok = rep["active"] & rep["est_valid"] & contact
        if ok.any():
            err = np.hypot(*(rep["est_force"][ok] - log.force[ok]).T)
            out["force_error_rms"] = float(np.sqrt(np.mean(err**2)))
            out["force_measured_rms"] = float(np.sqrt(np.mean(np.sum(log.force[ok] ** 2, axis=1))))
            out["force_error_samples"] = int(ok.sum())
    if log.contact_distance is not None and log.contact_link is not None:
        rep = run.replay
        ok = rep["active"] & rep["est_valid"] & contact & (rep["link"] == log.contact_link)
        if ok.any():
            out["distance_error_rms"] = float(
                np.sqrt(np.mean((rep["est_distance"][ok] - log.contact_distance[ok]) ** 2))
            )
    return out
