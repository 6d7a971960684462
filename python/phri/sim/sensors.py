"""What the controller can know about the simulated arm.

* `Encoder`: quantized joint positions (counts of 2π / (ppr · decoding)), optionally with
  Gaussian jitter in counts before rounding (a converter's last-bit toggling).
* Velocity estimators on the quantized position: `TrackingLoop` (type-II loop like a
  resolver-to-digital converter, the default), `LowPassDifference` (first-order low-pass of the
  backward difference), `TrueVelocity` (ideal).
* `Motor`: torque saturation at the motor limits, optional seeded torque noise.

The ground truth, the force sensor, is `phri.sim.force_sensor`. The classes hold the parameters
and draw the random numbers, once per run from seeded numpy Generators, so runs are bit-for-bit
repeatable; the per-tick formulas run in Rust (`phri-world`, through each class's `native`),
inside the world's tick and for `measure`, `update` and `apply` alike. The defaults are
`phri.sim.SensorConfig`'s; the classes are built by `phri.sim.Simulation` from a validated
scenario and do not check their arguments again.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from phri import _core
from phri._core import PAPER_TORQUE_LIMIT

from .config import SensorConfig as S

__all__ = [
    "Encoder",
    "LowPassDifference",
    "Motor",
    "SensorSet",
    "TrackingLoop",
    "TrueVelocity",
    "VelocityEstimator",
    "tracking_gains",
]


# --------------------------------------------------------------------------------- encoder
def _per_joint(value: float | Sequence[float], n: int) -> list[float]:
    """A scalar or per-joint value as one float per joint."""
    if np.isscalar(value):
        return [float(value)] * n  # type: ignore[arg-type]
    return [float(v) for v in value]  # type: ignore[union-attr]


class Encoder:
    """Quantized joint position: round(q / quantum + jitter) · quantum.

    Args:
        n: number of joints.
        ppr: encoder pulses per revolution (19,200 default).
        decoding: 4 (quadrature ×4, quantum 2π/76,800) or 1 (2π/19,200). 0 means no quantization.
        jitter_counts: std of the Gaussian noise added before rounding (counts); 0 = none.
        rng: seeded generator for the jitter.
    """

    def __init__(
        self,
        n: int,
        *,
        ppr: int = S.encoder_ppr,
        decoding: int = S.decoding,
        jitter_counts: float = S.jitter_counts,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.n = int(n)
        self.ppr = int(ppr)
        self.decoding = int(decoding)
        #: Position quantum (rad); 0 without quantization.
        self.quantum = 2.0 * math.pi / (self.ppr * self.decoding) if self.decoding else 0.0
        self.jitter_counts = float(jitter_counts)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        #: The encoder in Rust (`phri._core._SimEncoder`).
        self.native = _core._SimEncoder(self.n, self.quantum)

    def prepare(self, ticks: int) -> None:
        """Draws the jitter for a run of `ticks` control periods (one block: deterministic)."""
        if self.jitter_counts > 0.0 and self.decoding:
            self.native.set_jitter(self._rng.normal(0.0, self.jitter_counts, size=(ticks, self.n)))
        else:
            self.native.set_jitter(None)

    def measure(self, i: int, q: list[float]) -> list[float]:
        """The encoder reading (rad) at tick `i` of true positions `q` (rad):
        floor(q / quantum + jitter + ½) · quantum."""
        return self.native.measure(i, q)


# ------------------------------------------------------------------------------- velocity
class VelocityEstimator:
    """Interface: `reset(q, qd)` at the start, `update(q_meas, qd_true)` once per tick → rad/s."""

    def __init__(self, n: int, dt: float) -> None:
        self.n = int(n)
        self.dt = float(dt)
        #: The estimator in Rust (`phri._core._SimVelocity`).
        self.native = _core._SimVelocity.true_velocity(self.n)

    def reset(self, q: list[float], qd: list[float]) -> None:
        """Initializes the estimator at positions `q` (rad) and velocities `qd` (rad/s)."""
        self.native.reset(q, qd)

    def update(self, q_meas: list[float], qd_true: list[float]) -> list[float]:
        """The velocity estimate (rad/s) from this tick's measured positions."""
        return self.native.update(q_meas, qd_true)

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {"velocity": "true"}


class TrueVelocity(VelocityEstimator):
    """The ideal velocity sensor: returns the true joint velocities."""


def tracking_gains(dt: Any, bandwidth_hz: float, damping: float) -> tuple[Any, Any]:
    """The gains (a, b) of `TrackingLoop`'s update for a step of `dt` s (a number or an array
    of steps): the two discrete closed-loop poles at e^{s·dt}, s the roots of
    s² + 2ζω_n s + ω_n², ω_n = 2π `bandwidth_hz`, ζ = `damping`."""
    wn = 2.0 * math.pi * bandwidth_hz
    root = cmath.sqrt(damping**2 - 1.0)
    step = np.asarray(dt, dtype=np.float64)
    z1 = np.exp((-damping + root) * wn * step)
    z2 = np.exp((-damping - root) * wn * step)
    trace, det = (z1 + z2).real, (z1 * z2).real
    # Closed loop of the update: trace = 2 − a·dt − b, det = 1 − b.
    b = 1.0 - det
    a = (2.0 - b - trace) / step
    return a, b


