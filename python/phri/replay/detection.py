"""Detection replayed over a logged residual: `phri.CollisionDetector` over every tick in one
call (`detect`), and the detections a simulated run's controller made (`count_detections`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import phri
from phri.io import Log

__all__ = ["RELEASE_FRACTION", "Detection", "count_detections", "detect"]

#: The release level (hysteresis) as a fraction of the threshold.
RELEASE_FRACTION = 0.5


@dataclass
class Detection:
    """Offline detection on one residual (docs/detection.md) with `phri.CollisionDetector`.

    Attributes:
        threshold, release: per-joint levels (N·m).
        active: (T,) bool, collision in progress after each tick.
        link: (T,) int, the isolated link (−1: none).
        onsets: tick indices at which a detection started (rising edges).
    """

    threshold: np.ndarray
    release: np.ndarray
    active: np.ndarray
    link: np.ndarray
    onsets: np.ndarray

    def count(self, start: int = 0, stop: int | None = None) -> int:
        """Detections that started in ticks [start, stop)."""
        o = self.onsets
        return int(
            np.count_nonzero((o >= start) & (o < (len(self.active) if stop is None else stop)))
        )

    def first_after(self, tick: int) -> int | None:
        """The first detection onset at or after `tick` (a tick index), or None."""
        later = self.onsets[self.onsets >= tick]
        return int(later[0]) if later.size else None


def detect(r: np.ndarray, threshold: np.ndarray, release: np.ndarray | None = None) -> Detection:
    """Runs `phri.CollisionDetector(threshold, release)` over a (T, n) residual log (N·m).

    `release` defaults to `RELEASE_FRACTION` × `threshold`."""
    thr = np.asarray(threshold, dtype=np.float64)
    rel = RELEASE_FRACTION * thr if release is None else np.asarray(release, dtype=np.float64)
    det = phri.CollisionDetector(thr, release=rel)
    active, link = det.run(np.ascontiguousarray(r, dtype=np.float64))
    rising = np.flatnonzero(active & ~np.concatenate(([False], active[:-1])))
    return Detection(thr, rel, active, link, rising)


def count_detections(log: Log) -> int:
    """Number of detections in a log: rising edges of `detected` (including one at tick 0)."""
    d = np.asarray(log["detected"], dtype=bool)
    if d.size == 0:
        return 0
    return int(d[0]) + int(np.count_nonzero(d[1:] & ~d[:-1]))
