"""Scenarios as data: everything one simulated run needs, loadable from TOML or a dict and
validated before the run.

A `Scenario` is a tree of frozen dataclasses (robot, world, friction, sensors, controller,
trajectory, hand, obstacles, duration, seed). `Scenario.from_dict` / `from_toml` reject unknown
keys and wrong types; `Scenario.validate()` checks every value (finite numbers, positive
stiffness and mass, dt > 0, a contact point on an existing link, ...). Every problem raises
`phri.PhriError` naming the field, e.g. ``hand.distance: must be in [0, 0.4], got 0.5``.

The factories build the standard scenarios: `free_motion`, `held_contact` and
`obstacle_collision`; `sensor_preset` and `friction_preset` name the usual sensor and friction
settings ("ideal", "x4", "x1", "paper"; "none", "lugre").
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

import phri
from phri import PhriError

__all__ = [
    "PAPER_TORQUE_LIMIT",
    "ControllerConfig",
    "FrictionConfig",
    "HandConfig",
    "ObstacleConfig",
    "RobotConfig",
    "Scenario",
    "SensorConfig",
    "TrajectoryConfig",
    "WorldConfig",
    "free_motion",
    "friction_preset",
    "held_contact",
    "joint_pattern",
    "min_jerk",
    "obstacle_collision",
    "sensor_preset",
    "sinusoid",
]

Vec = tuple[float, ...]
ScalarOrVec = float | tuple[float, ...]

#: The SPEC §7 experiment pose (rad) for the two-link default robot.
EXPERIMENT_POSE = (0.0, 0.6)


# =============================================================================== trajectories
def sinusoid(
    t: np.ndarray,
    offset: Sequence[float],
    amplitude: Sequence[float],
    omega: Sequence[float],
    phase: Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d = offset + amplitude · sin(omega t + phase) per joint, and its first two derivatives.

    `t` (s) of shape (T,); the others of length n (rad, rad, rad/s, rad). Returns (T, n) arrays
    q_d (rad), qd_d (rad/s), qdd_d (rad/s²).
    """
    t = np.asarray(t, dtype=np.float64)[:, None]
    off, amp, om, ph = (
        np.asarray(v, dtype=np.float64)[None, :] for v in (offset, amplitude, omega, phase)
    )
    arg = om * t + ph
    return off + amp * np.sin(arg), amp * om * np.cos(arg), -amp * om**2 * np.sin(arg)


def min_jerk(
    t: np.ndarray, start: Sequence[float], goal: Sequence[float], t_start: float, duration: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk point-to-point motion from `start` to `goal` (rad) during
    [t_start, t_start + duration] (s), at rest before and after. Returns (T, n) q, qd, qdd."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    a, b = np.asarray(start, dtype=np.float64)[None, :], np.asarray(goal, dtype=np.float64)[None, :]
    s = np.clip((t - t_start) / duration, 0.0, 1.0)
    inside = ((t >= t_start) & (t <= t_start + duration)).astype(np.float64)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration * inside
    ddshape = (60 * s - 180 * s**2 + 120 * s**3) / duration**2 * inside
    return a + (b - a) * shape, (b - a) * dshape, (b - a) * ddshape


# ============================================================================== the configs
@dataclass(frozen=True)
class RobotConfig:
    """The arm (SPEC §2). All None: the §7 default robot. Otherwise `lengths` (m) and `masses`
    (kg) are required; `com` (m from the joint) defaults to l/2 and `inertias` (kg·m², about the
    centre of mass) to uniform rods, m l²/12. `gravity` (m/s², along −y)."""

    lengths: Vec | None = None
    masses: Vec | None = None
    com: Vec | None = None
    inertias: Vec | None = None
    gravity: float = 0.0

    def parameters(self) -> tuple[Vec, Vec, Vec, Vec]:
        """(lengths, masses, com, inertias) with the defaults filled in."""
        if self.lengths is None and self.masses is None:
            d = phri.PlanarArm.default()
            lengths = tuple(float(v) for v in d.lengths)
            masses = tuple(float(v) for v in d.masses)
            com = self.com if self.com is not None else tuple(float(v) for v in d.com)
            inertias = (
                self.inertias if self.inertias is not None else tuple(float(v) for v in d.inertias)
            )
            return lengths, masses, com, inertias
        if self.lengths is None or self.masses is None:
            missing = "robot.lengths" if self.lengths is None else "robot.masses"
            raise PhriError(f"{missing}: required when the other of lengths/masses is given")
        com = self.com if self.com is not None else tuple(0.5 * v for v in self.lengths)
        inertias = (
            self.inertias
            if self.inertias is not None
            else tuple(m * ln**2 / 12.0 for m, ln in zip(self.masses, self.lengths, strict=False))
        )
        return self.lengths, self.masses, com, inertias

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.parameters()[0])

    def build(self) -> phri.PlanarArm:
        """The `phri.PlanarArm` of this config."""
        lengths, masses, com, inertias = self.parameters()
        return phri.PlanarArm(
            np.array(lengths),
            np.array(masses),
            np.array(com),
            np.array(inertias),
            gravity=float(self.gravity),
        )


