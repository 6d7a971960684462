"""The detection thresholds of a Monte Carlo sweep, one per sensors/friction pair of its spec
(`sweep_thresholds`), keyed by `setting_key`."""

from __future__ import annotations

import sys
from concurrent.futures import Executor, as_completed
from dataclasses import replace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the sweep's spec, read for its settings, residual, seed and factor
    from phri.safety.sweep.spec import SweepSpec

__all__ = [
    "CALIBRATION_FREE_S",
    "CALIBRATION_HOLDS",
    "CALIBRATION_HOLD_S",
    "progress_bar",
    "setting_key",
    "sweep_thresholds",
]


def progress_bar(total: int, desc: str, show: bool, initial: int = 0) -> Any:
    """A tqdm bar of `total` runs on stderr, or None when not shown."""
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="run", file=sys.stderr)


def setting_key(sensors: str, friction: str) -> str:
    """The key of a sensors/friction pair's thresholds: "sensors/friction"."""
    return f"{sensors}/{friction}"


#: Elbow angles (rad) of the calibration holds: the range the sweep's runs start and rest at.
CALIBRATION_HOLDS = (-1.2, -0.9, -0.6, 0.4, 0.7, 1.0)
#: Length (s) of the calibration's free-motion run (three periods of the calibration
#: trajectory) and of each static hold: long enough for the rate rule's windows (1 s each).
CALIBRATION_FREE_S = 30.0
CALIBRATION_HOLD_S = 10.0


def setting_thresholds(spec: SweepSpec, sensors: str, friction: str) -> list[float]:
    """The detection thresholds (N·m, per joint) of one sensors/friction pair of `spec`, by
    `sweep_thresholds`' rule: a task of its own, so that pairs calibrate in parallel. The
    calibration's controller is the runs' (`spec.controller` over the scenario's defaults,
    e.g. a residual generator's gains); its reaction and detection are off while it
    calibrates."""
    from phri import sim  # the simulated world (pymunk), only when a sweep calibrates

    from .rule import FALSE_ALARM_RATE
    from .simulated import calibrate_thresholds

    free = sim.free_motion(
        CALIBRATION_FREE_S,
        sensors=sensors,
        friction=friction,
        residual=spec.residual,
        seed=spec.seed + 7919,  # other noise than any run's
    )
    if spec.controller:  # the controller the runs use: its gains shape the residual's noise
        free = free.replace(controller=replace(free.controller, **dict(spec.controller)))
    cal = calibrate_thresholds(
        free,
        factor=spec.threshold_factor,
        hold_poses=[(0.0, elbow) for elbow in CALIBRATION_HOLDS],
        hold_duration=CALIBRATION_HOLD_S,
        mismatch=sorted({1.0 - spec.mismatch, 1.0 + spec.mismatch}),
        rate=FALSE_ALARM_RATE,
    )
    return [float(v) for v in cal.threshold]


def sweep_thresholds(
    spec: SweepSpec, *, progress: bool = False, executor: Executor | None = None
) -> dict[str, list[float]]:
    """The detection thresholds (N·m, per joint) for every sensors/friction pair of `spec`, by
    `calibrate_thresholds` (docs/calibration.md) over a `CALIBRATION_FREE_S` free-motion run on
    the calibration trajectory and `CALIBRATION_HOLD_S` static holds at the elbow angles
    `CALIBRATION_HOLDS` (a quantized encoder makes the computed-torque loop dither at rest: a
    noise the moving trajectory does not show), each with the simulated arm at 1 − mismatch
    and at 1 + mismatch: the larger of `spec.threshold_factor` × the peak |residual| (the peak
    rule) and the level the residual's noise crosses `FALSE_ALARM_RATE` times an hour in the
    worst of these runs (the rate rule: the peaks of noise grow with the hours watched, which
    a peak over seconds does not cover). Keys "sensors/friction" (`setting_key`), in the
    order of `spec.sensors` × `spec.friction`.

    `executor` (a `concurrent.futures` executor, e.g. the sweep's worker pool): the pairs
    calibrate as its tasks, in parallel; each pair's thresholds depend on the pair and `spec`
    alone, so they are the same either way."""
    pairs = [(s, f) for s in spec.sensors for f in spec.friction]
    bar = progress_bar(len(pairs), "calibrating", progress)
    out: dict[str, list[float]] = {}
    try:
        if executor is None:
            for sensors, friction in pairs:
                out[setting_key(sensors, friction)] = setting_thresholds(spec, sensors, friction)
                if bar is not None:
                    bar.update(1)
        else:
            tasks = [executor.submit(setting_thresholds, spec, s, f) for s, f in pairs]
            for _ in as_completed(tasks):
                if bar is not None:
                    bar.update(1)
            for (sensors, friction), task in zip(pairs, tasks, strict=True):
                out[setting_key(sensors, friction)] = task.result()
    finally:
        if bar is not None:
            bar.close()
    return out
