"""Residuals of recorded runs and the detection thresholds calibrated from them.

`calibrate_thresholds` is the package's one threshold calibration (docs/calibration.md): `factor` ×
the largest |residual| per joint over runs without contact — a free-motion run of the scenario and,
optionally, static holds at given poses — each run optionally repeated at uniform model-mismatch
scales, the first `skip` seconds of every run left out. Every caller states its options:
`phri.experiments.calibrate` (the paper's experiments), `phri.safety.sweep.calibrate` (the Monte
Carlo sweep), or the defaults (one free-motion run of the scenario as it is).

`ResidualSpec` names one estimate of tau_ext and `replay_residuals` reads or replays it from a
log: the controller's own residuals are logged every tick, and a momentum observer at any other
gain is replayed over the logged sensors with `phri.replay_observer`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

import phri
from phri import PhriError
from phri.io import Log

from .config import ScalarOrVec, Scenario, TrajectoryConfig, WorldConfig
from .loop import run
from .world import ModelMismatch

__all__ = [
    "THRESHOLD_FACTOR",
    "MismatchScale",
    "ResidualSpec",
    "ThresholdCalibration",
    "calibrate_thresholds",
    "controller_friction",
    "count_detections",
    "peak_thresholds",
    "replay_residuals",
]

#: The calibration rule's margin over the largest residual seen without contact.
THRESHOLD_FACTOR = 1.25


def peak_thresholds(peaks: Sequence[np.ndarray], factor: float = THRESHOLD_FACTOR) -> np.ndarray:
    """The calibration rule (docs/calibration.md): `factor` × the largest of `peaks` per joint
    (N·m), where each entry of `peaks` is the largest |r_i| of one contact-free run."""
    if not (math.isfinite(factor) and factor > 0.0):
        raise PhriError(f"factor: must be finite and > 0, got {factor}", arg="factor")
    return factor * np.max(np.asarray(peaks, dtype=np.float64), axis=0)


@dataclass(frozen=True)
class ResidualSpec:
    """One estimate of tau_ext.

    Attributes:
        key: identifier in results and metrics ("error", "momentum200", "momentum50", ...).
        kind: "error" (M K_P (q − q_ref), paper eq. 7) or "momentum" (paper eqs. 3–5).
        gain: the observer gain K_I (1/s) of a replayed momentum observer; None for "error" and
            for the controller's own momentum residual (as logged).
    """

    key: str
    kind: str
    gain: float | None = None

    @property
    def label(self) -> str:
        """Legend text, e.g. "momentum K_I=200"."""
        if self.kind == "error":
            return "error-based (K_P)"
        if self.gain is None:
            return "momentum (the controller's K_I)"
        return f"momentum K_I={self.gain:g}"


def controller_friction(log: Log) -> phri.JointFriction | None:
    """The joint friction the controller's model of a simulated run knew
    (``controller.friction`` of the scenario in ``log.meta``), or None (none, or not a
    simulation log)."""
    data = log.meta.get("scenario")
    if not isinstance(data, dict):
        return None
    sc = Scenario.from_dict(data)
    f = sc.controller.friction
    return None if f is None else f.build(sc.robot.n)


def replay_residuals(
    arm: phri.PlanarArm,
    log: Log,
    specs: Sequence[ResidualSpec],
    *,
    friction: phri.JointFriction | str | None = "controller",
) -> dict[str, np.ndarray]:
    """Every residual of `specs` for a logged run, (T, n) in N·m, keyed by `ResidualSpec.key`.

    "error": the controller's own error residual (`log.r_error`, computed in Rust each tick from
    the measured q and the tracked reference). "momentum" with a gain: `phri.replay_observer`
    over the measured q, qd and the applied torque (tau[k] acts from tick k to k + 1), dt from
    the log, the joint friction `friction` subtracted from the torque (default "controller":
    the friction the run's controller knew, `controller_friction`, as its own observer does;
    None: none); without a gain: the controller's own (`log.r_momentum`). `arm` is the model
    the observer uses (the run's ``robot``, not its ``plant``).
    """
    dt = float(log.meta["dt"])
    if isinstance(friction, str):
        if friction != "controller":
            raise PhriError(
                f"friction: expected 'controller', None or a JointFriction, got {friction!r}"
            )
        friction = controller_friction(log)
    out: dict[str, np.ndarray] = {}
    for s in specs:
        if s.kind == "error":
            out[s.key] = np.asarray(log.r_error, dtype=np.float64)
        elif s.gain is None:
            out[s.key] = np.asarray(log.r_momentum, dtype=np.float64)
        else:
            out[s.key] = np.asarray(
                phri.replay_observer(
                    arm, log.q_meas, log.qd_meas, log.tau_applied, s.gain, dt, friction=friction
                )
            )
    return out


def count_detections(log: Log) -> int:
    """Number of detections in a log: rising edges of `detected` (including one at tick 0)."""
    d = np.asarray(log["detected"], dtype=bool)
    if d.size == 0:
        return 0
    return int(d[0]) + int(np.count_nonzero(d[1:] & ~d[:-1]))


@dataclass
class ThresholdCalibration:
    """The result of `calibrate_thresholds`.

    Attributes:
        thresholds: per residual key, the calibrated threshold of each joint (N·m).
        peaks: per run (in `runs` order), per residual key, the largest |residual| of each
            joint after the skipped start (N·m).
        runs: what each run was ("free motion", "hold (0, 0.6)", with " ×s" for a mismatch
            scale s).
        log: the first run (free motion at the first mismatch scale).
        factor: the factor on the peaks.
    """

    thresholds: dict[str, np.ndarray]
    peaks: list[dict[str, np.ndarray]]
    runs: list[str]
    log: Log
    factor: float

    @property
    def threshold(self) -> np.ndarray:
        """The thresholds (N·m, per joint) when one residual was calibrated (the default: the
        scenario controller's own)."""
        if len(self.thresholds) != 1:
            raise PhriError(
                f"calibration: {len(self.thresholds)} residuals were calibrated "
                f"({list(self.thresholds)}); read `thresholds[key]`",
                arg="calibration",
            )
        return next(iter(self.thresholds.values()))


#: One entry of `calibrate_thresholds`' `mismatch`: a factor on every link, one per link, or
#: a `ModelMismatch` (per-link factors of mass, inertia and centre of mass apart).
MismatchScale = float | Sequence[float] | ModelMismatch


def _label(scale: MismatchScale) -> str:
    if isinstance(scale, ModelMismatch):
        return f"(mass {scale.mass}, inertia {scale.inertia}, com {scale.com})"
    if np.isscalar(scale):
        return f"{float(scale):g}"  # type: ignore[arg-type]
    return "(" + ", ".join(f"{float(v):g}" for v in scale) + ")"  # type: ignore[union-attr]


def _scaled_world(world: WorldConfig, scale: MismatchScale) -> WorldConfig:
    """`world` with its mismatch factors multiplied by `scale` (per link where either is)."""
    mm = scale if isinstance(scale, ModelMismatch) else ModelMismatch(scale, scale, scale)

    def times(base: ScalarOrVec, by: float | Sequence[float]) -> ScalarOrVec:
        try:
            v = np.asarray(base, dtype=np.float64) * np.asarray(by, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise PhriError(
                f"mismatch: {scale!r} is not a factor or one factor per link ({exc})"
            ) from None
        if v.ndim > 1 or not np.all(np.isfinite(v) & (v > 0)):
            raise PhriError(
                f"mismatch: expected finite factors > 0, one or one per link, got {scale!r}"
            )
        return float(v) if v.ndim == 0 else tuple(float(x) for x in v)

    return replace(
        world,
        mismatch_mass=times(world.mismatch_mass, mm.mass),
        mismatch_inertia=times(world.mismatch_inertia, mm.inertia),
        mismatch_com=times(world.mismatch_com, mm.com),
    )


def calibrate_thresholds(
    scenario: Scenario,
    *,
    factor: float = THRESHOLD_FACTOR,
    residuals: Sequence[ResidualSpec] | None = None,
    hold_poses: Sequence[Sequence[float]] = (),
    hold_duration: float | None = None,
    skip: float = 0.0,
    mismatch: Sequence[MismatchScale] = (),
    progress: bool | None = False,
) -> ThresholdCalibration:
    """Detection thresholds from runs without contact: `factor` × the largest |residual| per
    joint (N·m) over every run.

    The runs are `scenario` with the human removed, no reaction and detection disabled (its
    free motion), then one static hold of `hold_duration` s (default: the scenario's duration)
    at each of `hold_poses` (rad) with the same settings and seed: at rest a quantized joint
    toggles between two counts, and the velocity pulses of those toggles can exceed anything
    the moving arm shows. With `mismatch` scales, every run is repeated with the simulated
    arm's masses, inertias and centres of mass scaled by each (the thresholds then cover
    that model error): an entry is one factor for every link, one factor per link, or a
    `phri.sim.ModelMismatch` (per-link factors of mass, inertia and centre of mass apart), and
    multiplies the scenario's own mismatch factors (per-link ones are kept, not overwritten).
    The first `skip` seconds of every run are left out (a run that starts in motion needs a
    few ticks for the velocity estimate to settle).

    `residuals` (default: the controller's own residual, keyed "error" or "momentum") are read
    or replayed from each run's log (`replay_residuals`).
    """
    if not (math.isfinite(factor) and factor > 0.0):
        raise PhriError(f"factor: must be finite and > 0, got {factor}", arg="factor")
    if not (math.isfinite(skip) and skip >= 0.0):
        raise PhriError(f"skip: must be finite and ≥ 0, got {skip}", arg="skip")
    free = scenario.replace(
        hand=None,
        obstacles=(),
        controller=replace(
            scenario.controller,
            reaction="none",
            threshold=1e9,
            release=None,
            norm_threshold=None,
            norm_release=None,
            kc=None,
        ),
    )
    runs = [("free motion", free)] + [
        (
            f"hold ({', '.join(f'{v:g}' for v in pose)})",
            free.replace(
                duration=free.duration if hold_duration is None else hold_duration,
                trajectory=TrajectoryConfig(kind="hold", position=tuple(pose)),
            ),
        )
        for pose in hold_poses
    ]
    if mismatch:
        runs = [
            (f"{name} ×{_label(scale)}", sc.replace(world=_scaled_world(sc.world, scale)))
            for scale in mismatch
            for name, sc in runs
        ]
    arm = free.robot.build()  # the controller's model: what the replayed observers use
    peaks: list[dict[str, np.ndarray]] = []
    first: Log | None = None
    for _, sc in runs:
        log = run(sc, progress=progress)
        first = log if first is None else first
        specs = residuals
        if specs is None:
            kind = str(log.meta["residual"])
            specs = (ResidualSpec(kind, kind),)
        k0 = round(skip / float(log.meta["dt"]))
        residual = replay_residuals(arm, log, specs)
        peaks.append({k: np.max(np.abs(r[k0:]), axis=0) for k, r in residual.items()})
    assert first is not None
    thresholds = {k: peak_thresholds([p[k] for p in peaks], factor) for k in peaks[0]}
    return ThresholdCalibration(thresholds, peaks, [name for name, _ in runs], first, factor)
