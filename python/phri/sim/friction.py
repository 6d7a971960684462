"""Joint friction of the simulated arm, applied as joint torques in every physics substep.

The controller never sees these models: friction shows up in every residual, as on a real arm.
`LuGre` is the default for paper-like runs (docs/simulation.md): it has stiction, so the "small
constant error caused by friction" of the paper can appear; a smooth tanh model has no friction at
rest.

The classes hold the parameters; the formulas run in Rust (`phri-world`'s `Friction`, through
`native`), inside the world's substep loop and for `torques` alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from phri import _core

from .config import FrictionConfig as F
from .config import SensorConfig as S
from .config import paper_coulomb, paper_viscous

__all__ = [
    "FrictionModel",
    "LuGre",
    "NoFriction",
    "ViscousCoulomb",
    "default_bristle_deflection",
]


def default_bristle_deflection() -> float:
    """A quarter of the default encoder count (rad): 2π / 76,800 / 4.

    The bristle deflection at breakaway; stiffer bristles than this are not seen by the encoder
    anyway, and softer ones would let a stuck joint creep visibly.
    """
    return 2.0 * math.pi / (S.encoder_ppr * S.decoding) / 4.0


def _per_joint(value: float | Sequence[float], n: int) -> list[float]:
    """A scalar or per-joint parameter as one float per joint."""
    if isinstance(value, (int, float)):
        return [float(value)] * n
    return [float(v) for v in value]


class FrictionModel:
    """Interface: `torques(qd, h)` returns the friction torque of each joint (N·m, opposing the
    motion, so the joint receives tau − friction) for joint velocities `qd` (rad/s) held over a
    substep of `h` seconds, and advances any internal state over that substep."""

    def __init__(self, n: int) -> None:
        self.n = int(n)
        #: The model in Rust (`phri._core._SimFriction`): the world runs a copy of it.
        self.native = _core._SimFriction.none(self.n)

    def torques(self, qd: list[float], h: float) -> list[float]:
        """Friction torques (N·m) for joint velocities `qd` (rad/s) over a substep `h` (s);
        advances the model's own state (not that of a world running a copy)."""
        return self.native.torques(qd, h)

    def reset(self) -> None:
        """Clears the internal state (no-op for memoryless models)."""
        self.native.reset()

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict (for the log metadata)."""
        return {"model": "none"}


class NoFriction(FrictionModel):
    """No joint friction (ideal runs)."""


class ViscousCoulomb(FrictionModel):
    """Viscous + Coulomb friction, `b·qd + F_c·tanh(qd / v_eps)` per joint (N·m).

    No stiction: at rest it exerts no torque. Kept as the smooth comparison model.

    Args:
        n: number of joints.
        viscous: b (N·m·s/rad), scalar or per joint.
        coulomb: F_c (N·m), scalar or per joint.
        smoothing_velocity: v_eps of the tanh (rad/s), > 0.
    """

    def __init__(
        self,
        n: int,
        *,
        viscous: float | Sequence[float] | None = None,
        coulomb: float | Sequence[float] | None = None,
        smoothing_velocity: float = F.smoothing_velocity,
    ) -> None:
        super().__init__(n)
        self.viscous = _per_joint(paper_viscous(n) if viscous is None else viscous, n)
        self.coulomb = _per_joint(paper_coulomb(n) if coulomb is None else coulomb, n)
        self.smoothing_velocity = float(smoothing_velocity)
        self.native = _core._SimFriction.viscous_coulomb(
            self.viscous, self.coulomb, self.smoothing_velocity
        )

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {
            "model": "viscous_coulomb",
            "viscous": self.viscous,
            "coulomb": self.coulomb,
            "smoothing_velocity": self.smoothing_velocity,
        }


class LuGre(FrictionModel):
    """LuGre friction (Canudas de Wit et al. 1995) per joint, with Stribeck curve.

        g(v) = F_c + (F_s − F_c) exp(−(v / v_s)²)
        ż = v − σ0 |v| z / g(v)
        τ_f = σ0 z + σ1 ż + σ2 v

    The bristle state z is integrated **exactly** over each substep with v held (ż is linear in
    z), so it is stable for any substep; the damping term uses the substep's mean ż = Δz / h.
    σ1 defaults to 10 % of critical for the bristle spring on the joint's inertia: the critical
    value spiked ~2.3 N·m at every velocity reversal (4× Coulomb, measured).

    Args:
        n: number of joints.
        viscous: σ2 (N·m·s/rad). coulomb: F_c (N·m). static_ratio: F_s / F_c (≥ 1).
        stribeck_velocity: v_s (rad/s), > 0.
        stiffness: σ0 (N·m/rad); default F_s / `bristle_deflection`.
        bristle_deflection: breakaway bristle deflection (rad) used for the default σ0.
        damping: σ1 (N·m·s/rad); default `2 · damping_ratio · sqrt(σ0 · inertia)`.
        damping_ratio: fraction of critical bristle damping for the default σ1.
        inertia: joint inertia (kg·m²) for the default σ1, e.g. diag M(q) at the working pose.
    """

    def __init__(
        self,
        n: int,
        *,
        viscous: float | Sequence[float] | None = None,
        coulomb: float | Sequence[float] | None = None,
        static_ratio: float = F.static_ratio,
        stribeck_velocity: float = F.stribeck_velocity,
        stiffness: float | Sequence[float] | None = None,
        bristle_deflection: float | None = None,
        damping: float | Sequence[float] | None = None,
        damping_ratio: float = F.damping_ratio,
        inertia: float | Sequence[float] = 1.0,
    ) -> None:
        super().__init__(n)
        self.viscous = _per_joint(paper_viscous(n) if viscous is None else viscous, n)
        self.coulomb = _per_joint(paper_coulomb(n) if coulomb is None else coulomb, n)
        self.static_ratio = float(static_ratio)
        self.stribeck_velocity = float(stribeck_velocity)
        self.static = [self.static_ratio * fc for fc in self.coulomb]
        if stiffness is None:
            defl = (
                default_bristle_deflection()
                if bristle_deflection is None
                else float(bristle_deflection)
            )
            # A joint without Coulomb friction gets a nominal stiffness: z stays 0 there anyway.
            stiffness = [fs / defl if fs > 0.0 else 1.0 for fs in self.static]
        self.stiffness = _per_joint(stiffness, n)
        if damping is None:
            inertias = _per_joint(inertia, n)
            damping = [
                2.0 * damping_ratio * math.sqrt(s0 * j)
                for s0, j in zip(self.stiffness, inertias, strict=True)
            ]
        self.damping = _per_joint(damping, n)
        self.native = _core._SimFriction.lugre(
            self.coulomb,
            [fs - fc for fs, fc in zip(self.static, self.coulomb, strict=True)],
            self.stiffness,
            self.damping,
            self.viscous,
            self.stribeck_velocity,
        )

    @property
    def bristle_state(self) -> list[float]:
        """The bristle deflections z (rad), one per joint."""
        return self.native.bristle_state

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {
            "model": "lugre",
            "viscous": self.viscous,
            "coulomb": self.coulomb,
            "static": self.static,
            "stribeck_velocity": self.stribeck_velocity,
            "stiffness": self.stiffness,
            "damping": self.damping,
        }
