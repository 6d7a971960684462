"""Unexpected collisions: a moving arm runs into a body part; reactions compared on the same runs.

A `CollisionCase` describes one run on the default robot (SPEC §7): joint 0 sweeps (minimum jerk)
so that the point at `distance_m` on `link` meets a body part (`BODY_PARTS`: hand, lower arm,
chest, head) at `speed_m_s` along the link's normal, and the reference carries on `depth_m` past
the part's undeformed surface (the arm "wants" to go through). `clamped` backs the part by a
wall. `reaction` is the controller's reaction: "none", "stop", "impedance" (joint impedance with
low stiffness), "strategy" (the paper's) or "reflex" (τ = g + K_R r for a short phase, then a
latched hold). `run_case` simulates it (phri.sim) and measures `collision_metrics`;
`compare_reactions` runs one case with every reaction.

**The body-part model.** phri.sim's obstacle is one rigid shape of mass m on a spring–damper
mount. A rigid contact transfers the momentum μ·v (μ the reduced mass of arm and part) within one
physics substep, which the 1 kHz force sensor reads as a spike of μ v / 1 ms in the first tick —
for the ISO/TS 15066 hand mass of 0.6 kg at 0.5 m/s ~220 N, whatever the reaction: the spike is
over before any controller can act. The part is therefore modelled as a light contact surface
(`surface_mass_kg`, 0.05 kg: skin and soft tissue; spike ~25 N at 0.5 m/s) on a spring whose
stiffness is the region's effective spring constant (ISO/TS 15066 Table A.3, from the limit
table) in series with how firmly the person holds the part (`support_stiffness_n_per_m`,
project choice) for a free part, or the spring constant alone for a clamped part (rigid wall
behind it). The peak force of a free impact is then ~v √(k m_robot) and builds over a few ms;
it, the force after the first 20 ms (`peak_force_after_n`), the impulse and the clamping force
are what reactions can change, and what `compare_reactions` shows. A two-mass body model
(surface spring, then the part's effective mass on its support) is not available in phri.sim.

**What the reactions do in a clamp.** "stop" latches the *measured* position of the detection
tick. The paper's servo is soft at the contact point (the stiffness M K_P seen through the
Jacobian: a few N/mm on link 0, well under 1 N/mm on link 1) compared with clamped tissue
(25–150 N/mm), so the part pushes the arm back until the force is about the servo stiffness
times the penetration at detection: the stop keeps pressing with that force (a few N with the
momentum residual, ~15 N with the slower error residual) for as long as it is latched. The
strategy and the impedance keep tracking q_d with more compliance: a clamp deep inside q_d
stays pressed, with less force, and is let go when the task retreats (`retreat=True`); in a
stiff clamp the strategy may alternate between yielding and pressing as its estimate crosses
the release level. The reflex pushes the arm back along the contact force and then holds clear.

Units: m, m/s, s, N, N·s, kg, N/m; times in the metrics are s unless the name says ms.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import phri
from phri import PhriError
from phri.safety import DEFAULT_TRANSIENT_WINDOW_S, LimitTable, default_limits

if TYPE_CHECKING:  # phri.sim imports pymunk: only when a run is made
    from phri.sim import Log, Scenario

__all__ = [
    "BODY_PARTS",
    "REACTIONS",
    "BodyPart",
    "BuiltCase",
    "CaseResult",
    "CollisionCase",
    "build_case",
    "clamping",
    "collision_metrics",
    "compare_reactions",
    "format_comparison",
    "hand_collision",
    "plot_comparison",
    "run_case",
]

#: The reactions compared, in the order of the tables.
REACTIONS = ("none", "stop", "impedance", "strategy", "reflex")

#: A tick counts as contact when the force sensor reads more than this (N).
CONTACT_FORCE_N = 0.1


@dataclass(frozen=True)
class BodyPart:
    """A body part as phri.sim obstacle (see the module doc for the model).

    Attributes:
        region: the ISO/TS 15066 region (or alias) whose limits and spring constant apply.
        radius_m: radius of the part's circle (m).
        surface_mass_kg: mass of the contact surface that moves with the contact (kg).
        support_stiffness_n_per_m: how firmly the person holds a free part (N/m), in series
            with the region's spring constant; project choice, not from a standard.
        damping_ratio: damping of the mount as a fraction of critical.
    """

    region: str
    radius_m: float
    surface_mass_kg: float = 0.05
    support_stiffness_n_per_m: float = 3000.0
    damping_ratio: float = 0.3

    def stiffness(self, limits: LimitTable, *, clamped: bool) -> float:
        """The mount stiffness (N/m): the region's spring constant (clamped: a rigid wall
        behind the part), or that in series with the support (free)."""
        k = limits[self.region].stiffness_n_per_m
        if k is None:
            raise PhriError(f"{self.region}: the limit table gives no spring constant")
        if clamped:
            return k
        s = self.support_stiffness_n_per_m
        return 1.0 / (1.0 / k + 1.0 / s)


#: The body parts a case can name. Radii (m) are the part's size seen from the arm; support
#: stiffnesses (N/m) are project choices: a hand or forearm held out in the air gives way
#: easily, the chest and head less.
BODY_PARTS: dict[str, BodyPart] = {
    "hand": BodyPart("hand", radius_m=0.04, support_stiffness_n_per_m=3000.0),
    "lower_arm": BodyPart("lower_arm", radius_m=0.04, support_stiffness_n_per_m=3000.0),
    "chest": BodyPart("chest", radius_m=0.15, support_stiffness_n_per_m=20000.0),
    "head": BodyPart("head", radius_m=0.09, support_stiffness_n_per_m=8000.0),
}


@dataclass(frozen=True)
class CollisionCase:
    """One collision run on the default robot (SPEC §7: two links, 0.5 m and 0.4 m).

    Geometry and motion:
        part: a key of `BODY_PARTS`.
        link, distance_m: where the part meets the arm (link 0 or 1; m from joint `link`).
        speed_m_s: normal speed of that point when it meets the part (m/s, of the reference).
        elbow_rad: q_1 during the motion (rad); joint 0 sweeps.
        depth_m: how far past the part's undeformed surface the reference goes (m).
        runup_rad: joint-0 travel before the contact (rad); None: 0.4 rad, lengthened until
            the reference's peak joint-0 acceleration is at most `max_acceleration_rad_s2`
            (rad/s²; default 8, that of the SPEC calibration trajectory). A faster start makes
            the velocity estimate of quantized encoders lag, and the residual with it: false
            alarms that the calibrated thresholds were never meant to cover.
        clamped: a rigid wall behind the part (see `BodyPart.stiffness`).
        dwell_s: time the reference rests at its goal (s).
        retreat: after the dwell, the reference returns to its start (same profile) and the run
            goes on for `settle_s` (s).
        t_start_s: when the motion starts (s).

    Controller and world:
        reaction: one of `REACTIONS`.
        residual: "momentum" or "error".
        threshold: detection thresholds (N·m, per joint).
        controller: other `phri.sim.ControllerConfig` fields, as (name, value) pairs.
        detector: extra `phri.Controller` keyword settings not in ControllerConfig (e.g.
            ``contact_threshold``), as (name, value) pairs.
        sensors, friction: phri.sim preset names ("ideal", "x4", "x1", "paper"; "none",
            "lugre", "viscous_coulomb").
        mismatch_mass, mismatch_inertia, mismatch_com: the simulated arm's parameters over the
            model's, per link (1 = exact).
        substeps: physics substeps per 1 ms tick.
        seed: seed of every random draw of the run (sensor noise).
    """

    part: str = "hand"
    link: int = 1
    distance_m: float = 0.15
    speed_m_s: float = 0.5
    elbow_rad: float = 0.6
    depth_m: float = 0.15
    runup_rad: float | None = None
    max_acceleration_rad_s2: float = 8.0
    clamped: bool = False
    dwell_s: float = 0.8
    retreat: bool = False
    settle_s: float = 0.5
    t_start_s: float = 0.2
    reaction: str = "none"
    residual: str = "momentum"
    threshold: tuple[float, ...] = (2.0, 0.5)
    controller: tuple[tuple[str, Any], ...] = ()
    detector: tuple[tuple[str, Any], ...] = ()
    sensors: str = "ideal"
    friction: str = "none"
    mismatch_mass: tuple[float, ...] = (1.0, 1.0)
    mismatch_inertia: tuple[float, ...] = (1.0, 1.0)
    mismatch_com: tuple[float, ...] = (1.0, 1.0)
    substeps: int = 10
    seed: int = 0

    def with_reaction(self, reaction: str) -> CollisionCase:
        """The same case with another reaction."""
        return replace(self, reaction=reaction)

    def as_dict(self) -> dict[str, Any]:
        """The case as a flat JSON-ready dict (pairs become dicts)."""
        d = asdict(self)
        d["controller"] = dict(self.controller)
        d["detector"] = dict(self.detector)
        return d


def hand_collision(**changes: Any) -> CollisionCase:
    """The acceptance case: a free hand hit at 0.5 m/s by the second link (link 1), 0.15 m from
    the elbow, the reference going 0.15 m on. With no reaction the arm keeps pushing the hand
    (until joint 1 saturates): ~210 N; every reaction stays below the hand's 140 N. `changes`
    override `CollisionCase` fields."""
    return replace(CollisionCase(), **changes)


def clamping(**changes: Any) -> CollisionCase:
    """The clamping case: a hand against a wall (rigid behind the hand's 75 N/mm), met by the
    first link 0.3 m from the base at 0.1 m/s (a slow, quasi-static clamp); the task goes 3 cm
    into it, rests 1 s (`dwell_s`) and retreats. Measured (momentum residual, detection after
    4 ms): without a reaction the arm presses ~146 N through the dwell; "stop" holds ~2 N
    until it is resumed (after the task has retreated: the hand stays pinched); the strategy
    yields (~39 N) and lets go with the task; the reflex backs off within ~30 ms. `changes`
    override `CollisionCase` fields."""
    base = CollisionCase(
        part="hand",
        link=0,
        distance_m=0.3,
        speed_m_s=0.1,
        elbow_rad=-0.8,
        depth_m=0.03,
        runup_rad=0.3,
        clamped=True,
        dwell_s=1.0,
        retreat=True,
        settle_s=0.8,
    )
    return replace(base, **changes)


# ==================================================================================== build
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
        centre, radius_m: the part's rest centre (m, base frame) and radius (m).
        lever_m: the point's normal speed per unit joint-0 speed at the contact pose (m/rad).
        t_retreat_s: when the reference leaves its goal (s; the end of the run without
            retreat).
    """

    case: CollisionCase
    scenario: Scenario
    reference: tuple[np.ndarray, np.ndarray, np.ndarray]
    t_contact_s: float
    stiffness_n_per_m: float
    centre: tuple[float, float]
    radius_m: float
    lever_m: float
    t_retreat_s: float


def _check_case(c: CollisionCase) -> BodyPart:
    if c.part not in BODY_PARTS:
        raise PhriError(f"part: unknown body part {c.part!r}; expected one of {list(BODY_PARTS)}")
    if c.reaction not in REACTIONS:
        raise PhriError(f"reaction: must be one of {list(REACTIONS)}, got {c.reaction!r}")
    if c.link not in (0, 1):
        raise PhriError(f"link: the default robot has links 0 and 1, got {c.link}")
    length = (0.5, 0.4)[c.link]
    if not (math.isfinite(c.distance_m) and 0.0 < c.distance_m <= length):
        raise PhriError(
            f"distance_m: must be in (0, {length}] m on link {c.link}, got {c.distance_m}"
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
        raise PhriError(f"elbow_rad: must be finite and away from ±π/2, got {c.elbow_rad}")
    return BODY_PARTS[c.part]


def build_case(case: CollisionCase, *, limits: LimitTable | None = None) -> BuiltCase:
    """Makes `case` concrete (see `BuiltCase`); raises `phri.PhriError` naming a bad field."""
    from phri import sim
    from phri.sim.human import approach_line

    part = _check_case(case)
    limits = limits or default_limits()
    arm = sim.RobotConfig().build()
    q_c = np.array([0.0, case.elbow_rad])
    jac = np.asarray(arm.point_jacobian(q_c, case.link, case.distance_m))[:2]
    theta = float(q_c[: case.link + 1].sum())
    y_k = np.array([-math.sin(theta), math.cos(theta)])
    lever = float(y_k @ jac[:, 0])  # normal speed (m/s) per rad/s of joint 0
    if abs(lever) < 0.05:
        raise PhriError(
            f"distance_m: joint 0 barely moves the point at {case.distance_m} m on link "
            f"{case.link} along its normal at elbow {case.elbow_rad} rad"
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
    s_c, move, accel = profile(runup)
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
        threshold=tuple(float(v) for v in case.threshold),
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
    clear = _penetration(
        np.asarray([start]), np.asarray(arm.lengths), link_width, centre, part.radius_m
    )
    if clear[0] > 0.0:
        raise PhriError(
            f"runup_rad: the {case.part} overlaps the arm at the start pose; change "
            f"runup_rad ({runup:.3f}), elbow_rad ({case.elbow_rad}) or distance_m"
        )
    return BuiltCase(
        case=case,
        scenario=scenario,
        reference=(q_d, qd_d, qdd_d),
        t_contact_s=t_contact,
        stiffness_n_per_m=k,
        centre=(float(centre[0]), float(centre[1])),
        radius_m=part.radius_m,
        lever_m=abs(lever),
        t_retreat_s=t_back,
    )


# ====================================================================================== run
class _ContactRecorder:
    """A `phri.Controller` stand-in for phri.sim's loop that also records the controller's
    `contact` flag (the lower, flag-only level) every tick; the sim log does not carry it.
    Everything else is forwarded to the controller."""

    @staticmethod
    def estimate_reasons() -> list[str]:
        """`phri.Controller.estimate_reasons` (the loop reads it from the class)."""
        return list(phri.Controller.estimate_reasons())

    def __init__(self, ctl: Any) -> None:
        self._ctl = ctl
        self.contact: list[bool] = []
        inner = ctl.step_scalars
        record = self.contact.append

        def step_scalars(*values: float) -> tuple[float, ...]:
            out = inner(*values)
            record(bool(ctl.contact))
            return out

        self.step_scalars = step_scalars

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctl, name)


def _controller(built: BuiltCase) -> Any:
    """The phri.Controller of the case when it needs settings ControllerConfig lacks, else None
    (phri.sim builds it)."""
    case = built.case
    if not case.detector:
        return None
    s = built.scenario
    arm = s.robot.build()
    try:
        ctl = phri.Controller(arm, dt=s.dt, **s.controller.kwargs(), **dict(case.detector))
    except TypeError as exc:
        names = ", ".join(k for k, _ in case.detector)
        raise PhriError(
            f"detector: this build of phri.Controller does not take {names} ({exc})"
        ) from exc
    return _ContactRecorder(ctl) if "contact_threshold" in dict(case.detector) else ctl


@dataclass
class CaseResult:
    """One simulated case: the case, its metrics (`collision_metrics`) and, if kept, the log."""

    case: CollisionCase
    metrics: dict[str, Any]
    log: Log | None = None
    built: BuiltCase | None = field(default=None, repr=False)


def run_case(
    case: CollisionCase, *, limits: LimitTable | None = None, keep_log: bool = False
) -> CaseResult:
    """Simulates `case` and measures it (`collision_metrics`); `keep_log` keeps the phri.sim
    `Log` in the result (otherwise it is dropped: memory stays flat over many runs)."""
    from phri.sim import Simulation

    limits = limits or default_limits()
    built = build_case(case, limits=limits)
    ctl = _controller(built)
    sim_run = Simulation(built.scenario, controller=ctl)
    log = sim_run.run(progress=False, reference=built.reference)
    metrics = collision_metrics(
        log,
        region=BODY_PARTS[case.part].region,
        clamped=case.clamped,
        limits=limits,
        centre=built.centre,
        radius_m=built.radius_m,
    )
    metrics["stiffness_n_per_m"] = built.stiffness_n_per_m
    metrics["t_contact_ref_s"] = built.t_contact_s
    metrics["hold_force_n"] = _hold_force(log, built.t_retreat_s)
    flags = None
    if "contact" in log:  # a phri.sim that logs the flag itself
        flags = np.asarray(log["contact"], dtype=bool)
    elif isinstance(ctl, _ContactRecorder):
        flags = np.asarray(ctl.contact, dtype=bool)
    if flags is not None and case.detector:
        k0 = metrics.get("_k0", -1)
        onset = np.flatnonzero(flags[k0:]) if k0 >= 0 else np.array([], dtype=int)
        metrics["contact_flag_delay_ms"] = (
            round(float(onset[0]) * 1e3 * log.meta["dt"], 9) if onset.size else math.nan
        )
    metrics.pop("_k0", None)
    return CaseResult(case, metrics, log if keep_log else None, built)


def compare_reactions(
    case: CollisionCase,
    reactions: Iterable[str] = REACTIONS,
    *,
    limits: LimitTable | None = None,
    keep_logs: bool = False,
) -> list[CaseResult]:
    """Runs `case` once per reaction (same seed, same world) and returns the results in order."""
    return [run_case(case.with_reaction(r), limits=limits, keep_log=keep_logs) for r in reactions]


# ================================================================================== metrics
def _penetration(
    q: np.ndarray, lengths: np.ndarray, link_width: float, centre: Sequence[float], radius: float
) -> np.ndarray:
    """Per tick, how deep the arm's links reach into a circle of `radius` (m) at `centre` (m):
    radius − distance from the centre to the nearest link box (m; negative: clear). `q` (T, n)."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    theta = np.cumsum(q, axis=1)
    c, s = np.cos(theta), np.sin(theta)
    n = q.shape[1]
    ox = np.zeros(q.shape[0])
    oy = np.zeros(q.shape[0])
    best = np.full(q.shape[0], -np.inf)
    half = 0.5 * link_width
    for k in range(n):
        rx, ry = centre[0] - ox, centre[1] - oy
        x = rx * c[:, k] + ry * s[:, k]
        y = -rx * s[:, k] + ry * c[:, k]
        dx = np.maximum(np.maximum(-x, x - lengths[k]), 0.0)
        dy = np.maximum(np.abs(y) - half, 0.0)
        outside = np.hypot(dx, dy)
        inside = np.minimum(np.minimum(half - np.abs(y), x), lengths[k] - x)
        dist = np.where((dx > 0.0) | (dy > 0.0), outside, -inside)
        best = np.maximum(best, radius - dist)
        ox = ox + lengths[k] * c[:, k]
        oy = oy + lengths[k] * s[:, k]
    return best


def _hold_force(log: Log, t_end: float, window_s: float = 0.3) -> float:
    """Mean contact force (N) over the `window_s` (s) before `t_end` (s): the force the task
    still applies at the end of its dwell."""
    dt = float(log.meta["dt"])
    f = np.asarray(log.contact_normal_force, dtype=np.float64)
    end = min(round(t_end / dt), f.size)
    start = max(end - round(window_s / dt), 0)
    return float(f[start:end].mean()) if end > start else math.nan


def _onsets(flags: np.ndarray) -> np.ndarray:
    f = np.asarray(flags, dtype=bool)
    if f.size == 0:
        return np.array([], dtype=int)
    rising = np.concatenate(([f[0]], f[1:] & ~f[:-1]))
    return np.flatnonzero(rising)


def collision_metrics(
    log: Log,
    *,
    region: str,
    clamped: bool = False,
    limits: LimitTable | None = None,
    centre: Sequence[float] | None = None,
    radius_m: float | None = None,
    post_window_s: float = 0.02,
    separation_gap_s: float = 0.02,
    guard_s: float = 0.005,
    transient_window_s: float = DEFAULT_TRANSIENT_WINDOW_S,
) -> dict[str, Any]:
    """The metrics of one collision run from its phri.sim `Log`.

    A tick is in contact when the force sensor reads more than `CONTACT_FORCE_N`; the first
    such tick is the first true contact (k0). Returned keys (NaN where not applicable):

    - ``contact`` (bool), ``true_link`` (the highest link touched between k0 and the
      detection, −1 without contact), ``first_contact_s``;
    - ``detected`` (a detection at or after k0), ``detection_delay_ms`` (from k0; the
      earliest possible is 1 ms: the controller sees a tick's contact at the next tick),
      ``isolated_link`` (the controller's link at the detection tick, SPEC §4) and
      ``isolation_correct``. The controller updates the link while the collision lasts; at
      the first tick only the joint whose threshold the contact torque crosses first may be
      above it (a contact on link 1 near the elbow loads joint 0 with the longer lever);
    - ``false_alarms``: detections that started more than `guard_s` before k0 (all of them
      without contact), ``free_time_s`` (time before k0 − guard, or the whole run);
    - ``impact_speed_m_s``: normal speed of the contact point at k0 (true state);
    - forces (N): ``peak_force_n``, ``peak_force_after_n`` (after the first `post_window_s`
      of contact: what a reaction can change), ``mean_force_n`` (over contact ticks),
      ``final_force_n`` (mean of the last 0.1 s); ``impulse_ns`` (N·s), ``contact_duration_s``;
    - ``max_penetration_m``: deepest reach of the arm into the part's undeformed (rest) shape,
      i.e. the part's compression (needs `centre` and `radius_m`, else NaN);
    - ``time_to_separation_s``: from k0 to the end of the last contact, the part free from
      then on (NaN if it is still touched within the last `separation_gap_s` of the run);
    - ``iso_*``: `phri.safety.LimitTable.judge` against `region` (``clamped``: quasi-static
      limit throughout).
    """
    dt = float(log.meta["dt"])
    f = np.asarray(log.contact_normal_force, dtype=np.float64)
    clink = np.asarray(log.contact_link)
    contact = (clink >= 0) & (f > CONTACT_FORCE_N)
    det = np.asarray(log.detected, dtype=bool)
    dlink = np.asarray(log.detected_link)
    onsets = _onsets(det)
    ticks = f.size
    nan = math.nan
    out: dict[str, Any] = {"region": region, "clamped": bool(clamped)}
    if not contact.any():
        out.update(
            contact=False,
            true_link=-1,
            first_contact_s=nan,
            detected=False,
            detection_delay_ms=nan,
            isolated_link=-1,
            isolation_correct=False,
            false_alarms=int(onsets.size),
            free_time_s=ticks * dt,
            impact_speed_m_s=nan,
            peak_force_n=0.0,
            peak_force_after_n=0.0,
            mean_force_n=0.0,
            final_force_n=0.0,
            impulse_ns=0.0,
            contact_duration_s=0.0,
            max_penetration_m=nan,
            time_to_separation_s=nan,
            _k0=-1,
        )
    else:
        k0 = int(np.argmax(contact))
        guard = round(guard_s / dt)
        early = onsets[onsets < k0 - guard]
        after = onsets[onsets >= k0 - guard]
        # A detection latched since before the contact (no new onset) is a false alarm, not a
        # detection of this contact.
        k_det = int(after[0]) if after.size else -1
        window = clink[k0 : (k_det if k_det >= k0 else k0) + 1]
        true_link = int(window.max())
        iso = int(dlink[k_det]) if k_det >= 0 else -1
        link = int(clink[k0])
        d = float(log.contact_distance[k0])
        q, qd = log.q_true[k0], log.qd_true[k0]
        speed = _normal_speed(q, qd, link, d, log)
        in_f = f[contact]
        post = round(post_window_s / dt)
        gap = max(round(separation_gap_s / dt), 1)
        sep = _separation(contact, k0, gap)
        out.update(
            contact=True,
            true_link=true_link,
            first_contact_s=k0 * dt,
            detected=k_det >= 0,
            detection_delay_ms=round((k_det - k0) * dt * 1e3, 9) if k_det >= 0 else nan,
            isolated_link=iso,
            isolation_correct=bool(k_det >= 0 and iso == true_link),
            false_alarms=int(early.size),
            free_time_s=max(k0 - guard, 0) * dt,
            impact_speed_m_s=speed,
            peak_force_n=float(in_f.max()),
            peak_force_after_n=float(np.where(contact, f, 0.0)[k0 + post :].max(initial=0.0)),
            mean_force_n=float(in_f.mean()),
            final_force_n=float(np.where(contact, f, 0.0)[-max(round(0.1 / dt), 1) :].mean()),
            impulse_ns=float(in_f.sum() * dt),
            contact_duration_s=float(contact.sum() * dt),
            time_to_separation_s=(sep - k0) * dt if sep >= 0 else nan,
            _k0=k0,
        )
        if centre is not None and radius_m is not None:
            meta_s = log.meta.get("scenario", {})
            width = float(meta_s.get("world", {}).get("link_width", 0.04))
            lengths = np.asarray(_robot_lengths(log))
            pen = _penetration(log.q_true, lengths, width, centre, radius_m)
            out["max_penetration_m"] = float(max(pen.max(), 0.0))
        else:
            out["max_penetration_m"] = nan
    judged = (limits or default_limits()).judge(
        f, contact, dt, region, clamped=clamped, transient_window_s=transient_window_s
    )
    out.update(judged.as_dict())
    return out


def _robot_lengths(log: Log) -> list[float]:
    from phri.sim import RobotConfig

    robot = log.meta.get("scenario", {}).get("robot", {})
    cfg = RobotConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in robot.items()})
    return list(cfg.parameters()[0])


def _normal_speed(q: np.ndarray, qd: np.ndarray, link: int, distance: float, log: Log) -> float:
    """Speed (m/s) of the point at `distance` on `link` along the link normal (model kinematics)."""
    from phri.sim import RobotConfig

    robot = log.meta.get("scenario", {}).get("robot", {})
    arm = RobotConfig(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in robot.items()}
    ).build()
    length = float(np.asarray(arm.lengths)[link])
    jac = np.asarray(arm.point_jacobian(q, link, min(max(distance, 0.0), length)))[:2]
    theta = float(np.sum(q[: link + 1]))
    y_k = np.array([-math.sin(theta), math.cos(theta)])
    return float(abs(y_k @ (jac @ np.asarray(qd))))


def _separation(contact: np.ndarray, k0: int, gap: int) -> int:
    """The tick after the last contact, if the run then stays free for at least `gap` ticks
    (to its end); −1 if the part is still touched within the last `gap` ticks."""
    last = int(np.flatnonzero(contact)[-1])
    if contact.size - (last + 1) < gap:
        return -1
    return last + 1


# ================================================================================== report
_COLUMNS = (
    ("reaction", "reaction", "{}"),
    ("detection_delay_ms", "delay ms", "{:.0f}"),
    ("isolation_correct", "iso link", "{}"),
    ("peak_force_n", "peak N", "{:.1f}"),
    ("peak_force_after_n", "peak>20ms N", "{:.1f}"),
    ("mean_force_n", "mean N", "{:.1f}"),
    ("hold_force_n", "hold N", "{:.1f}"),
    ("final_force_n", "final N", "{:.1f}"),
    ("impulse_ns", "impulse N·s", "{:.3f}"),
    ("contact_duration_s", "contact s", "{:.3f}"),
    ("max_penetration_m", "pen. mm", "{:.1f}"),
    ("time_to_separation_s", "separ. s", "{:.3f}"),
    ("iso_passed", "ISO", "{}"),
)


def format_comparison(results: Sequence[CaseResult]) -> str:
    """A plain-text table of `compare_reactions` results (one row per reaction)."""
    head = [title for _, title, _ in _COLUMNS]
    rows = []
    for res in results:
        m = dict(res.metrics, reaction=res.case.reaction)
        row = []
        for key, _, fmt in _COLUMNS:
            v = m.get(key)
            if key == "max_penetration_m" and isinstance(v, float):
                v = v * 1e3
            if key == "isolation_correct":
                v = "yes" if v else ("-" if not m.get("detected") else "no")
            elif key == "iso_passed":
                v = "pass" if v else "FAIL"
            elif isinstance(v, float) and math.isnan(v):
                v = "-"
            else:
                v = fmt.format(v)
            row.append(str(v))
        rows.append(row)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    if results:
        m0 = results[0].metrics
        lim = f"{m0['iso_quasi_static_limit_n']:.0f} N quasi-static"
        if m0["iso_transient_limit_n"] != m0["iso_quasi_static_limit_n"]:
            lim += f", {m0['iso_transient_limit_n']:.0f} N transient"
        lines.append(f"ISO/TS 15066 limits for {m0['iso_region']}: {lim}")
    return "\n".join(lines)


def plot_comparison(
    results: Sequence[CaseResult],
    path: str | os.PathLike,
    *,
    limits: LimitTable | None = None,
    before_s: float = 0.05,
) -> Path:
    """Draws the contact force (N) over time from `before_s` (s) before the first contact, one
    line per reaction, with the region's ISO/TS 15066 limits; needs results with logs
    (`keep_log=True`). Writes a PNG to `path` and returns it. Imports matplotlib (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with_logs = [r for r in results if r.log is not None]
    if not with_logs:
        raise PhriError("results: no logs to plot (run with keep_log=True)")
    limits = limits or default_limits()
    starts = [r.metrics["first_contact_s"] for r in with_logs]
    t0 = min(s for s in starts if math.isfinite(s)) if any(map(math.isfinite, starts)) else 0.0
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [1, 2]})
    for r in with_logs:
        t = (np.asarray(r.log.time) - t0) * 1e3
        f = np.asarray(r.log.contact_normal_force)
        ax.plot(t, f, label=r.case.reaction, lw=1)
        ax2.plot(t / 1e3, f, label=r.case.reaction, lw=1)
    case = with_logs[0].case
    lim = limits[BODY_PARTS[case.part].region]
    qs = lim.quasi_static_force_n
    for a in (ax, ax2):
        a.axhline(qs, color="k", ls="--", lw=0.8, label=f"quasi-static {qs:.0f} N")
        if lim.transient_force_n is not None and not case.clamped:
            a.axhline(
                lim.transient_force_n,
                color="k",
                ls=":",
                lw=0.8,
                label=f"transient {lim.transient_force_n:.0f} N",
            )
        a.set_ylabel("contact force (N)")
        a.grid(True, alpha=0.3)
    ax.set_xlim(-before_s * 1e3, 60.0)
    ax.set_xlabel("time from first contact (ms)")
    ax.set_title("impact (first 60 ms)")
    ax2.set_xlim(-before_s, None)
    ax2.set_xlabel("time from first contact (s)")
    ax2.set_title(f"{case.part} {'clamped' if case.clamped else 'free'}, link {case.link}")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=120)
    plt.close(fig)
    return p
