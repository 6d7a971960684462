"""The human in the simulated world (docs/simulation.md): a scripted hand and compliant body
obstacles.

* `Hand`: a dynamic circle pulled through a spring–damper (`DampedSpring`) by a kinematic wrist
  that follows a script along a line normal to a chosen link at a chosen point: wait, press (to a
  target depth of wrist travel, or to a target force with a slow force servo, like a person
  pushing), hold (optionally sliding along the link), release. Optionally a `GrooveJoint` keeps
  the hand on the line (a compressed spring alone is laterally unstable).
* `BodyObstacle`: a torso/arm/head shape on a compliant mount (a dynamic body tied to static
  anchors by two orthogonal `DampedSpring`s, plus a rotary spring) or rigidly fixed; a moving
  arm can run into it.

Every part carries a `region` (ISO/TS 15066 body-model names, `REGIONS`), and the force sensor
reports which part the arm touched.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk

from .. import PhriError
from . import chipmunk
from .config import HandConfig as H
from .config import ObstacleConfig as O
from .force_sensor import ForceSensor
from .geometry import touch_coordinate
from .validation import REGIONS
from .world import CT_HUMAN, HUMAN_GROUP, World

__all__ = [
    "PHASES",
    "REGIONS",
    "BodyObstacle",
    "Hand",
    "HumanPart",
    "HumanScene",
]


#: Hand script phases, in order; the log stores the index.
PHASES = ("wait", "press", "hold", "release", "done")

#: The `Hand` settings its script runs with (sent to the world again when one is set).
_SCRIPT = (
    "force",
    "depth",
    "t_start",
    "approach_speed",
    "hold_time",
    "slide_distance",
    "slide_speed",
    "release_speed",
    "force_gain",
    "stiffness",
    "damping",
    "rest_length",
)

#: The `Hand` settings that must be finite (checked before the script is handed to the world):
#: the line's and the body's, and the script's.
_FINITE = ("distance", "gap", "mass", "radius", "friction", *_SCRIPT)


def _finite(name: str, value: float) -> float:
    """`value` when finite; else a `PhriError` naming the setting `name`."""
    if not math.isfinite(value):
        raise PhriError(f"{name}: must be finite, got {value!r}", arg=name)
    return value


def _gravity_free(body: pymunk.Body, gravity, damping: float, dt: float) -> None:
    # Held up by the person (hand) or by the mount (obstacle): no weight in the vertical plane.
    pymunk.Body.update_velocity(body, (0.0, 0.0), damping, dt)


@dataclass
class HumanPart:
    """One shape of the human the arm can touch: `name` (unique), `region` (see `REGIONS`)."""

    name: str
    region: str
    body: pymunk.Body
    shape: pymunk.Shape


# ---------------------------------------------------------------------------------- hand
class Hand:
    """A hand driven by a scripted wrist through a spring–damper along an approach line.

    The line is normal to `link` through the point at `distance` (m) at pose `pose` (rad, e.g.
    from `deflected_pose`), on the `side` (±1) of the link. The hand starts `gap` (m) short of
    touching the link at `start_pose` (the arm's pose at t = 0; default `pose`), the wrist
    `rest_length` behind it.

    Script: wait until `t_start` (s); press: the wrist advances at `approach_speed` (m/s) to its
    goal, `depth` (m) past the first touch (`mode="depth"`: the spring would be compressed by
    `depth` against a rigid link), or (`mode="force"`) to where the spring pushes `force` (N)
    once the arm sits at `pose`, so a line placed for the deflected pose gives the force at
    once; hold for `hold_time` (s) from reaching the goal, with (force mode) a slow force servo
    ẋ_w = force_gain · (force − F_spring) (clipped to the approach and release speeds) that
    trims what friction and model errors leave, and sliding the line by `slide_distance` (m)
    along the link at `slide_speed` (m/s); release: the wrist returns to its start at
    `release_speed` (m/s); done. Phases are `PHASES`.

    The script itself runs in the world's Rust tick (the crate `phri-world`), which steps it at
    the start of every tick; this object builds the bodies and the spring, hands the script its
    settings (again when one of them is set) and reads its state back (`phase`,
    `script_state`, `state()`). Non-finite settings are refused here, naming the field.
    """

    def __init__(
        self,
        world: World,
        sensor: ForceSensor | None,
        *,
        link: int = H.link,
        distance: float = H.distance,
        pose: Sequence[float],
        start_pose: Sequence[float] | None = None,
        side: int = H.side,
        mode: str = H.mode,
        force: float = H.force,
        depth: float = H.depth,
        gap: float = H.gap,
        t_start: float = H.t_start,
        approach_speed: float = H.approach_speed,
        hold_time: float = H.hold_time,
        slide_distance: float = H.slide_distance,
        slide_speed: float = H.slide_speed,
        release_speed: float = H.release_speed,
        force_gain: float = H.force_gain,
        mass: float = H.mass,
        radius: float = H.radius,
        friction: float = H.friction,
        stiffness: float = H.stiffness,
        damping: float = H.damping,
        rest_length: float = H.rest_length,
        groove: bool = H.groove,
        name: str = H.name,
        region: str = H.region,
    ) -> None:
        pose_arr = np.asarray(pose, dtype=np.float64)
        self.world = world
        self.link, self.distance, self.side, self.mode = int(link), float(distance), side, mode
        if mode not in ("depth", "force"):
            raise PhriError(f"mode: expected 'depth' or 'force', got {mode!r}", arg="mode")
        self.force = float(force)
        self.depth = float(depth)
        self.gap = float(gap)
        self.t_start = float(t_start)
        self.approach_speed = float(approach_speed)
        self.hold_time = float(hold_time)
        self.slide_distance = float(slide_distance)
        self.slide_speed = float(slide_speed)
        self.release_speed = float(release_speed)
        self.force_gain = float(force_gain)
        self.mass = float(mass)
        self.radius = float(radius)
        self.friction = float(friction)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.rest_length = float(rest_length)
        self.region = region
        self.name = name
        for field in _FINITE:
            _finite(field, getattr(self, field))

        start = pose_arr if start_pose is None else np.asarray(start_pose, dtype=np.float64)
        p0, u, t_dir, self._x_touch = touch_coordinate(
            world.arm,
            pose_arr,
            start,
            self.link,
            self.distance,
            side=side,
            link_width=world.link_width,
            radius=self.radius,
        )
        self._u = (float(u[0]), float(u[1]))
        self._t = (float(t_dir[0]), float(t_dir[1]))
        self._p0 = (float(p0[0]), float(p0[1]))
        self._xh0 = self._x_touch - self.gap  # hand start on the line (m)
        self._xw0 = self._xh0 - self.rest_length  # wrist start on the line (m)

        space = world.space
        wrist = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        wrist.angle = math.atan2(self._u[1], self._u[0])  # local x = approach direction
        wrist.position = self._point(self._xw0, 0.0)
        # A hand with surface friction does not roll along the link like a free wheel (which
        # would leave no tangential force): its rotation is locked. Without friction the contact
        # force passes through the centre and the rotation does not matter.
        moment = (
            math.inf
            if self.friction > 0.0
            else pymunk.moment_for_circle(self.mass, 0.0, self.radius)
        )
        hand = pymunk.Body(self.mass, moment)
        hand.position = self._point(self._xh0, 0.0)
        if world.arm.gravity != 0.0:
            hand.velocity_func = _gravity_free
        shape = pymunk.Circle(hand, self.radius)
        shape.filter = pymunk.ShapeFilter(group=HUMAN_GROUP)
        shape.collision_type = CT_HUMAN
        shape.friction = self.friction
        spring = pymunk.DampedSpring(
            wrist, hand, (0.0, 0.0), (0.0, 0.0), self.rest_length, self.stiffness, self.damping
        )
        space.add(wrist, hand, shape, spring)
        if groove:
            # Groove in the wrist's frame along its local x: the approach line itself.
            reach = 2.0 * (self.rest_length + self.gap + abs(self._x_touch) + abs(self.depth) + 1.0)
            joint = pymunk.GrooveJoint(wrist, hand, (-reach, 0.0), (reach, 0.0), (0.0, 0.0))
            space.add(joint)
        self.wrist_body, self.hand_body, self.shape, self.spring = wrist, hand, shape, spring
        self._handles = (chipmunk.body_handle(wrist), chipmunk.body_handle(hand))
        self.part = HumanPart(name, self.region, hand, shape)
        index = world.add_human_part(self.part)
        if sensor is not None:
            sensor.register(shape, index)
        # The script runs in the world's Rust tick, which steps it at the start of every tick;
        # a script setting changed later (`__setattr__`) is sent again.
        self._engine = world.engine
        self._send_script()

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _SCRIPT and "_engine" in self.__dict__:
            super().__setattr__(name, _finite(name, float(value)))
            self._send_script()
        else:
            super().__setattr__(name, value)

    def _send_script(self) -> None:
        """Hands the script's settings and line to the world (its state is kept)."""
        self._engine.set_hand(
            chipmunk.address(self._handles[0]),
            chipmunk.address(self._handles[1]),
            mode=self.mode,
            x_touch=self._x_touch,
            wrist_start=self._xw0,
            origin=self._p0,
            approach=self._u,
            tangent=self._t,
            **{name: getattr(self, name) for name in _SCRIPT},
        )

    def _point(self, x: float, slide: float) -> tuple[float, float]:
        """World point at line coordinate `x` (m) with the line slid by `slide` (m)."""
        (px, py), (ux, uy), (tx, ty) = self._p0, self._u, self._t
        return (px + x * ux + slide * tx, py + x * uy + slide * ty)

    def spring_force(self) -> float:
        """The spring–damper force pushing the hand towards the link now (N):
        k (L0 − ℓ) − c ℓ̇."""
        return self._engine.hand_spring_force()

    def update(self, t: float, dt: float) -> None:
        """Advances the script to time `t` (s) and sets the wrist's pose and velocity for the
        coming period of `dt` (s), for a loop of the caller's own: `Simulation.run`'s world
        steps the script itself at the start of every tick."""
        self._engine.update_hand(t, dt)

    @property
    def phase(self) -> int:
        """The script's phase index (`PHASES`) after its last update."""
        return self._engine.hand_state()[0]

    @property
    def script_state(self) -> tuple[float, float]:
        """(the spring force at the last update (N), the phase index): what the loop logs of
        the script besides the bodies' positions."""
        phase, force, *_ = self._engine.hand_state()
        return force, float(phase)

    def state(self) -> list[float]:
        """[wrist x, wrist y, hand x, hand y (m), spring force (N), phase index]."""
        wp, hp = chipmunk.position(self._handles[0]), chipmunk.position(self._handles[1])
        return [wp.x, wp.y, hp.x, hp.y, *self.script_state]

    def describe(self) -> dict:
        """The script and the line as a JSON-ready dict."""
        return {
            "link": self.link,
            "distance": self.distance,
            "side": self.side,
            "mode": self.mode,
            "force": self.force,
            "depth": self.depth,
            "line_point": list(self._p0),
            "approach_direction": list(self._u),
            "region": self.region,
            "name": self.name,
        }


# ------------------------------------------------------------------------------ obstacle
class BodyObstacle:
    """A part of the human body fixed in the world that a moving arm can run into.

    A circle (`radius`) or a box (`size` = (width, height), rotated by `angle`) centred at
    `position` (m, base frame). `mount="spring"`: a dynamic body of `mass` (kg) tied to static
    anchors by two orthogonal `DampedSpring`s of `stiffness` (N/m) and `damping` (N·s/m) each,
    plus a rotary spring that keeps its orientation; `mount="fixed"`: a rigid static shape.
    """

    def __init__(
        self,
        world: World,
        sensor: ForceSensor | None,
        *,
        name: str = O.name,
        region: str = O.region,
        position: Sequence[float] = O.position,
        shape: str = O.shape,
        radius: float = O.radius,
        size: Sequence[float] = O.size,
        angle: float = O.angle,
        mass: float = O.mass,
        stiffness: float = O.stiffness,
        damping: float = O.damping,
        mount: str = O.mount,
        friction: float = O.friction,
    ) -> None:
        self.region = region
        pos = [float(v) for v in position]
        self.name, self.mount, self.rest_position = name, mount, (pos[0], pos[1])
        self.mass = float(mass)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        friction = float(friction)
        radius = float(radius)
        w, h = (float(v) for v in size)
        space = world.space
        if mount == "fixed":
            # A static body of its own (not the space's): the force sensor tells parts apart
            # by their body.
            body = pymunk.Body(body_type=pymunk.Body.STATIC)
            body.position = (pos[0], pos[1])
            body.angle = float(angle)
            offset = (0.0, 0.0)
        else:
            if shape == "circle":
                moment = pymunk.moment_for_circle(self.mass, 0.0, radius)
            else:
                moment = pymunk.moment_for_box(self.mass, (w, h))
            body = pymunk.Body(self.mass, moment)
            body.position = (pos[0], pos[1])
            body.angle = float(angle)
            if world.arm.gravity != 0.0:
                body.velocity_func = _gravity_free
            offset = (0.0, 0.0)
        if shape == "circle":
            shp: pymunk.Shape = pymunk.Circle(body, radius, offset)
            extent = radius
        else:
            corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
            shp = pymunk.Poly(body, corners)
            extent = 0.5 * math.hypot(w, h)
        shp.filter = pymunk.ShapeFilter(group=HUMAN_GROUP)
        shp.collision_type = CT_HUMAN
        shp.friction = friction
        items: list = [body, shp]
        if mount == "spring":
            arm_len = 0.2  # spring length (m): long enough that small motions stay linear
            static = space.static_body
            items += [
                pymunk.DampedSpring(
                    static,
                    body,
                    (pos[0] - arm_len, pos[1]),
                    (0.0, 0.0),
                    arm_len,
                    self.stiffness,
                    self.damping,
                ),
                pymunk.DampedSpring(
                    static,
                    body,
                    (pos[0], pos[1] - arm_len),
                    (0.0, 0.0),
                    arm_len,
                    self.stiffness,
                    self.damping,
                ),
                pymunk.DampedRotarySpring(
                    static, body, float(angle), self.stiffness * extent**2, self.damping * extent**2
                ),
            ]
        space.add(*items)
        self.body, self.shape = body, shp
        self.part = HumanPart(name, self.region, body, shp)
        index = world.add_human_part(self.part)
        if sensor is not None:
            sensor.register(shp, index)

    def displacement(self) -> tuple[float, float]:
        """How far the obstacle has been pushed from its rest position (m); 0 when fixed."""
        if self.mount == "fixed":
            return (0.0, 0.0)
        p = self.body.position
        return (p.x - self.rest_position[0], p.y - self.rest_position[1])


# -------------------------------------------------------------------------------- scene
class HumanScene:
    """The hand (optional) and the obstacles of one run; what the loop updates and records."""

    def __init__(self, hand: Hand | None = None, obstacles: Sequence[BodyObstacle] = ()) -> None:
        self.hand = hand
        self.obstacles = list(obstacles)
        self.width = (6 if hand is not None else 0) + 2 * len(self.obstacles)

    def update(self, t: float, dt: float) -> None:
        """Advances the hand script to time `t` (s) for the coming period `dt` (s)."""
        if self.hand is not None:
            self.hand.update(t, dt)

    def state(self) -> list[float]:
        """Flat human state: hand `Hand.state()` (6 values) then each obstacle's displacement."""
        out = self.hand.state() if self.hand is not None else []
        for ob in self.obstacles:
            out.extend(ob.displacement())
        return out
