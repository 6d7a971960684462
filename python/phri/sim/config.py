"""Scenarios as data: everything one simulated run needs, loadable from TOML or a dict and
validated before the run.

A `Scenario` is a tree of frozen dataclasses (robot, world, friction, sensors, controller,
trajectory, hand, obstacles, duration, seed). `Scenario.from_dict` / `from_toml` reject unknown
keys and wrong types (`phri.sim.parsing`); `Scenario.validate()` checks every value
(`phri.sim.validation`). Every problem raises `phri.PhriError` naming the field, e.g.
``hand.distance: must be in [0, 0.4], got 0.5``. Named settings and the standard scenarios are
in `phri.sim.presets`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

import phri
from phri import PhriError
from phri._core import PAPER_TORQUE_LIMIT
from phri._files import parse_toml, read_toml
from phri.io.robot import RobotConfig

from .parsing import build, drop_none
from .trajectories import min_jerk, sinusoid
from .validation import validate

__all__ = [
    "EXPERIMENT_POSE",
    "FRICTION_COULOMB",
    "FRICTION_VISCOUS",
    "ControllerConfig",
    "ControllerFriction",
    "FrictionConfig",
    "HandConfig",
    "ObstacleConfig",
    "RobotConfig",
    "Scenario",
    "SensorConfig",
    "TrajectoryConfig",
    "WorldConfig",
    "paper_coulomb",
    "paper_viscous",
]

Vec = tuple[float, ...]

#: The largest scenario file `Scenario.from_toml` reads (bytes).
MAX_SCENARIO_BYTES = 1 << 20


ScalarOrVec = float | tuple[float, ...]


#: The experiment pose (rad) of the two-link default robot: q_d of both experiments, and the
#: default hold position; cos q1 ≈ 0.83 keeps the one-link contact estimate well conditioned.
EXPERIMENT_POSE = (0.0, 0.6)

#: The paper-like joint friction of the simulated world (docs/simulation.md):
#: viscous (N·m·s/rad) and Coulomb (N·m) levels on joint 0 and on every further joint.
FRICTION_VISCOUS = (0.5, 0.1)
FRICTION_COULOMB = (0.5, 0.2)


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
    default to F_s / bristle_deflection and damping_ratio × critical at the starting pose (for
    the inertia of the scenario's plant, before the world's mismatch factors).

    `viscous` and `coulomb` left at None take the paper-like values, (0.5, 0.1) N·m·s/rad and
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
class ControllerFriction:
    """The joint friction the controller's model knows (`phri.JointFriction`): `viscous`
    (N·m·s/rad) and `coulomb` (N·m), scalars or one per joint; optionally the Stribeck term,
    `static` (N·m) with `stribeck_velocity` (rad/s); `smoothing_velocity` (rad/s; None: the
    package's default). The observer subtracts it from the torque and the computed-torque law
    compensates it (docs/residuals.md). `from_joint_friction` takes an identified one
    (`phri.identify(...).friction`)."""

    viscous: ScalarOrVec = 0.0
    coulomb: ScalarOrVec = 0.0
    static: ScalarOrVec | None = None
    stribeck_velocity: ScalarOrVec | None = None
    smoothing_velocity: ScalarOrVec | None = None

    @classmethod
    def from_joint_friction(cls, friction: phri.JointFriction) -> ControllerFriction:
        """The config of a `phri.JointFriction` (e.g. an identified one)."""

        def vec(v: Any) -> Vec | None:
            return None if v is None else tuple(float(x) for x in v)

        return cls(
            viscous=vec(friction.viscous) or 0.0,
            coulomb=vec(friction.coulomb) or 0.0,
            static=vec(friction.static),
            stribeck_velocity=vec(friction.stribeck_velocity),
            smoothing_velocity=vec(friction.smoothing_velocity),
        )

    def build(self, n: int) -> phri.JointFriction:
        """The `phri.JointFriction` for `n` joints (validated by the core)."""
        kwargs: dict[str, Any] = {"n": n}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is not None:
                kwargs[f.name] = list(v) if isinstance(v, tuple) else v
        return phri.JointFriction(**kwargs)


@dataclass(frozen=True)
class ControllerConfig:
    """Options of `phri.Controller` (the whole 1 kHz cycle in Rust). None = the controller's own
    default. Gains: kp (s⁻²), kd (s⁻¹), observer_gain K_I (s⁻¹); detection `threshold` and
    `release` (N·m, per joint) and optionally `norm_threshold` / `norm_release` (N·m, on ‖r‖);
    `torque_limit` (N·m; `inf` = no limit); contact estimator `estimator` ("adaptive" or
    "direct"), `estimator_law` ("ratio": the paper's eq. 23, or "normalised"), `estimator_gain`
    k_a (s⁻¹), `min_force` (N), `initial_distance` (m);
    `error_kd` adds the K_D term to the error residual. Detector options: `contact_threshold`
    (N·m, per joint, ≤ threshold: a lower level that only flags, logged as `contact`),
    `threshold_velocity_gain` (N·m·s/rad, per joint: every level of joint i becomes
    level_i + gain_i·|qd_i|), `bias_window` (s: the residual's mean over this window after the
    start, detection off meanwhile, is subtracted afterwards; 0 = off).

    `release_delay` (s): how long every residual stays below release before a collision ends.

    `reaction` after a detection: "none"; "stop" (latched: holds the position of the detection
    until `phri.Controller.resume()`); "strategy" (the paper's, q_r = q_d + K_P⁻¹ K_C τ̂ with
    `kc` K_C in 1/(kg·m²) and `reaction_filter` the bandwidth of its estimate in s⁻¹, 0 = none;
    docs/reaction.md); "impedance" (`stiffness` N·m/rad,
    `damping` N·m·s/rad); "reflex" (τ = g + `reflex_gain` · r for `reflex_duration` s, then a
    latched hold); "brake" (τ = g − `brake_rate` · M q̇, 1/s: damping only, latched; the
    recommended reaction, docs/reaction.md). `friction` (a `ControllerFriction`, e.g. an
    identified one): the joint friction the controller's model knows.

    The residual generators' gains, per joint (docs/residuals.md): `bandwidth` ω (s⁻¹, ω·dt ≤ 1)
    of the disturbance observer (residual "dob"); `k1` K₁ (s⁻¹, K₁·dt < 2), `k2` K₂ (s⁻²), `t1`
    T₁ (√(N·m/s)) and `t2` T₂ (N·m/s) of the super-twisting observer (residual
    "super_twisting"). As in `phri.Controller`, each is checked whichever residual is in use and
    read only by its own generator.

    Every field left at None takes `phri.Controller`'s own default (`Controller.settings` lists
    them; the core owns them). `kp`, `kd` and `torque_limit` are filled in by `Scenario` for its
    robot, so that a scenario reads as concrete gains: kp and kd as the controller resolves them
    for that arm, torque_limit the paper's motor limits (`phri._core.PAPER_TORQUE_LIMIT`) on the
    default robot and no limit on any other robot."""

    kp: ScalarOrVec | None = None
    kd: ScalarOrVec | None = None
    residual: str | None = None
    observer_gain: ScalarOrVec | None = None
    threshold: ScalarOrVec | None = None
    release: ScalarOrVec | None = None
    norm_threshold: float | None = None
    norm_release: float | None = None
    reaction: str | None = None
    kc: ScalarOrVec | None = None
    stiffness: ScalarOrVec | None = None
    damping: ScalarOrVec | None = None
    reflex_gain: ScalarOrVec | None = None
    reflex_duration: float | None = None
    torque_limit: ScalarOrVec | None = None
    estimator: str | None = None
    estimator_gain: float | None = None
    min_force: float | None = None
    initial_distance: float | None = None
    error_kd: bool | None = None
    contact_threshold: ScalarOrVec | None = None
    threshold_velocity_gain: ScalarOrVec | None = None
    bias_window: float | None = None
    reaction_filter: float | None = None
    brake_rate: float | None = None
    release_delay: float | None = None
    estimator_law: str | None = None
    friction: ControllerFriction | None = None
    bandwidth: ScalarOrVec | None = None
    k1: ScalarOrVec | None = None
    k2: ScalarOrVec | None = None
    t1: ScalarOrVec | None = None
    t2: ScalarOrVec | None = None

    def kwargs(self, n: int | None = None) -> dict[str, Any]:
        """Keyword arguments for `phri.Controller` (None entries left to its defaults) of an
        arm of `n` joints (needed with a friction model).

        An infinite torque limit (no limit) is passed as the largest float, which the Rust
        controller accepts; a limit that is infinite on every joint is left out (none)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if f.name == "friction":
                if n is None:
                    raise PhriError("controller.friction: the number of joints is needed")
                out[f.name] = v.build(n)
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
    "hold": constant `position` (rad; default the experiment pose (0, 0.6) for two joints);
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
    the reference at t = 0 (`phri.sim.geometry.deflected_pose`)."""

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
        (`phri.sim.geometry.deflected_pose`)."""
        if self.pose is not None:
            return tuple(float(v) for v in self.pose)
        from .geometry import deflected_pose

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
        link_width: float = WorldConfig.link_width,
    ) -> dict[str, float]:
        """Predicted times (s from t = 0) of the script for an arm starting at `q_start` (rad):
        "touch" (first contact), "hold" (the wrist reaches its goal), "release" and "done" (the
        wrist is back at its start). Kinematic: the force servo of the hold may shift the
        release by a few ms."""
        from .geometry import touch_coordinate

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

    `robot` is the controller's model of the arm; `plant` the arm the world simulates (its
    true dynamics; None: the same as `robot`). A model identified on the true arm goes in
    `robot` (with its friction in ``controller.friction``) and the true arm in `plant`; the
    world's mismatch factors scale the plant (`true_arm`).

    Per-joint settings left at None (controller kp, kd, torque_limit; friction viscous,
    coulomb; sensors torque_limit) are filled in at construction for this scenario's robot, any
    number of joints; the default robot gets exactly the paper's values (docs/conventions.md).
    `replace(robot=...)` keeps the values already filled in (validation then names them)."""

    name: str = "custom"
    duration: float = 5.0
    dt: float = 0.001
    seed: int = 0
    robot: RobotConfig = field(default_factory=RobotConfig)
    plant: RobotConfig | None = None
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
            if not 1 <= n <= phri.MAX_LINKS:
                return  # nothing is built for an arm that size; `validate` says why
            arm = self.robot.build()
        except (PhriError, TypeError, AttributeError):
            return
        for name, cfg in (
            ("controller", self.controller),
            ("friction", self.friction),
            ("sensors", self.sensors),
        ):
            changes = {
                key: value
                for key, value in _joint_defaults(name, n, self.robot, arm).items()
                if getattr(cfg, key, 0.0) is None
            }
            if changes and dataclasses.is_dataclass(cfg):
                object.__setattr__(self, name, replace(cfg, **changes))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """A scenario from a (TOML-like) dict; unknown keys or wrong types raise PhriError.
        The result is validated."""
        scenario = build(cls, data, "")
        scenario.validate()
        return scenario

    @classmethod
    def from_toml(cls, source: str | os.PathLike) -> Scenario:
        """A scenario from a TOML file path, or from TOML text (when `source` is a str that
        contains a newline or '=')."""
        if isinstance(source, str) and ("\n" in source or "=" in source):
            where = "scenario"
            data = parse_toml(source, where)
        else:
            path = Path(source)
            where = str(path)
            data = read_toml(path, "scenario", MAX_SCENARIO_BYTES)
        try:
            return cls.from_dict(data)
        except PhriError as exc:
            if where == "scenario":
                raise
            raise exc.in_file(where) from None

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a plain dict (JSON/TOML-ready; None entries dropped)."""
        return drop_none(dataclasses.asdict(self))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (`dataclasses.replace`)."""
        return replace(self, **changes)

    def true_arm(self) -> phri.PlanarArm:
        """The arm the world simulates before its mismatch factors: `plant`, or `robot`."""
        return (self.plant if self.plant is not None else self.robot).build()

    @property
    def ticks(self) -> int:
        """Number of control periods of the run."""
        ticks = self.duration / self.dt if self.dt > 0 else math.inf
        if not (math.isfinite(ticks) and ticks <= 2**62):
            raise PhriError(
                f"duration: {self.duration} s at dt = {self.dt} s is not a number of periods"
            )
        return round(ticks)

    # ------------------------------------------------------------------- validation
    def validate(self) -> Scenario:
        """Checks every value; raises `phri.PhriError` naming the first bad field. Returns self."""
        validate(self)
        return self


def _first_then_rest(first: float, rest: float, n: int) -> Vec:
    """`first` on joint 0 and `rest` on every further joint."""
    return (float(first),) + (float(rest),) * max(n - 1, 0)


def paper_viscous(n: int) -> Vec:
    """The paper-like viscous joint friction (N·m·s/rad) for `n` joints: `FRICTION_VISCOUS`,
    joint 0's value on joint 0 and joint 1's on every further joint."""
    return _first_then_rest(*FRICTION_VISCOUS, n)


def paper_coulomb(n: int) -> Vec:
    """The paper-like Coulomb joint friction (N·m) for `n` joints (see `paper_viscous`)."""
    return _first_then_rest(*FRICTION_COULOMB, n)


def _joint_defaults(
    section: str, n: int, robot: RobotConfig, arm: phri.PlanarArm
) -> dict[str, Any]:
    """The per-joint defaults of `section` ("controller", "friction", "sensors") for `n` joints:
    the controller's kp and kd as `phri.Controller` resolves them for this arm (the core owns
    them), the paper-like friction, and the torque limits — the paper's
    (`phri._core.PAPER_TORQUE_LIMIT`) on the default robot, none (inf) on any other robot."""
    default_robot = robot.lengths is None and robot.masses is None
    limit = PAPER_TORQUE_LIMIT if default_robot and n == 2 else math.inf
    if section == "controller":
        settings = phri.Controller(arm).settings
        return {
            "kp": tuple(settings["kp"]),
            "kd": tuple(settings["kd"]),
            "torque_limit": limit,
        }
    if section == "friction":
        return {"viscous": paper_viscous(n), "coulomb": paper_coulomb(n)}
    if section == "sensors":
        return {"torque_limit": limit}
    raise ValueError(section)  # pragma: no cover
