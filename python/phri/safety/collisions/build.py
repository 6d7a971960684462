"""A collision case made concrete: the `phri.sim` scenario, the reference it tracks and the
geometry of the part."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

import phri
from phri import PhriError
from phri.safety.limits import LimitTable, default_limits

from .cases import BODY_PARTS, REACTIONS, BodyPart, CollisionCase
from .metrics import _penetration

if TYPE_CHECKING:  # phri.sim imports pymunk: only when a run is made
    from phri.sim import Scenario

__all__ = ["BuiltCase", "build_case"]


def _shape(s: float) -> float:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _dshape(s: float) -> float:
    return 30 * s**2 - 60 * s**3 + 30 * s**4


@dataclass(frozen=True)
class BuiltCase:
    """A case made concrete: the phri.sim scenario, the reference it tracks and the geometry.

    Attributes:
        case: the case.
        scenario: the `phri.sim.Scenario` (its trajectory is the approach; the full reference,
            with dwell and retreat, is `reference`).
        reference: (q_d, qd_d, qdd_d), each (ticks, 2) (rad, rad/s, rad/s²).
        t_contact_s: when the reference reaches the undeformed surface (s).
        stiffness_n_per_m: the part's mount stiffness (N/m).
        centre_m, radius_m: the part's rest centre (m, base frame) and radius (m).
        lever_m: the point's normal speed per unit joint-0 speed at the contact pose (m/rad).
        t_retreat_s: when the reference leaves its goal (s; the end of the run without
            retreat).
    """

    case: CollisionCase
    scenario: Scenario
    reference: tuple[np.ndarray, np.ndarray, np.ndarray]
    t_contact_s: float
    stiffness_n_per_m: float
    centre_m: tuple[float, float]
    radius_m: float
    lever_m: float
    t_retreat_s: float


def _check_case(c: CollisionCase) -> BodyPart:
    if c.part not in BODY_PARTS:
        raise PhriError(
            f"part: unknown body part {c.part!r}; expected one of {list(BODY_PARTS)}", arg="part"
        )
    if c.reaction not in REACTIONS:
        raise PhriError(
            f"reaction: must be one of {list(REACTIONS)}, got {c.reaction!r}", arg="reaction"
        )
    if c.link not in (0, 1):
        raise PhriError(f"link: the default robot has links 0 and 1, got {c.link}", arg="link")
    length = float(phri.PlanarArm.default().lengths[c.link])
    if not (math.isfinite(c.distance_m) and 0.0 < c.distance_m <= length):
        raise PhriError(
            f"distance_m: must be in (0, {length}] m on link {c.link}, got {c.distance_m}",
            arg="distance_m",
        )
    for name in ("speed_m_s", "depth_m", "runup_rad", "max_acceleration_rad_s2"):
        v = getattr(c, name)
        if v is None and name == "runup_rad":
            continue
        if not (math.isfinite(v) and v > 0.0):
            raise PhriError(f"{name}: must be finite and > 0, got {v}")
    for name in ("dwell_s", "settle_s", "t_start_s"):
        v = getattr(c, name)
        if not (math.isfinite(v) and v >= 0.0):
            raise PhriError(f"{name}: must be finite and ≥ 0, got {v}")
    if not math.isfinite(c.elbow_rad) or abs(math.cos(c.elbow_rad)) < 0.05:
        raise PhriError(
            f"elbow_rad: must be finite and away from ±π/2, got {c.elbow_rad}", arg="elbow_rad"
        )
    return BODY_PARTS[c.part]


def build_case(case: CollisionCase, *, limits: LimitTable | None = None) -> BuiltCase:
    """Makes `case` concrete (see `BuiltCase`); raises `phri.PhriError` naming a bad field."""
    from phri import sim
    from phri.sim.geometry import approach_line, normal_velocity

    part = _check_case(case)
    limits = limits or default_limits()
    arm = sim.RobotConfig().build()
    q_c = np.array([0.0, case.elbow_rad])
    # Normal speed (m/s) of the point per rad/s of joint 0.
    lever = normal_velocity(arm, q_c, (1.0, 0.0), case.link, case.distance_m)
    if abs(lever) < 0.05:
        raise PhriError(
            f"distance_m: joint 0 barely moves the point at {case.distance_m} m on link "
            f"{case.link} along its normal at elbow {case.elbow_rad} rad",
            arg="distance_m",
        )
    side = 1 if lever > 0 else -1
    overshoot = case.depth_m / abs(lever)
    qd0 = case.speed_m_s / abs(lever)

    def profile(runup: float) -> tuple[float, float, float]:
        """(s_c, move duration, peak acceleration) of a minimum-jerk sweep with this run-up:
        s_c where it crosses the contact, the duration that gives the speed there."""
        travel = runup + overshoot
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _shape(mid) < runup / travel else (lo, mid)
        s_c = 0.5 * (lo + hi)
        move = travel * _dshape(s_c) / qd0
        return s_c, move, 5.7735 * travel / move**2

    runup = case.runup_rad if case.runup_rad is not None else 0.4
    try:
        s_c, move, accel = profile(runup)
    except (ZeroDivisionError, OverflowError):
        move = math.nan
    if not (math.isfinite(move) and move > 0.0):
        raise PhriError(
            f"speed_m_s: {case.speed_m_s} m/s with depth_m = {case.depth_m} m gives no usable "
            f"motion (its duration is {move} s)",
            arg="speed_m_s",
        )
    while case.runup_rad is None and accel > case.max_acceleration_rad_s2 and runup < 3.0:
        runup = min(1.25 * runup, 3.0)
        s_c, move, accel = profile(runup)
    t0 = case.t_start_s
    t_contact = t0 + s_c * move
    start = (-side * runup, case.elbow_rad)
    goal = (side * overshoot, case.elbow_rad)
    t_back = t0 + move + case.dwell_s
    duration = t_back + (move + case.settle_s if case.retreat else 0.0)
    dt = 0.001
    ticks = round(duration / dt)
    t = np.arange(ticks) * dt
    q_d, qd_d, qdd_d = sim.min_jerk(t, start, goal, t0, move)
    if case.retreat:
        back = t > t_back
        qb, qdb, qddb = sim.min_jerk(t[back], goal, start, t_back, move)
        q_d[back], qd_d[back], qdd_d[back] = qb, qdb, qddb

    k = part.stiffness(limits, clamped=case.clamped)
    m = part.surface_mass_kg
    link_width = sim.WorldConfig().link_width
    surface, u, _ = approach_line(
        arm, q_c, case.link, case.distance_m, side=side, link_width=link_width
    )
    centre = surface - (part.radius_m + 5e-4) * u  # 0.5 mm clear of the link at the contact pose
    obstacle = sim.ObstacleConfig(
        name=case.part,
        region=part.region,
        position=(float(centre[0]), float(centre[1])),
        radius=part.radius_m,
        mass=m,
        stiffness=k,
        damping=2.0 * part.damping_ratio * math.sqrt(k * m),
    )
    ctl = sim.ControllerConfig(
        residual=case.residual,
        reaction=case.reaction,
        threshold=tuple(float(v) for v in case.threshold_nm),
    )
    if case.controller:
        ctl = replace(ctl, **dict(case.controller))
    scenario = sim.Scenario(
        name=f"collision {case.part} link {case.link} {case.reaction}",
        duration=round(ticks * dt, 6),
        dt=dt,
        seed=case.seed,
        world=sim.WorldConfig(
            substeps=case.substeps,
            mismatch_mass=tuple(case.mismatch_mass),
            mismatch_inertia=tuple(case.mismatch_inertia),
            mismatch_com=tuple(case.mismatch_com),
        ),
        friction=sim.friction_preset(case.friction),
        sensors=sim.sensor_preset(case.sensors),
        controller=ctl,
        trajectory=sim.TrajectoryConfig(
            kind="move", position=start, goal=goal, t_start=t0, move_duration=move
        ),
        obstacles=(obstacle,),
    ).validate()
    clear = _penetration(arm, np.asarray([start]), link_width, centre, part.radius_m)
    if clear[0] > 0.0:
        raise PhriError(
            f"runup_rad: the {case.part} overlaps the arm at the start pose; change "
            f"runup_rad ({runup:.3f}), elbow_rad ({case.elbow_rad}) or distance_m",
            arg="runup_rad",
        )
    return BuiltCase(
        case=case,
        scenario=scenario,
        reference=(q_d, qd_d, qdd_d),
        t_contact_s=t_contact,
        stiffness_n_per_m=k,
        centre_m=(float(centre[0]), float(centre[1])),
        radius_m=part.radius_m,
        lever_m=abs(lever),
        t_retreat_s=t_back,
    )
