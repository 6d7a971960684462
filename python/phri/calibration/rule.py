"""The calibration rules (docs/calibration.md). The peak rule: a threshold is
`THRESHOLD_FACTOR` × the largest |residual| seen without contact, per joint (`peak_thresholds`);
every calibration of the package (through simulated runs, on a log's window, per sweep setting)
applies it. The rate rule: the level the residual's noise crosses `FALSE_ALARM_RATE` times an
hour, by Rice's formula over windows of a contact-free run (`rate_levels`, `crossing_rate`);
the sweep's calibration takes the larger of the two.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from phri import PhriError

__all__ = [
    "FALSE_ALARM_RATE",
    "RATE_WINDOW_S",
    "THRESHOLD_FACTOR",
    "crossing_rate",
    "peak_thresholds",
    "rate_levels",
]

#: The calibration rule's margin over the largest residual seen without contact.
THRESHOLD_FACTOR = 1.25


def peak_thresholds(peaks: Sequence[np.ndarray], factor: float = THRESHOLD_FACTOR) -> np.ndarray:
    """The calibration rule (docs/calibration.md): `factor` × the largest of `peaks` per joint
    (N·m), where each entry of `peaks` is the largest |r_i| of one contact-free run."""
    if not (math.isfinite(factor) and factor > 0.0):
        raise PhriError(f"factor: must be finite and > 0, got {factor}", arg="factor")
    return factor * np.max(np.asarray(peaks, dtype=np.float64), axis=0)


#: The false-alarm rate (per hour, all joints together) the rate rule sets its thresholds for:
#: a twentieth of the 0.1 per hour a detector is judged against, so that a 50 h endurance run
#: of a detector at this rate counts at most one alarm with probability 0.97 (λT = 0.25).
FALSE_ALARM_RATE = 0.005
#: Length (s) of the windows in which the rate rule takes the residual as stationary.
RATE_WINDOW_S = 1.0


def _window_stats(r: np.ndarray, dt: float, window_s: float) -> tuple[np.ndarray, ...]:
    """Per window of `window_s` s of `r` (ticks, n): the mean, the standard deviation and the
    rate (1/s) of upcrossings of the mean, each (windows, n); a shorter tail is dropped unless
    it is the only window."""
    m = max(round(window_s / dt), 2)
    k = max(r.shape[0] // m, 1)
    m = min(m, r.shape[0])
    w = r[: k * m].reshape(k, m, r.shape[1])
    mean = w.mean(axis=1)
    sd = w.std(axis=1)
    c = w - mean[:, None, :]
    up = np.sum((c[:, :-1, :] < 0.0) & (c[:, 1:, :] >= 0.0), axis=1)
    return mean, sd, up / (m * dt)


def crossing_rate(level: float, mean: np.ndarray, sd: np.ndarray, nu: np.ndarray) -> float:
    """Rice's formula for the rate (1/h) at which |r| crosses `level` upwards, for a Gaussian
    residual with, in each window, mean `mean`, standard deviation `sd` and `nu` upcrossings
    of its mean per second (1-D arrays over the windows, one joint): the mean over the
    windows of ν·(exp(−(u − m)²/2σ²) + exp(−(u + m)²/2σ²)). A window with σ = 0 crosses
    only if |m| ≥ u (then at its ν, counted as ν ≥ 1/s)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        z_hi = np.where(sd > 0.0, (level - mean) / sd, np.where(level > mean, np.inf, 0.0))
        z_lo = np.where(sd > 0.0, (level + mean) / sd, np.where(level > -mean, np.inf, 0.0))
    per_s = np.maximum(nu, 1.0) * (np.exp(-0.5 * z_hi**2) + np.exp(-0.5 * z_lo**2))
    return float(3600.0 * np.mean(per_s))


def rate_levels(
    residual: np.ndarray,
    dt: float,
    rate: float = FALSE_ALARM_RATE,
    window_s: float = RATE_WINDOW_S,
) -> np.ndarray:
    """The level (N·m, per joint) that |r_j| of one contact-free run `residual` (ticks, n)
    crosses upwards `rate` / n times an hour by `crossing_rate` (the rate split evenly over
    the joints, whose alarms add up), the run's windows of `window_s` s each taken as a
    stationary Gaussian process (docs/calibration.md)."""
    r = np.asarray(residual, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] < 2 or not np.all(np.isfinite(r)):
        raise PhriError(
            f"residual: expected finite (ticks ≥ 2, joints) values, got shape {r.shape}",
            arg="residual",
        )
    for name, v in (("rate", rate), ("window_s", window_s), ("dt", dt)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
            raise PhriError(f"{name}: must be finite and > 0, got {v!r}", arg=name)
    mean, sd, nu = _window_stats(r, float(dt), float(window_s))
    target = float(rate) / r.shape[1]
    out = np.empty(r.shape[1])
    for j in range(r.shape[1]):
        lo, hi = 0.0, float(np.max(np.abs(mean[:, j]) + 40.0 * sd[:, j])) + 1e-12
        for _ in range(200):  # bisection: the rate falls monotonically with the level
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            if crossing_rate(mid, mean[:, j], sd[:, j], nu[:, j]) > target:
                lo = mid
            else:
                hi = mid
        out[j] = hi
    return out
