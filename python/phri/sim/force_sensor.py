"""The ground-truth force sensor of the simulated world: the true contact force on the arm from
pymunk's collision arbiters, summed over the substeps of a control period, with the contact
point, the human part touched and the joint torque J_cᵀF (through the core's kinematics). The
accounting runs in Rust, in the world's engine (`phri._core._SimWorld`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from . import chipmunk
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
    for any point (including off the axis and with several contacts), through the core's
    kinematics. The arbiters are read after every substep, in Rust, by the world's engine
    (`phri-world`'s `ForceSensor`) once a human part is registered.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.n = world.n
        self.dt = world.dt
        self._engine = world.engine

    def register(self, shape, part_index: int) -> None:
        """Maps a human shape to its index in `world.human_parts` (called by `phri.sim.human`).
        Every part needs a body of its own (fixed parts get their own static body)."""
        body = shape.body
        self._engine.keep_alive(body)
        self._engine.register_part(chipmunk.address(chipmunk.body_handle(body)), int(part_index))

    @property
    def last_contact_count(self) -> int:
        """Contact points of the first contact pair in the last substep (1 or 2; for tests)."""
        return self._engine.last_contact_count

    # --------------------------------------------------------------------- read-out
    def collect(self, q: Sequence[float]) -> list[float]:
        """Ends the period: returns the flat `CONTACT_FIELDS` values followed by the n values of
        J_cᵀF (N·m), evaluated at the true positions `q` (rad) of the end of the period: the
        wrench (F, μ_k) of each touched link k through the core's Jacobian."""
        return self._engine.collect(q)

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
