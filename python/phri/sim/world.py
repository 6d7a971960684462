"""The arm as pymunk bodies: the "real world" plant of the simulation (SPEC §8).

One dynamic body per link, positioned at the link's centre of mass, carrying the link's mass and
its inertia about the centre of mass; pivot joints at the base and between links; joint torques
applied as equal and opposite body torques before **every** substep (Chipmunk zeroes body torques
after each step). Links never collide with each other (one shape-filter group).

The per-substep loop runs through pymunk's cffi binding directly (`pymunk._chipmunk.lib` on the
raw body and space pointers): the public property and `Space.step` wrappers cost 3-4x the
physics itself (measured: 0.7 µs per torque write and 1.8 µs per step through the wrappers,
0.15 µs and 0.65 µs direct). The public API is the fallback when those internals are missing;
both give bit-identical trajectories (tested).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pymunk

from phri import PhriError

from .friction import FrictionModel, NoFriction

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

try:  # pymunk's cffi binding; present in pymunk 7.x, private, so guarded.
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _lib

    _FAST = all(
        hasattr(_lib, name)
        for name in (
            "cpBodySetTorque",
            "cpBodyGetAngularVelocity",
            "cpBodyGetAngle",
            "cpBodyGetPosition",
            "cpBodyGetVelocity",
            "cpBodySetPosition",
            "cpBodySetVelocity",
            "cpSpaceStep",
        )
    )
    #: The C iterator that copies every arbiter's impulse and points into flat buffers
    #: (`pymunk.batch`), read by the force sensor after each substep instead of a Python
    #: post_solve callback per contact (0.4 µs instead of ~8 µs per substep, measured).
    _BATCH = _FAST and all(
        hasattr(_lib, name)
        for name in ("cpSpaceEachCachedArbiter", "pmSpaceArbiterIteratorFuncBatched")
    )
except ImportError:  # pragma: no cover - depends on the pymunk build
    _ffi = _lib = None
    _FAST = _BATCH = False


def _scales(name: str, value: float | Sequence[float], n: int) -> tuple[float, ...]:
    """Broadcasts a scalar or per-link scale factor and checks it is finite and positive."""
    vals = [float(value)] * n if np.isscalar(value) else [float(v) for v in value]  # type: ignore[union-attr]
    if len(vals) != n:
        raise PhriError(f"{name}: must have one entry per link ({n}), got {len(vals)}")
    for v in vals:
        if not math.isfinite(v) or v <= 0.0:
            raise PhriError(f"{name}: every scale must be finite and > 0, got {vals}")
    return tuple(vals)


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
    """The simulated arm (SPEC §8): pymunk bodies built from a `phri.PlanarArm`.

    Args:
        arm: the nominal model; the world copies its parameters (and applies `mismatch`).
        dt: control period (s); `step` advances the physics by exactly this.
        substeps: physics steps per control period (10 gives a ~0.003 N·m residual floor).
        iterations: pymunk solver iterations (≥ 10 for accurate contacts).
        link_width: thickness of the link collision boxes (m).
        mismatch: optional model mismatch (the controller keeps the nominal model).
        friction: joint friction applied as joint torques in every substep.
        collision_slop: allowed overlap (m); pymunk's default 0.1 would be 10 cm in SI units.
        fast: use pymunk's cffi binding in the substep loop when available.
    """

    def __init__(
        self,
        arm,
        *,
        dt: float = 0.001,
        substeps: int = 10,
        iterations: int = 10,
        link_width: float = 0.04,
        mismatch: ModelMismatch | None = None,
        friction: FrictionModel | None = None,
        collision_slop: float = 1e-4,
        fast: bool = True,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise PhriError(f"world.dt: must be finite and > 0, got {dt}")
        if int(substeps) != substeps or substeps < 1:
            raise PhriError(f"world.substeps: must be an integer ≥ 1, got {substeps}")
        if int(iterations) != iterations or iterations < 1:
            raise PhriError(f"world.iterations: must be an integer ≥ 1, got {iterations}")
        if not (math.isfinite(link_width) and link_width > 0.0):
            raise PhriError(f"world.link_width: must be finite and > 0, got {link_width}")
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
        s_m = _scales("world.mismatch.mass", mm.mass, n)
        s_i = _scales("world.mismatch.inertia", mm.inertia, n)
        s_c = _scales("world.mismatch.com", mm.com, n)
        self.lengths = tuple(lengths)
        self.masses = tuple(float(m) * s for m, s in zip(arm.masses, s_m, strict=True))
        self.inertias = tuple(float(i) * s for i, s in zip(arm.inertias, s_i, strict=True))
        self.com = tuple(float(c) * s for c, s in zip(arm.com, s_c, strict=True))
        for k, (c, ln) in enumerate(zip(self.com, lengths, strict=True)):
            if not 0.0 <= c <= ln:
                raise PhriError(
                    f"world.mismatch.com: link {k} centre of mass {c} m is off the link [0, {ln}]"
                )
        self.friction: FrictionModel = friction if friction is not None else NoFriction(n)
        if self.friction.n != n:
            raise PhriError(f"friction: model is for {self.friction.n} joints, arm has {n}")

        space = pymunk.Space()
        space.iterations = int(iterations)
        space.collision_slop = float(collision_slop)
        space.gravity = (0.0, -float(arm.gravity))
        self.space = space
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Poly] = []
        self.joints: list[pymunk.PivotJoint] = []
        #: Link index of each link shape (the force sensor looks contacts up here).
        self.link_of_shape: dict[pymunk.Shape, int] = {}
        #: Human parts registered by `phri.sim.human` (hand, obstacles), in order.
        self.human_parts: list = []
        #: Called after every physics substep when set (the force sensor's batch read).
        self.after_substep: Callable[[], None] | None = None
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
        self._fast = bool(fast and _FAST)
        # (set torque, get angular velocity, step, body handles, space handle) for the loop.
        if self._fast:
            self._ptrs = [b._body for b in self.bodies]
            self._space_ptr = space._space
            self._io = (
                _lib.cpBodySetTorque,
                _lib.cpBodyGetAngularVelocity,
                _lib.cpSpaceStep,
                self._ptrs,
                self._space_ptr,
            )
        else:
            self._io = (_set_torque, _get_angular_velocity, _space_step, self.bodies, space)
        self.time = 0.0
        self.set_state([0.0] * n, [0.0] * n)

    # ----------------------------------------------------------------------------- state I/O
    def set_state(self, q: Sequence[float], qd: Sequence[float]) -> None:
        """Places every link consistently with joint positions `q` (rad) and velocities `qd`
        (rad/s); resets the friction state. Uses the arm's kinematics (Rust) for the points."""
        q_arr = np.asarray(q, dtype=np.float64)
        qd_arr = np.asarray(qd, dtype=np.float64)
        if q_arr.shape != (self.n,) or qd_arr.shape != (self.n,):
            raise PhriError(
                f"state: q and qd must have shape ({self.n},), got {q_arr.shape} and {qd_arr.shape}"
            )
        if not (np.all(np.isfinite(q_arr)) and np.all(np.isfinite(qd_arr))):
            raise PhriError("state: q and qd must be finite")
        theta = np.cumsum(q_arr)
        omega = np.cumsum(qd_arr)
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

    def state(self) -> tuple[list[float], list[float]]:
        """True joint positions (rad) and velocities (rad/s) as lists: q_k = θ_k − θ_{k−1}."""
        q: list[float] = []
        qd: list[float] = []
        pa = pw = 0.0
        if self._fast:
            get_a, get_w = _lib.cpBodyGetAngle, _lib.cpBodyGetAngularVelocity
            for p in self._ptrs:
                a, w = get_a(p), get_w(p)
                q.append(a - pa)
                qd.append(w - pw)
                pa, pw = a, w
        else:
            for b in self.bodies:
                a, w = b.angle, b.angular_velocity
                q.append(a - pa)
                qd.append(w - pw)
                pa, pw = a, w
        return q, qd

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
        tau_k − tau_{k+1} (net of friction); after every substep `after_substep` (if set).
        Returns the mean friction torque of each joint over the period (N·m, the torque the
        friction exerted *against* the motion).
        """
        n = self.n
        h = self.h
        last = n - 1
        set_t, get_w, step, ptrs, sp = self._io
        after = self.after_substep
        if self.friction.is_none:
            # Friction-free: the body torques are the same in every substep.
            body_t = [tau[k] - tau[k + 1] for k in range(last)]
            body_t.append(tau[last])
            pairs = list(zip(ptrs, body_t, strict=True))
            if n == 2:
                (p0, t0), (p1, t1) = pairs
                for _ in range(self.substeps):
                    set_t(p0, t0)
                    set_t(p1, t1)
                    step(sp, h)
                    if after is not None:
                        after()
            else:
                for _ in range(self.substeps):
                    for p, t in pairs:
                        set_t(p, t)
                    step(sp, h)
                    if after is not None:
                        after()
            self.time += self.dt
            return [0.0] * n
        fric = self.friction.torques
        acc = [0.0] * n
        if n == 1:
            p0 = ptrs[0]
            for _ in range(self.substeps):
                tf = fric([get_w(p0)], h)[0]
                set_t(p0, tau[0] - tf)
                acc[0] += tf
                step(sp, h)
                if after is not None:
                    after()
        elif n == 2 and self._fast:
            p0, p1 = ptrs
            tau0, tau1 = tau[0], tau[1]
            pair = getattr(self.friction, "torques_pair", None)
            if pair is None:

                def pair(v0: float, v1: float, h: float) -> list[float]:
                    return fric([v0, v1], h)

            a0 = a1 = 0.0
            for _ in range(self.substeps):
                w0 = get_w(p0)
                f0, f1 = pair(w0, get_w(p1) - w0, h)
                net1 = tau1 - f1
                set_t(p1, net1)
                set_t(p0, (tau0 - f0) - net1)
                a0 += f0
                a1 += f1
                step(sp, h)
                if after is not None:
                    after()
            acc = [a0, a1]
        else:
            joints = range(last, -1, -1)
            for _ in range(self.substeps):
                w = [get_w(p) for p in ptrs]
                # Joint velocities from the absolute angular velocities.
                qd = [w[0]] + [w[k] - w[k - 1] for k in range(1, n)]
                tf = fric(qd, h)
                net_next = 0.0
                for k in joints:
                    f = tf[k]
                    net = tau[k] - f
                    set_t(ptrs[k], net - net_next)
                    net_next = net
                    acc[k] += f
                step(sp, h)
                if after is not None:
                    after()
        self.time += self.dt
        inv = 1.0 / self.substeps
        return [a * inv for a in acc]


def _set_torque(body: pymunk.Body, t: float) -> None:
    body.torque = t


def _get_angular_velocity(body: pymunk.Body) -> float:
    return body.angular_velocity


def _space_step(space: pymunk.Space, h: float) -> None:
    space.step(h)
