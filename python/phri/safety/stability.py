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
from phri._checks import number, numbers

__all__ = ["CONTACT_POINTS", "ELBOW_ANGLES", "robot_mass", "stable_gain_region"]

#: Elbow angles (rad) of the pose grid (joint 0 does not matter in the horizontal plane).
ELBOW_ANGLES = tuple(float(v) for v in np.linspace(-2.8, 2.8, 8))
#: Contact points (link, fraction of its length) of the grid.
CONTACT_POINTS = ((0, 0.6), (0, 1.0), (1, 0.4), (1, 1.0))


def robot_mass(arm: phri.PlanarArm, q: Sequence[float], link: int, distance: float) -> float:
    """The arm's effective mass (kg) at the point `distance` (m) on `link` along the link's
    normal at pose `q` (rad): 1 / (nᵀ J M⁻¹ Jᵀ n)."""
    jacobian = np.asarray(arm.point_jacobian(q, link, distance))[:2]  # checks q, link, distance
    qa = np.asarray(q, dtype=np.float64)
    # The link's absolute angle, each joint taken modulo 2π first (the same value for angles
    # within a turn, added in the same order as before) so that no sum of finite angles
    # overflows.
    a = sum(math.fmod(float(v), 2.0 * math.pi) for v in qa[: link + 1])
    jn = np.array([-math.sin(a), math.cos(a)]) @ jacobian
    inverse = float(jn @ np.linalg.inv(np.asarray(arm.mass_matrix(qa))) @ jn)
    if not inverse > 0.0 or not math.isfinite(1.0 / inverse):
        raise phri.PhriError(
            f"distance: the point {distance} m on link {link} cannot move along the link's "
            "normal at this pose (on joint 0's axis): its effective mass is infinite",
            arg="distance",
        )
    return 1.0 / inverse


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
    gain = number("gain", gain, low=0.0, low_open=True)
    ks = numbers("stiffness_n_per_mm", stiffness_n_per_mm, low=0.0, low_open=True).tolist()
    zetas = numbers("damping_ratios", damping_ratios, low=0.0).tolist()
    elbows = numbers("elbows", elbows).tolist()
    # The default points are those of a two-link arm or longer: an arm with fewer links keeps
    # the ones on its links. Points given are checked against the arm.
    if points is CONTACT_POINTS:
        points = [p for p in CONTACT_POINTS if p[0] < arm.n]
    points = list(points)
    for p in points:
        ok = (
            isinstance(p, (tuple, list))
            and len(p) == 2
            and isinstance(p[0], (int, np.integer))
            and not isinstance(p[0], bool)
            and 0 <= p[0] < arm.n
            and isinstance(p[1], (int, float))
            and 0.0 <= p[1] <= 1.0
        )
        if not ok:
            raise phri.PhriError(
                f"points: expected (link in 0..{arm.n - 1}, fraction of its length in [0, 1]) "
                f"pairs, got {p!r}",
                arg="points",
            )
    if not points:
        raise phri.PhriError("points: needs at least one contact point", arg="points")
    table = []
    for zeta in zetas:
        row = []
        for k in ks:
            worst = math.inf
            for q1 in elbows:
                q = [0.0, float(q1)] + [0.0] * (arm.n - 2)
                for link, frac in points:
                    d = frac * float(arm.lengths[link])
                    c = 2.0 * zeta * math.sqrt(k * 1e3 * robot_mass(arm, q, link, d))
                    v = phri.reaction_stability(controller, q, link, d, k * 1e3, c)
                    worst = min(worst, v["gain_margin"])
            row.append(gain * worst)
        table.append(row)
    return {"stiffness_n_per_mm": ks, "damping_ratios": zetas, "stable_gain": table, "gain": gain}
