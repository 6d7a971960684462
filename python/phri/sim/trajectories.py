"""Desired joint motions q_d(t) as arrays: a sinusoid per joint, and a minimum-jerk move."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["min_jerk", "sinusoid"]


def sinusoid(
    t: np.ndarray,
    offset: Sequence[float],
    amplitude: Sequence[float],
    omega: Sequence[float],
    phase: Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d = offset + amplitude · sin(omega t + phase) per joint, and its first two derivatives.

    `t` (s) of shape (T,); the others of length n (rad, rad, rad/s, rad). Returns (T, n) arrays
    q_d (rad), qd_d (rad/s), qdd_d (rad/s²).
    """
    t = np.asarray(t, dtype=np.float64)[:, None]
    off, amp, om, ph = (
        np.asarray(v, dtype=np.float64)[None, :] for v in (offset, amplitude, omega, phase)
    )
    arg = om * t + ph
    return off + amp * np.sin(arg), amp * om * np.cos(arg), -amp * om**2 * np.sin(arg)


def min_jerk(
    t: np.ndarray, start: Sequence[float], goal: Sequence[float], t_start: float, duration: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk point-to-point motion from `start` to `goal` (rad) during
    [t_start, t_start + duration] (s), at rest before and after. Returns (T, n) q, qd, qdd."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    a, b = np.asarray(start, dtype=np.float64)[None, :], np.asarray(goal, dtype=np.float64)[None, :]
    s = np.clip((t - t_start) / duration, 0.0, 1.0)
    inside = ((t >= t_start) & (t <= t_start + duration)).astype(np.float64)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration * inside
    ddshape = (60 * s - 180 * s**2 + 120 * s**3) / duration**2 * inside
    return a + (b - a) * shape, (b - a) * dshape, (b - a) * ddshape
