"""The detection thresholds of a sweep, one per sensors/friction pair of its spec."""

from __future__ import annotations

import sys
from typing import Any

from .spec import SweepSpec

__all__ = ["CALIBRATION_HOLDS", "calibrate"]


def _bar(total: int, desc: str, show: bool, initial: int = 0) -> Any:
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="run", file=sys.stderr)


def _config_key(sensors: str, friction: str) -> str:
    return f"{sensors}/{friction}"


#: Elbow angles (rad) of the calibration holds: the range the sweep's runs start and rest at.
CALIBRATION_HOLDS = (-1.2, -0.9, -0.6, 0.4, 0.7, 1.0)


def calibrate(spec: SweepSpec, *, progress: bool = False) -> dict[str, list[float]]:
    """The detection thresholds (N·m, per joint) for every sensors/friction pair of `spec`, by
    `phri.sim.calibrate_thresholds` (docs/calibration.md):
    `spec.threshold_factor` × the peak |residual| of a 5 s free-motion run on the calibration
    trajectory and of 2 s static holds at the elbow angles `CALIBRATION_HOLDS` (a quantized
    encoder makes the computed-torque loop dither at rest: a noise the moving trajectory does
    not show), the maximum over the simulated arm at 1 − mismatch and at 1 + mismatch.
    Keys "sensors/friction"."""
    from phri import sim

    out: dict[str, list[float]] = {}
    pairs = [(s, f) for s in spec.sensors for f in spec.friction]
    bar = _bar(len(pairs), "calibrating", progress)
    for sensors, friction in pairs:
        free = sim.free_motion(
            5.0,
            sensors=sensors,
            friction=friction,
            residual=spec.residual,
            seed=spec.seed + 7919,  # other noise than any run's
        )
        cal = sim.calibrate_thresholds(
            free,
            factor=spec.threshold_factor,
            hold_poses=[(0.0, elbow) for elbow in CALIBRATION_HOLDS],
            hold_duration=2.0,
            mismatch=sorted({1.0 - spec.mismatch, 1.0 + spec.mismatch}),
        )
        out[_config_key(sensors, friction)] = [float(v) for v in cal.threshold]
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return out
