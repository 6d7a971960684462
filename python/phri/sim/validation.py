"""Validation of a scenario's fields: every value of the configuration checked once, before a
run, with `phri.PhriError` naming the field (``hand.distance: must be in [0, 0.4], got 0.5``).
The world built from a validated scenario does not check its arguments again.

Besides each field's own range, the sizes that cost memory or time are capped (docs/errors.md):
`DT_RANGE` (s), at most `MAX_TICKS` control periods, `MAX_SUBSTEPS` physics substeps and
`MAX_ITERATIONS` solver iterations per period, `MAX_LINKS` links, `MAX_OBSTACLES` obstacles,
seeds below 2**63."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from phri import PhriError
from phri._core import MAX_LINKS, RESIDUALS, Controller

if TYPE_CHECKING:  # pragma: no cover
    from .config import HandConfig, ObstacleConfig, ScalarOrVec, Scenario, Vec

__all__ = [
    "DT_RANGE",
    "ESTIMATORS",
    "FRICTION_MODELS",
    "GENERATOR_GAINS",
    "KIND_GAINS",
    "MAX_ITERATIONS",
    "MAX_OBSTACLES",
    "MAX_SUBSTEPS",
    "MAX_TICKS",
    "REACTIONS",
    "REGIONS",
    "RESIDUALS",
    "VELOCITY_ESTIMATORS",
    "validate",
]

# The names the configuration accepts.
#: Body regions a human part may carry: the ISO/TS 15066 body model, plus coarse "head" and
#: "torso".
REGIONS = (
    "skull_forehead",
    "face",
    "neck",
    "back_shoulders",
    "chest",
    "abdomen",
    "pelvis",
    "upper_arm",
    "lower_arm",
    "hand",
    "thigh",
    "lower_leg",
    "head",
    "torso",
)

#: The controller's options that take a name, and the names it knows (`phri.Controller`).
REACTIONS = ("none", "stop", "strategy", "impedance", "reflex", "brake")
ESTIMATORS = ("adaptive", "direct")
ESTIMATOR_LAWS = ("ratio", "normalised")
#: The gains of each residual generator of the controller (per joint; docs/residuals.md), as
#: `phri.Controller` and `phri.replay_residual` name them.
KIND_GAINS = {"dob": ("bandwidth",), "super_twisting": ("k1", "k2", "t1", "t2")}
#: Every residual generator's gain.
GENERATOR_GAINS = tuple(g for names in KIND_GAINS.values() for g in names)
#: The joint-friction models and the velocity estimators of the simulated world.
FRICTION_MODELS = ("lugre", "viscous_coulomb", "none")
VELOCITY_ESTIMATORS = ("tracking", "lowpass", "true")

#: The control period's range (s): 10 µs to 50 ms.
DT_RANGE = (1e-5, 0.05)
#: The most control periods of a run: 5 million (83 min at 1 kHz; the log of a two-link run is
#: then ~3 GB).
MAX_TICKS = 5_000_000
#: The most physics substeps and solver iterations per period.
MAX_SUBSTEPS = 1000
MAX_ITERATIONS = 1000
#: The most obstacles (body parts) of a scenario.
MAX_OBSTACLES = 100


def _finite(path: str, v: float) -> None:
    if not math.isfinite(v):
        raise PhriError(f"{path}: must be finite, got {v}", field=path, value=v)


def _positive(path: str, v: float) -> None:
    if not (math.isfinite(v) and v > 0.0):
        raise PhriError(f"{path}: must be finite and > 0, got {v}", field=path, value=v)


def _limit(path: str, v: float) -> None:
    """A torque limit: > 0, `inf` meaning no limit."""
    if math.isnan(v) or v <= 0.0:
        raise PhriError(f"{path}: must be > 0 (inf = no limit), got {v}", field=path, value=v)


def _nonneg(path: str, v: float) -> None:
    if not (math.isfinite(v) and v >= 0.0):
        raise PhriError(f"{path}: must be finite and ≥ 0, got {v}", field=path, value=v)


def _optional(check, path: str, v: float | None) -> None:
    """`check(path, v)` unless `v` is None (the controller's own default)."""
    if v is not None:
        check(path, v)


def _choice(path: str, v: str | None, options: Sequence[str]) -> None:
    """`v` is one of `options`, or None (the default)."""
    if v is not None and v not in options:
        raise PhriError(f"{path}: must be one of {list(options)}, got {v!r}", field=path, value=v)


def _vec(path: str, v: Vec, n: int) -> None:
    if len(v) != n:
        raise PhriError(f"{path}: must have {n} entries (one per joint), got {len(v)}", field=path)
    for i, x in enumerate(v):
        _finite(f"{path}[{i}]", x)


def _per_joint(path: str, v: ScalarOrVec | None, n: int, check) -> None:
    """A scalar or length-n value whose every entry passes `check(path, x)`."""
    if v is None:
        return
    if isinstance(v, tuple):
        if len(v) != n:
            raise PhriError(
                f"{path}: must be a scalar or have {n} entries, got {len(v)}", field=path
            )
        for i, x in enumerate(v):
            check(f"{path}[{i}]", x)
    else:
        check(path, v)


def _robot(prefix: str, robot: Any) -> int:
    """Checks an arm's parameters (`RobotConfig`), naming the fields `prefix`.…; returns n."""
    lengths, masses, com, inertias = robot.parameters()
    n = len(lengths)
    if n < 1:
        raise PhriError(
            f"{prefix}.lengths: the arm needs at least one link", field=f"{prefix}.lengths"
        )
    if n > MAX_LINKS:
        raise PhriError(
            f"{prefix}.lengths: at most {MAX_LINKS} links, got {n}", field=f"{prefix}.lengths"
        )
    for name, vals in (("masses", masses), ("com", com), ("inertias", inertias)):
        if len(vals) != n:
            raise PhriError(
                f"{prefix}.{name}: must have {n} entries (one per link), got {len(vals)}",
                field=f"{prefix}.{name}",
            )
    for i in range(n):
        _positive(f"{prefix}.lengths[{i}]", lengths[i])
        _positive(f"{prefix}.masses[{i}]", masses[i])
        _positive(f"{prefix}.inertias[{i}]", inertias[i])
        if not (math.isfinite(com[i]) and 0.0 <= com[i] <= lengths[i]):
            raise PhriError(
                f"{prefix}.com[{i}]: must be in [0, {lengths[i]}], got {com[i]}",
                field=f"{prefix}.com",
                index=i,
            )
    _finite(f"{prefix}.gravity", robot.gravity)
    return n


def validate(s: Scenario) -> None:
    """Checks every field of `s`; raises `phri.PhriError` naming the first bad one."""
    _positive("dt", s.dt)
    if not DT_RANGE[0] <= s.dt <= DT_RANGE[1]:
        raise PhriError(
            f"dt: must be in [{DT_RANGE[0]:g}, {DT_RANGE[1]:g}] s, got {s.dt}", field="dt"
        )
    _positive("duration", s.duration)
    if s.duration < s.dt:
        raise PhriError(
            f"duration: must be at least one control period ({s.dt} s), got {s.duration}",
            field="duration",
        )
    if s.duration / s.dt > MAX_TICKS:
        raise PhriError(
            f"duration: at most {MAX_TICKS} control periods ({MAX_TICKS * s.dt:g} s at dt = "
            f"{s.dt} s), got {s.duration}",
            field="duration",
        )
    if not 0 <= s.seed < 2**63:
        raise PhriError(f"seed: must be in [0, 2**63), got {s.seed}", field="seed")
    n = _robot("robot", s.robot)
    if s.plant is not None:
        if _robot("plant", s.plant) != n:
            raise PhriError(
                f"plant.lengths: the simulated arm must have the model's {n} links, got "
                f"{len(s.plant.parameters()[0])}",
                field="plant.lengths",
            )
        if s.plant.rotor_inertia is not None or s.plant.gear_ratio is not None:
            raise PhriError(
                "plant.rotor_inertia: the pymunk world simulates the links only",
                field="plant.rotor_inertia",
            )
    lengths, _, com, _ = (s.plant or s.robot).parameters()

    w = s.world
    if not 1 <= w.substeps <= MAX_SUBSTEPS:
        raise PhriError(
            f"world.substeps: must be in [1, {MAX_SUBSTEPS}], got {w.substeps}",
            field="world.substeps",
        )
    if not 1 <= w.iterations <= MAX_ITERATIONS:
        raise PhriError(
            f"world.iterations: must be in [1, {MAX_ITERATIONS}], got {w.iterations}",
            field="world.iterations",
        )
    _positive("world.link_width", w.link_width)
    _nonneg("world.collision_slop", w.collision_slop)
    for name in ("mismatch_mass", "mismatch_inertia", "mismatch_com"):
        _per_joint(f"world.{name}", getattr(w, name), n, _positive)
    scale_c = w.mismatch_com if isinstance(w.mismatch_com, tuple) else (w.mismatch_com,) * n
    for i in range(n):
        if com[i] * scale_c[i] > lengths[i]:
            raise PhriError(
                f"world.mismatch_com[{i}]: moves the centre of mass off the link "
                f"({com[i] * scale_c[i]} m > {lengths[i]} m)",
                field="world.mismatch_com",
                index=i,
            )

    f = s.friction
    _choice("friction.model", f.model, FRICTION_MODELS)
    if f.model != "none":
        _per_joint("friction.viscous", f.viscous, n, _nonneg)
        _per_joint("friction.coulomb", f.coulomb, n, _nonneg)
        if not (math.isfinite(f.static_ratio) and f.static_ratio >= 1.0):
            raise PhriError(
                f"friction.static_ratio: must be finite and ≥ 1, got {f.static_ratio}",
                field="friction.static_ratio",
            )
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
            raise PhriError(
                f"sensors.decoding: must be 1, 2 or 4, got {se.decoding}", field="sensors.decoding"
            )
        if se.encoder_ppr < 1:
            raise PhriError(
                f"sensors.encoder_ppr: must be ≥ 1, got {se.encoder_ppr}",
                field="sensors.encoder_ppr",
            )
        _nonneg("sensors.jitter_counts", se.jitter_counts)
        _choice("sensors.velocity", se.velocity, VELOCITY_ESTIMATORS)
        _positive("sensors.velocity_hz", se.velocity_hz)
        if se.velocity_hz >= 0.5 / s.dt:
            raise PhriError(
                f"sensors.velocity_hz: must be below the Nyquist frequency "
                f"{0.5 / s.dt} Hz, got {se.velocity_hz}",
                field="sensors.velocity_hz",
            )
        _positive("sensors.velocity_damping", se.velocity_damping)
    _per_joint("sensors.torque_limit", se.torque_limit, n, _limit)
    _per_joint("sensors.torque_noise", se.torque_noise, n, _nonneg)

    c = s.controller
    _per_joint("controller.kp", c.kp, n, _positive)
    _per_joint("controller.kd", c.kd, n, _positive)
    _choice("controller.residual", c.residual, RESIDUALS)
    _per_joint("controller.observer_gain", c.observer_gain, n, _positive)
    _per_joint("controller.threshold", c.threshold, n, _positive)
    _per_joint("controller.release", c.release, n, _nonneg)
    if c.norm_threshold is not None:
        _positive("controller.norm_threshold", c.norm_threshold)
    if c.norm_release is not None:
        if c.norm_threshold is None:
            raise PhriError(
                "controller.norm_release: given without controller.norm_threshold",
                field="controller.norm_release",
            )
        _nonneg("controller.norm_release", c.norm_release)
    _choice("controller.reaction", c.reaction, REACTIONS)
    _per_joint("controller.kc", c.kc, n, _nonneg)
    _per_joint("controller.stiffness", c.stiffness, n, _nonneg)
    _per_joint("controller.damping", c.damping, n, _nonneg)
    _per_joint("controller.reflex_gain", c.reflex_gain, n, _nonneg)
    _per_joint("controller.contact_threshold", c.contact_threshold, n, _positive)
    _per_joint("controller.threshold_velocity_gain", c.threshold_velocity_gain, n, _nonneg)
    _optional(_nonneg, "controller.bias_window", c.bias_window)
    _optional(_positive, "controller.reflex_duration", c.reflex_duration)
    _per_joint("controller.torque_limit", c.torque_limit, n, _limit)
    _choice("controller.estimator", c.estimator, ESTIMATORS)
    _choice("controller.estimator_law", c.estimator_law, ESTIMATOR_LAWS)
    _optional(_nonneg, "controller.reaction_filter", c.reaction_filter)
    _optional(_positive, "controller.brake_rate", c.brake_rate)
    _optional(_nonneg, "controller.release_delay", c.release_delay)
    if c.friction is not None:
        try:
            c.friction.build(n)
        except PhriError as exc:
            field = "controller.friction" + (f".{exc.arg}" if exc.arg else "")
            raise exc.restated(f"controller.friction.{exc}", field=field, arg=None) from None
    _optional(_positive, "controller.estimator_gain", c.estimator_gain)
    _optional(_nonneg, "controller.min_force", c.min_force)
    _optional(_nonneg, "controller.initial_distance", c.initial_distance)
    _generator_gains(s, n)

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
        raise PhriError(
            "trajectory: a sinusoid needs offset, amplitude and omega", field="trajectory"
        )
    if tr.kind == "move" and tr.goal is None:
        raise PhriError("trajectory.goal: required for a move", field="trajectory.goal")
    _nonneg("trajectory.t_start", tr.t_start)
    _positive("trajectory.move_duration", tr.move_duration)
    if s.initial_q is not None:
        _vec("initial_q", s.initial_q, n)
    if s.initial_qd is not None:
        _vec("initial_qd", s.initial_qd, n)

    if s.hand is not None:
        _validate_hand(s.hand, lengths, s.world.link_width)
    names = [s.hand.name] if s.hand is not None else []
    if len(s.obstacles) > MAX_OBSTACLES:
        raise PhriError(
            f"obstacles: at most {MAX_OBSTACLES}, got {len(s.obstacles)}", field="obstacles"
        )
    for i, ob in enumerate(s.obstacles):
        _validate_obstacle(f"obstacles[{i}]", ob)
        names.append(ob.name)
    if len(set(names)) != len(names):
        raise PhriError(
            f"obstacles: every human part needs a unique name, got {names}", field="obstacles"
        )


def _generator_gains(s: Scenario, n: int) -> None:
    """The residual generators' gains the scenario gives: each entry finite and > 0 (`bandwidth`,
    `k1`) or ≥ 0 (`k2`, `t1`, `t2`), then the discrete observers' stability bounds at the
    scenario's dt (ω·dt ≤ 1, K₁·dt < 2), which the core states: a controller is built with those
    gains and a gain it refuses is named as the field. Like the core, a gain is checked whether
    or not the residual in use reads it."""
    c = s.controller
    _per_joint("controller.bandwidth", c.bandwidth, n, _positive)
    _per_joint("controller.k1", c.k1, n, _positive)
    for name in ("k2", "t1", "t2"):
        _per_joint(f"controller.{name}", getattr(c, name), n, _nonneg)
    given = {
        name: list(v) if isinstance(v, tuple) else v
        for name in GENERATOR_GAINS
        if (v := getattr(c, name)) is not None
    }
    if not given:
        return
    try:
        Controller(s.robot.build(), dt=s.dt, **given)
    except PhriError as exc:
        if exc.arg in given:
            field = f"controller.{exc.arg}"
            raise exc.restated(f"controller.{exc}", field=field, arg=None) from None
        # Another setting at its default is refused at this dt: the run names it.


def _validate_hand(h: HandConfig, lengths: Vec, link_width: float) -> None:
    n = len(lengths)
    if not 0 <= h.link < n:
        raise PhriError(
            f"hand.link: unknown link {h.link}; the arm has links 0 to {n - 1}", field="hand.link"
        )
    ln = lengths[h.link]
    if not (math.isfinite(h.distance) and 0.0 <= h.distance <= ln):
        raise PhriError(
            f"hand.distance: must be in [0, {ln}], got {h.distance}", field="hand.distance"
        )
    if h.side not in (1, -1):
        raise PhriError(f"hand.side: must be 1 or -1, got {h.side}", field="hand.side")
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
            f"hand.region: unknown body region {h.region!r}; expected one of {list(REGIONS)}",
            field="hand.region",
        )
    _positive("world.link_width", link_width)


def _validate_obstacle(path: str, ob: ObstacleConfig) -> None:
    if ob.region not in REGIONS:
        raise PhriError(
            f"{path}.region: unknown body region {ob.region!r}; expected one of {list(REGIONS)}",
            field=f"{path}.region",
        )
    _vec(f"{path}.position", ob.position, 2)
    _choice(f"{path}.shape", ob.shape, ("circle", "box"))
    _choice(f"{path}.mount", ob.mount, ("spring", "fixed"))
    if ob.shape == "circle":
        _positive(f"{path}.radius", ob.radius)
    else:
        if len(ob.size) != 2:
            raise PhriError(
                f"{path}.size: must be (width, height), got {ob.size}", field=f"{path}.size"
            )
        for i, v in enumerate(ob.size):
            _positive(f"{path}.size[{i}]", v)
    _finite(f"{path}.angle", ob.angle)
    _positive(f"{path}.mass", ob.mass)
    _positive(f"{path}.stiffness", ob.stiffness)
    _nonneg(f"{path}.damping", ob.damping)
    _nonneg(f"{path}.friction", ob.friction)
