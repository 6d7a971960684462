"""The calibration rules (docs/calibration.md). The peak rule: a threshold is
`THRESHOLD_FACTOR` × the largest |residual| seen without contact, per joint (`peak_thresholds`);
every calibration of the package (through simulated runs, on a log's window, per sweep setting)
applies it. The rate rule: the level the residual's noise crosses `FALSE_ALARM_RATE` times an
hour, by Rice's formula over windows of a contact-free run (`rate_levels`, `crossing_rate`);
the sweep's calibration takes the larger of the two.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from phri import PhriError
from phri._checks import number, shown

__all__ = [
    "FALSE_ALARM_RATE",
    "RATE_WINDOW_S",
    "SMOOTH_S",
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
    factor = number("factor", factor, low=0.0, low_open=True)
    try:
        p = np.asarray(peaks, dtype=np.float64)
    except (TypeError, ValueError):
        p = None
    if p is None or p.ndim != 2 or p.shape[0] == 0 or p.shape[1] == 0 or not np.all(p >= 0.0):
        raise PhriError(
            "peaks: expected the largest |r_i| ≥ 0 of each of one or more runs, one value per "
            f"joint each, got {shown(peaks)}",
            arg="peaks",
        )
    with np.errstate(over="ignore"):
        out = factor * np.max(p, axis=0)
    if not np.all(np.isfinite(out)):
        raise PhriError(
            f"peaks: {factor} × the largest peak is not a finite threshold, got {out.tolist()}",
            arg="peaks",
        )
    return out


#: The false-alarm rate (per hour, all joints together) the rate rule sets its thresholds for:
#: a twentieth of the 0.1 per hour a detector is judged against, so that a 50 h endurance run
#: of a detector at this rate counts at most one alarm with probability 0.97 (λT = 0.25).
FALSE_ALARM_RATE = 0.005
#: Length (s) of the windows in which the rate rule takes the residual's noise as stationary.
RATE_WINDOW_S = 1.0
#: Length (s) of the centred moving average that the rate rule takes as the residual's
#: deterministic part (model error, friction: the motion's own frequencies); the rest is its
#: noise, correlated over a few ticks (the observer's 1/K_I = 5 ms, the velocity filter's).
SMOOTH_S = 0.02


def _split(r: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """`r` (ticks, n) as its centred moving average over `SMOOTH_S` (edges held) and the
    rest."""
    m = max(round(SMOOTH_S / dt), 1) | 1  # odd: centred
    pad = np.concatenate([np.repeat(r[:1], m // 2, 0), r, np.repeat(r[-1:], m // 2, 0)])
    c = np.cumsum(np.vstack([np.zeros((1, r.shape[1])), pad]), axis=0)
    smooth = (c[m:] - c[:-m]) / m
    return smooth, r - smooth


def _noise_stats(r: np.ndarray, dt: float, window_s: float) -> tuple[np.ndarray, ...]:
    """`r` (ticks, n) as its deterministic part s per tick and, per window of `window_s` s
    (a shorter tail joins the last window), the standard deviation of the rest (its noise)
    and its rate (1/s) of upcrossings of zero, the two held over the window's ticks: three
    (ticks, n) arrays (`_split`)."""
    smooth, noise = _split(r, dt)
    ticks = r.shape[0]
    m = min(max(round(window_s / dt), 2), ticks)
    edges = np.arange(0, ticks, m)
    edges = edges[:-1] if edges.size > 1 and ticks - edges[-1] < m else edges
    bounds = np.append(edges, ticks)
    sd = np.empty_like(r)
    nu = np.empty_like(r)
    for lo, hi in itertools.pairwise(bounds):
        w = noise[lo:hi]
        up = np.sum((w[:-1] < 0.0) & (w[1:] >= 0.0), axis=0)
        sd[lo:hi] = np.sqrt(np.mean(w**2, axis=0))
        nu[lo:hi] = up / ((hi - lo) * dt)
    return smooth, sd, nu


def crossing_rate(level: float, smooth: np.ndarray, sd: np.ndarray, nu: np.ndarray) -> float:
    """The rate (1/h) at which |r| = |s + e| crosses `level` upwards, for a deterministic part
    s = `smooth` and Gaussian noise e of standard deviation `sd` with `nu` upcrossings of zero
    per second (1-D arrays over the ticks, one joint), by Rice's formula with a slowly varying
    mean: the mean over the ticks of ν·(exp(−(u − s)²/2σ²) + exp(−(u + s)²/2σ²)), where a
    tick whose |s| reaches u counts ν (ν counted as ≥ 1/s; a tick without noise, σ = 0,
    counts ν once for each side its |s| reaches u)."""
    return _Crossings(smooth, sd, nu)(level)


def rate_levels(
    residual: np.ndarray,
    dt: float,
    rate: float = FALSE_ALARM_RATE,
    window_s: float = RATE_WINDOW_S,
) -> np.ndarray:
    """The level (N·m, per joint) that |r_j| of one contact-free run `residual` (ticks, n)
    crosses upwards `rate` / n times an hour by `crossing_rate` (the rate split evenly over
    the joints, whose alarms add up): the residual's moving average over `SMOOTH_S` is its
    deterministic part, the rest is Gaussian noise, stationary within each window of
    `window_s` s (docs/calibration.md)."""
    r = np.asarray(residual, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] < 2 or not np.all(np.isfinite(r)):
        raise PhriError(
            f"residual: expected finite (ticks ≥ 2, joints) values, got shape {r.shape}",
            arg="residual",
        )
    for name, v in (("rate", rate), ("window_s", window_s), ("dt", dt)):
        number(name, v, low=0.0, low_open=True)
    with np.errstate(over="ignore", invalid="ignore"):
        smooth, sd, nu = _noise_stats(r, float(dt), float(window_s))
    if not (np.all(np.isfinite(smooth)) and np.all(np.isfinite(sd))):
        raise _too_large(r)
    target = float(rate) / r.shape[1]
    out = np.empty(r.shape[1])
    for j in range(r.shape[1]):
        lo, hi = 0.0, float(np.max(np.abs(smooth[:, j]) + 40.0 * sd[:, j])) + 1e-12
        rate_at = _Crossings(smooth[:, j], sd[:, j], nu[:, j])
        for _ in range(60):  # bisection: the rate falls monotonically with the level
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            if rate_at(mid) > target:
                lo = mid
            else:
                hi = mid
        out[j] = hi
    if not np.all(np.isfinite(out)):
        raise _too_large(r)
    return out


def _too_large(r: np.ndarray) -> PhriError:
    """A residual finite but so large that the rate rule's sums overflow (no real torque)."""
    return PhriError(
        f"residual: too large for the rate rule (|r| up to {float(np.max(np.abs(r))):.3g} N·m "
        "overflows its sums)",
        arg="residual",
    )


