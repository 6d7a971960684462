"""Named settings and the standard scenarios: the sensor and friction presets ("ideal", "x4",
"x1", "paper"; "none", "lugre", "viscous_coulomb"), the free-motion trajectories, and the
factories `free_motion`, `held_contact` and `obstacle_collision`."""

from __future__ import annotations

import math
from typing import Any

from phri import PhriError

from .config import (
    EXPERIMENT_POSE,
    ControllerConfig,
    FrictionConfig,
    HandConfig,
    ObstacleConfig,
    RobotConfig,
    ScalarOrVec,
    Scenario,
    SensorConfig,
    TrajectoryConfig,
    WorldConfig,
)
from .geometry import approach_line

__all__ = [
    "FRICTION_PRESETS",
    "SENSOR_PRESETS",
    "TRAJECTORIES",
    "free_motion",
    "friction_preset",
    "held_contact",
    "obstacle_collision",
    "sensor_preset",
]


#: The named sensor settings: "ideal" (exact q and qd; the motors still saturate); "x4" (the
#: default sensors: 19,200 ppr decoded ×4, 50 Hz tracking loop); "x1" (×1 decoding); "paper"
#: (×4 with 0.5 count of encoder jitter: the paper-like sensors).
SENSOR_PRESETS: dict[str, SensorConfig] = {
    "ideal": SensorConfig(ideal=True),
    "x4": SensorConfig(),
    "x1": SensorConfig(decoding=1),
    "paper": SensorConfig(jitter_counts=0.5),
}

#: The named friction settings: "none"; "lugre" (the paper-like LuGre model with stiction, the
#: default); "viscous_coulomb" (the same viscous and Coulomb levels, smooth, no stiction).
FRICTION_PRESETS: dict[str, FrictionConfig] = {
    "none": FrictionConfig(model="none"),
    "lugre": FrictionConfig(),
    "viscous_coulomb": FrictionConfig(model="viscous_coulomb"),
}

#: The free-motion trajectories: "calibration" (q0 = 0.8 sin(πt), q1 = 1.2 + 0.7 sin(1.6πt):
#: peak speeds 2.5 and 3.5 rad/s; it repeats every 10 s) and "validation" (0.95π and 1.35π
#: rad/s, other phases: for counting false detections on a motion the calibration never saw).
TRAJECTORIES: dict[str, TrajectoryConfig] = {
    "calibration": TrajectoryConfig(
        kind="sinusoid",
        offset=(0.0, 1.2),
        amplitude=(0.8, 0.7),
        omega=(math.pi, 1.6 * math.pi),
        phase=(0.0, 0.0),
    ),
    "validation": TrajectoryConfig(
        kind="sinusoid",
        offset=(0.0, 1.2),
        amplitude=(0.8, 0.7),
        omega=(0.95 * math.pi, 1.35 * math.pi),
        phase=(0.7, 1.9),
    ),
}


def _named(kind: str, registry: dict[str, Any], value: Any) -> Any:
    """`value` itself, or the registry entry it names; an unknown name raises PhriError."""
    if not isinstance(value, str):
        return value
    if value not in registry:
        raise PhriError(f"{kind}: unknown preset {value!r}; expected one of {list(registry)}")
    return registry[value]


def sensor_preset(name: str) -> SensorConfig:
    """The sensor settings called `name` (one of `SENSOR_PRESETS`)."""
    return _named("sensors", SENSOR_PRESETS, name)


def friction_preset(name: str) -> FrictionConfig:
    """The friction settings called `name` (one of `FRICTION_PRESETS`)."""
    return _named("friction", FRICTION_PRESETS, name)


def _world(substeps: int | None) -> WorldConfig:
    return WorldConfig() if substeps is None else WorldConfig(substeps=substeps)


def free_motion(
    duration: float = 5.0,
    *,
    sensors: str | SensorConfig = "ideal",
    friction: str | FrictionConfig = "none",
    substeps: int | None = None,
    residual: str = "momentum",
    observer_gain: ScalarOrVec | None = None,
    trajectory: str | TrajectoryConfig = "calibration",
    seed: int = 0,
    threshold: ScalarOrVec | None = None,
) -> Scenario:
    """Free-motion sinusoidal tracking, no human (duration s). `trajectory` "calibration"
    (q0 = 0.8 sin(πt), q1 = 1.2 + 0.7 sin(1.6πt)) or "validation" (0.95π, 1.35π rad/s, other
    phases) or a `TrajectoryConfig`."""
    traj = _named("trajectory", TRAJECTORIES, trajectory)
    return Scenario(
        name="free_motion",
        duration=duration,
        seed=seed,
        world=_world(substeps),
        friction=_named("friction", FRICTION_PRESETS, friction),
        sensors=_named("sensors", SENSOR_PRESETS, sensors),
        controller=ControllerConfig(
            residual=residual, observer_gain=observer_gain, threshold=threshold
        ),
        trajectory=traj,
    ).validate()


