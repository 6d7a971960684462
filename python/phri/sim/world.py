"""The arm as pymunk bodies: the "real world" plant of the simulation.

One dynamic body per link, positioned at the link's centre of mass, carrying the link's mass and
its inertia about the centre of mass; pivot joints at the base and between links; joint torques
applied as equal and opposite body torques before **every** substep (Chipmunk zeroes body torques
after each step). Links never collide with each other (one shape-filter group).

The scene is built here with pymunk's public API; every period is then stepped in Rust
(`phri._core._SimWorld`, the crate `phri-world`), which calls pymunk's C library directly by the
addresses `phri.sim.chipmunk` hands it: the substeps with joint friction, the force sensor's
reads, and (from `phri.sim.Simulation`) the sensors, the controller and the log row.

A `World` is built by `phri.sim.Simulation` from a validated `Scenario` (`phri.sim.validation`)
and does not check its arguments again.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk

import phri
from phri import PhriError, _core

from . import chipmunk
from .config import WorldConfig
from .friction import FrictionModel, NoFriction
from .geometry import link_angles

__all__ = [
    "ARM_GROUP",
    "CT_HUMAN",
    "CT_LINK",
    "HUMAN_GROUP",
    "ModelMismatch",
    "World",
]

#: Collision type of every link shape.
CT_LINK = 1
#: Collision type of every human part (hand, body obstacles).
CT_HUMAN = 2
#: Shape-filter group of the links: shapes in one group never collide with each other.
ARM_GROUP = 1
#: Shape-filter group of the human parts (the hand does not collide with the torso).
HUMAN_GROUP = 2


@functools.cache
def _world_functions() -> tuple[int, ...]:
    """The addresses of the Chipmunk functions the Rust world calls, resolved and checked once
    per process (`phri.sim.chipmunk.world_functions`)."""
    return tuple(chipmunk.world_functions(_core._SimWorld.function_names()))


def _scales(value: float | Sequence[float], n: int) -> tuple[float, ...]:
    """A scalar or per-link scale factor as one factor per link."""
    if np.isscalar(value):
        return (float(value),) * n  # type: ignore[arg-type]
    return tuple(float(v) for v in value)  # type: ignore[union-attr]


@dataclass(frozen=True)
class ModelMismatch:
    """Per-link factors that make the simulated arm differ from the controller's nominal model.

    Each field is a scalar (every link) or one factor per link; 1.0 is the nominal value.
    `mass` scales m_k, `inertia` scales I_k (about the centre of mass), `com` scales the centre of
    mass distance c_k (the scaled c_k must stay on the link).
    """

    mass: float | tuple[float, ...] = 1.0
    inertia: float | tuple[float, ...] = 1.0
    com: float | tuple[float, ...] = 1.0


class World:
    """The simulated arm: pymunk bodies built from a `phri.PlanarArm`.

    Args:
        arm: the nominal model; the world copies its parameters (and applies `mismatch`).
        dt: control period (s); `step` advances the physics by exactly this.
        substeps: physics steps per control period (10 gives a ~0.003 N·m residual floor).
        iterations: pymunk solver iterations (≥ 10 for accurate contacts).
        link_width: thickness of the link collision boxes (m).
        mismatch: optional model mismatch (the controller keeps the nominal model).
        friction: joint friction applied as joint torques in every substep.
        collision_slop: allowed overlap (m); pymunk's default 0.1 would be 10 cm in SI units.

    The defaults are `phri.sim.WorldConfig`'s.
    """

    def __init__(
        self,
        arm: phri.PlanarArm,
        *,
        dt: float = 0.001,
        substeps: int = WorldConfig.substeps,
        iterations: int = WorldConfig.iterations,
        link_width: float = WorldConfig.link_width,
        mismatch: ModelMismatch | None = None,
        friction: FrictionModel | None = None,
        collision_slop: float = WorldConfig.collision_slop,
    ) -> None:
        if arm.rotor_inertia is not None:
            # The bodies here are the links; a rotor turning behind a gear is not one of them.
            raise PhriError(
                "arm: the pymunk world simulates the links only, not drives (rotor_inertia, "
                "gear_ratio); simulate a geared arm with phri.Plant",
                arg="arm",
            )
        self.arm = arm
        self.n: int = int(arm.n)
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.h = self.dt / self.substeps
        self.link_width = float(link_width)
        n = self.n
        mm = mismatch or ModelMismatch()
        self.mismatch = mm
        lengths = [float(v) for v in arm.lengths]
        s_m, s_i, s_c = (_scales(v, n) for v in (mm.mass, mm.inertia, mm.com))
        self.lengths = tuple(lengths)
        self.masses = tuple(float(m) * s for m, s in zip(arm.masses, s_m, strict=True))
        self.inertias = tuple(float(i) * s for i, s in zip(arm.inertias, s_i, strict=True))
        self.com = tuple(float(c) * s for c, s in zip(arm.com, s_c, strict=True))
        self.friction: FrictionModel = friction if friction is not None else NoFriction(n)

        space = pymunk.Space()
        space.iterations = int(iterations)
        space.collision_slop = float(collision_slop)
        space.gravity = (0.0, -float(arm.gravity))
        self.space = space
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Poly] = []
        self.joints: list[pymunk.PivotJoint] = []
        #: Link index of each link shape.
        self.link_of_shape: dict[pymunk.Shape, int] = {}
        #: Human parts registered by `phri.sim.human` (hand, obstacles; `add_human_part`), in
        #: order.
        self.human_parts: list = []
        half_w = 0.5 * self.link_width
        prev: pymunk.Body = space.static_body
        prev_anchor = (0.0, 0.0)
        for k in range(n):
            m, inertia, c, ln = self.masses[k], self.inertias[k], self.com[k], lengths[k]
            body = pymunk.Body(m, inertia)
            # Body origin = centre of mass; the joint is at local (-c, 0), the next at (l - c, 0).
            verts = [(-c, -half_w), (ln - c, -half_w), (ln - c, half_w), (-c, half_w)]
            shape = pymunk.Poly(body, verts)  # massless: Body(m, I) keeps m and I exactly
            shape.filter = pymunk.ShapeFilter(group=ARM_GROUP)
            shape.collision_type = CT_LINK
            # pymunk multiplies the two shapes' coefficients: 1 here makes the human part's
            # coefficient the contact's (0 by default: a pure normal force, as the paper assumes).
            shape.friction = 1.0
            joint = pymunk.PivotJoint(prev, body, prev_anchor, (-c, 0.0))
            space.add(body, shape, joint)
            self.bodies.append(body)
            self.shapes.append(shape)
            self.joints.append(joint)
            self.link_of_shape[shape] = k
            prev, prev_anchor = body, (ln - c, 0.0)
        #: The C handles of the link bodies and of the space (`phri.sim.chipmunk`).
        self.handles = [chipmunk.body_handle(b) for b in self.bodies]
        self.space_handle = chipmunk.space_handle(space)
        #: The Rust side of the world: substeps, friction, force sensor, sensors, log rows. It
        #: runs its own copy of `friction` (the model's state lives there).
        self.engine = _core._SimWorld(
            list(_world_functions()),
            chipmunk.address(self.space_handle),
            [chipmunk.address(p) for p in self.handles],
            arm,
            list(self.com),
            self.dt,
            self.substeps,
            self.friction.native,
            [space, *self.bodies],
        )
        self._link_contacts = True
        self.time = 0.0
        self.set_state([0.0] * n, [0.0] * n)

    # ----------------------------------------------------------------------------- state I/O
    def set_state(self, q: Sequence[float], qd: Sequence[float]) -> None:
        """Places every link consistently with joint positions `q` (rad) and velocities `qd`
        (rad/s); resets the friction state. The points and velocities come from the arm's
        kinematics (Rust), the link angles from `phri.sim.geometry`."""
        q_arr = np.asarray(q, dtype=np.float64)
        qd_arr = np.asarray(qd, dtype=np.float64)
        if q_arr.shape != (self.n,) or qd_arr.shape != (self.n,):
            raise PhriError(
                f"state: q and qd must have shape ({self.n},), got {q_arr.shape} and "
                f"{qd_arr.shape}",
                arg="state",
            )
        if not (np.all(np.isfinite(q_arr)) and np.all(np.isfinite(qd_arr))):
            raise PhriError("state: q and qd must be finite", arg="state")
        theta = link_angles(q_arr)
        omega = link_angles(qd_arr)
        joints = np.asarray(self.arm.joint_positions(q_arr), dtype=np.float64)
        for k, body in enumerate(self.bodies):
            x_axis = np.array([math.cos(theta[k]), math.sin(theta[k])])
            # The world's own centre of mass (mismatch may move it off the model's c_k).
            com = joints[k] + self.com[k] * x_axis
            v_com = np.asarray(self.arm.point_jacobian(q_arr, k, self.com[k]))[:2] @ qd_arr
            body.position = (float(com[0]), float(com[1]))
            body.angle = float(theta[k])
            body.velocity = (float(v_com[0]), float(v_com[1]))
            body.angular_velocity = float(omega[k])
            body.force = (0.0, 0.0)
            body.torque = 0.0
        self.friction.reset()
        self.engine.reset_friction()

    @property
    def link_contacts(self) -> bool:
        """Whether the link shapes are in the space (the default): a scene without human parts
        may take them out (`set_link_contacts`)."""
        return self._link_contacts

    def set_link_contacts(self, on: bool) -> None:
        """Puts the link shapes into the space (`on`) or takes them out. Nothing touches a link
        without its shape; a scene without human parts (free motion) has nothing to touch, and
        without the shapes Chipmunk skips their bounding boxes and broadphase every substep.
        The shapes are massless (the bodies carry m and I), so the dynamics is the same either
        way, bit for bit. `phri.sim.Simulation` takes them out for a scenario without a hand
        or obstacles; registering a human part (`add_human_part`) puts them back."""
        if not isinstance(on, (bool, np.bool_)):
            raise PhriError(f"on: expected True or False, got {on!r}", arg="on")
        on = bool(on)
        if on == self._link_contacts:
            return
        if on:
            self.space.add(*self.shapes)
        else:
            self.space.remove(*self.shapes)
        self._link_contacts = on

    def add_human_part(self, part: Any) -> int:
        """Registers a human part (`phri.sim.human`: its body and shape are already in the
        space) and returns its index; the link shapes go back into the space if they were
        out, so that the part touches the links. A part has a `name` and a `region` (the log's
        metadata names them)."""
        if not (isinstance(getattr(part, "name", None), str) and hasattr(part, "region")):
            raise PhriError(
                f"part: expected a human part of phri.sim.human (with a name and a region), "
                f"got {type(part).__name__}",
                arg="part",
            )
        self.human_parts.append(part)
        self.set_link_contacts(True)
        return len(self.human_parts) - 1

    def state(self) -> tuple[list[float], list[float]]:
        """True joint positions (rad) and velocities (rad/s) as lists: q_k = θ_k − θ_{k−1}."""
        return self.engine.state()

    @property
    def bristle_state(self) -> list[float]:
        """The joint friction's bristle deflections (rad) in the running world (LuGre only,
        else empty)."""
        return self.engine.bristle_state

    def joint_gap(self) -> float:
        """Largest distance between the two anchors of any pivot joint (m): constraint error."""
        gap = 0.0
        prev_world = pymunk.Vec2d(0.0, 0.0)
        for k, body in enumerate(self.bodies):
            here = body.local_to_world((-self.com[k], 0.0))
            gap = max(gap, (here - prev_world).length)
            prev_world = body.local_to_world((self.lengths[k] - self.com[k], 0.0))
        return float(gap)

    # ----------------------------------------------------------------------------- stepping
    def step(self, tau: Sequence[float]) -> list[float]:
        """Advances the physics by one control period with joint torques `tau` (N·m, held).

        Before every substep: joint friction from the true joint velocities, then body torques
        tau_k − tau_{k+1} net of friction (the torque of joint k+1 reacts on link k); after
        every substep the force sensor reads the contacts (once a human part is registered).
        Returns the mean friction torque of each joint over the period (N·m, the torque the
        friction exerted *against* the motion). All of it in one Rust call.
        """
        out = self.engine.step(tau)
        self.time += self.dt
        return out
