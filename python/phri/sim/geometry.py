"""The arm's geometry as the simulated world and the human need it, from the core's kinematics.

Link frames follow the package's conventions: link k's frame has its origin at joint k
(`phri.PlanarArm.joint_positions`), x_k along the link at the absolute angle
θ_k = q_0 + … + q_k, and y_k = z × x_k. This module is the one place in Python that turns joint
angles into link directions; points, Jacobians and contact torques come from the core
(`joint_positions`, `point_jacobian`, `contact_torque`). The angles are summed in the core's
order, so every value here is bit-identical to what the core computes.

Also here, built on those: the line along which a hand approaches a link (`approach_line`,
`touch_coordinate`) and the static pose of an arm pushed by a hand (`deflected_pose`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

import phri
from phri import PhriError, _core

__all__ = [
    "approach_line",
    "deflected_pose",
    "link_angles",
    "link_axes",
    "link_frame",
    "link_frames",
    "normal_velocity",
    "touch_coordinate",
    "wrench_torque",
]


# ==================================================================================== link frames
def link_angles(q: Sequence[float]) -> list[float]:
    """The absolute link angles θ_k = q_0 + … + q_k (rad), summed in the core's order."""
    out = []
    theta = 0.0
    for x in q:
        theta += float(x)
        out.append(theta)
    return out