def held_contact(
    force: float = 10.0,
    distance: float = 0.35,
    *,
    link: int = 1,
    sensors: str | SensorConfig = "ideal",
    friction: str | FrictionConfig = "none",
    substeps: int | None = None,
    residual: str = "momentum",
    observer_gain: ScalarOrVec | None = None,
    reaction: str = "none",
    kc: ScalarOrVec | None = None,
    threshold: ScalarOrVec | None = None,
    hold_time: float = 2.5,
    duration: float | None = None,
    settle: float = 1.5,
    seed: int = 0,
) -> Scenario:
    """Experiment 1 of the paper (docs/simulation.md): the arm holds q_d = (0, 0.6) and the hand
    presses `force` (N) normal to `link` at `distance` (m), the line placed for the deflected pose;
    hold for `hold_time` (s), then release. `duration` (s) defaults to the end of the script (the
    wrist back at its start, `HandConfig.script_times`) plus `settle` (s) for the released arm to
    return: its joint-1 loop (K_P 100 s⁻², K_D 10 s⁻¹) settles to 1 % in ~0.9 s."""
    hand = HandConfig(
        link=link, distance=distance, mode="force", force=force, hold_time=hold_time, t_start=0.3
    )
    if duration is None:
        times = hand.script_times(RobotConfig().build(), EXPERIMENT_POSE)
        duration = round(times["done"] + settle, 3)
    return Scenario(
        name="held_contact",
        duration=duration,
        seed=seed,
        world=_world(substeps),
        friction=_named("friction", FRICTION_PRESETS, friction),
        sensors=_named("sensors", SENSOR_PRESETS, sensors),
        controller=ControllerConfig(
            residual=residual,
            observer_gain=observer_gain,
            reaction=reaction,
            kc=kc,
            threshold=threshold,
        ),
        trajectory=TrajectoryConfig(kind="hold", position=EXPERIMENT_POSE),
        hand=hand,
    ).validate()


def obstacle_collision(
    *,
    region: str = "lower_arm",
    reaction: str = "stop",
    sensors: str | SensorConfig = "ideal",
    friction: str | FrictionConfig = "none",
    substeps: int | None = None,
    residual: str = "momentum",
    observer_gain: ScalarOrVec | None = None,
    threshold: ScalarOrVec | None = (2.0, 0.5),
    kc: ScalarOrVec | None = None,
    contact_q0: float = 0.2,
    distance: float = 0.3,
    move_duration: float = 3.0,
    duration: float = 4.5,
    stiffness: float = 40_000.0,
    mass: float = 2.0,
    radius: float = 0.04,
    seed: int = 0,
) -> Scenario:
    """A moving arm runs into a body part: joint 0 sweeps from −0.6 to 0.6 rad (minimum jerk,
    `move_duration` s) with q1 = 0.6; a circle of `radius` (m) on a spring mount (`stiffness`
    N/m, `mass` kg) sits where the point at `distance` on the second link passes at
    q0 = `contact_q0`. `threshold` (N·m) drives the detection and the `reaction`."""
    arm = RobotConfig().build()
    q_contact = (contact_q0, EXPERIMENT_POSE[1])
    surface, u, _ = approach_line(
        arm, q_contact, 1, distance, side=1, link_width=WorldConfig().link_width
    )
    centre = surface - (radius + 1e-3) * u  # 1 mm clear of the link at that pose
    damping = 2.0 * 0.1 * math.sqrt(stiffness * mass)  # 10 % of critical on the mount
    obstacle = ObstacleConfig(
        name=region,
        region=region,
        position=(float(centre[0]), float(centre[1])),
        radius=radius,
        mass=mass,
        stiffness=stiffness,
        damping=damping,
    )
    return Scenario(
        name="obstacle_collision",
        duration=duration,
        seed=seed,
        world=_world(substeps),
        friction=_named("friction", FRICTION_PRESETS, friction),
        sensors=_named("sensors", SENSOR_PRESETS, sensors),
        controller=ControllerConfig(
            residual=residual,
            observer_gain=observer_gain,
            reaction=reaction,
            kc=kc,
            threshold=threshold,
        ),
        trajectory=TrajectoryConfig(
            kind="move",
            position=(-0.6, EXPERIMENT_POSE[1]),
            goal=(0.6, EXPERIMENT_POSE[1]),
            t_start=0.25,
            move_duration=move_duration,
        ),
        obstacles=(obstacle,),
    ).validate()
