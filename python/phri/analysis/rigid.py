"""Whether a rigid model can fit a log at all: a joint driven bang-bang whose motion the torque
does not explain (backlash, a dead zone, a slipping clutch) is refused by name before the
identification, instead of a fit that means nothing (or a refusal about masses the user never
gave).

A joint is taken as such when both hold on the identification's samples:

* its torque is **two-level**: at least `BANG_FRACTION` of the samples lie within
  `BANG_BAND` of the torque's range from one of its two extreme levels (the 2nd and 98th
  percentiles), one positive and one negative;
* the nominal model's momentum **residual follows the switching**: its correlation with the
  sign of the torque about its median is at least `SWITCH_CORRELATION` (a rigid model that
  explained the motion would leave a residual uncorrelated with the drive's switching).
"""

from __future__ import annotations

import numpy as np

from phri import PhriError

__all__ = ["BANG_BAND", "BANG_FRACTION", "SWITCH_CORRELATION", "check_rigid_fit"]

BANG_FRACTION = 0.8
BANG_BAND = 0.1
SWITCH_CORRELATION = 0.8


def check_rigid_fit(
    tau: np.ndarray, r: np.ndarray, *, source: str, joints: tuple[str, ...] = ()
) -> None:
    """Raises PhriError naming every joint that `tau` (N·m, (T, n)) drives bang-bang with a
    nominal residual `r` ((T, n)) following the switching (see the module)."""
    found = []
    for j in range(tau.shape[1]):
        x = tau[:, j]
        lo, hi = np.percentile(x, [2.0, 98.0])
        if not (lo < 0.0 < hi):
            continue
        band = BANG_BAND * (hi - lo)
        at_levels = float(np.mean((np.abs(x - lo) <= band) | (np.abs(x - hi) <= band)))
        if at_levels < BANG_FRACTION:
            continue
        switch = np.sign(x - np.median(x))
        if np.std(switch) == 0.0 or np.std(r[:, j]) == 0.0:
            continue
        corr = float(np.corrcoef(r[:, j], switch)[0, 1])
        if abs(corr) >= SWITCH_CORRELATION:
            name = f"joint {j}" + (f" ({joints[j]!r})" if j < len(joints) else "")
            found.append(
                f"{name} is driven bang-bang ({lo:+.3g} / {hi:+.3g} N·m in {at_levels:.0%} of "
                f"the samples) and the residual follows the switching (correlation {corr:.2f})"
            )
    if found:
        raise PhriError(
            f"{source}: identify: no rigid model fits: {'; '.join(found)}: backlash or a dead "
            "zone dominates that joint; identify on a motion that drives it smoothly"
        )
