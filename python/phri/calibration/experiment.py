"""The detection thresholds of one experiment setup (`calibrate`, docs/calibration.md) and their
check on a free-motion run the calibration never saw (`validate`): the paper's experiments'
calibration, through `calibrate_thresholds` with the experiments' runs, holds and seeds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from phri import sim
from phri.replay import PAPER_GAIN, RELEASE_FRACTION, detect, replay_residuals, residual_specs

from .rule import THRESHOLD_FACTOR
from .simulated import calibrate_thresholds

if TYPE_CHECKING:  # the experiments' setup, read for its sensors, friction and name
    from phri.experiments.setups import Setup

__all__ = [
    "CALIBRATION_POSES",
    "CALIBRATION_SEED_OFFSET",
    "STARTUP",
    "Calibration",
    "Validation",
    "calibrate",
    "calibrate_on",
    "validate",
]

#: Start-up of a run that begins in motion, left out of the false-detection count (s).
STARTUP = 0.5
#: The calibration's runs draw their noise from `seed + CALIBRATION_SEED_OFFSET`, the validation
#: run from `seed + 1` and the experiments from `seed`: three independent draws.
CALIBRATION_SEED_OFFSET = 1000
#: The static holds of the calibration (rad): spread over the workspace, none at the experiment
#: pose (0, 0.6), so that the pre-contact hold of the experiments is data the calibration never
#: saw (at rest a quantized joint toggles between two counts, in a pattern set by where the pose
#: falls between counts).
CALIBRATION_POSES: tuple[tuple[float, float], ...] = (
    (0.3, 0.9),
    (-0.4, 1.4),
    (0.7, 0.35),
    (-0.8, 2.0),
)


@dataclass
class Calibration:
    """Detection thresholds of one setup (docs/calibration.md, see `calibrate`): per residual key
    (N·m, per joint); `log` is the free-motion run of `duration_s` (s), None in a copy made by
    `without_log`; `set_by_hold[key]` says per joint whether a static hold, not the free motion,
    set the threshold; `seed` is the noise seed of the calibration's runs, `hold_poses` (rad)
    and `hold_duration_s` (s) its static holds."""

    setup: Setup
    duration_s: float
    observer_gains: tuple[float, ...]
    thresholds: dict[str, np.ndarray]
    log: sim.Log | None
    set_by_hold: dict[str, np.ndarray]
    seed: int = 0
    hold_poses: tuple[tuple[float, ...], ...] = ()
    hold_duration_s: float = 0.0

    def without_log(self) -> Calibration:
        """This calibration without its free-motion log (`log` None): what detecting and
        recalibrating read (thresholds, gains, seed, holds), a few kB instead of the log's MB
        to send to another process."""
        return replace(self, log=None)

    def release(self, key: str) -> np.ndarray:
        """The release levels for residual `key` (N·m)."""
        return RELEASE_FRACTION * self.thresholds[key]


def _free_run(
    setup: Setup, duration: float, trajectory: str | sim.TrajectoryConfig, seed: int, name: str
) -> sim.Log:
    sc = sim.free_motion(
        duration,
        sensors=setup.sensors,
        friction=setup.friction,
        residual="error",
        trajectory=trajectory,
        seed=seed,
        threshold=1e9,
    )
    return sim.run(sc.replace(name=f"{name} {setup.name}"), progress=False)


def calibrate(
    setup: Setup,
    *,
    duration: float = 60.0,
    hold_duration: float = 5.0,
    observer_gains: Sequence[float] = (PAPER_GAIN, 50.0),
    seed: int = 0,
    hold_poses: Sequence[Sequence[float]] = CALIBRATION_POSES,
) -> Calibration:
    """Calibrates the thresholds of every residual of `setup` with `calibrate_thresholds`
    (docs/calibration.md): `THRESHOLD_FACTOR` × the largest |residual| per joint over a
    free-motion run of `duration` (s) on the calibration trajectory (`phri.sim.free_motion`) and
    over static holds of `hold_duration` (s) at `hold_poses` (rad; by default
    `CALIBRATION_POSES`, none at the experiment pose) without contact (at rest a quantized joint
    toggles between two counts, and the velocity pulses of those toggles are larger than
    anything the moving arm shows). Every run draws its noise from
    `seed + CALIBRATION_SEED_OFFSET`, independent of the experiments' (`seed`) and the
    validation's (`seed + 1`). The momentum residuals are replayed on the same runs. The first
    `STARTUP` s of each run are left out: the free motion starts moving, and the velocity
    estimate needs a few ticks to settle (with the low-pass velocity the K_I = 200 residual
    reaches ~135 N·m there)."""
    free = sim.free_motion(
        duration,
        sensors=setup.sensors,
        friction=setup.friction,
        residual="error",
        trajectory="calibration",
        seed=seed + CALIBRATION_SEED_OFFSET,
        threshold=1e9,
    ).replace(name=f"calibration {setup.name}")
    return calibrate_on(
        setup,
        free,
        duration=duration,
        hold_duration=hold_duration,
        observer_gains=observer_gains,
        seed=seed,
        hold_poses=hold_poses,
    )


@dataclass
class Validation:
    """False detections of every residual at `calibration`'s thresholds over a free-motion run
    on a different trajectory and jitter seed (`duration_s` s); `residuals` holds each residual
    of that run, (T, n) in N·m, keyed like the thresholds."""

    setup: Setup
    duration_s: float
    false_detections: dict[str, int]
    peak_ratio: dict[str, np.ndarray]
    log: sim.Log
    residuals: dict[str, np.ndarray]


def calibrate_on(
    setup: Setup,
    free: sim.Scenario,
    *,
    duration: float,
    hold_duration: float,
    observer_gains: Sequence[float],
    seed: int,
    hold_poses: Sequence[Sequence[float]],
) -> Calibration:
    """The `Calibration` of `setup` from its calibration run `free` (a contact-free scenario of
    `duration` s, noise seed `seed + CALIBRATION_SEED_OFFSET`) and static holds of
    `hold_duration` (s) at `hold_poses` (rad): `calibrate_thresholds` at `THRESHOLD_FACTOR`
    with `STARTUP` left out, the momentum residuals at `observer_gains` replayed. `calibrate`
    uses it for the default arm, the robustness cases for other arms."""
    poses = tuple(tuple(float(v) for v in p) for p in hold_poses)
    cal = calibrate_thresholds(
        free,
        factor=THRESHOLD_FACTOR,
        residuals=residual_specs(tuple(observer_gains)),
        hold_poses=list(poses),
        hold_duration=hold_duration,
        skip=STARTUP,
        mismatch=(),
    )
    moving, *holds = cal.peaks
    return Calibration(
        setup,
        float(duration),
        tuple(float(g) for g in observer_gains),
        cal.thresholds,
        cal.log,
        {k: np.max([h[k] for h in holds], axis=0) >= moving[k] for k in moving}
        if holds
        else {k: np.zeros_like(v, dtype=bool) for k, v in moving.items()},
        seed + CALIBRATION_SEED_OFFSET,
        poses,
        float(hold_duration),
    )


def validate(calibration: Calibration, *, duration: float = 60.0, seed: int = 1) -> Validation:
    """Counts detections (all false: there is no contact) of each residual over a free-motion
    run on the validation trajectory, after its first `STARTUP` s (the run starts in motion and
    the velocity estimate and observer need a few ticks to settle); `peak_ratio` is max|r| /
    threshold per joint over the same part."""
    setup = calibration.setup
    log = _free_run(setup, duration, "validation", seed, "validation")
    arm = sim.RobotConfig().build()
    res = replay_residuals(arm, log, residual_specs(calibration.observer_gains))
    skip = round(STARTUP / float(log.meta["dt"]))
    false: dict[str, int] = {}
    ratio: dict[str, np.ndarray] = {}
    for k, r in res.items():
        thr = calibration.thresholds[k]
        false[k] = detect(r, thr, calibration.release(k)).count(skip)
        ratio[k] = np.max(np.abs(r[skip:]), axis=0) / thr
    return Validation(setup, float(duration), false, ratio, log, res)
