"""What a collision case is: the body parts, the reactions compared, and `CollisionCase` with the
two named cases (`hand_collision`, `clamping`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from phri import PhriError
from phri.safety.limits import LimitTable

__all__ = ["BODY_PARTS", "REACTIONS", "BodyPart", "CollisionCase", "clamping", "hand_collision"]


#: The reactions compared, in the order of the tables.
REACTIONS = ("none", "stop", "impedance", "strategy", "reflex", "brake")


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
    """One collision run on the default robot (two links, 0.5 m and 0.4 m).

    Geometry and motion:
        part: a key of `BODY_PARTS`.
        link, distance_m: where the part meets the arm (link 0 or 1; m from joint `link`).
        speed_m_s: normal speed of that point when it meets the part (m/s, of the reference).
        elbow_rad: q_1 during the motion (rad); joint 0 sweeps.
        depth_m: how far past the part's undeformed surface the reference goes (m).
        runup_rad: joint-0 travel before the contact (rad); None: 0.4 rad, lengthened until
            the reference's peak joint-0 acceleration is at most `max_acceleration_rad_s2`
            (rad/s²; default 8, that of the calibration trajectory). A faster start makes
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
        threshold_nm: detection thresholds (N·m, per joint).
        controller: other `phri.sim.ControllerConfig` fields, as (name, value) pairs (e.g. the
            detector options ``contact_threshold``, ``threshold_velocity_gain``,
            ``bias_window``).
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
    threshold_nm: tuple[float, ...] = (2.0, 0.5)
    controller: tuple[tuple[str, Any], ...] = ()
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
        return d


def hand_collision(**changes: Any) -> CollisionCase:
    """The acceptance case: a free hand hit at 0.5 m/s by the second link (link 1), 0.15 m from
    the elbow, the reference going 0.15 m on. With no reaction the arm keeps pushing the hand
    (until joint 1 saturates): ~210 N; every reaction stays below the hand's 140 N (the brake
    and the stop at 25 N, the impact itself). `changes` override `CollisionCase` fields."""
    return _changed(CollisionCase(), changes)


def clamping(**changes: Any) -> CollisionCase:
    """The clamping case: a hand against a wall (rigid behind the hand's 75 N/mm), met by the
    first link 0.3 m from the base at 0.1 m/s (a slow, quasi-static clamp); the task goes 3 cm
    into it, rests 1 s (`dwell_s`) and retreats. Measured (momentum residual, detection after
    4 ms; peak force): without a reaction 153 N, pressing ~146 N through the dwell; "stop"
    70 N, then holds ~2 N until it is resumed (after the task has retreated: the hand stays
    pinched); the impedance (latched) 94 N, the hand free after 43 ms; the paper's strategy
    185 N, hammering the hand until the task retreats (it yields, the residual falls below
    release, it returns to the task and presses again); the reflex 76 N and the brake
    (recommended) 59 N, one contact each, the hand free after 30 and 55 ms. `changes` override
    `CollisionCase` fields."""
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
    return _changed(base, changes)


def _changed(base: CollisionCase, changes: dict[str, Any]) -> CollisionCase:
    """`base` with `changes`, a name that is no `CollisionCase` field refused by name."""
    known = {f.name for f in fields(CollisionCase)}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise PhriError(
            f"{', '.join(unknown)}: not a CollisionCase field; expected one of {sorted(known)}",
            arg=unknown[0],
        )
    return replace(base, **changes)
