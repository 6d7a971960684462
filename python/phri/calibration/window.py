"""Threshold calibration on a window of a log: a contact-free window, its bias, the package's
one threshold rule (`peak_thresholds`, docs/calibration.md), and the false alarms on the rest of
the contact-free data.

The window is the user's, or else chosen: when the log knows its contacts (a force sensor or
the simulation's truth), the first contact-free stretch before any contact (the part of it
`margin` s from the contact left out), or its first half when the whole log is contact-free;
without that knowledge, the first `fraction` of the log, which must then be free motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from phri import PhriError
from phri._checks import flags, number, times

from .rule import peak_thresholds

__all__ = [
    "CONTACT_MARGIN",
    "FREE_FRACTION",
    "STEP_DURATION",
    "STEP_SIGMA",
    "LogCalibration",
    "calibrate_window",
    "choose_window",
    "contact_free",
    "contact_suspects",
]

#: Samples closer than this (s) to a known contact count as neither contact-free nor contact.
CONTACT_MARGIN = 0.5
#: Without knowledge of the contacts, the calibration window is this first part of the log.
FREE_FRACTION = 0.5
#: A calibration window looks like contact where a joint's residual, through a running median
#: of `STEP_DURATION` s (which no single-sample spike survives), leaves the window's median by
#: more than `STEP_SIGMA` times its robust noise (1.4826 × the median absolute deviation).
#: Gaussian noise over a 10^6-sample window reaches 5σ; free motion's model error keeps the
#: ratio of peak to robust spread near that (a sinusoid of the motion: ≈ 1.4).
STEP_SIGMA = 8.0
STEP_DURATION = 0.02


def _contact(contact: np.ndarray, ticks: int) -> np.ndarray:
    """`contact` as (ticks,) flags, or a PhriError naming it."""
    c = flags("contact", contact)
    if c.shape != (ticks,):
        raise PhriError(
            f"contact: expected one flag per sample ({ticks}), got shape {c.shape}", arg="contact"
        )
    return c


def contact_free(
    t: np.ndarray, contact: np.ndarray | None, margin: float = CONTACT_MARGIN
) -> np.ndarray | None:
    """(T,) bool: the samples at least `margin` s from any known contact; None without
    knowledge of the contacts."""
    t = times("t", t)
    margin = number("margin", margin, low=0.0)
    if contact is None:
        return None
    contact = _contact(contact, len(t))
    if not contact.any():
        return np.ones(len(t), dtype=bool)
    touched = t[contact]
    # Distance in time to the nearest contact sample.
    k = np.searchsorted(touched, t)
    before = np.abs(t - touched[np.clip(k - 1, 0, len(touched) - 1)])
    after = np.abs(touched[np.clip(k, 0, len(touched) - 1)] - t)
    return (np.minimum(before, after) >= margin) & ~contact


def choose_window(
    t: np.ndarray,
    contact: np.ndarray | None,
    window: tuple[float, float] | None = None,
    *,
    margin: float = CONTACT_MARGIN,
    fraction: float = FREE_FRACTION,
) -> tuple[tuple[float, float], str]:
    """The calibration window (start, end) in s and how it was chosen (a sentence for the
    report). A given window must lie in the log and, when the contacts are known, hold none."""
    t = times("t", t)
    fraction = number("fraction", fraction, low=0.0, high=1.0, low_open=True)
    t0, t1 = float(t[0]), float(t[-1])
    free = contact_free(t, contact, margin)
    if window is not None:
        start, end = (float(v) for v in window)
        if not (math.isfinite(start) and math.isfinite(end) and start < end):
            raise PhriError(
                f"calibration window: expected start < end (s), got {window}", arg="window"
            )
        if start >= t1 or end <= t0:
            raise PhriError(
                f"calibration window: [{start:g}, {end:g}] s is not inside the log "
                f"[{t0:g}, {t1:g}] s",
                arg="window",
            )
        clipped = []
        if start < t0:
            clipped.append(f"its start to the log's start {t0:g} s")
            start = t0
        if end > t1:
            # t < end selects the samples: the log's last sample stays in.
            clipped.append(f"its end to the log's end {t1:g} s")
            end = math.nextafter(t1, math.inf)
        if contact is not None:
            inside = (t >= start) & (t < end)
            if np.asarray(contact, dtype=bool)[inside].any():
                first = float(t[inside & np.asarray(contact, dtype=bool)][0])
                raise PhriError(
                    f"calibration window: [{start:g}, {end:g}] s holds a contact (at {first:g} s)",
                    arg="window",
                )
        given = f"given: {window[0]:g}–{window[1]:g} s"
        if clipped:
            given += " (past the log: clipped " + " and ".join(clipped) + ")"
        return (start, end), given
    if free is None:
        end = t0 + fraction * (t1 - t0)
        return (t0, end), (
            f"the first {fraction:.0%} of the log ({t0:g}–{end:g} s), assumed free of contact "
            "(the log does not say where its contacts are)"
        )
    if free.all():
        end = t0 + 0.5 * (t1 - t0)
        return (t0, end), (
            f"the first half of the log ({t0:g}–{end:g} s): the log has no contact; the other "
            "half measures the false alarms"
        )
    # The first contact-free stretch.
    start_k = int(np.argmax(free))
    if not free[start_k]:
        raise PhriError("calibration window: the log has no contact-free stretch", arg="window")
    stop = np.flatnonzero(~free[start_k:])
    end_k = start_k + (int(stop[0]) if len(stop) else len(free) - start_k) - 1
    start, end = float(t[start_k]), float(t[end_k])
    if end - start < 0.5:
        raise PhriError(
            f"calibration window: the first contact-free stretch ({start:g}–{end:g} s, at least "
            f"{margin:g} s from any contact) is shorter than 0.5 s; give a window",
            arg="window",
        )
    return (start, end), (
        f"the first contact-free stretch ({start:g}–{end:g} s, at least {margin:g} s from any "
        "known contact)"
    )


@dataclass
class LogCalibration:
    """Thresholds calibrated on a window of one residual, and their false alarms.

    Attributes:
        window: (start, end) s.
        bias: the residual's mean over the window (N·m, per joint), subtracted before detection.
        peaks: the largest |r − bias| per joint over the window (N·m).
        thresholds, release: the detection levels (N·m, per joint).
        evaluated: seconds of contact-free data outside the window the false alarms are counted
            on (0 when there are none).
        above_rate: the fraction of those samples with some |r_i − bias_i| above its threshold.
        false_detections: detections (onsets) in those samples.
    """

    window: tuple[float, float]
    bias: np.ndarray
    peaks: np.ndarray
    thresholds: np.ndarray
    release: np.ndarray
    factor: float
    evaluated: float = 0.0
    above_rate: float = math.nan
    false_detections: int = 0

    @property
    def false_detections_per_minute(self) -> float:
        return 60.0 * self.false_detections / self.evaluated if self.evaluated > 0 else math.nan


def calibrate_window(
    t: np.ndarray,
    r: np.ndarray,
    window: tuple[float, float],
    *,
    factor: float,
    release_fraction: float,
    skip: float = 0.0,
) -> LogCalibration:
    """Bias and thresholds of residual `r` (T, n) over `window` (s), the first `skip` s of
    the window left out (a velocity estimate settling): bias = the window's mean, thresholds by
    the package's rule on |r − bias| (`peak_thresholds`)."""
    t = times("t", t)
    r = np.asarray(r, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] != len(t) or r.shape[1] == 0 or not np.all(np.isfinite(r)):
        raise PhriError(
            f"r: expected finite values of shape ({len(t)}, n) (one row per sample time), got "
            f"shape {r.shape}",
            arg="r",
        )
    release_fraction = number(
        "release_fraction", release_fraction, low=0.0, high=1.0, low_open=True, high_open=True
    )
    skip = number("skip", skip, low=0.0)
    start, end = window
    inside = (t >= start + skip) & (t < end)
    if inside.sum() < 10:
        raise PhriError(
            f"calibration window: {start + skip:g}–{end:g} s has {int(inside.sum())} samples "
            "(at least 10 are needed)",
            arg="window",
        )
    bias = r[inside].mean(axis=0)
    peaks = np.abs(r[inside] - bias).max(axis=0)
    thr = peak_thresholds([peaks], factor)
    # A joint whose residual is identically zero in the window (e.g. a replay without motion)
    # would get a zero threshold, which no detector accepts.
    thr = np.maximum(thr, 1e-9)
    return LogCalibration(
        window=(float(start), float(end)),
        bias=bias,
        peaks=peaks,
        thresholds=thr,
        release=release_fraction * thr,
        factor=factor,
    )


