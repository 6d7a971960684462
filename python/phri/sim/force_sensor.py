"""The ground-truth force sensor of the simulated world: the true contact force on the arm from
pymunk's collision arbiters, summed over the substeps of a control period, with the contact
point, the human part touched and the joint torque J_cᵀF (through the core's point Jacobian,
`phri.sim.geometry.wrench_torque`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from phri import PhriError

from .world import _BATCH, CT_HUMAN, CT_LINK, World, _ffi, _lib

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
    for any point (including off the axis and with several contacts).

    With `batch` (the default when the world runs on pymunk's cffi binding) the arbiters are
    copied out by pymunk's C iterator after every substep (`World.after_substep`); otherwise a
    post_solve callback reads them. Both give bit-identical readings for one contact pair (with
    several pairs in one substep the summation order may differ in the last bit).
    """

    def __init__(self, world: World, *, batch: bool | None = None) -> None:
        self.world = world
        self.n = world.n
        self.dt = world.dt
        self._link_of = world.link_of_shape
        self._com = world.com
        self._part_of: dict = {}
        self._part_of_id: dict[int, int] = {}  # body id → part index (batch reading)
        self._acc: dict[int, list[float]] = {}
        self._part_w: dict[int, float] = {}
        self._pairs = 0
        self._none = [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0] + [0.0] * self.n
        use_batch = world._fast and _BATCH if batch is None else bool(batch)
        if use_batch and not (world._fast and _BATCH):
            raise PhriError("force sensor: batch reading needs pymunk's cffi binding (fast=True)")
        self.batch = use_batch
        if use_batch:
            self._setup_batch()
        else:
            world.space.on_collision(CT_HUMAN, CT_LINK, post_solve=self._post_solve)

    def register(self, shape, part_index: int) -> None:
        """Maps a human shape to its index in `world.human_parts` (called by `phri.sim.human`).
        Every part needs a body of its own (fixed parts get their own static body)."""
        self._part_of[shape] = int(part_index)
        self._part_of_id[shape.body.id] = int(part_index)
        if self.batch and self.world.after_substep is None:
            # Only once a part can touch the arm: a world without a human reads nothing.
            self.world.after_substep = self._make_batch_reader()

    # ------------------------------------------------------------------- batch reading
    def _setup_batch(self) -> None:
        from pymunk.batch import ArbiterFields as F
        from pymunk.batch import Buffer

        self._buffer = Buffer()  # keeps the C arrays alive
        data = _ffi.new("pmBatchedData *")
        # Layout per arbiter (pymunk.batch): ints [body a id, body b id, contact count];
        # floats [impulse x, y, normal x, y, point a1 x, y, point b1 x, y, a2 x, y, b2 x, y].
        data.fields = (
            F.BODY_A_ID
            | F.BODY_B_ID
            | F.CONTACT_COUNT
            | F.TOTAL_IMPULSE
            | F.NORMAL
            | F.POINT_A_1
            | F.POINT_B_1
            | F.POINT_A_2
            | F.POINT_B_2
        ).value
        data.floatArray = self._buffer._float_arr
        data.intArray = self._buffer._int_arr
        self._data = data
        self._floats = self._buffer._float_arr
        self._ints = self._buffer._int_arr
        self._iterate = _lib.cpSpaceEachCachedArbiter
        self._iterator = _ffi.addressof(_lib, "pmSpaceArbiterIteratorFuncBatched")
        self._space_ptr = self.world.space._space
        self._link_of_id = {b.id: k for k, b in enumerate(self.world.bodies)}
        self._link_ptr = [b._body for b in self.world.bodies]

    def _make_batch_reader(self):
        """The after-substep reader: copies every arbiter out (one C call) and accumulates the
        touching human–link pairs. A closure over everything it needs: it runs every substep."""
        fa, ia, data = self._floats, self._ints, self._data
        iterate, iterator, space_ptr = self._iterate, self._iterator, self._space_ptr
        link_of, part_of = self._link_of_id, self._part_of_id
        link_ptr, com = self._link_ptr, self._com
        get_angle, get_pos, unpack = _lib.cpBodyGetAngle, _lib.cpBodyGetPosition, _ffi.unpack
        cos, sin, hypot = math.cos, math.sin, math.hypot
        sensor = self

        def read() -> None:
            fa.num = 0
            ia.num = 0
            iterate(space_ptr, iterator, data)
            m = ia.num
            if not m:
                return
            if fa.num != 4 * m:  # 12 floats per 3 ints: the layout this reader assumes
                raise PhriError(f"force sensor: unexpected pymunk batch layout ({fa.num}, {m})")
            ints = unpack(ia.arr, m)
            fl = unpack(fa.arr, fa.num)
            accs, part_w = sensor._acc, sensor._part_w
            for j in range(0, m, 3):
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
                # Mean of the points' midpoints, summed in the callback path's order (bit-equal).
                if count == 1:
                    px = (fl[f + 4] + fl[f + 6]) * 0.5
                    py = (fl[f + 5] + fl[f + 7]) * 0.5
                else:
                    px = ((fl[f + 4] + fl[f + 6]) + (fl[f + 8] + fl[f + 10])) * 0.25
                    py = ((fl[f + 5] + fl[f + 7]) + (fl[f + 9] + fl[f + 11])) * 0.25
                # `_accumulate`, inlined.
                ptr = link_ptr[k]
                pos = get_pos(ptr)
                ang = get_angle(ptr)
                c, s = cos(ang), sin(ang)
                ck = com[k]
                rx, ry = px - (pos.x - ck * c), py - (pos.y - ck * s)
                w = hypot(jx, jy)
                acc = accs.get(k)
                if acc is None:
                    acc = accs[k] = [0.0] * 10
                along, across = rx * c + ry * s, -rx * s + ry * c
                acc[0] += jx
                acc[1] += jy
                acc[2] += rx * jy - ry * jx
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

    # ---------------------------------------------------------------- callback reading
    def _post_solve(self, arb, space, data) -> None:
        # Runs once per substep per touching pair; copy values out, never keep the arbiter.
        human_shape, link_shape = arb.shapes
        k = self._link_of[link_shape]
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
        nrm = cps.normal  # from shapes[0] to shapes[1]: human → link
        body = link_shape.body
        pos = body.position
        self._accumulate(
            k,
            self._part_of.get(human_shape, -1),
            -imp.x,
            -imp.y,
            px * inv,
            py * inv,
            nrm.x,
            nrm.y,
            body.angle,
            pos.x,
            pos.y,
        )

    def _accumulate(
        self,
        k: int,
        part: int,
        jx: float,
        jy: float,
        px: float,
        py: float,
        nx: float,
        ny: float,
        ang: float,
        bx: float,
        by: float,
    ) -> None:
        """Adds one pair's substep: impulse (jx, jy) on link k (N·s) at point (px, py) (m),
        normal (nx, ny) human → link, link body at angle `ang` (rad) and COM (bx, by) (m)."""
        c, s = math.cos(ang), math.sin(ang)
        ck = self._com[k]
        rx, ry = px - (bx - ck * c), py - (by - ck * s)  # point relative to joint k
        w = math.hypot(jx, jy)
        acc = self._acc.get(k)
        if acc is None:
            acc = self._acc[k] = [0.0] * 10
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
        self._part_w[part] = self._part_w.get(part, 0.0) + w
        self._pairs += 1

    # --------------------------------------------------------------------- read-out
    def collect(self, q: Sequence[float]) -> list[float]:
        """Ends the period: returns the flat `CONTACT_FIELDS` values followed by the n values of
        J_cᵀF (N·m), evaluated at the true positions `q` (rad) of the end of the period.

        J_cᵀF from the wrench (F, μ_k) at joint k: τ_i = μ_k + (o_k − o_i) × F for i ≤ k, 0 above,
        with the joint positions o_i from the planar kinematics of `q` (SPEC §1)."""
        if not self._acc:
            return self._none
        inv_dt = 1.0 / self.dt
        n = self.n
        lengths = self.world.lengths
        # Joint positions o_0 … o_{n−1} of the model at q (base at the origin).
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
            xk, yk = ox[k], oy[k]
            for i in range(k + 1):
                tau[i] += mu + (xk - ox[i]) * fy - (yk - oy[i]) * fx
            mag = math.hypot(acc[0], acc[1])
            if mag > best:
                best_k, best = k, mag
        acc = self._acc[best_k]
        if acc[4] > 0.0:
            dist, lat = acc[5] / acc[4], acc[6] / acc[4]
        else:  # touching without impulse: plain mean of the points
            dist, lat = acc[8] / acc[7], acc[9] / acc[7]
        # Point in the base frame from the link pose at the end of the period.
        if self.batch:
            ptr = self._link_ptr[best_k]
            ang, pos = _lib.cpBodyGetAngle(ptr), _lib.cpBodyGetPosition(ptr)
        else:
            body = self.world.bodies[best_k]
            ang, pos = body.angle, body.position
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
