"""The detection thresholds of a Monte Carlo sweep, one per sensors/friction pair of its spec
(`sweep_thresholds`), keyed by `setting_key`."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the sweep's spec, read for its settings, residual, seed and factor
    from phri.safety.sweep.spec import SweepSpec

__all__ = ["CALIBRATION_HOLDS", "progress_bar", "setting_key", "sweep_thresholds"]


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


def sweep_thresholds(spec: SweepSpec, *, progress: bool = False) -> dict[str, list[float]]:
    """The detection thresholds (N·m, per joint) for every sensors/friction pair of `spec`, by
    `calibrate_thresholds` (docs/calibration.md): `spec.threshold_factor` × the peak |residual|
    of a 5 s free-motion run on the calibration trajectory and of 2 s static holds at the elbow
    angles `CALIBRATION_HOLDS` (a quantized encoder makes the computed-torque loop dither at
    rest: a noise the moving trajectory does not show), the maximum over the simulated arm at
    1 − mismatch and at 1 + mismatch. Keys "sensors/friction" (`setting_key`)."""
    from phri import sim  # the simulated world (pymunk), only when a sweep calibrates

    from .simulated import calibrate_thresholds

    out: dict[str, list[float]] = {}
    pairs = [(s, f) for s in spec.sensors for f in spec.friction]
    bar = progress_bar(len(pairs), "calibrating", progress)
    for sensors, friction in pairs:
        free = sim.free_motion(
            5.0,
            sensors=sensors,
            friction=friction,
            residual=spec.residual,
            seed=spec.seed + 7919,  # other noise than any run's
        )
        cal = calibrate_thresholds(
            free,
            factor=spec.threshold_factor,
            hold_poses=[(0.0, elbow) for elbow in CALIBRATION_HOLDS],
            hold_duration=2.0,
            mismatch=sorted({1.0 - spec.mismatch, 1.0 + spec.mismatch}),
        )
        out[setting_key(sensors, friction)] = [float(v) for v in cal.threshold]
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return out