def contact_suspects(
    t: np.ndarray,
    r: np.ndarray,
    window: tuple[float, float],
    *,
    skip: float = 0.0,
    joints: tuple[str, ...] = (),
) -> list[str]:
    """What looks like contact in the residual `r` (T, n) over `window` (s), the first `skip`
    s left out: one sentence per joint whose running median leaves the robust noise band (see
    `STEP_SIGMA`); empty when the window looks free."""
    start, end = window
    inside = (t >= start + skip) & (t < end)
    ts, rs = t[inside], r[inside]
    if len(ts) < 10:
        return []
    period = float(np.median(np.diff(ts)))
    width = max(1, round(STEP_DURATION / period)) if period > 0 else 1
    width = min(width, len(ts))
    out = []
    for j in range(rs.shape[1]):
        x = rs[:, j]
        centre = float(np.median(x))
        sigma = 1.4826 * float(np.median(np.abs(x - centre)))
        smooth = np.median(np.lib.stride_tricks.sliding_window_view(x, width), axis=1)
        dev = np.abs(smooth - centre)
        k = int(np.argmax(dev))
        if sigma > 0.0 and dev[k] > STEP_SIGMA * sigma:
            name = f"joint {j}" + (f" ({joints[j]!r})" if j < len(joints) else "")
            at = float(ts[k + width // 2])
            out.append(
                f"{name}'s residual steps to {float(smooth[k]) - centre:+.3g} N·m at {at:.3f} s, "
                f"{dev[k] / sigma:.0f}× its noise ({sigma:.2g} N·m)"
            )
    return out