@dataclass(frozen=True)
class WorldConfig:
    """pymunk settings and model mismatch (`phri.sim.world.World`). Mismatch factors scale the
    simulated arm's mass, inertia and centre-of-mass distance per link (scalar or per link)."""

    substeps: int = 10
    iterations: int = 10
    link_width: float = 0.04
    collision_slop: float = 1e-4
    mismatch_mass: ScalarOrVec = 1.0
    mismatch_inertia: ScalarOrVec = 1.0
    mismatch_com: ScalarOrVec = 1.0


@dataclass(frozen=True)
class FrictionConfig:
    """Joint friction of the simulated arm (`phri.sim.friction`): `model` is "lugre" (default,
    with stiction), "viscous_coulomb" (smooth, no stiction) or "none". Per-joint values are
    scalars or one entry per joint: viscous (N·m·s/rad), coulomb (N·m); static = static_ratio ×
    Coulomb; stribeck_velocity (rad/s); bristle stiffness (N·m/rad) and damping (N·m·s/rad)
    default to F_s / bristle_deflection and damping_ratio × critical at the starting pose.

    `viscous` and `coulomb` left at None take the SPEC §7 values, (0.5, 0.1) N·m·s/rad and
    (0.5, 0.2) N·m on the two-link arm: joint 0 the first value, every further joint the second
    (filled in by `Scenario` for its robot)."""

    model: str = "lugre"
    viscous: ScalarOrVec | None = None
    coulomb: ScalarOrVec | None = None
    static_ratio: float = 1.2
    stribeck_velocity: float = 0.01
    damping_ratio: float = 0.1
    stiffness: ScalarOrVec | None = None
    damping: ScalarOrVec | None = None
    bristle_deflection: float | None = None
    smoothing_velocity: float = 0.01


@dataclass(frozen=True)
class SensorConfig:
    """Sensors (`phri.sim.sensors`). `ideal`: exact position and velocity (the motors still
    saturate at `torque_limit`). Otherwise an encoder of `encoder_ppr` pulses per revolution
    decoded ×`decoding` (4 or 1; quantum 2π/(ppr·decoding)) with `jitter_counts` of Gaussian
    noise (counts) before rounding; velocity "tracking" (type-II loop, `velocity_hz`,
    `velocity_damping`), "lowpass" (first order, cut-off `velocity_hz`) or "true"; motor limits
    `torque_limit` (N·m; `inf` = no limit) and torque noise std `torque_noise` (N·m).

    `torque_limit` left at None is the paper's (250, 40) N·m on the default robot and no limit
    on any other robot (filled in by `Scenario`)."""

    ideal: bool = False
    encoder_ppr: int = 19_200
    decoding: int = 4
    jitter_counts: float = 0.0
    velocity: str = "tracking"
    velocity_hz: float = 50.0
    velocity_damping: float = 0.707
    torque_limit: ScalarOrVec | None = None
    torque_noise: ScalarOrVec = 0.0


