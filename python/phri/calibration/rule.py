"""The calibration rule (docs/calibration.md): a threshold is `THRESHOLD_FACTOR` × the largest
|residual| seen without contact, per joint (`peak_thresholds`). Every calibration of the package
(through simulated runs, on a log's window, per sweep setting) applies it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from phri import PhriError

__all__ = ["THRESHOLD_FACTOR", "peak_thresholds"]

#: The calibration rule's margin over the largest residual seen without contact.
THRESHOLD_FACTOR = 1.25


def peak_thresholds(peaks: Sequence[np.ndarray], factor: float = THRESHOLD_FACTOR) -> np.ndarray:
    """The calibration rule (docs/calibration.md): `factor` × the largest of `peaks` per joint
    (N·m), where each entry of `peaks` is the largest |r_i| of one contact-free run."""
    if not (math.isfinite(factor) and factor > 0.0):
        raise PhriError(f"factor: must be finite and > 0, got {factor}", arg="factor")
    return factor * np.max(np.asarray(peaks, dtype=np.float64), axis=0)
