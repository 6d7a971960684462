"""The frames of a robot description (a URDF's links) and a wrench moved into phri's plane.

A ``geometry_msgs/WrenchStamped`` names its frame in ``header.frame_id``. In the URDF's root
link (the arm's base) its force is used as it is; in any other link of the description (a
link, a tool or tip frame) it is rotated into the base with the robot's kinematics at the
joint angles of the sample; phri then takes its components along the plane's axes, the ones
`robot_from_urdf` uses: for joints turning about a horizontal axis a (a vertical plane) x =
z × a and y = z (up); for a vertical axis (a horizontal plane) x = the base's x without its
part along a, y = a × x. With the axes of `phri.io.urdf_writer` that is the URDF's (x, z) for a
vertical plane and (x, y) for a horizontal one. Any other frame is refused by name.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np

from phri import PhriError

from .robot import PlanarRobot

__all__ = ["RobotFrames", "robot_from_description"]

_PARALLEL = 1e-6
T = TypeVar("T")


def _with_file(text: str, source: str, fn: Callable[[Path], T]) -> T:
    """Calls `fn(path)` on `text` written to a temporary .urdf file; the file's name in an
    error becomes `source`."""
    fd, name = tempfile.mkstemp(suffix=".urdf")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        try:
            return fn(Path(name))
        except PhriError as exc:
            raise type(exc)(str(exc).replace(name, source)) from None
    finally:
        os.unlink(name)


def robot_from_description(text: str, *, source: str, gravity: float | None = None) -> PlanarRobot:
    """The planar arm of a robot description (URDF text, e.g. a bag's ``/robot_description``),
    read by `phri.io.robot_from_urdf`; `source` names it in errors."""
    from .urdf import robot_from_urdf

    kw = {} if gravity is None else {"gravity": gravity}
    robot = _with_file(text, source, lambda p: robot_from_urdf(p, **kw))
    from dataclasses import replace

    return replace(robot, source=source)


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations about the unit `axis` by each of `angle` (rad), shape (T, 3, 3) (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


@dataclass(frozen=True)
class _Step:
    joint: str
    moving: bool
    fixed: np.ndarray  # the joint origin's rotation (3, 3)
    axis: np.ndarray  # unit axis in the child frame


class RobotFrames:
    """The frames of a URDF (see the module): `base` (the root link), every link's rotation in
    the base at given joint angles, and the plane's axes in the base."""

    def __init__(self, text: str, *, source: str) -> None:
        from . import urdf

        links, joints, _drives = _with_file(text, source, urdf._parse)
        self.source = source
        self._rpy = urdf._rpy
        self._parent_of = {j.child: j for j in joints}
        # a root the URDF names only as a joint's parent ("world", as people write them) is
        # a frame like any other
        named = list(links) + [j.parent for j in joints if j.parent not in links]
        roots = list(dict.fromkeys(n for n in named if n not in self._parent_of))
        if len(roots) != 1:
            raise PhriError(f"{source}: expected one root link, found {len(roots)}")
        self.base: str = roots[0]
        self.links: tuple[str, ...] = tuple(dict.fromkeys(named))
        self._paths: dict[str, list[_Step]] = {}
        # the first moving joint: breadth first from the root
        children: dict[str, list] = {}
        for j in joints:
            children.setdefault(j.parent, []).append(j)
        first, queue, seen = None, [self.base], {self.base}
        for link in queue:
            for j in children.get(link, ()):
                if j.kind != "fixed":
                    first = j.child
                    break
                if j.child not in seen:
                    seen.add(j.child)
                    queue.append(j.child)
            if first is not None:
                break
        if first is None:
            raise PhriError(f"{source}: no moving joint")
        a = self.rotation(first, {})[0] @ self._path(first)[-1].axis
        up = np.array([0.0, 0.0, 1.0])
        if abs(float(a @ up)) > 1.0 - _PARALLEL:
            x = np.array([1.0, 0.0, 0.0])
            e1 = x - (x @ a) * a
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(a, e1)
        else:
            e2 = up - (up @ a) * a
            e2 /= np.linalg.norm(e2)
            e1 = np.cross(e2, a)
        self.plane = np.stack([e1, e2])  # (2, 3): phri's x and y in the base frame

    def _path(self, frame: str) -> list[_Step]:
        """The joints from the base to `frame`, base first (cached)."""
        if frame not in self._paths:
            path: list[_Step] = []
            link, seen = frame, set()
            while link in self._parent_of:
                if link in seen:
                    raise PhriError(f"{self.source}: the joints form a cycle at link {link!r}")
                seen.add(link)
                j = self._parent_of[link]
                norm = float(np.linalg.norm(j.axis))
                axis = j.axis / norm if norm > 0 else np.array([1.0, 0.0, 0.0])
                path.append(_Step(j.name, j.kind != "fixed", self._rpy(*j.rpy), axis))
                link = j.parent
            self._paths[frame] = path[::-1]
        return self._paths[frame]

    def rotation(self, frame: str, q: Mapping[str, np.ndarray], count: int = 1) -> np.ndarray:
        """The rotation of `frame` in the base, shape (T, 3, 3), at the joint angles `q` (rad,
        each (T,), by joint name; a moving joint not given is at 0)."""
        if frame not in self.links:
            raise PhriError(f"{self.source}: no link {frame!r}")
        t = max([count, *(len(v) for v in q.values())])
        r = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
        for step in self._path(frame):
            r = r @ step.fixed
            if step.moving:
                angle = np.asarray(q.get(step.joint, np.zeros(t)), dtype=np.float64)
                r = r @ _axis_angle(step.axis, np.broadcast_to(angle, (t,)))
        return r

    def to_plane(
        self,
        frame: str,
        force: np.ndarray,
        q: np.ndarray,
        joint_names: Sequence[str],
        *,
        topic: str,
    ) -> np.ndarray:
        """`force` (T, 3) given in `frame` at joint angles `q` (T, n) as phri's plane force
        (T, 2) in the base; a frame the description does not name is refused with `topic`."""
        if frame not in self.links:
            shown = ", ".join(repr(x) for x in self.links[:12])
            raise PhriError(
                f"{topic}: the wrench is in frame {frame!r}, which the robot description "
                f"({self.source}) does not name (its frames: {shown}); phri takes a wrench in "
                f"the base {self.base!r} or in one of the robot's links"
            )
        angles = {name: q[:, i] for i, name in enumerate(joint_names)}
        missing = [s.joint for s in self._path(frame) if s.moving and s.joint not in angles]
        if missing:
            raise PhriError(
                f"{topic}: frame {frame!r} moves with joint {missing[0]!r}, which the joint "
                "states do not list"
            )
        r = self.rotation(frame, angles, len(force))
        base = np.einsum("tij,tj->ti", r, force)
        return base @ self.plane.T