class TrackingLoop(VelocityEstimator):
    """A type-II tracking loop on the measured position, like a resolver-to-digital converter.

        e = q_m − θ̂;   ω̂ += a·e;   θ̂ += dt·ω̂ + b·e;   velocity = ω̂

    The gains place the two discrete closed-loop poles at e^{s·dt}, with s the roots of
    s² + 2ζω_n s + ω_n²: the velocity is a 2nd-order low-pass (Butterworth at ζ = 0.707) of the
    derivative of the position, with no lag on a ramp (type II).

    Args:
        n: number of joints.
        dt: control period (s).
        bandwidth_hz: f_n (Hz), ω_n = 2π f_n.
        damping: ζ.
    """

    def __init__(
        self,
        n: int,
        dt: float,
        *,
        bandwidth_hz: float = S.velocity_hz,
        damping: float = S.velocity_damping,
    ) -> None:
        super().__init__(n, dt)
        self.bandwidth_hz = float(bandwidth_hz)
        self.damping = float(damping)
        a, b = tracking_gains(self.dt, self.bandwidth_hz, self.damping)
        self._a, self._b = float(a), float(b)
        self.native = _core._SimVelocity.tracking(self.n, self._a, self._b, self.dt)

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {"velocity": "tracking", "bandwidth_hz": self.bandwidth_hz, "damping": self.damping}


class LowPassDifference(VelocityEstimator):
    """First-order low-pass (cut-off `cutoff_hz`) of the backward difference (q_k − q_{k−1})/dt.

    The discrete pole is matched to the continuous one: α = exp(−2π f_c dt).
    """

    def __init__(self, n: int, dt: float, *, cutoff_hz: float = S.velocity_hz) -> None:
        super().__init__(n, dt)
        self.cutoff_hz = float(cutoff_hz)
        self._alpha = math.exp(-2.0 * math.pi * self.cutoff_hz * self.dt)
        self.native = _core._SimVelocity.lowpass(self.n, self._alpha, self.dt)

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {"velocity": "lowpass", "cutoff_hz": self.cutoff_hz}


# ----------------------------------------------------------------------------------- motor
class Motor:
    """The torque the motors deliver: (commanded + noise) saturated at ±limit (N·m).

    Args:
        n: number of joints.
        limits: per-joint limit (N·m) or None (no saturation).
        noise_std: per-joint std of Gaussian torque noise (N·m); 0 = none.
        rng: seeded generator for the noise.
    """

    def __init__(
        self,
        n: int,
        *,
        limits: float | Sequence[float] | None = PAPER_TORQUE_LIMIT,
        noise_std: float | Sequence[float] = S.torque_noise,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.n = int(n)
        self.limits = _per_joint(math.inf if limits is None else limits, n)
        self.noise_std = _per_joint(noise_std, n)
        self._rng = rng if rng is not None else np.random.default_rng(0)
        #: The motors in Rust (`phri._core._SimMotor`).
        self.native = _core._SimMotor(self.limits)

    def prepare(self, ticks: int) -> None:
        """Draws the torque noise of a run of `ticks` control periods."""
        if any(s > 0.0 for s in self.noise_std):
            noise = self._rng.standard_normal(size=(ticks, self.n)) * np.asarray(self.noise_std)
            self.native.set_noise(noise)
        else:
            self.native.set_noise(None)

    def apply(self, i: int, tau_cmd: list[float]) -> list[float]:
        """The delivered torque (N·m) at tick `i` for the commanded `tau_cmd` (N·m):
        (commanded + noise) clipped to ±limit."""
        return self.native.apply(i, tau_cmd)


# ------------------------------------------------------------------------------ sensor set
@dataclass
class SensorSet:
    """The sensors of one run: an encoder, a velocity estimator and the motors.

    `SensorSet.ideal(n, dt)` has no quantization and the true velocity (the motors still
    saturate unless `torque_limit=None`).
    """

    encoder: Encoder
    velocity: VelocityEstimator
    motor: Motor

    @classmethod
    def ideal(
        cls, n: int, dt: float, *, torque_limit: float | Sequence[float] | None = None
    ) -> SensorSet:
        """Perfect sensors: exact position, exact velocity, torque saturated at `torque_limit`."""
        return cls(Encoder(n, decoding=0), TrueVelocity(n, dt), Motor(n, limits=torque_limit))

    def prepare(self, ticks: int) -> None:
        """Draws every random sequence of a run of `ticks` periods."""
        self.encoder.prepare(ticks)
        self.motor.prepare(ticks)

    def reset(self, q: list[float], qd: list[float]) -> None:
        """Initializes the velocity estimator on the first reading of `q` at velocity `qd`."""
        self.velocity.reset(self.encoder.measure(0, q), qd)

    def describe(self) -> dict:
        """The parameters as a JSON-ready dict."""
        return {
            "quantum": self.encoder.quantum,
            "decoding": self.encoder.decoding,
            "jitter_counts": self.encoder.jitter_counts,
            **self.velocity.describe(),
            "torque_limit": [v if math.isfinite(v) else None for v in self.motor.limits],
            "torque_noise": self.motor.noise_std,
        }