class _Crossings:
    """`crossing_rate(level, smooth, sd, nu)` as a function of `level` alone, for the ~60
    levels of a bisection: what does not depend on the level (ν ≥ 1/s, the ticks without
    noise) is computed once and the per-tick terms go through two buffers."""

    def __init__(self, smooth: np.ndarray, sd: np.ndarray, nu: np.ndarray) -> None:
        self.smooth = np.ascontiguousarray(smooth, dtype=np.float64)
        self.sd = np.ascontiguousarray(sd, dtype=np.float64)
        # σ = 0: a side with u ∓ s > 0 divides to +inf (no crossing); one with u ∓ s = 0
        # to 0/0 = NaN, set to z = 0 (that side counts ν)
        self.silent = self.sd <= 0.0
        self.any_silent = bool(self.silent.any())
        self.nu_floor = np.maximum(np.asarray(nu, dtype=np.float64), 1.0)
        self.a = np.empty_like(self.smooth)
        self.b = np.empty_like(self.smooth)

    def __call__(self, level: float) -> float:
        a, b = self.a, self.b
        for buf, side in ((a, np.subtract), (b, np.add)):  # u − s, u + s
            side(level, self.smooth, out=buf)
            np.maximum(buf, 0.0, out=buf)
            with np.errstate(divide="ignore", invalid="ignore"):
                np.divide(buf, self.sd, out=buf)
            if self.any_silent:
                np.copyto(buf, 0.0, where=self.silent & np.isnan(buf))
            np.square(buf, out=buf)
            np.multiply(-0.5, buf, out=buf)
            np.exp(buf, out=buf)
        np.add(a, b, out=a)
        np.multiply(self.nu_floor, a, out=a)
        return float(3600.0 * np.mean(a))