def link_axes(q: Sequence[float], link: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit vectors (x_k, y_k) of link `link`'s frame at joint angles `q` (rad), base frame:
    x_k along the link, y_k = z × x_k its normal."""
    theta = link_angles(q[: link + 1])[link]
    x_k = np.array([math.cos(theta), math.sin(theta)])
    return x_k, np.array([-x_k[1], x_k[0]])


def link_frame(
    arm: phri.PlanarArm, q: Sequence[float], link: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(o_k, x_k, y_k): the origin (m, base frame, joint `link`) and the unit axes of link
    `link`'s frame at joint angles `q` (rad)."""
    q_arr = np.asarray(q, dtype=np.float64)
    origin = np.asarray(arm.joint_positions(q_arr), dtype=np.float64)[link]
    return (origin, *link_axes(q_arr, link))


def link_frames(arm: phri.PlanarArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a (T, n) trajectory of joint angles (rad): the joint positions (T, n + 1, 2) in m
    (base, joints, tip) and the absolute link angles (T, n) in rad."""
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=np.float64)))
    # One core call for the whole trajectory; the angles summed in the core's order.
    return _core._sim_joint_positions(arm, q), np.cumsum(q, axis=1)


def normal_velocity(
    arm: phri.PlanarArm, q: Sequence[float], qd: Sequence[float], link: int, distance: float
) -> float:
    """The velocity (m/s) of the point at `distance` (m) on `link` along the link's normal y_k,
    at joint angles `q` (rad) and velocities `qd` (rad/s): y_kᵀ J(q, link, d)[:2] qd."""
    _, y_k = link_axes(q, link)
    jac = np.asarray(arm.point_jacobian(np.asarray(q, dtype=np.float64), link, distance))[:2]
    return float(y_k @ (jac @ np.asarray(qd, dtype=np.float64)))


def wrench_torque(
    arm: phri.PlanarArm, q: Sequence[float], link: int, fx: float, fy: float, moment: float
) -> list[float]:
    """The joint torques (N·m) of a planar wrench (F, μ) acting on `link` and expressed at its
    joint, at joint angles `q` (rad): J(q, link, 0)ᵀ (F_x, F_y, μ_z), i.e.
    τ_i = μ + ((o_link − o_i) × F)_z for i ≤ link and 0 above. Any set of contact forces on the
    link, at any points, has one such wrench; F in N (base frame), μ in N·m."""
    jac = arm.point_jacobian(np.asarray(q, dtype=np.float64), link, 0.0).tolist()
    vx, vy = jac[0], jac[1]
    return [moment + vy[i] * fy + vx[i] * fx if i <= link else 0.0 for i in range(len(vx))]


# =================================================================================== a hand's line
def approach_line(
    arm: phri.PlanarArm,
    pose: Sequence[float],
    link: int,
    distance: float,
    *,
    side: int = 1,
    link_width: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The line along which a hand reaches the point at `distance` (m) on `link` at `pose` (rad)
    of an arm whose links are `link_width` (m) thick.

    Returns `(surface, u, t)`: the surface point (base frame, m) on the `side` (+1: the +y_k side
    of the link, −1: the −y_k side), the unit approach direction `u` (towards the link, = −side·y_k)
    and the unit link direction `t` (= x_k) for sliding.
    """
    origin, x_k, y_k = link_frame(arm, pose, link)
    surface = origin + distance * x_k + side * 0.5 * link_width * y_k
    return surface, -side * y_k, x_k


def touch_coordinate(
    arm: phri.PlanarArm,
    pose: Sequence[float],
    start_pose: Sequence[float],
    link: int,
    distance: float,
    *,
    side: int = 1,
    link_width: float,
    radius: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The line of a hand of `radius` (m) placed for `pose` (rad), and where on it the hand
    first touches the link when the arm is at `start_pose` (rad).

    Returns `(p0, u, t, x_touch)`: the line's origin p0 (the hand centre touching the link at
    `pose`, base frame, m), the unit approach direction u and link direction t (see
    `approach_line`), and the line coordinate x_touch (m along u from p0) of the first touch at
    `start_pose`. The arm deflects under the push, so the line may be placed for another pose
    than the start; x_touch < 0 when the start pose is nearer the hand.
    """
    surface, u, t_dir = approach_line(arm, pose, link, distance, side=side, link_width=link_width)
    p0 = surface - radius * u
    o0, _, y0 = link_frame(arm, start_pose, link)
    cos_in = float(u @ y0)
    if abs(cos_in) < 0.2:
        raise PhriError(
            "hand.pose: the approach line is almost parallel to the link at the "
            "start pose (more than 78° of deflection)",
            field="hand.pose",
        )
    clear = side * (0.5 * link_width + radius)
    return p0, u, t_dir, float((clear - (p0 - o0) @ y0) / cos_in)


def deflected_pose(
    arm: phri.PlanarArm,
    q_d: Sequence[float],
    link: int,
    distance: float,
    force: float,
    *,
    kp: float | Sequence[float] | None = None,
    kc: float | Sequence[float] = 0.0,
    side: int = 1,
    iterations: int = 60,
) -> np.ndarray:
    """The static pose (rad) of a computed-torque arm holding `q_d` while a force of `force` (N)
    pushes the point at `distance` on `link`, normal to the link at that pose (the reaction's
    static deflection, docs/reaction.md):
    q − q_d = (M(q) K_P)⁻¹ (I + M(q) K_C) J_c(q)ᵀ F. Friction is ignored.

    Use it to place a hand's approach line for the deflected pose (the joint-1 stiffness of the
    default arm is only ~16 N·m/rad: 15 N deflect q1 by ~0.3 rad). Solved by damped fixed-point
    iteration on the arm's own dynamics (Rust). `kp` (s⁻²) defaults to the controller's
    (`phri.Controller(arm).settings["kp"]`), `kc` (1/(kg·m²)) to 0 (no reaction).
    """
    n = int(arm.n)
    q_ref = np.asarray(q_d, dtype=np.float64)
    if kp is None:
        kp = phri.Controller(arm).settings["kp"]
    kp_v = np.broadcast_to(np.asarray(kp, dtype=np.float64), (n,))
    kc_v = np.broadcast_to(np.asarray(kc, dtype=np.float64), (n,))
    q = q_ref.copy()
    for _ in range(int(iterations)):
        _, y_k = link_axes(q, link)
        tau = np.asarray(arm.contact_torque(q, link, distance, force * (-side * y_k)))
        q_new = q_ref + phri.assigned_deflection(arm, q, tau, kp_v, kc_v)
        q = 0.5 * (q + q_new)
    return q
