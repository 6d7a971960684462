"""The observer gain chosen from the data: the residual's noise floor against the smallest
contact to detect and its duration (docs/real-data.md#choosing-the-observer-gain).

The momentum residual follows the external torque through a first-order lag of time
constant 1/K_I: a contact torque F held for T s brings it to F (1 − e^{−K_I T}). Its noise —
what the thresholds must clear — grows with K_I (the velocity estimate's error reaches the
residual as K_I M times it), and below some gain the model's error, which no gain filters,
dominates. So for a contact of duration T the smallest torque detected on joint i at gain K_I
is

    F_min,i(K_I) = threshold_i(K_I) / (1 − e^{−K_I T}),

the threshold calibrated on the log's own contact-free window at that gain. `gain_guidance`
replays the observer over the window at each of `GUIDE_GAINS`, calibrates each with the
analysis' rule, and chooses the gain whose worst joint's F_min is smallest. A longer contact
favours a lower gain (less noise, time to rise); a short one a higher.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import phri
from phri import PhriError
from phri.calibration import calibrate_window

__all__ = ["GUIDE_DURATION", "GUIDE_GAINS", "GainGuidance", "gain_guidance"]

#: The gains K_I (1/s) compared: from a 200 ms to a 2.5 ms time constant.
GUIDE_GAINS = (5.0, 10.0, 25.0, 50.0, 100.0, 200.0, 400.0)
#: The duration (s) of the contact the gain is chosen for by default: a brief bump (the
#: pulses of a hand's touch last 0.05–0.3 s).
GUIDE_DURATION = 0.1


@dataclass
class GainGuidance:
    """What each gain gives on the calibration window (`gain_guidance`).

    Attributes:
        duration: the contact duration T (s) the gain is chosen for.
        gains: the gains compared (1/s); those the log's sampling cannot take are left out.
        thresholds: the calibrated threshold per gain and joint (N·m), (G, n).
        smallest: the smallest torque detected in T s per gain and joint (N·m), (G, n).
        chosen: the gain whose worst joint's smallest torque is least (1/s).
    """

    duration: float
    gains: np.ndarray
    thresholds: np.ndarray
    smallest: np.ndarray
    chosen: float

    def at(self, gain: float) -> np.ndarray | None:
        """The smallest torques (N·m, per joint) at `gain` if it was compared, else None."""
        hit = np.flatnonzero(np.isclose(self.gains, gain, rtol=1e-12, atol=0.0))
        return self.smallest[hit[0]] if len(hit) else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "contact_duration_s": self.duration,
            "gains": self.gains,
            "thresholds": self.thresholds,
            "smallest_detected": self.smallest,
            "chosen_gain": self.chosen,
        }


def gain_guidance(
    arm: phri.PlanarArm,
    friction: phri.JointFriction | None,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    *,
    torque: str,
    window: tuple[float, float],
    skip: float,
    factor: float,
    release_fraction: float,
    duration: float = GUIDE_DURATION,
    gains: tuple[float, ...] = GUIDE_GAINS,
) -> GainGuidance:
    """Compares `gains` on the contact-free `window` of a log (t, q, qd, tau with the model
    `arm` and `friction`); see the module."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise PhriError(f"contact duration: must be > 0 (s), got {duration!r}")
    kept, thresholds = [], []
    for k in gains:
        try:
            r = np.asarray(
                phri.replay_observer(arm, q, qd, tau, k, time=t, torque=torque, friction=friction)
            )
        except PhriError:
            continue  # a gain the sampling cannot take (K_I·dt ≥ 2)
        cal = calibrate_window(
            t, r, window, factor=factor, release_fraction=release_fraction, skip=skip
        )
        kept.append(k)
        thresholds.append(cal.thresholds)
    if not kept:
        raise PhriError("gain guidance: the log's sampling takes none of the gains compared")
    g = np.asarray(kept)
    thr = np.asarray(thresholds)
    smallest = thr / (1.0 - np.exp(-g * duration))[:, None]
    chosen = float(g[int(np.argmin(smallest.max(axis=1)))])
    return GainGuidance(duration, g, thr, smallest, chosen)
