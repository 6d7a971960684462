"""The ground-truth force sensor of the simulated world: the true contact force on the arm from
pymunk's collision arbiters, summed over the substeps of a control period, with the contact
point, the human part touched and the joint torque J_cᵀF (through the core's point Jacobian,
`phri.sim.geometry.wrench_torque`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from . import chipmunk
from .geometry import wrench_torque
from .world import World

__all__ = ["CONTACT_FIELDS", "ContactReading", "ForceSensor"]


# ---------------------------------------------------------------------------- force sensor
#: Layout of `ForceSensor.collect()` (names of the flat values, n = arm.n for "tau").
CONTACT_FIELDS = (
    "link",
    "distance",
    "lateral",
    "point_x",
    "point_y",
    "force_x",
    "force_y",
    "normal_force",
    "part",
    "pairs",
)


@dataclass
class ContactReading:
    """The true contact of one control period (ground truth for plots and checks).

    `link` is −1 and every value 0 when nothing touched the arm. With several contacts, the
    geometric fields describe the link with the largest impulse and `tau` sums all of them.
    """

    link: int
    distance: float  # m along the link from its joint (impulse-weighted mean point)
    lateral: float  # m off the link axis (± half the link width on the surface)
    point: tuple[float, float]  # base frame (m)
    force: tuple[float, float]  # on the arm, base frame (N), mean over the period
    normal_force: float  # along the contact normal, > 0 = pressing (N)
    part: int  # index in world.human_parts of the part with the largest impulse, −1 = none
    pairs: int  # part–link contact pairs seen in the period
    tau: list[float] = field(default_factory=list)  # J_cᵀF (N·m)


class ForceSensor:
    """Ideal force sensor: contacts between any human part and any link, from pymunk's arbiters.

    The impulse on the link (−total_impulse of the human shape) is summed over the substeps of a
    period and divided by the period: F = −Σ J / dt. The wrench is accumulated at the joint of the
    touched link, (F, μ_k) with μ_k = Σ (p − o_k) × J / dt, so J_cᵀF = J(q, k, 0)ᵀ (F, μ_k) is exact
    for any point (including off the axis and with several contacts). The arbiters are copied
    out after every substep by pymunk's C iterator (`phri.sim.chipmunk.ArbiterReader`, run by
    `World.after_substep` once a human part is registered).
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.n = world.n
        self.dt = world.dt
        self._com = world.com
        self._part_of_id: dict[int, int] = {}  # body id → part index
        self._acc: dict[int, list[float]] = {}
        self._part_w: dict[int, float] = {}
        self._pairs = 0
        self._none = [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0] + [0.0] * self.n
        self._arbiters = chipmunk.ArbiterReader(world.space)
        self._link_of_id = {b.id: k for k, b in enumerate(world.bodies)}

    def register(self, shape, part_index: int) -> None:
        """Maps a human shape to its index in `world.human_parts` (called by `phri.sim.human`).
        Every part needs a body of its own (fixed parts get their own static body)."""
        self._part_of_id[shape.body.id] = int(part_index)
        if self.world.after_substep is None:
            # Only once a part can touch the arm: a world without a human reads nothing.
            self.world.after_substep = self._make_reader()

    @property
    def last_contact_count(self) -> int:
        """Contact points of the first arbiter in the last substep (1 or 2; for tests)."""
        return self._arbiters.last_contact_count

    def _make_reader(self):
        """The after-substep reader: copies every arbiter out (one C call) and accumulates the
        touching human–link pairs. A closure over everything it needs: it runs every substep."""
        read_arbiters = self._arbiters.read
        link_of, part_of = self._link_of_id, self._part_of_id
        link_ptr, com = self.world.handles, self._com
        get_angle, get_pos = chipmunk.angle, chipmunk.position
        cos, sin, hypot = math.cos, math.sin, math.hypot
        sensor = self

        def read() -> None:
            arbiters = read_arbiters()
            if arbiters is None:
                return
            ints, fl = arbiters
            accs, part_w = sensor._acc, sensor._part_w
            for j in range(0, len(ints), 3):
                count = ints[j + 2]
                if not count:  # a cached arbiter of a pair that is no longer touching
                    continue
                a, b = ints[j], ints[j + 1]
                k = link_of.get(b)
                if k is not None:  # the impulse acts on body a (the human part): −J on the link
                    sign = -1.0
                    part = part_of.get(a, -1)
                else:
                    k = link_of.get(a)
                    if k is None:
                        continue
                    sign = 1.0
                    part = part_of.get(b, -1)
                f = 4 * j
                jx, jy = sign * fl[f], sign * fl[f + 1]
                nx, ny = -sign * fl[f + 2], -sign * fl[f + 3]  # human → link
                # Mean of the contact points' midpoints (one or two points per arbiter).
                if count == 1:
                    px = (fl[f + 4] + fl[f + 6]) * 0.5
                    py = (fl[f + 5] + fl[f + 7]) * 0.5
                else:
                    px = ((fl[f + 4] + fl[f + 6]) + (fl[f + 8] + fl[f + 10])) * 0.25
                    py = ((fl[f + 5] + fl[f + 7]) + (fl[f + 9] + fl[f + 11])) * 0.25
                ptr = link_ptr[k]
                pos = get_pos(ptr)
                ang = get_angle(ptr)
                c, s = cos(ang), sin(ang)
                ck = com[k]
                rx, ry = px - (pos.x - ck * c), py - (pos.y - ck * s)  # point relative to joint k
                w = hypot(jx, jy)
                acc = accs.get(k)
                if acc is None:
                    acc = accs[k] = [0.0] * 10
                along, across = rx * c + ry * s, -rx * s + ry * c
                acc[0] += jx
                acc[1] += jy
                acc[2] += rx * jy - ry * jx  # moment of the impulse about joint k
                acc[3] += jx * nx + jy * ny
                acc[4] += w
                acc[5] += w * along
                acc[6] += w * across
                acc[7] += 1.0
                acc[8] += along
                acc[9] += across
                part_w[part] = part_w.get(part, 0.0) + w
                sensor._pairs += 1

        return read

    # --------------------------------------------------------------------- read-out
    def collect(self, q: Sequence[float]) -> list[float]:
        """Ends the period: returns the flat `CONTACT_FIELDS` values followed by the n values of
        J_cᵀF (N·m), evaluated at the true positions `q` (rad) of the end of the period: the
        wrench (F, μ_k) of each touched link k through the core's Jacobian
        (`phri.sim.geometry.wrench_torque`)."""
        if not self._acc:
            return self._none
        inv_dt = 1.0 / self.dt
        arm = self.world.arm
        tau = [0.0] * self.n
        best_k, best = -1, -1.0
        for k, acc in self._acc.items():
            fx, fy, mu = acc[0] * inv_dt, acc[1] * inv_dt, acc[2] * inv_dt
            for i, t in enumerate(wrench_torque(arm, q, k, fx, fy, mu)):
                tau[i] += t
            mag = math.hypot(acc[0], acc[1])
            if mag > best:
                best_k, best = k, mag
        acc = self._acc[best_k]
        if acc[4] > 0.0:
            dist, lat = acc[5] / acc[4], acc[6] / acc[4]
        else:  # touching without impulse: plain mean of the points
            dist, lat = acc[8] / acc[7], acc[9] / acc[7]
        # Point in the base frame from the link pose at the end of the period.
        ptr = self.world.handles[best_k]
        ang, pos = chipmunk.angle(ptr), chipmunk.position(ptr)
        c, s = math.cos(ang), math.sin(ang)
        bx = pos.x - self._com[best_k] * c
        by = pos.y - self._com[best_k] * s
        part_w = self._part_w
        part = next(iter(part_w)) if len(part_w) == 1 else max(part_w, key=part_w.__getitem__)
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
        self._acc = {}
        self._part_w = {}
        self._pairs = 0
        return out

    def read(self, q: Sequence[float]) -> ContactReading:
        """`collect` as a `ContactReading` (convenience for interactive use; slower)."""
        v = self.collect(q)
        return ContactReading(
            link=int(v[0]),
            distance=v[1],
            lateral=v[2],
            point=(v[3], v[4]),
            force=(v[5], v[6]),
            normal_force=v[7],
            part=int(v[8]),
            pairs=int(v[9]),
            tau=list(v[10:]),
        )
