"""The joint velocity an analysis gives the observer: zero-phase (offline), causal (what an
online controller would have) or the log's own (docs/real-data.md).

`causal_velocity` is the simulated world's velocity estimator (`phri.sim.TrackingLoop`: a
type-II tracking loop on the measured position, 50 Hz, ζ = 0.707 by default) run over a log's
own, possibly irregular, time stamps: at each sample the loop's estimate is carried forward
over the elapsed step, corrected by the position error with the gains of that step
(`phri.sim.sensors.tracking_gains`). On a log with a constant period it is the simulated
controller's estimate, sample for sample.
"""

from __future__ import annotations

import numpy as np

import phri
from phri import PhriError
from phri._checks import times

__all__ = ["VELOCITIES", "causal_velocity", "joint_velocity"]

#: Where the observer takes the joint velocity from: the zero-phase derivative of q
#: (`phri.zero_phase_velocity`: no lag, non-causal), the causal tracking loop of the simulated
#: controller (`causal_velocity`: lags ≈ 2ζ/ω_n, 4.5 ms at 50 Hz) or the log's own velocity.
VELOCITIES = ("zero-phase", "causal", "logged")


def causal_velocity(
    t: np.ndarray,
    q: np.ndarray,
    *,
    bandwidth_hz: float | None = None,
    damping: float | None = None,
) -> np.ndarray:
    """The tracking loop's velocity estimate (rad/s), (T, n), of positions `q` (rad, (T, n))
    sampled at times `t` (s, (T,)); defaults: the simulated sensors' `velocity_hz` and
    `velocity_damping`. The loop starts at q[0] with the first difference as its velocity."""
    from phri.sim.config import SensorConfig
    from phri.sim.sensors import tracking_gains

    fn = SensorConfig.velocity_hz if bandwidth_hz is None else float(bandwidth_hz)
    zeta = SensorConfig.velocity_damping if damping is None else float(damping)
    if not (np.isfinite(fn) and fn > 0.0 and np.isfinite(zeta) and zeta > 0.0):
        raise PhriError(
            f"causal velocity: bandwidth_hz and damping must be finite and > 0, got {fn}, {zeta}"
        )
    t = times("t", t, min_size=2, strict=True)
    q = np.asarray(q, dtype=np.float64)
    steps = np.diff(t)
    if q.ndim != 2 or q.shape[0] != t.size or not np.all(np.isfinite(q)):
        raise PhriError(
            f"q: expected finite positions (rad) of shape ({t.size}, n), got shape {q.shape}",
            arg="q",
        )
    a, b = tracking_gains(steps, fn, zeta)
    out = np.empty_like(q)
    theta = q[0].copy()
    omega = (q[1] - q[0]) / steps[0]
    out[0] = omega
    for k in range(1, len(t)):
        # Forward over the elapsed step, then the correction by the position error.
        predicted = theta + steps[k - 1] * omega
        e = q[k] - predicted
        omega = omega + a[k - 1] * e
        theta = predicted + b[k - 1] * e
        out[k] = omega
    if not np.all(np.isfinite(out)):
        raise PhriError("q: too large for the tracking loop (its estimate overflows)", arg="q")
    return out


def joint_velocity(log: phri.io.RobotLog, velocity: str) -> np.ndarray:
    """The velocity (rad/s) the observer uses on `log`, by `velocity` (one of `VELOCITIES`)."""
    if velocity == "zero-phase":
        return np.asarray(phri.zero_phase_velocity(log.t, log.q))
    if velocity == "causal":
        return causal_velocity(log.t, log.q)
    if velocity == "logged":
        if log.qd is None:
            raise PhriError(f'{log.source}: velocity="logged" but the log has no velocity')
        return np.asarray(log.qd)
    raise PhriError(f"velocity: expected one of {list(VELOCITIES)}, got {velocity!r}")