@dataclass(frozen=True)
class ControllerConfig:
    """Options of `phri.Controller` (the whole 1 kHz cycle in Rust). None = the controller's own
    default. Gains: kp (s⁻²), kd (s⁻¹), observer_gain K_I (s⁻¹); detection `threshold` and
    `release` (N·m, per joint) and optionally `norm_threshold` / `norm_release` (N·m, on ‖r‖);
    `torque_limit` (N·m; `inf` = no limit); contact estimator `estimator` ("adaptive" or
    "direct"), `estimator_gain` k_a (s⁻¹), `min_force` (N), `initial_distance` (m);
    `error_kd` adds the K_D term to the error residual. Detector options: `contact_threshold`
    (N·m, per joint, ≤ threshold: a lower level that only flags, logged as `contact`),
    `threshold_velocity_gain` (N·m·s/rad, per joint: every level of joint i becomes
    level_i + gain_i·|qd_i|), `bias_window` (s: the residual's mean over this window after the
    start, detection off meanwhile, is subtracted afterwards; 0 = off).

    `reaction` after a detection: "none"; "stop" (latched: holds the position of the detection
    until `phri.Controller.resume()`); "strategy" (the paper's, q_r = q_d + K_P⁻¹ K_C τ̂ with
    `kc` K_C in 1/(kg·m²), SPEC §5; default 5 with the error residual, 80 % of the stability
    bound with the momentum residual); "impedance" (`stiffness`
    N·m/rad, `damping` N·m·s/rad); "reflex" (τ = g + `reflex_gain` · r for `reflex_duration` s,
    then a latched hold).

    `kp`, `kd` and `torque_limit` left at None are filled in by `Scenario` for its robot: kp
    (500, 100, 100, …) s⁻² and kd (50, 10, 10, …) s⁻¹ (the paper's values on joints 0 and 1,
    joint 1's on further joints, as `phri.Controller` does); torque_limit the paper's (250, 40)
    N·m on the default robot, no limit on any other robot."""

    kp: ScalarOrVec | None = None
    kd: ScalarOrVec | None = None
    residual: str = "error"
    observer_gain: ScalarOrVec = 200.0
    threshold: ScalarOrVec | None = None
    release: ScalarOrVec | None = None
    norm_threshold: float | None = None
    norm_release: float | None = None
    reaction: str = "none"
    kc: ScalarOrVec | None = None
    stiffness: ScalarOrVec | None = None
    damping: ScalarOrVec | None = None
    reflex_gain: ScalarOrVec | None = None
    reflex_duration: float = 0.05
    torque_limit: ScalarOrVec | None = None
    estimator: str = "adaptive"
    estimator_gain: float = 10.0
    min_force: float = 0.5
    initial_distance: float | None = None
    error_kd: bool = False
    contact_threshold: ScalarOrVec | None = None
    threshold_velocity_gain: ScalarOrVec | None = None
    bias_window: float = 0.0

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments for `phri.Controller` (None entries left to its defaults).

        An infinite torque limit (no limit) is passed as the largest float, which the Rust
        controller accepts; a limit that is infinite on every joint is left out (none)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if f.name == "torque_limit":
                lim = np.broadcast_to(np.asarray(v, dtype=np.float64), np.shape(v))
                if np.all(np.isinf(lim)):
                    continue
                v = np.where(np.isinf(lim), sys.float_info.max, lim)
                out[f.name] = v if v.ndim else float(v)
                continue
            out[f.name] = np.array(v, dtype=np.float64) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class TrajectoryConfig:
    """The desired joint motion q_d(t). `kind`:
    "hold": constant `position` (rad; default the SPEC experiment pose (0, 0.6) for two joints);
    "sinusoid": `offset` + `amplitude` sin(`omega` t + `phase`) (rad, rad, rad/s, rad);
    "move": minimum jerk from `position` to `goal` (rad) starting at `t_start` (s), lasting
    `move_duration` (s)."""

    kind: str = "hold"
    position: Vec | None = None
    goal: Vec | None = None
    offset: Vec | None = None
    amplitude: Vec | None = None
    omega: Vec | None = None
    phase: Vec | None = None
    t_start: float = 0.0
    move_duration: float = 1.0

    def hold_position(self, n: int) -> Vec:
        """The hold/start position (rad) with its default."""
        if self.position is not None:
            return self.position
        return EXPERIMENT_POSE if n == 2 else (0.0,) * n

    def sample(self, t: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, qd_d, qdd_d (T, n) at times `t` (s)."""
        if self.kind == "sinusoid":
            zeros = (0.0,) * n
            return sinusoid(
                t,
                self.offset or zeros,
                self.amplitude or zeros,
                self.omega or zeros,
                self.phase or zeros,
            )
        start = self.hold_position(n)
        if self.kind == "move":
            return min_jerk(t, start, self.goal or start, self.t_start, self.move_duration)
        q = np.broadcast_to(np.asarray(start, dtype=np.float64), (len(t), n)).copy()
        return q, np.zeros_like(q), np.zeros_like(q)


@dataclass(frozen=True)
class HandConfig:
    """The scripted hand (`phri.sim.human.Hand`; see it for the script). The approach line is
    placed for `pose` (rad); when None, for the pose the arm deflects to under `pose_force` (N,
    default: `force` in force mode, 0 in depth mode) with reaction gain `pose_kc`, starting from
    the reference at t = 0 (`phri.sim.human.deflected_pose`)."""

    link: int = 1
    distance: float = 0.35
    side: int = 1
    pose: Vec | None = None
    pose_force: float | None = None
    pose_kc: ScalarOrVec = 0.0
    mode: str = "force"
    force: float = 10.0
    depth: float = 0.02
    gap: float = 0.03
    t_start: float = 0.5
    approach_speed: float = 0.1
    hold_time: float = 2.0
    slide_distance: float = 0.0
    slide_speed: float = 0.02
    release_speed: float = 0.1
    force_gain: float = 0.02
    mass: float = 0.5
    radius: float = 0.025
    friction: float = 0.0
    stiffness: float = 1000.0
    damping: float = 20.0
    rest_length: float = 0.1
    groove: bool = True
    name: str = "hand"
    region: str = "hand"

    def line_pose(
        self, arm: phri.PlanarArm, q_start: Sequence[float], kp: ScalarOrVec | None = None
    ) -> Vec:
        """The pose (rad) the approach line is placed for: `pose` when given, else the static
        pose of an arm holding `q_start` (rad) with gains `kp` (s⁻²) under `pose_force`
        (`phri.sim.human.deflected_pose`)."""
        if self.pose is not None:
            return tuple(float(v) for v in self.pose)
        from .human import deflected_pose

        if self.pose_force is not None:
            f = self.pose_force
        else:
            f = self.force if self.mode == "force" else 0.0
        q = deflected_pose(
            arm, q_start, self.link, self.distance, f, kp=kp, kc=self.pose_kc, side=self.side
        )
        return tuple(float(v) for v in q)

    def script_times(
        self,
        arm: phri.PlanarArm,
        q_start: Sequence[float],
        kp: ScalarOrVec | None = None,
        link_width: float = 0.04,
    ) -> dict[str, float]:
        """Predicted times (s from t = 0) of the script for an arm starting at `q_start` (rad):
        "touch" (first contact), "hold" (the wrist reaches its goal), "release" and "done" (the
        wrist is back at its start). Kinematic: the force servo of the hold may shift the
        release by a few ms."""
        from .human import touch_coordinate

        pose = self.line_pose(arm, q_start, kp)
        *_, x_touch = touch_coordinate(
            arm,
            pose,
            q_start,
            self.link,
            self.distance,
            side=self.side,
            link_width=link_width,
            radius=self.radius,
        )
        x_wrist0 = x_touch - self.gap - self.rest_length
        if self.mode == "depth":
            goal = x_touch + self.depth - self.rest_length
        else:
            goal = self.force / self.stiffness - self.rest_length
        travel = max(goal - x_wrist0, 0.0)
        hold = self.t_start + travel / self.approach_speed
        release = hold + self.hold_time
        return {
            "touch": self.t_start + self.gap / self.approach_speed,
            "hold": hold,
            "release": release,
            "done": release + travel / self.release_speed,
        }


@dataclass(frozen=True)
class ObstacleConfig:
    """A body part fixed in the world (`phri.sim.human.BodyObstacle`): a circle (`radius`, m) or
    box (`size`, m; `angle`, rad) at `position` (m), on a spring mount (`mass` kg, `stiffness`
    N/m, `damping` N·s/m) or rigidly fixed (`mount="fixed"`)."""

    name: str = "obstacle"
    region: str = "chest"
    position: Vec = (0.6, 0.3)
    shape: str = "circle"
    radius: float = 0.05
    size: Vec = (0.1, 0.1)
    angle: float = 0.0
    mass: float = 5.0
    stiffness: float = 5000.0
    damping: float = 50.0
    mount: str = "spring"
    friction: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """One simulated run: duration (s), control period dt (s), seed of every random draw, and
    the parts above. `initial_q` / `initial_qd` (rad, rad/s) default to the reference at t = 0.

    Per-joint settings left at None (controller kp, kd, torque_limit; friction viscous,
    coulomb; sensors torque_limit) are filled in at construction for this scenario's robot, any
    number of joints (see `joint_pattern`); the default robot gets exactly the SPEC §7 values.
    `replace(robot=...)` keeps the values already filled in (validation then names them)."""

    name: str = "custom"
    duration: float = 5.0
    dt: float = 0.001
    seed: int = 0
    robot: RobotConfig = field(default_factory=RobotConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    friction: FrictionConfig = field(default_factory=FrictionConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    hand: HandConfig | None = None
    obstacles: tuple[ObstacleConfig, ...] = ()
    initial_q: Vec | None = None
    initial_qd: Vec | None = None

    def __post_init__(self) -> None:
        # Fill in the per-joint defaults left at None for this scenario's robot (any n), so
        # that every config reads as concrete values. A robot that cannot be read is left for
        # `validate` to report.
        try:
            n = len(self.robot.parameters()[0])
        except (PhriError, TypeError, AttributeError):
            return
        for name, cfg in (
            ("controller", self.controller),
            ("friction", self.friction),
            ("sensors", self.sensors),
        ):
            changes = {
                key: value
                for key, value in _joint_defaults(name, n, self.robot).items()
                if getattr(cfg, key, 0.0) is None
            }
            if changes and dataclasses.is_dataclass(cfg):
                object.__setattr__(self, name, replace(cfg, **changes))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """A scenario from a (TOML-like) dict; unknown keys or wrong types raise PhriError.
        The result is validated."""
        scenario = _build(cls, data, "")
        scenario.validate()
        return scenario

    @classmethod
    def from_toml(cls, source: str | os.PathLike) -> Scenario:
        """A scenario from a TOML file path, or from TOML text (when `source` is a str that
        contains a newline or '=')."""
        if isinstance(source, str) and ("\n" in source or "=" in source):
            try:
                data = tomllib.loads(source)
            except tomllib.TOMLDecodeError as exc:
                raise PhriError(f"scenario: invalid TOML ({exc})") from exc
        else:
            path = Path(source)
            try:
                with path.open("rb") as fh:
                    data = tomllib.load(fh)
            except OSError as exc:
                raise PhriError(f"{path}: cannot read the scenario ({exc})") from exc
            except tomllib.TOMLDecodeError as exc:
                raise PhriError(f"{path}: invalid TOML ({exc})") from exc
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a plain dict (JSON/TOML-ready; None entries dropped)."""
        return _drop_none(dataclasses.asdict(self))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (`dataclasses.replace`)."""
        return replace(self, **changes)

    @property
    def ticks(self) -> int:
        """Number of control periods of the run."""
        return round(self.duration / self.dt)

    # ------------------------------------------------------------------- validation
    def validate(self) -> Scenario:
        """Checks every value; raises `phri.PhriError` naming the first bad field. Returns self."""
        _validate(self)
        return self


# ======================================================================= per-joint defaults
#: The paper's motor limits (N·m) of the default robot (SPEC §7).
PAPER_TORQUE_LIMIT = (250.0, 40.0)


def joint_pattern(first: float, rest: float, n: int) -> Vec:
    """`first` on joint 0 and `rest` on every further joint: how the SPEC §7 two-joint values
    extend to an arm of `n` joints (the rule `phri.Controller` uses for its own kp, kd)."""
    return (float(first),) + (float(rest),) * max(n - 1, 0)


def _joint_defaults(section: str, n: int, robot: RobotConfig) -> dict[str, Any]:
    """The per-joint defaults of `section` ("controller", "friction", "sensors") for `n` joints.
    Torque limits (N·m): the paper's on the default robot, none (inf) on any other robot."""
    default_robot = robot.lengths is None and robot.masses is None
    limit = PAPER_TORQUE_LIMIT if default_robot and n == 2 else math.inf
    if section == "controller":
        return {
            "kp": joint_pattern(500.0, 100.0, n),
            "kd": joint_pattern(50.0, 10.0, n),
            "torque_limit": limit,
        }
    if section == "friction":
        return {"viscous": joint_pattern(0.5, 0.1, n), "coulomb": joint_pattern(0.5, 0.2, n)}
    if section == "sensors":
        return {"torque_limit": limit}
    raise ValueError(section)  # pragma: no cover


# ==================================================================== dict → dataclass
def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _convert(path: str, value: Any, tp: Any) -> Any:
    """Converts a TOML/JSON value to the annotated type `tp`, or raises PhriError at `path`."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            if len(args) < len(typing.get_args(tp)):
                return None
            raise PhriError(f"{path}: must not be empty")
        # Pick the member matching the value's kind, so that its own error is the one reported.
        if isinstance(value, (list, tuple)):
            fits = [a for a in args if typing.get_origin(a) is tuple]
        elif isinstance(value, Mapping):
            fits = [a for a in args if dataclasses.is_dataclass(a)]
        else:
            fits = [
                a
                for a in args
                if typing.get_origin(a) is not tuple and not dataclasses.is_dataclass(a)
            ]
        if len(fits) == 1:
            return _convert(path, value, fits[0])
        if len(args) == 1:
            return _convert(path, value, args[0])
        expected = " or ".join(_describe(a) for a in args)
        raise PhriError(f"{path}: expected {expected}, got {value!r}")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise PhriError(f"{path}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(f"{path}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise PhriError(f"{path}: expected {len(args)} entries, got {len(value)}")
        return tuple(
            _convert(f"{path}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise PhriError(f"{path}: expected a table of {_type_name(tp)} fields, got {value!r}")
        return _build(tp, value, path)
    if tp is float:
        if not _is_number(value):
            raise PhriError(f"{path}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            raise PhriError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise PhriError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise PhriError(f"{path}: expected a string, got {value!r}")
        return value
    raise PhriError(f"{path}: unsupported field type {tp!r}")  # pragma: no cover


def _describe(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return "a list of numbers"
    return {float: "a number", int: "an integer", str: "a string", bool: "a boolean"}.get(
        tp, _type_name(tp)
    )


def _build(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    """Builds dataclass `cls` from `data`, converting each field; unknown keys raise."""
    if not isinstance(data, Mapping):
        raise PhriError(f"{prefix or 'scenario'}: expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if key not in names:
            raise PhriError(f"{path}: unknown field (expected one of {names})")
        kwargs[key] = _convert(path, value, hints[key])
    return cls(**kwargs)


def _drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_drop_none(v) for v in obj]
    return obj


# ========================================================================= value checks
def _finite(path: str, v: float) -> None:
    if not math.isfinite(v):
        raise PhriError(f"{path}: must be finite, got {v}")


def _positive(path: str, v: float) -> None:
    if not (math.isfinite(v) and v > 0.0):
        raise PhriError(f"{path}: must be finite and > 0, got {v}")


def _limit(path: str, v: float) -> None:
    """A torque limit: > 0, `inf` meaning no limit."""
    if math.isnan(v) or v <= 0.0:
        raise PhriError(f"{path}: must be > 0 (inf = no limit), got {v}")


def _nonneg(path: str, v: float) -> None:
    if not (math.isfinite(v) and v >= 0.0):
        raise PhriError(f"{path}: must be finite and ≥ 0, got {v}")


def _choice(path: str, v: str, options: Sequence[str]) -> None:
    if v not in options:
        raise PhriError(f"{path}: must be one of {list(options)}, got {v!r}")


def _vec(path: str, v: Vec, n: int) -> None:
    if len(v) != n:
        raise PhriError(f"{path}: must have {n} entries (one per joint), got {len(v)}")
    for i, x in enumerate(v):
        _finite(f"{path}[{i}]", x)


def _per_joint(path: str, v: ScalarOrVec | None, n: int, check) -> None:
    """A scalar or length-n value whose every entry passes `check(path, x)`."""
    if v is None:
        return
    if isinstance(v, tuple):
        if len(v) != n:
            raise PhriError(f"{path}: must be a scalar or have {n} entries, got {len(v)}")
        for i, x in enumerate(v):
            check(f"{path}[{i}]", x)
    else:
        check(path, v)


def _validate(s: Scenario) -> None:
    _positive("dt", s.dt)
    _positive("duration", s.duration)
    if s.duration < s.dt:
        raise PhriError(
            f"duration: must be at least one control period ({s.dt} s), got {s.duration}"
        )
    if s.seed < 0:
        raise PhriError(f"seed: must be ≥ 0, got {s.seed}")
    lengths, masses, com, inertias = s.robot.parameters()
    n = len(lengths)
    if n < 1:
        raise PhriError("robot.lengths: the arm needs at least one link")
    for name, vals in (("robot.masses", masses), ("robot.com", com), ("robot.inertias", inertias)):
        if len(vals) != n:
            raise PhriError(f"{name}: must have {n} entries (one per link), got {len(vals)}")
    for i in range(n):
        _positive(f"robot.lengths[{i}]", lengths[i])
        _positive(f"robot.masses[{i}]", masses[i])
        _positive(f"robot.inertias[{i}]", inertias[i])
        if not (math.isfinite(com[i]) and 0.0 <= com[i] <= lengths[i]):
            raise PhriError(f"robot.com[{i}]: must be in [0, {lengths[i]}], got {com[i]}")
    _finite("robot.gravity", s.robot.gravity)

    w = s.world
    if w.substeps < 1:
        raise PhriError(f"world.substeps: must be ≥ 1, got {w.substeps}")
    if w.iterations < 1:
        raise PhriError(f"world.iterations: must be ≥ 1, got {w.iterations}")
    _positive("world.link_width", w.link_width)
    _nonneg("world.collision_slop", w.collision_slop)
    for name in ("mismatch_mass", "mismatch_inertia", "mismatch_com"):
        _per_joint(f"world.{name}", getattr(w, name), n, _positive)
    scale_c = w.mismatch_com if isinstance(w.mismatch_com, tuple) else (w.mismatch_com,) * n
    for i in range(n):
        if com[i] * scale_c[i] > lengths[i]:
            raise PhriError(
                f"world.mismatch_com[{i}]: moves the centre of mass off the link "
                f"({com[i] * scale_c[i]} m > {lengths[i]} m)"
            )

    f = s.friction
    _choice("friction.model", f.model, ("lugre", "viscous_coulomb", "none"))
    if f.model != "none":
        _per_joint("friction.viscous", f.viscous, n, _nonneg)
        _per_joint("friction.coulomb", f.coulomb, n, _nonneg)
        if not (math.isfinite(f.static_ratio) and f.static_ratio >= 1.0):
            raise PhriError(f"friction.static_ratio: must be finite and ≥ 1, got {f.static_ratio}")
        _positive("friction.stribeck_velocity", f.stribeck_velocity)
        _nonneg("friction.damping_ratio", f.damping_ratio)
        _per_joint("friction.stiffness", f.stiffness, n, _positive)
        _per_joint("friction.damping", f.damping, n, _nonneg)
        if f.bristle_deflection is not None:
            _positive("friction.bristle_deflection", f.bristle_deflection)
        _positive("friction.smoothing_velocity", f.smoothing_velocity)

    se = s.sensors
    if not se.ideal:
        if se.decoding not in (1, 2, 4):
            raise PhriError(f"sensors.decoding: must be 1, 2 or 4, got {se.decoding}")
        if se.encoder_ppr < 1:
            raise PhriError(f"sensors.encoder_ppr: must be ≥ 1, got {se.encoder_ppr}")
        _nonneg("sensors.jitter_counts", se.jitter_counts)
        _choice("sensors.velocity", se.velocity, ("tracking", "lowpass", "true"))
        _positive("sensors.velocity_hz", se.velocity_hz)
        if se.velocity_hz >= 0.5 / s.dt:
            raise PhriError(
                f"sensors.velocity_hz: must be below the Nyquist frequency "
                f"{0.5 / s.dt} Hz, got {se.velocity_hz}"
            )
        _positive("sensors.velocity_damping", se.velocity_damping)
    _per_joint("sensors.torque_limit", se.torque_limit, n, _limit)
    _per_joint("sensors.torque_noise", se.torque_noise, n, _nonneg)

    c = s.controller
    _per_joint("controller.kp", c.kp, n, _positive)
    _per_joint("controller.kd", c.kd, n, _positive)
    _choice("controller.residual", c.residual, ("error", "momentum"))
    _per_joint("controller.observer_gain", c.observer_gain, n, _positive)
    _per_joint("controller.threshold", c.threshold, n, _positive)
    _per_joint("controller.release", c.release, n, _nonneg)
    if c.norm_threshold is not None:
        _positive("controller.norm_threshold", c.norm_threshold)
    if c.norm_release is not None:
        if c.norm_threshold is None:
            raise PhriError("controller.norm_release: given without controller.norm_threshold")
        _nonneg("controller.norm_release", c.norm_release)
    _choice("controller.reaction", c.reaction, ("none", "stop", "strategy", "impedance", "reflex"))
    _per_joint("controller.kc", c.kc, n, _nonneg)
    _per_joint("controller.stiffness", c.stiffness, n, _nonneg)
    _per_joint("controller.damping", c.damping, n, _nonneg)
    _per_joint("controller.reflex_gain", c.reflex_gain, n, _nonneg)
    _per_joint("controller.contact_threshold", c.contact_threshold, n, _positive)
    _per_joint("controller.threshold_velocity_gain", c.threshold_velocity_gain, n, _nonneg)
    _nonneg("controller.bias_window", c.bias_window)
    _positive("controller.reflex_duration", c.reflex_duration)
    _per_joint("controller.torque_limit", c.torque_limit, n, _limit)
    _choice("controller.estimator", c.estimator, ("adaptive", "direct"))
    _positive("controller.estimator_gain", c.estimator_gain)
    _nonneg("controller.min_force", c.min_force)
    if c.initial_distance is not None:
        _nonneg("controller.initial_distance", c.initial_distance)

    tr = s.trajectory
    _choice("trajectory.kind", tr.kind, ("hold", "sinusoid", "move"))
    for name in ("position", "goal", "offset", "amplitude", "omega", "phase"):
        v = getattr(tr, name)
        if v is not None:
            _vec(f"trajectory.{name}", v, n)
    if tr.omega is not None:
        for i, x in enumerate(tr.omega):
            _nonneg(f"trajectory.omega[{i}]", x)
    if tr.kind == "sinusoid" and (tr.offset is None or tr.amplitude is None or tr.omega is None):
        raise PhriError("trajectory: a sinusoid needs offset, amplitude and omega")
    if tr.kind == "move" and tr.goal is None:
        raise PhriError("trajectory.goal: required for a move")
    _nonneg("trajectory.t_start", tr.t_start)
    _positive("trajectory.move_duration", tr.move_duration)
    if s.initial_q is not None:
        _vec("initial_q", s.initial_q, n)
    if s.initial_qd is not None:
        _vec("initial_qd", s.initial_qd, n)

    if s.hand is not None:
        _validate_hand(s.hand, lengths, s.world.link_width)
    names = [s.hand.name] if s.hand is not None else []
    for i, ob in enumerate(s.obstacles):
        _validate_obstacle(f"obstacles[{i}]", ob)
        names.append(ob.name)
    if len(set(names)) != len(names):
        raise PhriError(f"obstacles: every human part needs a unique name, got {names}")


def _validate_hand(h: HandConfig, lengths: Vec, link_width: float) -> None:
    from .human import REGIONS

    n = len(lengths)
    if not 0 <= h.link < n:
        raise PhriError(f"hand.link: unknown link {h.link}; the arm has links 0 to {n - 1}")
    ln = lengths[h.link]
    if not (math.isfinite(h.distance) and 0.0 <= h.distance <= ln):
        raise PhriError(f"hand.distance: must be in [0, {ln}], got {h.distance}")
    if h.side not in (1, -1):
        raise PhriError(f"hand.side: must be 1 or -1, got {h.side}")
    if h.pose is not None:
        _vec("hand.pose", h.pose, n)
    if h.pose_force is not None:
        _nonneg("hand.pose_force", h.pose_force)
    _per_joint("hand.pose_kc", h.pose_kc, n, _nonneg)
    _choice("hand.mode", h.mode, ("force", "depth"))
    for name in ("force", "gap", "t_start", "hold_time", "friction", "damping"):
        _nonneg(f"hand.{name}", getattr(h, name))
    for name in (
        "approach_speed",
        "slide_speed",
        "release_speed",
        "force_gain",
        "mass",
        "radius",
        "stiffness",
        "rest_length",
    ):
        _positive(f"hand.{name}", getattr(h, name))
    _finite("hand.depth", h.depth)
    _finite("hand.slide_distance", h.slide_distance)
    if h.region not in REGIONS:
        raise PhriError(
            f"hand.region: unknown body region {h.region!r}; expected one of {list(REGIONS)}"
        )
    _positive("world.link_width", link_width)


def _validate_obstacle(path: str, ob: ObstacleConfig) -> None:
    from .human import REGIONS

    if ob.region not in REGIONS:
        raise PhriError(
            f"{path}.region: unknown body region {ob.region!r}; expected one of {list(REGIONS)}"
        )
    _vec(f"{path}.position", ob.position, 2)
    _choice(f"{path}.shape", ob.shape, ("circle", "box"))
    _choice(f"{path}.mount", ob.mount, ("spring", "fixed"))
    if ob.shape == "circle":
        _positive(f"{path}.radius", ob.radius)
    else:
        if len(ob.size) != 2:
            raise PhriError(f"{path}.size: must be (width, height), got {ob.size}")
        for i, v in enumerate(ob.size):
            _positive(f"{path}.size[{i}]", v)
    _finite(f"{path}.angle", ob.angle)
    _positive(f"{path}.mass", ob.mass)
    _positive(f"{path}.stiffness", ob.stiffness)
    _nonneg(f"{path}.damping", ob.damping)
    _nonneg(f"{path}.friction", ob.friction)


# ================================================================================ presets
def sensor_preset(name: str) -> SensorConfig:
    """Named sensor settings: "ideal" (exact q and qd); "x4" (19,200 ppr ×4, tracking loop
    50 Hz); "x1" (×1 decoding); "paper" (×4 with 0.5 count of jitter: SPEC §7 paper-like)."""
    presets = {
        "ideal": SensorConfig(ideal=True),
        "x4": SensorConfig(),
        "x1": SensorConfig(decoding=1),
        "paper": SensorConfig(jitter_counts=0.5),
    }
    if name not in presets:
        raise PhriError(f"sensors: unknown preset {name!r}; expected one of {list(presets)}")
    return presets[name]


def friction_preset(name: str) -> FrictionConfig:
    """Named friction settings: "none", "lugre" (SPEC §7 paper-like LuGre with stiction),
    "viscous_coulomb" (same viscous and Coulomb levels, smooth, no stiction)."""
    presets = {
        "none": FrictionConfig(model="none"),
        "lugre": FrictionConfig(),
        "viscous_coulomb": FrictionConfig(model="viscous_coulomb"),
    }
    if name not in presets:
        raise PhriError(f"friction: unknown preset {name!r}; expected one of {list(presets)}")
    return presets[name]


def _sensors(v: str | SensorConfig) -> SensorConfig:
    return sensor_preset(v) if isinstance(v, str) else v


def _friction(v: str | FrictionConfig) -> FrictionConfig:
    return friction_preset(v) if isinstance(v, str) else v


# ============================================================================== factories
#: The free-motion trajectory of notes/pymunk7-as-plant.md (peak speeds 2.5 and 3.5 rad/s).
CALIBRATION_TRAJECTORY = TrajectoryConfig(
    kind="sinusoid",
    offset=(0.0, 1.2),
    amplitude=(0.8, 0.7),
    omega=(math.pi, 1.6 * math.pi),
    phase=(0.0, 0.0),
)
#: A different, slightly slower trajectory for counting false detections (other phases too).
VALIDATION_TRAJECTORY = TrajectoryConfig(
    kind="sinusoid",
    offset=(0.0, 1.2),
    amplitude=(0.8, 0.7),
    omega=(0.95 * math.pi, 1.35 * math.pi),
    phase=(0.7, 1.9),
)


def free_motion(
    duration: float = 5.0,
    *,
    sensors: str | SensorConfig = "ideal",
    friction: str | FrictionConfig = "none",
    substeps: int = 10,
    residual: str = "momentum",
    observer_gain: float = 200.0,
    trajectory: str | TrajectoryConfig = "calibration",
    seed: int = 0,
    threshold: ScalarOrVec | None = None,
) -> Scenario:
    """Free-motion sinusoidal tracking, no human (duration s). `trajectory` "calibration"
    (q0 = 0.8 sin(πt), q1 = 1.2 + 0.7 sin(1.6πt)) or "validation" (0.95π, 1.35π rad/s, other
    phases) or a `TrajectoryConfig`."""
    traj = (
        {"calibration": CALIBRATION_TRAJECTORY, "validation": VALIDATION_TRAJECTORY}.get(trajectory)
        if isinstance(trajectory, str)
        else trajectory
    )
    if traj is None:
        raise PhriError(
            f"trajectory: must be 'calibration', 'validation' or a "
            f"TrajectoryConfig, got {trajectory!r}"
        )
    return Scenario(
        name="free_motion",
        duration=duration,
        seed=seed,
        world=WorldConfig(substeps=substeps),
        friction=_friction(friction),
        sensors=_sensors(sensors),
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
    substeps: int = 10,
    residual: str = "momentum",
    observer_gain: float = 200.0,
    reaction: str = "none",
    kc: ScalarOrVec | None = None,
    threshold: ScalarOrVec | None = None,
    hold_time: float = 2.5,
    duration: float | None = None,
    settle: float = 1.5,
    seed: int = 0,
) -> Scenario:
    """Experiment 1 of SPEC §8: the arm holds q_d = (0, 0.6) and the hand presses `force` (N)
    normal to `link` at `distance` (m), the line placed for the deflected pose; hold for
    `hold_time` (s), then release. `duration` (s) defaults to the end of the script (the
    wrist back at its start, `HandConfig.script_times`) plus `settle` (s) for the released
    arm to return: its joint-1 loop (K_P 100 s⁻², K_D 10 s⁻¹) settles to 1 % in ~0.9 s."""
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
        world=WorldConfig(substeps=substeps),
        friction=_friction(friction),
        sensors=_sensors(sensors),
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
    substeps: int = 10,
    residual: str = "momentum",
    observer_gain: float = 200.0,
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
    from .human import approach_line  # geometry only; keeps the factory in arm terms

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
        world=WorldConfig(substeps=substeps),
        friction=_friction(friction),
        sensors=_sensors(sensors),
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
