"""An independent reference for the world's physics and its force sensor, written with pymunk's
public API only (body properties, `Space.step`, a post_solve callback) and plain Python
kinematics: the package drives pymunk through its C binding (`phri.sim.chipmunk`), and these
stand-ins let the tests check that path against pymunk's own documented interface, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from phri import sim
from phri.sim.world import CT_HUMAN, CT_LINK


def public_step(world: sim.World, tau: Sequence[float]) -> list[float]:
    """`World.step` through pymunk's public API: friction from the bodies' angular velocities,
    body torques written as properties, `Space.step` per substep."""
    n, h = world.n, world.h
    acc = [0.0] * n
    for _ in range(world.substeps):
        w = [b.angular_velocity for b in world.bodies]
        qd = [w[0]] + [w[k] - w[k - 1] for k in range(1, n)]
        tf = world.friction.torques(qd, h)
        net_next = 0.0
        for k in range(n - 1, -1, -1):
            net = tau[k] - tf[k]
            world.bodies[k].torque = net - net_next
            net_next = net
            acc[k] += tf[k]
        world.space.step(h)
    world.time += world.dt
    inv = 1.0 / world.substeps
    return [a * inv for a in acc]


class PostSolveSensor:
    """The force sensor's readings from a post_solve callback per touching pair and substep,
    with J_cᵀF from the planar kinematics of q written out in Python: the same flat layout as
    `phri.sim.ForceSensor.collect`. Register the human parts with `register` (or `adopt`)."""

    def __init__(self, world: sim.World) -> None:
        self.world = world
        self.n, self.dt, self._com = world.n, world.dt, world.com
        self._part_of: dict = {}
        self._acc: dict[int, list[float]] = {}
        self._part_w: dict[int, float] = {}
        self._pairs = 0
        world.space.on_collision(CT_HUMAN, CT_LINK, post_solve=self._post_solve)

    def register(self, shape, part_index: int) -> None:
        self._part_of[shape] = int(part_index)

    def adopt(self) -> None:
        """Registers every human part of the world here (the package's sensor reads only when
        the world itself steps, not through `public_step`)."""
        for i, part in enumerate(self.world.human_parts):
            self.register(part.shape, i)

    def _post_solve(self, arb, space, data) -> None:
        human_shape, link_shape = arb.shapes
        k = self.world.link_of_shape[link_shape]
        imp = arb.total_impulse  # acts on shapes[0] (the human part)
        cps = arb.contact_point_set
        pts = cps.points
        if not pts:
            return
        px = py = 0.0
        for cp in pts:
            px += cp.point_a.x + cp.point_b.x
            py += cp.point_a.y + cp.point_b.y
        inv = 0.5 / len(pts)
        px, py = px * inv, py * inv
        jx, jy = -imp.x, -imp.y
        nx, ny = cps.normal.x, cps.normal.y  # from shapes[0] to shapes[1]: human → link
        body = link_shape.body
        ang, bx, by = body.angle, body.position.x, body.position.y
        c, s = math.cos(ang), math.sin(ang)
        ck = self._com[k]
        rx, ry = px - (bx - ck * c), py - (by - ck * s)
        w = math.hypot(jx, jy)
        acc = self._acc.setdefault(k, [0.0] * 10)
        along, across = rx * c + ry * s, -rx * s + ry * c
        for i, v in enumerate(
            (jx, jy, rx * jy - ry * jx, jx * nx + jy * ny, w, w * along, w * across, 1.0)
        ):
            acc[i] += v
        acc[8] += along
        acc[9] += across
        part = self._part_of.get(human_shape, -1)
        self._part_w[part] = self._part_w.get(part, 0.0) + w
        self._pairs += 1

    def collect(self, q: Sequence[float]) -> list[float]:
        if not self._acc:
            return [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0] + [0.0] * self.n
        inv_dt = 1.0 / self.dt
        n, lengths = self.n, self.world.lengths
        ox, oy = [0.0] * n, [0.0] * n
        theta = x = y = 0.0
        for i in range(n - 1):
            theta += q[i]
            x += lengths[i] * math.cos(theta)
            y += lengths[i] * math.sin(theta)
            ox[i + 1], oy[i + 1] = x, y
        tau = [0.0] * n
        best_k, best = -1, -1.0
        for k, acc in self._acc.items():
            fx, fy, mu = acc[0] * inv_dt, acc[1] * inv_dt, acc[2] * inv_dt
            for i in range(k + 1):
                tau[i] += mu + (ox[k] - ox[i]) * fy - (oy[k] - oy[i]) * fx
            if math.hypot(acc[0], acc[1]) > best:
                best_k, best = k, math.hypot(acc[0], acc[1])
        acc = self._acc[best_k]
        if acc[4] > 0.0:
            dist, lat = acc[5] / acc[4], acc[6] / acc[4]
        else:
            dist, lat = acc[8] / acc[7], acc[9] / acc[7]
        body = self.world.bodies[best_k]
        c, s = math.cos(body.angle), math.sin(body.angle)
        bx = body.position.x - self._com[best_k] * c
        by = body.position.y - self._com[best_k] * s
        pw = self._part_w
        part = next(iter(pw)) if len(pw) == 1 else max(pw, key=pw.__getitem__)
        out = [
            float(best_k),
            dist,
            lat,
            bx + dist * c - lat * s,
            by + dist * s + lat * c,
            acc[0] * inv_dt,
            acc[1] * inv_dt,
            acc[3] * inv_dt,
            float(part),
            float(self._pairs),
            *tau,
        ]
        self._acc, self._part_w, self._pairs = {}, {}, 0
        return out
