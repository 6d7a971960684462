"""Detection thresholds calibrated through simulated runs without contact
(`calibrate_thresholds`, docs/calibration.md): `factor` × the largest |residual| per joint over
a free-motion run of the scenario and, optionally, static holds at given poses, each run
optionally repeated at uniform model-mismatch scales, the first `skip` seconds of every run
left out. Every caller states its options: `phri.calibration.calibrate` (the paper's
experiments), `phri.calibration.sweep_thresholds` (the Monte Carlo sweep), or the defaults (one
free-motion run of the scenario as it is).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from phri import PhriError
from phri.io import Log
from phri.replay import ResidualSpec, replay_residuals
from phri.sim import ModelMismatch, Scenario, TrajectoryConfig, WorldConfig, run
from phri.sim.config import ScalarOrVec

from .rule import THRESHOLD_FACTOR, peak_thresholds, rate_levels

__all__ = ["MismatchScale", "ThresholdCalibration", "calibrate_thresholds"]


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
        rate: the false-alarm rate (per hour) of the rate rule, or None (the peak rule alone).
        levels: per run, per residual key, the rate rule's level of each joint (N·m; empty
            without `rate`).
    """

    thresholds: dict[str, np.ndarray]
    peaks: list[dict[str, np.ndarray]]
    runs: list[str]
    log: Log
    factor: float
    rate: float | None = None
    levels: list[dict[str, np.ndarray]] = field(default_factory=list)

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
    rate: float | None = None,
    progress: bool | None = False,
) -> ThresholdCalibration:
    """Detection thresholds from runs without contact: `factor` × the largest |residual| per
    joint (N·m) over every run (the peak rule) or, with `rate` (false alarms per hour), the
    larger of that and the largest over the runs of the level the residual's noise crosses at
    `rate` (the rate rule, `phri.calibration.rule.rate_levels`).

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
    if rate is not None and not (
        isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0.0
    ):
        raise PhriError(f"rate: must be finite and > 0 (per hour), got {rate!r}", arg="rate")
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
    levels: list[dict[str, np.ndarray]] = []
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
        if rate is not None:
            dt = float(log.meta["dt"])
            levels.append({k: rate_levels(r[k0:], dt, rate) for k, r in residual.items()})
    assert first is not None
    thresholds = {k: peak_thresholds([p[k] for p in peaks], factor) for k in peaks[0]}
    if rate is not None:
        thresholds = {
            k: np.maximum(v, np.max([lv[k] for lv in levels], axis=0))
            for k, v in thresholds.items()
        }
    return ThresholdCalibration(
        thresholds, peaks, [name for name, _ in runs], first, factor, rate, levels
    )
