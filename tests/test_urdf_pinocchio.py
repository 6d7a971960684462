"""The planar arm `phri.io.load_robot` reads from a URDF has the dynamics Pinocchio computes from
the same file: M(q) (CRBA), g(q) and C(q, q̇)q̇ (RNEA), at random joint angles and velocities,
for URDFs written the way public ones are (tests/data/urdf: a world link and a welded base,
inertials at the centres of mass off the link origins, sensor and tool frames on fixed joints,
a tip mass whose frame is at the last joint, a joint about −y, a horizontal-plane arm with
yawed joint frames).

phri's joint angles are the URDF's mapped by the robot's signs and offsets (q = s·q_urdf + o,
τ = s·τ_urdf), so with S = diag(s): M = S M_urdf S, g = S g_urdf, C q̇ = S (C q̇)_urdf at
q̇_urdf = S q̇. Needs Pinocchio (`pip install pin`); skipped without it. The figures are in
docs/real-data.md#urdf.
"""

from pathlib import Path

import numpy as np
import pytest
from phri import io

pin = pytest.importorskip("pinocchio")

URDFS = sorted((Path(__file__).parent / "data" / "urdf").glob("*.urdf"))
#: The largest difference allowed (N·m, or kg·m² for M): rounding of sums of a few terms of
#: order 1 (the measured differences are below 5e-14).
TOLERANCE = 1e-12


def _pinocchio(path: Path):
    model = pin.buildModelFromUrdf(str(path))
    return model, model.createData()


def _configuration(model, robot, q_urdf: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector of the URDF joint angles (a continuous joint is
    (cos, sin) in it), joints found by name."""
    q = pin.neutral(model)
    for name, angle in zip(robot.joint_names, q_urdf, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = (np.cos(angle), np.sin(angle))
        else:
            q[joint.idx_q] = angle
    return q


def _velocity_order(model, robot) -> np.ndarray:
    """The index in Pinocchio's velocity vector of each of phri's joints."""
    return np.array([model.joints[model.getJointId(n)].idx_v for n in robot.joint_names])


def compare(path: Path, samples: int = 200, seed: int = 0) -> dict[str, float]:
    """The largest |phri − Pinocchio| of M, g and C q̇ over `samples` random states."""
    robot = io.load_robot(path)
    arm = robot.arm
    model, data = _pinocchio(path)
    assert model.nv == robot.n, f"{path.name}: Pinocchio has {model.nv} joints, phri {robot.n}"
    idx = _velocity_order(model, robot)
    s = np.asarray(robot.signs)
    o = np.asarray(robot.offsets)
    rng = np.random.default_rng(seed)
    worst = {"M": 0.0, "g": 0.0, "Cqd": 0.0}
    for _ in range(samples):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        qd = rng.uniform(-3.0, 3.0, robot.n)
        q_urdf, qd_urdf = s * (q - o), s * qd
        qp = _configuration(model, robot, q_urdf)
        v = np.zeros(model.nv)
        v[idx] = qd_urdf
        m = pin.crba(model, data, qp)
        m = np.triu(m) + np.triu(m, 1).T  # CRBA fills the upper triangle
        g = pin.computeGeneralizedGravity(model, data, qp)
        cqd = pin.rnea(model, data, qp, v, np.zeros(model.nv)) - g
        m_ref = s[:, None] * m[np.ix_(idx, idx)] * s[None, :]
        worst["M"] = max(worst["M"], float(np.max(np.abs(arm.mass_matrix(q) - m_ref))))
        worst["g"] = max(worst["g"], float(np.max(np.abs(arm.gravity_torque(q) - s * g[idx]))))
        c = arm.coriolis_matrix(q, qd) @ qd
        worst["Cqd"] = max(worst["Cqd"], float(np.max(np.abs(c - s * cqd[idx]))))
    return worst


def test_there_are_urdfs():
    assert len(URDFS) >= 3


@pytest.mark.parametrize("path", URDFS, ids=[p.stem for p in URDFS])
def test_phri_has_pinocchios_dynamics(path):
    worst = compare(path)
    assert all(v <= TOLERANCE for v in worst.values()), f"{path.name}: {worst}"


def test_the_comparison_sees_a_wrong_sign():
    """One joint's sign flipped in phri's map is a difference far above the tolerance (the
    comparison can fail; flipping every sign is a mirror image, which it rightly accepts)."""
    path = next(p for p in URDFS if "rrbot" in p.stem)
    robot = io.load_robot(path)
    model, data = _pinocchio(path)
    idx = _velocity_order(model, robot)
    s = np.asarray(robot.signs) * np.array([1.0, -1.0, 1.0])  # joint2's sign wrong
    q = np.array([0.3, -0.8, 1.1])
    qp = _configuration(model, robot, s * (q - np.asarray(robot.offsets)))
    g = pin.computeGeneralizedGravity(model, data, qp)
    assert np.max(np.abs(robot.arm.gravity_torque(q) - s * g[idx])) > 0.1


if __name__ == "__main__":
    # The figures of docs/real-data.md#urdf: python tests/test_urdf_pinocchio.py
    for p in URDFS:
        print(p.name, {k: f"{v:.1e}" for k, v in compare(p, samples=1000).items()})
