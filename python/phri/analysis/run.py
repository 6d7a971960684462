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
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import phri
from phri import PhriError
from phri.calibration import (
    CONTACT_MARGIN,
    THRESHOLD_FACTOR,
    LogCalibration,
    calibrate_window,
    choose_window,
    contact_free,
    contact_suspects,
)
from phri.io import PlanarRobot, RobotLog, RobotProfile
from phri.replay import RELEASE_FRACTION

from .gain import GUIDE_DURATION, GainGuidance, gain_guidance
from .rigid import check_rigid_fit
from .velocity import VELOCITIES, joint_velocity

__all__ = ["DEFAULT_GAIN", "VELOCITIES", "AnalysisResult", "Detection", "ResidualRun", "analyze"]

#: The observer gain K_I (1/s) of an analysis. Offline, with the zero-phase velocity, the
#: observer's residual is left with the velocity estimate's error times K_I M: on the simulated
#: arm with paper-like sensors, after identification, 0.26 / 0.05 N·m RMS at the controller's
#: 200 1/s and 0.10 / 0.02 at 50 1/s, where the nominal model gives 1.3 / 0.37 at both. 50 1/s
#: (a 20 ms time constant) keeps what identification buys (13–18× less residual instead of
#: 5–9×) at the price of a 15 ms later detection.
DEFAULT_GAIN = 50.0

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
        warnings: what the analysis did although it looked wrong (a forced calibration).
        gain_guidance: the observer gain chosen from the calibration window's noise for the
            smallest contact of `contact_duration` (`phri.analysis.gain_guidance`; None with a
            profile, which calibrated none).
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
    warnings: list[str] = field(default_factory=list)
    gain_guidance: GainGuidance | None = None

    @property
    def run(self) -> ResidualRun:
        """The run that drives detection."""
        return self.runs[self.used]

    def profile(self, *, torque_limits: Any = None, date: str | None = None) -> RobotProfile:
        """A robot profile (`phri.io.RobotProfile`) of what this analysis found: the model
        and friction of the run used, the log-to-arm map, the calibrated bias, thresholds and
        release levels with their provenance (the calibration log, window, `date`, phri's
        version, the model). `torque_limits`: the motors' (N·m, one or one per joint)."""
        run = self.run
        cal = run.calibration
        n = self.robot.n
        limits = None
        if torque_limits is not None:
            limits = np.broadcast_to(np.asarray(torque_limits, dtype=np.float64), (n,))
        provenance = {
            "log": self.settings["calibrated_on"],
            "window": [float(cal.window[0]), float(cal.window[1])],
            "date": date or "undated",
            "phri_version": phri.__version__,
            "model": self.used,
            "factor": float(cal.factor),
        }
        return RobotProfile(
            robot=PlanarRobot(
                arm=run.arm,
                joint_names=self.robot.joint_names,
                signs=self.robot.signs,
                offsets=self.robot.offsets,
                source=self.robot.source,
            ),
            friction=run.friction,
            torque_limits=None if limits is None else tuple(float(x) for x in limits),
            observer_gain=float(self.settings["observer_gain"]),
            velocity=self.settings["velocity"],
            torque=self.settings["torque"],
            bias=tuple(float(x) for x in cal.bias),
            thresholds=tuple(float(x) for x in cal.thresholds),
            release=tuple(float(x) for x in cal.release),
            provenance=provenance,
            source="analysis",
        )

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
            "warnings": list(self.warnings),
            "gain_guidance": None if self.gain_guidance is None else self.gain_guidance.to_dict(),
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
    robot: PlanarRobot | phri.PlanarArm | None = None,
    *,
    identify: bool = False,
    window: tuple[float, float] | None = None,
    gain: float | None = None,
    velocity: str | None = None,
    torque: str | None = None,
    factor: float | None = None,
    release_fraction: float | None = None,
    calibrate_on: RobotLog | None = None,
    force_calibration: bool = False,
    profile: RobotProfile | None = None,
    contact_duration: float = GUIDE_DURATION,
    levels: Mapping[str, Any] | None = None,
) -> AnalysisResult:
    """Replays, calibrates, detects and estimates on a recorded log (see the module).

    Args:
        log: the recorded run (`phri.io.read_log`).
        robot: the robot (`phri.io.load_robot`) or a `phri.PlanarArm` whose joints are the
            log's as they are; None with a `profile` (the profile's robot).
        identify: identify the model and the friction on the calibration window first, and
            detect with them (the nominal model's residual is kept for the comparison).
        window: the contact-free calibration window (start, end) in s, of `calibrate_on` when
            given; default: chosen (`phri.calibration.choose_window`). A window past the log's
            ends is clipped to them (with a note in `window_how`).
        gain: the observer gain K_I (1/s); default the profile's, else `DEFAULT_GAIN`.
        velocity: "zero-phase" (default, or the profile's: `phri.zero_phase_velocity` of q,
            no lag, offline),
            "causal" (`causal_velocity`: the simulated controller's tracking loop, what an
            online observer would have) or "logged" (the log's qd).
        torque: "held" or "sampled" when the log does not say (overrides it when it does).
        factor: the calibration rule's margin (default `phri.calibration.THRESHOLD_FACTOR`);
            release_fraction: release = this × threshold (default the experiments').
        calibrate_on: another log of the same robot to identify and calibrate on (its
            contact-free window); `log` is then judged as a whole.
        force_calibration: calibrate even where the window looks like contact (a residual
            step, `contact_suspects`; a warning in `warnings`) instead of refusing.
        levels: the detection levels of the controller that recorded the log (a momentum
            residual: ``log.meta["detector"]`` of a bag phri wrote, `phri.io.detector_levels`):
            they judge the log instead of a calibration, their observer gain is the default
            `gain`, and the false alarms are counted over the whole contact-free part.
        profile: a robot profile (`phri.io.load_profile`): its model, friction, bias and
            thresholds are used as they are (no identification, no calibration).
        contact_duration: the duration (s) of the smallest contact to detect, which the
            reported gain guidance is chosen for (`gain_guidance`).
    """
    timing: dict[str, float] = {}
    clock = time.perf_counter()
    if profile is not None:
        if robot is not None:
            raise PhriError("robot: give a robot or a profile (which holds one), not both")
        if identify or calibrate_on is not None or window is not None:
            raise PhriError(
                "profile: it holds the model and the thresholds; identify, window and "
                "calibrate_on do not apply"
            )
        robot = profile.robot
    if robot is None:
        raise PhriError("robot: required (a PlanarRobot, a PlanarArm or a profile)")
    if isinstance(robot, phri.PlanarArm):
        robot = PlanarRobot(arm=robot, source="arm")
    log = robot.adapt(log)
    cal_log = log if calibrate_on is None else robot.adapt(calibrate_on)
    arm = robot.arm
    stated = torque or (profile.torque if profile is not None else None)
    convention = stated or log.torque
    if convention is None:
        raise PhriError(
            f"{log.source}: the log does not say what its torque samples mean: give torque "
            '"held" (a commanded torque, applied over each period) or "sampled" (a measured '
            "torque)"
        )
    if convention not in ("held", "sampled"):
        raise PhriError(f'torque: expected "held" or "sampled", got {convention!r}', arg="torque")
    cal_convention = stated or cal_log.torque or convention
    if velocity is None:
        velocity = profile.velocity if profile is not None else VELOCITIES[0]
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
    if levels is not None:
        levels = _recorded_levels(levels, profile, arm.n)
    if gain is None:
        gain = profile.observer_gain if profile is not None else None
        if levels is not None:
            gain = levels["observer_gain"][0]
        gain = DEFAULT_GAIN if gain is None else gain
    k_i = np.asarray(gain, dtype=np.float64)
    if not (k_i.ndim == 0 and math.isfinite(float(k_i)) and float(k_i) > 0.0):
        raise PhriError(f"gain: must be one finite number > 0 (1/s), got {gain!r}", arg="gain")
    estimator = {
        "estimator": defaults["estimator"],
        "estimator_gain": defaults["estimator_gain"],
        "min_force": defaults["min_force"],
    }
    t, q, tau = log.t, log.q, log.tau
    qd = joint_velocity(log, velocity)
    separate = cal_log is not log
    ct, cq, ctau = cal_log.t, cal_log.q, cal_log.tau
    cqd = joint_velocity(cal_log, velocity) if separate else qd
    contact = log.contact
    warnings: list[str] = []
    if profile is not None:
        (start, end) = profile.window
        how = f"the profile's ({profile.source}): {profile.provenance_line()}"
    elif levels is not None:
        # nothing is calibrated; a contact-free window, if there is one, guides the gain
        try:
            (start, end), _ = choose_window(ct, cal_log.contact, window)
        except PhriError:
            start = end = float(ct[0])
        how = "none: the levels of the controller that recorded the log (its phri.detector)"
    else:
        (start, end), how = choose_window(ct, cal_log.contact, window)
        if separate:
            how = f"on {cal_log.source}: {how}"
    # The analysed span: the velocity estimate settles, the zero-phase filter's ends are poor.
    settle = min(SETTLE, 0.1 * (t[-1] - t[0]))
    span = (t >= t[0] + settle) & (t <= t[-1] - settle)
    c_settle = min(SETTLE, 0.1 * (ct[-1] - ct[0]))
    inside = (ct >= start) & (ct < end)
    free = contact_free(t, contact, CONTACT_MARGIN)
    if free is None:
        evaluation = None
    elif separate or profile is not None or levels is not None:
        evaluation = free & span
    else:
        evaluation = free & ~inside & span
    timing["prepare"] = time.perf_counter() - clock

    if profile is not None:
        models: list[tuple[str, phri.PlanarArm, phri.JointFriction | None]] = [
            ("profile", arm, profile.friction)
        ]
    else:
        models = [("nominal", arm, None)]
    ident = None
    fit: dict[str, np.ndarray] = {}
    if identify:
        clock = time.perf_counter()
        nominal = np.asarray(
            phri.replay_observer(
                arm, cq, cqd, ctau, k_i, time=ct, torque=cal_convention, friction=None
            )
        )
        check_rigid_fit(
            ctau[inside], nominal[inside], source=cal_log.source, joints=robot.joint_names
        )
        ident = phri.identify(
            arm,
            ct[inside],
            cq[inside],
            None if cal_log.qd is None else cal_log.qd[inside],
            ctau[inside],
            torque=cal_convention,
        )
        models.append(("identified", ident.arm, ident.friction))
        fit = _fit(arm, ident, ct[inside], cq[inside], ctau[inside])
        timing["identify"] = time.perf_counter() - clock
    used = models[-1][0]

    runs: dict[str, ResidualRun] = {}
    for name, model_arm, friction in models:
        clock = time.perf_counter()
        r = np.asarray(
            phri.replay_observer(
                model_arm, q, qd, tau, k_i, time=t, torque=convention, friction=friction
            )
        )
        if profile is not None:
            cal = _profile_calibration(profile, factor)
        elif levels is not None:
            cal = LogCalibration(
                window=(start, end),
                bias=np.zeros(arm.n),
                peaks=np.full(arm.n, math.nan),
                thresholds=np.asarray(levels["threshold"]),
                release=np.asarray(levels["release"]),
                factor=math.nan,
            )
        else:
            r_cal = r
            if separate:
                r_cal = np.asarray(
                    phri.replay_observer(
                        model_arm,
                        cq,
                        cqd,
                        ctau,
                        k_i,
                        time=ct,
                        torque=cal_convention,
                        friction=friction,
                    )
                )
            skip = max(0.0, min(ct[0] + c_settle - start, 0.5 * (end - start)))
            if name == used and cal_log.contact is None:
                suspects = contact_suspects(
                    ct, r_cal, (start, end), skip=skip, joints=robot.joint_names
                )
                if suspects:
                    message = (
                        f"{cal_log.source}, {start:g}–{end:g} s, looks like contact: "
                        f"{'; '.join(suspects)}"
                    )
                    if not force_calibration:
                        raise PhriError(
                            f"calibration window: {message}; calibrate elsewhere (window=…, or "
                            "calibrate_on= another log) or force it (force_calibration=True)"
                        )
                    warnings.append(
                        f"calibration window {message} (calibrated there anyway: forced)"
                    )
            cal = calibrate_window(
                ct,
                r_cal,
                (start, end),
                factor=factor,
                release_fraction=release_fraction,
                skip=skip,
            )
        replay = _replay(model_arm, q, r, cal, log.period, estimator, span)
        _false_alarms(cal, t, r, replay["active"], evaluation)
        if evaluation is not None and evaluation.any():
            rms_mask = evaluation
        elif separate or profile is not None or levels is not None:
            rms_mask = span
        else:
            rms_mask = inside
        rms = np.sqrt(np.mean((r[rms_mask] - cal.bias) ** 2, axis=0))
        runs[name] = ResidualRun(name, model_arm, friction, r, cal, rms, replay)
        timing[f"replay_{name}"] = time.perf_counter() - clock

    run = runs[used]
    guidance = None
    if profile is None and end > start:
        clock = time.perf_counter()
        guidance = gain_guidance(
            run.arm,
            run.friction,
            ct,
            cq,
            cqd,
            ctau,
            torque=cal_convention,
            window=(start, end),
            skip=max(0.0, min(ct[0] + c_settle - start, 0.5 * (end - start))),
            factor=factor,
            release_fraction=release_fraction,
            duration=contact_duration,
        )
        timing["gain_guidance"] = time.perf_counter() - clock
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
        "calibrated_on": cal_log.source,
        "force_calibration": force_calibration,
        # where the detection levels came from
        "levels": "profile"
        if profile is not None
        else ("recorded" if levels is not None else "calibrated"),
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
        warnings=warnings,
        gain_guidance=guidance,
    )


