"""phri.sim: the simulated world (SPEC §8) in which phri's controller is exercised.

The pymunk plant (`World`), joint friction (`LuGre`, ...), sensors (`Encoder`, `TrackingLoop`,
`Motor`, `ForceSensor`), the human (`Hand`, `BodyObstacle`), scenarios as data (`Scenario` and
the factories), the 1 kHz loop (`Simulation`, `run`) and its `Log`.

This subpackage imports pymunk; `import phri` alone does not import it.

    from phri import sim
    log = sim.run(sim.held_contact(force=10.0))
    log.r_momentum[-1], log.contact_tau[-1]
"""

from .friction import FrictionModel, LuGre, NoFriction, ViscousCoulomb, default_bristle_deflection
from .human import (
    PHASES,
    REGIONS,
    BodyObstacle,
    Hand,
    HumanPart,
    HumanScene,
    approach_line,
    deflected_pose,
    touch_coordinate,
)
from .log import Log, load, save
from .loop import (
    Simulation,
    build_friction,
    build_sensors,
    calibrate_thresholds,
    controller_state,
    count_detections,
    format_quality_table,
    run,
    sensor_quality_table,
)
from .scenario import (
    ControllerConfig,
    FrictionConfig,
    HandConfig,
    ObstacleConfig,
    RobotConfig,
    Scenario,
    SensorConfig,
    TrajectoryConfig,
    WorldConfig,
    free_motion,
    friction_preset,
    held_contact,
    min_jerk,
    obstacle_collision,
    sensor_preset,
    sinusoid,
)
from .sensors import (
    ContactReading,
    Encoder,
    ForceSensor,
    LowPassDifference,
    Motor,
    SensorSet,
    TrackingLoop,
    TrueVelocity,
    VelocityEstimator,
)
from .world import ModelMismatch, World

__all__ = [
    "PHASES",
    "REGIONS",
    "BodyObstacle",
    "ContactReading",
    "ControllerConfig",
    "Encoder",
    "ForceSensor",
    "FrictionConfig",
    "FrictionModel",
    "Hand",
    "HandConfig",
    "HumanPart",
    "HumanScene",
    "Log",
    "LowPassDifference",
    "LuGre",
    "ModelMismatch",
    "Motor",
    "NoFriction",
    "ObstacleConfig",
    "RobotConfig",
    "Scenario",
    "SensorConfig",
    "SensorSet",
    "Simulation",
    "TrackingLoop",
    "TrajectoryConfig",
    "TrueVelocity",
    "VelocityEstimator",
    "ViscousCoulomb",
    "World",
    "WorldConfig",
    "approach_line",
    "build_friction",
    "build_sensors",
    "calibrate_thresholds",
    "controller_state",
    "count_detections",
    "default_bristle_deflection",
    "deflected_pose",
    "format_quality_table",
    "free_motion",
    "friction_preset",
    "held_contact",
    "load",
    "min_jerk",
    "obstacle_collision",
    "run",
    "save",
    "sensor_preset",
    "sensor_quality_table",
    "sinusoid",
    "touch_coordinate",
]
