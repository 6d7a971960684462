"""The contact estimate replayed over a log: `phri.ContactEstimator` run over every tick of
the measured q, a residual and the isolated link in one call (`estimate_contact`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import phri

__all__ = ["ContactTrack", "estimate_contact"]


@dataclass
class ContactTrack:
    """The contact estimate of every tick (docs/contact-estimation.md), from
    `phri.ContactEstimator`.

    Attributes:
        method: "adaptive" or "direct".
        force: (T, 2) base-frame force (N); zero while no contact is being estimated.
        normal_force: (T,) force along the link normal y_k (N).
        distance: (T,) contact point distance along the link (m); NaN while not estimated.
        point: (T, 2) the estimated contact point in the base frame (m); NaN while not
            estimated.
        moment: (T,) moment about the point the estimate is computed at (N·m): the estimated
            point (adaptive) or the joint of the link (direct).
        valid: (T,) bool.
    """

    method: str
    force: np.ndarray
    normal_force: np.ndarray
    distance: np.ndarray
    point: np.ndarray
    moment: np.ndarray
    valid: np.ndarray

    @property
    def force_magnitude(self) -> np.ndarray:
        """|F| (N), (T,)."""
        return np.hypot(self.force[:, 0], self.force[:, 1])


def estimate_contact(
    arm: phri.PlanarArm,
    q: np.ndarray,
    r: np.ndarray,
    link: np.ndarray,
    *,
    method: str = "adaptive",
    gain: float = 10.0,
    dt: float = 0.001,
    min_force: float = 0.5,
    law: str = "ratio",
) -> ContactTrack:
    """Runs `phri.ContactEstimator` over a log in one call (`phri.ContactEstimator.run`):
    measured `q` (T, n) in rad, residual `r` (T, n) in N·m, and the colliding `link` (T,)
    integers per tick (−1: no contact; the adaptive point restarts at each new contact, as in
    the controller; a link below −1 or ≥ n is refused). `gain` k_a (1/s), `dt` (s),
    `min_force` (N); `law` the adaptive point's update, "ratio" (the paper's eq. 23) or
    "normalised" (docs/contact-estimation.md)."""
    est = phri.ContactEstimator(arm, method=method, gain=gain, dt=dt, min_force=min_force, law=law)
    out = est.run(q, r, link)
    return ContactTrack(
        method,
        out["force"],
        out["normal_force"],
        out["distance"],
        out["point"],
        out["moment"],
        out["valid"],
    )
