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

from .robot_log import RobotLog

__all__ = ["PlanarRobot", "load_robot", "robot_from_toml"]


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
    from phri.sim.config import RobotConfig
    from phri.sim.parsing import build

    p = Path(path)
    data = read_toml(p, "robot description")  # size cap, UTF-8, nesting, long numbers
    if "robot" not in data:
        raise PhriError(f"{p}: no [robot] table")
    try:
        cfg = build(RobotConfig, data["robot"], "robot")
        arm = cfg.build()
    except PhriError as exc:
        raise PhriError(f"{p}: {exc}") from None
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
