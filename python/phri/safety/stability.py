"""The stable gain of a reaction against compliant contacts, over the workspace
(`phri.reaction_stability` swept over contact stiffness, damping, pose and contact point).

`stable_gain_region` answers "up to which K_C is the paper's strategy stable against a body
part of k N/mm?" (or the brake's rate, or any reaction's gain): for every stiffness and damping
ratio, the smallest gain margin over the poses and contact points, times the controller's gain.
The damping ratio ζ is on the arm's effective mass at the point, c = 2 ζ √(k m_robot).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

import phri

__all__ = ["CONTACT_POINTS", "ELBOW_ANGLES", "robot_mass", "stable_gain_region"]

#: Elbow angles (rad) of the pose grid (joint 0 does not matter in the horizontal plane).
ELBOW_ANGLES = tuple(float(v) for v in np.linspace(-2.8, 2.8, 8))
#: Contact points (link, fraction of its length) of the grid.
CONTACT_POINTS = ((0, 0.6), (0, 1.0), (1, 0.4), (1, 1.0))


def robot_mass(arm: phri.PlanarArm, q: Sequence[float], link: int, distance: float) -> float:
    """The arm's effective mass (kg) at the point `distance` (m) on `link` along the link's
    normal at pose `q` (rad): 1 / (nᵀ J M⁻¹ Jᵀ n)."""
    qa = np.asarray(q, dtype=np.float64)
    a = float(np.sum(qa[: link + 1]))
    jn = (
        np.array([-math.sin(a), math.cos(a)])
        @ np.asarray(arm.point_jacobian(qa, link, distance))[:2]
    )
    return float(1.0 / (jn @ np.linalg.inv(np.asarray(arm.mass_matrix(qa))) @ jn))


def stable_gain_region(
    controller: phri.Controller,
    arm: phri.PlanarArm,
    *,
    gain: float,
    stiffness_n_per_mm: Iterable[float] = (1, 2, 5, 10, 25, 50, 75, 100, 150),
    damping_ratios: Iterable[float] = (0.0, 0.1, 0.3, 1.0),
    elbows: Iterable[float] = ELBOW_ANGLES,
    points: Iterable[tuple[int, float]] = CONTACT_POINTS,
) -> dict[str, Any]:
    """The largest stable reaction gain against each contact: `gain` (the controller's own value
    of the gain `phri.reaction_stability` scales, e.g. its K_C) times the smallest gain margin
    over `elbows` × `points`; `arm` is the controller's. Returns ``{"stiffness_n_per_mm":
    [...], "damping_ratios": [...], "stable_gain": [[per stiffness] per damping ratio],
    "gain": gain}``."""
    ks = [float(k) for k in stiffness_n_per_mm]
    zetas = [float(z) for z in damping_ratios]
    table = []
    for zeta in zetas:
        row = []
        for k in ks:
            worst = math.inf
            for q1 in elbows:
                q = [0.0, float(q1)] + [0.0] * (arm.n - 2)
                for link, frac in points:
                    if link >= arm.n:
                        continue
                    d = frac * float(arm.lengths[link])
                    c = 2.0 * zeta * math.sqrt(k * 1e3 * robot_mass(arm, q, link, d))
                    v = phri.reaction_stability(controller, q, link, d, k * 1e3, c)
                    worst = min(worst, v["gain_margin"])
            row.append(gain * worst)
        table.append(row)
    return {"stiffness_n_per_mm": ks, "damping_ratios": zetas, "stable_gain": table, "gain": gain}
