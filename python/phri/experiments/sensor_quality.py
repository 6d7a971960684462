"""Residual noise without contact per sensor set and observer gain: what sensor quality and K_I
buy (`sensor_quality_table`; the table as text is `phri.report.format_quality_table`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from phri import sim
from phri.sim import (
    EXPERIMENT_POSE,
    ControllerConfig,
    FrictionConfig,
    Scenario,
    SensorConfig,
    TrajectoryConfig,
    WorldConfig,
    free_motion,
    friction_preset,
    sensor_preset,
)

from .setups import PAPER_GAIN

__all__ = ["sensor_quality_table"]


def sensor_quality_table(
    *,
    duration: float = 3.0,
    settle: float = 1.0,
    gains: Sequence[float] = (PAPER_GAIN, 50.0),
    variants: Sequence[tuple[str, SensorConfig]] | None = None,
    friction: str | FrictionConfig = "none",
    substeps: int = 10,
    pose: Sequence[float] = EXPERIMENT_POSE,
    trajectory: str | TrajectoryConfig | None = None,
    seed: int = 0,
    progress: bool | None = False,
) -> list[dict]:
    """Residual noise without contact, per sensor set and observer gain K_I.

    One run of `duration` (s) per (variant, gain): the arm holds `pose` (rad), or, with
    `trajectory` ("calibration", "validation" or a `TrajectoryConfig`), tracks that free motion.
    Over [settle, duration] the std and the peak of each residual (N·m, per joint): with no
    contact both residuals would be 0 on a perfect plant, so this is their noise (plus the
    ~0.003 N·m plant floor and, with friction, the friction torque).

    Default variants: "ideal"; "x4 TL50" (×4 decoding, 50 Hz tracking loop: the default
    sensors); "paper" (the same with 0.5 count of encoder jitter: the paper-like sensors);
    "x1 TL50" (×1 decoding); "x4 TL100" (a 100 Hz tracking loop); "x4 LPF20" and
    "x4 LPF50" (20 Hz and 50 Hz low-passed backward differences). Returns rows
    `{"sensors", "observer_gain", "momentum_std_nm", "error_std_nm", "momentum_peak_nm",
    "error_peak_nm"}`
    (lists of n floats, N·m). The error residual M K_P (q − q_d) does not depend on K_I.
    """
    if variants is None:
        x4 = sensor_preset("x4")
        variants = [
            ("ideal", sensor_preset("ideal")),
            ("x4 TL50", x4),
            ("paper", sensor_preset("paper")),
            ("x1 TL50", sensor_preset("x1")),
            ("x4 TL100", replace(x4, velocity_hz=100.0)),
            ("x4 LPF20", replace(x4, velocity="lowpass", velocity_hz=20.0)),
            ("x4 LPF50", replace(x4, velocity="lowpass", velocity_hz=50.0)),
        ]
    fric = friction_preset(friction) if isinstance(friction, str) else friction
    if trajectory is None:
        traj = TrajectoryConfig(kind="hold", position=tuple(pose))
    elif isinstance(trajectory, str):
        traj = free_motion(trajectory=trajectory).trajectory
    else:
        traj = trajectory
    rows = []
    for name, sens in variants:
        for gain in gains:
            sc = Scenario(
                name=f"quality {name} K_I={gain}",
                duration=duration,
                seed=seed,
                world=WorldConfig(substeps=substeps),
                friction=fric,
                sensors=sens,
                controller=ControllerConfig(residual="momentum", observer_gain=gain, threshold=1e9),
                trajectory=traj,
            )
            log = sim.Simulation(sc).run(progress=progress)
            k0 = round(settle / sc.dt)
            rm, re = log.r_momentum[k0:], log.r_error[k0:]
            rows.append(
                {
                    "sensors": name,
                    "observer_gain": float(gain),
                    "momentum_std_nm": rm.std(axis=0).tolist(),
                    "error_std_nm": re.std(axis=0).tolist(),
                    "momentum_peak_nm": np.abs(rm).max(axis=0).tolist(),
                    "error_peak_nm": np.abs(re).max(axis=0).tolist(),
                }
            )
    return rows
