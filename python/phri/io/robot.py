"""A robot for the analysis of a log: the planar arm model and how the log's joints map to it.

`load_robot` reads a URDF (`phri.io.urdf`) or phri's own TOML robot description (the
``[robot]`` table of a scenario file, read by the scenario parser itself). A URDF's joints may
turn the other way round from phri's and have their zero elsewhere, so a `PlanarRobot` keeps
per joint a sign and an offset: q_phri = sign · q_log + offset (velocities and torques take the
sign only).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import phri
from phri import PhriError
from phri._files import read_toml
from phri._parsing import build

from .robot_log import RobotLog

__all__ = ["PlanarRobot", "RobotConfig", "load_robot", "robot_from_toml"]

Vec = tuple[float, ...]


@dataclass(frozen=True)
class RobotConfig:
    """The arm (docs/dynamics.md). All None: the default robot (`phri.PlanarArm.default()`).
    Otherwise `lengths` (m) and `masses` (kg) are required; `com` (m from the joint) defaults to l/2
    and `inertias` (kg·m², about the centre of mass) to uniform rods, m l²/12. `gravity` (m/s²,
    along −y). `rotor_inertia` (kg·m²) and `gear_ratio` (signed): the joints' motors, the motor
    of joint j riding on link j − 1 (docs/dynamics.md#the-drives); None: no drives. The pymunk
    world simulates links only and refuses a robot with drives (use `phri.Plant`)."""

    lengths: Vec | None = None
    masses: Vec | None = None
    com: Vec | None = None
    inertias: Vec | None = None
    gravity: float = 0.0
    rotor_inertia: Vec | None = None
    gear_ratio: Vec | None = None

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
            rotor_inertia=None if self.rotor_inertia is None else np.array(self.rotor_inertia),
            gear_ratio=None if self.gear_ratio is None else np.array(self.gear_ratio),
        )


@dataclass(frozen=True)
class PlanarRobot:
    """A planar arm and the map from a log's joints to its joints.

    Attributes:
        arm: the model (`phri.PlanarArm`).
        joint_names: the log's names of the arm's joints, in order (empty: by column order).
        signs: +1 or −1 per joint (−1: the log's joint turns the other way).
        offsets: added to the signed log angle (rad), per joint.
        source: the file it was read from.
    """

    arm: phri.PlanarArm
    joint_names: tuple[str, ...] = ()
    signs: tuple[float, ...] = ()
    offsets: tuple[float, ...] = ()
    source: str = "robot"
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = int(self.arm.n)
        if not self.signs:
            object.__setattr__(self, "signs", (1.0,) * n)
        if not self.offsets:
            object.__setattr__(self, "offsets", (0.0,) * n)
        for name in ("signs", "offsets"):
            if len(getattr(self, name)) != n:
                raise PhriError(
                    f"{self.source}: {name} has {len(getattr(self, name))} entries for {n} joints"
                )
        if self.joint_names and len(self.joint_names) != n:
            raise PhriError(f"{self.source}: {len(self.joint_names)} joint names for {n} joints")

    @property
    def n(self) -> int:
        return int(self.arm.n)

    @property
    def is_identity(self) -> bool:
        """Whether the log's joints are the arm's as they are."""
        return all(s == 1.0 for s in self.signs) and all(o == 0.0 for o in self.offsets)

    def adapt(self, log: RobotLog) -> RobotLog:
        """`log` in the arm's joint angles: checked against the robot (number of joints, and
        the joint names when both have them), signs and offsets applied."""
        if log.n != self.n:
            raise PhriError(
                f"{log.source}: the log has {log.n} joints, the robot ({self.source}) {self.n}"
            )
        if self.joint_names and log.joint_names and tuple(log.joint_names) != self.joint_names:
            raise PhriError(
                f"{log.source}: joints {list(log.joint_names)} do not match the robot's "
                f"{list(self.joint_names)} ({self.source}); read the log with joints= the robot's"
            )
        if self.is_identity:
            return log
        s = np.asarray(self.signs)
        o = np.asarray(self.offsets)
        from dataclasses import replace

        return replace(
            log,
            q=log.q * s + o,
            qd=None if log.qd is None else log.qd * s,
            tau=log.tau * s,
        )


def robot_from_toml(path: str | os.PathLike) -> PlanarRobot:
    """The ``[robot]`` table of a TOML file (a scenario file, or a file with only that table),
    read by the scenario parser: lengths (m), masses (kg), com (m), inertias (kg·m²), gravity
    (m/s²); an empty table is the default robot."""
    p = Path(path)
    data = read_toml(p, "robot description")  # size cap, UTF-8, nesting, long numbers
    if "robot" not in data:
        raise PhriError(f"{p}: no [robot] table")
    try:
        cfg = build(RobotConfig, data["robot"], "robot")
        arm = cfg.build()
    except PhriError as exc:
        raise exc.in_file(p) from None
    except RecursionError:
        raise PhriError(f"{p}: robot: nested too deep") from None
    return PlanarRobot(arm=arm, source=str(p))


def load_robot(path: str | os.PathLike, *, gravity: float | None = None) -> PlanarRobot:
    """A robot from a URDF (``.urdf``) or TOML (``.toml``) file. `gravity` (m/s², URDF only):
    the magnitude along the URDF base frame's −z (default 9.81)."""
    p = Path(path)
    if not p.is_file():
        raise PhriError(f"{p}: no such robot file")
    if p.suffix.lower() == ".urdf":
        from .urdf import robot_from_urdf

        return robot_from_urdf(p, gravity=9.81 if gravity is None else gravity)
    if p.suffix.lower() == ".toml":
        if gravity is not None:
            raise PhriError(f"{p}: gravity is part of the TOML robot (robot.gravity)")
        return robot_from_toml(p)
    raise PhriError(f"{p}: expected a .urdf or .toml robot description")