def _recorded_levels(
    levels: Mapping[str, Any], profile: RobotProfile | None, n: int
) -> dict[str, Any]:
    """`levels` checked for `analyze`: a momentum residual, n joints, one observer gain."""
    from phri.io import detector_levels

    if profile is not None:
        raise PhriError("levels: a profile holds its own levels; give one or the other")
    out = detector_levels(dict(levels), n, "levels")
    if out["residual"] != "momentum":
        raise PhriError(
            f"levels: the recording controller's residual is {out['residual']!r}; the analysis "
            "replays the momentum observer, so it calibrates instead (give no levels)"
        )
    if len(set(out["observer_gain"])) != 1:
        raise PhriError("levels.observer_gain: differs per joint; the analysis takes one (gain=)")
    return out


def _profile_calibration(profile: RobotProfile, factor: float) -> LogCalibration:
    """The calibration a profile holds."""
    if profile.thresholds is None or profile.release is None:
        raise PhriError(f"{profile.source}: the profile holds no thresholds (detection.thresholds)")
    n = profile.robot.n
    return LogCalibration(
        window=profile.window,
        bias=np.asarray(profile.bias if profile.bias is not None else (0.0,) * n),
        peaks=np.full(n, math.nan),
        thresholds=np.asarray(profile.thresholds),
        release=np.asarray(profile.release),
        factor=factor,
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
