"""phri.sim: the simulated world in which phri's controller is exercised (docs/simulation.md).

Scenarios as data (`Scenario` and its parts in `config`; named settings and the standard
scenarios in `presets`), the pymunk plant (`World`, through the one adapter `chipmunk`), joint
friction (`LuGre`, ...), sensors (`Encoder`, `TrackingLoop`, `Motor`, `ForceSensor`), the human
(`Hand`, `BodyObstacle`), the arm's geometry from the core (`geometry`), the 1 kHz loop
(`Simulation`, `run`) and its `Log` (`phri.Log`). The thresholds calibrated through simulated
runs are in `phri.calibration`, the residuals replayed over a run's log in `phri.replay`.

This subpackage imports pymunk; `import phri` alone does not import it.

    from phri import sim
    log = sim.run(sim.held_contact(force=10.0))
    log.r_momentum[-1], log.contact_tau[-1]
"""

from phri.io import Log, load, save

from .config import (
    EXPERIMENT_POSE,
    ControllerConfig,
    ControllerFriction,
    FrictionConfig,
    HandConfig,
    ObstacleConfig,
    RobotConfig,
    Scenario,
    SensorConfig,
    TrajectoryConfig,
    WorldConfig,
)
from .force_sensor import ContactReading, ForceSensor
from .friction import FrictionModel, LuGre, NoFriction, ViscousCoulomb, default_bristle_deflection
from .geometry import approach_line, deflected_pose, touch_coordinate
from .human import PHASES, REGIONS, BodyObstacle, Hand, HumanPart, HumanScene
from .loop import Simulation, build_friction, build_sensors, run
from .presets import (
    FRICTION_PRESETS,
    SENSOR_PRESETS,
    TRAJECTORIES,
    free_motion,
    friction_preset,
    held_contact,
    obstacle_collision,
    sensor_preset,
)
from .sensors import (
    Encoder,
    LowPassDifference,
    Motor,
    SensorSet,
    TrackingLoop,
    TrueVelocity,
    VelocityEstimator,
)
from .trajectories import min_jerk, sinusoid
from .world import ModelMismatch, World

__all__ = [
    "EXPERIMENT_POSE",
    "FRICTION_PRESETS",
    "PHASES",
    "REGIONS",
    "SENSOR_PRESETS",
    "TRAJECTORIES",
    "BodyObstacle",
    "ContactReading",
    "ControllerConfig",
    "ControllerFriction",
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
    "default_bristle_deflection",
    "deflected_pose",
    "free_motion",
    "friction_preset",
    "held_contact",
    "load",
    "min_jerk",
    "obstacle_collision",
    "run",
    "save",
    "sensor_preset",
    "sinusoid",
    "touch_coordinate",
]
