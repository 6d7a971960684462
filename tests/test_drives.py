"""Drives in the model: rotor inertias behind gears, the motor of joint j riding on link j − 1.

The model's M is checked against the Hessian of a kinetic energy written independently (the
links from their centre-of-mass positions, the rotors from their absolute angles), and the
plant's motion against a hand-written RK4 of the Lagrangian of the chain with the rotors as
bodies. Without drives nothing changes, bit for bit.
"""

from __future__ import annotations

import pickle

import numpy as np
import phri
import pytest

# A quasi-direct-drive motor behind a 6:1 gear on each joint of a small two-link arm.
ROTOR = 7.5e-5  # kg·m², before the gear
RATIO = 6.0


def small_arm(gravity: float = 9.81) -> phri.PlanarArm:
    return phri.PlanarArm([0.3, 0.25], [0.9, 0.6], [0.15, 0.12], [6e-3, 3e-3], gravity=gravity)


def com_positions(arm: phri.PlanarArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres of mass (n, 2) and absolute link angles (n,), from the link geometry alone."""
    theta = np.cumsum(q)
    origin = np.zeros(2)
    out = np.zeros((arm.n, 2))
    for k in range(arm.n):
        axis = np.array([np.cos(theta[k]), np.sin(theta[k])])
        out[k] = origin + arm.com[k] * axis
        origin = origin + arm.lengths[k] * axis
    return out, theta


def rotor_angles(q: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """Absolute angle of each rotor: its carrier link's angle (the base for joint 0) plus N q_j."""
    carrier = np.concatenate([[0.0], np.cumsum(q)[:-1]])
    return carrier + ratio * q


def jacobian(f, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of f at q, shape f(q).shape + (n,)."""
    cols = []
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = h
        cols.append((f(q + e) - f(q - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def kinetic_energy(arm, rotor, ratio, q, qd) -> float:
    """T = Σ ½ m_k |ṗ_k|² + ½ I_k θ̇_k² + Σ ½ I_r,j φ̇_j², every velocity by differentiation."""
    jp = jacobian(lambda x: com_positions(arm, x)[0], q)  # (n, 2, n)
    v = jp @ qd
    theta_d = np.cumsum(qd)
    phi_d = jacobian(lambda x: rotor_angles(x, ratio), q) @ qd
    return float(
        0.5 * np.sum(arm.masses * np.sum(v * v, axis=1))
        + 0.5 * np.sum(arm.inertias * theta_d**2)
        + 0.5 * np.sum(rotor * phi_d**2)
    )


def mass_matrix_from_energy(arm, rotor, ratio, q) -> np.ndarray:
    """M_ab = ∂²T/∂q̇_a∂q̇_b by central second differences (T is quadratic in q̇: exact but for
    the rounding of the differences)."""
    n = len(q)
    h = 1.0
    m = np.zeros((n, n))
    for a in range(n):
        for b in range(n):
            ea, eb = np.eye(n)[a] * h, np.eye(n)[b] * h
            m[a, b] = (
                kinetic_energy(arm, rotor, ratio, q, ea + eb)
                - kinetic_energy(arm, rotor, ratio, q, ea - eb)
                - kinetic_energy(arm, rotor, ratio, q, -ea + eb)
                + kinetic_energy(arm, rotor, ratio, q, -ea - eb)
            ) / (4 * h * h)
    return m


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_mass_matrix_is_the_hessian_of_the_kinetic_energy(n, sign):
    rng = np.random.default_rng(n)
    arm = phri.PlanarArm.uniform_rods(rng.uniform(0.2, 0.5, n), rng.uniform(0.5, 3.0, n))
    rotor = rng.uniform(2e-5, 2e-4, n)
    ratio = sign * rng.uniform(3.0, 50.0, n)
    geared = arm.with_drives(rotor, ratio)
    for _ in range(5):
        q = rng.uniform(-3, 3, n)
        ref = mass_matrix_from_energy(arm, rotor, ratio, q)
        got = geared.mass_matrix(q)
        # Finite differences of positions at h = 1e-6: ~1e-9 relative.
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8 * np.abs(ref).max())
        # The rotors change M by far more than that tolerance.
        assert np.abs(got - arm.mass_matrix(q)).max() > 1e3 * 1e-8 * np.abs(ref).max()


def test_two_link_terms_as_stated():
    """I_r(N² + 1) on the proximal joint, ±I_r N off the diagonal (the sign of the gear), I_r N²
    on the distal joint."""
    arm = small_arm()
    q = np.array([0.4, -1.1])
    for sign in (1.0, -1.0):
        n = sign * RATIO
        d = arm.with_drives([ROTOR, ROTOR], [n, n]).mass_matrix(q) - arm.mass_matrix(q)
        expected = ROTOR * np.array([[RATIO**2 + 1, n], [n, RATIO**2]])
        np.testing.assert_allclose(d, expected, rtol=1e-9, atol=1e-16)


def extended_lagrangian_rk4(arm, rotor, ratio, q0, qd0, tau, dt):
    """The chain and its rotors as rigid bodies, integrated by classical RK4 with the torque
    held per period. M(q) = Σ m_k J_kᵀ J_k + I_k j_kᵀ j_k + Σ I_r,j ρ_jᵀ ρ_j with J_k the
    centre-of-mass Jacobian written out link by link, j_k the row of θ̇_k and ρ_j that of the
    rotor angle φ_j = θ_{j−1} + N_j q_j; then the Lagrange equations
    M q̈ = τ − (Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q) − ∂U/∂q, the derivatives of M and U by central
    differences."""
    n = len(q0)
    rho = jacobian(lambda x: rotor_angles(x, ratio), np.zeros(n))  # constant (n, n)

    def mass(q):
        theta = np.cumsum(q)
        perp = np.column_stack([-np.sin(theta), np.cos(theta)])  # d(axis_a)/dθ_a
        m = np.zeros((n, n))
        for k in range(n):
            lam = np.array([arm.lengths[a] if a < k else arm.com[k] for a in range(k + 1)])
            jk = np.zeros((2, n))
            for i in range(k + 1):
                jk[:, i] = (lam[i:, None] * perp[i : k + 1]).sum(axis=0)
            jw = (np.arange(n) <= k).astype(float)
            m += arm.masses[k] * jk.T @ jk + arm.inertias[k] * np.outer(jw, jw)
        return m + rho.T @ np.diag(rotor) @ rho

    def potential(q):
        return float(np.sum(arm.masses * arm.gravity * com_positions(arm, q)[0][:, 1]))

    def accel(q, qd, u):
        h = 1e-5
        dm = [(mass(q + h * e) - mass(q - h * e)) / (2 * h) for e in np.eye(n)]
        mdot = sum(dm[i] * qd[i] for i in range(n))
        dT = np.array([0.5 * qd @ dm[i] @ qd for i in range(n)])
        grad_u = np.array(
            [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(n)]
        )
        return np.linalg.solve(mass(q), u - (mdot @ qd - dT) - grad_u)

    q, qd = np.array(q0, float), np.array(qd0, float)
    out = [q.copy()]
    for u in tau:
        k1q, k1v = qd, accel(q, qd, u)
        k2q, k2v = qd + 0.5 * dt * k1v, accel(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, u)
        k3q, k3v = qd + 0.5 * dt * k2v, accel(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, u)
        k4q, k4v = qd + dt * k3v, accel(q + dt * k3q, qd + dt * k3v, u)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        out.append(q.copy())
    return np.array(out)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_plant_moves_like_the_chain_with_rotor_bodies(sign):
    arm = small_arm()
    rotor = np.array([ROTOR, ROTOR])
    ratio = sign * np.array([RATIO, RATIO])
    geared = arm.with_drives(rotor, ratio)
    dt, steps = 2e-3, 250
    t = np.arange(steps) * dt
    tau = np.column_stack([2.0 + 1.5 * np.sin(9 * t), 0.6 * np.cos(13 * t)])
    q0, qd0 = [0.2, 0.5], [1.0, -2.0]
    ref = extended_lagrangian_rk4(arm, rotor, ratio, q0, qd0, tau, dt)
    plant = phri.Plant(geared, dt=dt)
    plant.set_state(q0, qd0)
    q, _ = plant.run(tau)
    err = np.abs(q - ref).max()
    assert err < 1e-8, err
    # Without the rotors the motion is measurably different (so the comparison can fail).
    rigid = phri.Plant(arm, dt=dt)
    rigid.set_state(q0, qd0)
    q_rigid, _ = rigid.run(tau)
    assert np.abs(q_rigid - ref).max() > 0.1


def test_no_drives_is_bit_for_bit_the_rigid_arm():
    arm = small_arm()
    same = phri.PlanarArm(arm.lengths, arm.masses, arm.com, arm.inertias, gravity=arm.gravity)
    assert same.rotor_inertia is None and same.gear_ratio is None
    assert arm.with_drives() == arm
    q, qd, tau = np.array([0.3, -0.7]), np.array([1.2, 0.4]), np.array([1.0, -0.5])
    assert np.array_equal(arm.with_drives().mass_matrix(q), arm.mass_matrix(q))
    fd = arm.forward_dynamics(q, qd, tau)
    assert np.array_equal(arm.with_drives().forward_dynamics(q, qd, tau), fd)
    # Drives of zero inertia give the same M numerically, but an arm with drives is another arm.
    zero = arm.with_drives([0.0, 0.0], [6.0, 6.0])
    assert zero != arm
    np.testing.assert_allclose(zero.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=0)


def test_drives_validation_names_the_argument():
    arm = small_arm()
    with pytest.raises(phri.PhriError, match=r"^rotor_inertia\[1\]: must be in \[0.0, inf\]"):
        arm.with_drives([1e-4, -1e-4], [6.0, 6.0])
    with pytest.raises(phri.PhriError, match=r"^gear_ratio: gear_ratio\[0\] is 0"):
        phri.PlanarArm([0.3], [1.0], [0.1], [1e-3], gear_ratio=[0.0])
    with pytest.raises(phri.PhriError, match=r"^gear_ratio: expected 2 values, got 3"):
        arm.with_drives(None, [6.0, 6.0, 6.0])
    with pytest.raises(phri.PhriError, match=r"^rotor_inertia\[0\]: must be finite"):
        arm.with_drives([float("nan"), 0.0])
    overflow = r"^rotor_inertia: too large: the rotors' mass matrix overflows"
    with pytest.raises(phri.PhriError, match=overflow):
        arm.with_drives([1e300, 0.0], [1e10, 1.0])


def test_drives_pickle_compare_and_repr():
    arm = small_arm().with_drives([ROTOR, 2 * ROTOR], [RATIO, -RATIO])
    back = pickle.loads(pickle.dumps(arm))
    assert back == arm
    np.testing.assert_array_equal(back.rotor_inertia, [ROTOR, 2 * ROTOR])
    np.testing.assert_array_equal(back.gear_ratio, [RATIO, -RATIO])
    assert back != small_arm()
    assert arm != small_arm().with_drives([ROTOR, 2 * ROTOR], [RATIO, RATIO])
    assert "gear_ratio=[6.0, -6.0]" in repr(arm)
    # Defaults: zeros for the rotors, ones for the gears.
    only_ratio = small_arm().with_drives(gear_ratio=[6.0, 6.0])
    np.testing.assert_array_equal(only_ratio.rotor_inertia, [0.0, 0.0])
    np.testing.assert_array_equal(small_arm().with_drives([ROTOR, ROTOR]).gear_ratio, [1.0, 1.0])


def test_observer_sees_no_rotor_torque_with_the_geared_model():
    """The momentum observer on a geared plant's free motion: with the geared model its
    residual is at the discretisation floor, with the rigid model it shows the rotors."""
    arm = small_arm()
    geared = arm.with_drives([ROTOR, ROTOR], [RATIO, RATIO])
    dt, steps = 1e-3, 2000
    t = np.arange(steps) * dt
    tau = np.column_stack([1.5 * np.sin(2 * np.pi * 1.3 * t), 0.5 * np.sin(2 * np.pi * 2.1 * t)])
    plant = phri.Plant(geared, dt=dt)
    plant.set_state([0.0, 0.3], [0.0, 0.0])
    q, qd = plant.run(tau)
    r_geared = phri.replay_observer(geared, q[:-1], qd[:-1], tau, gain=50.0, dt=dt)
    r_rigid = phri.replay_observer(arm, q[:-1], qd[:-1], tau, gain=50.0, dt=dt)
    peak_geared = np.abs(r_geared).max()
    peak_rigid = np.abs(r_rigid).max()
    assert peak_geared < 5e-3, peak_geared
    assert peak_rigid > 10 * peak_geared, (peak_rigid, peak_geared)


def test_toml_robot_with_drives(tmp_path):
    from phri.io.robot import load_robot

    path = tmp_path / "geared.toml"
    path.write_text(
        "[robot]\nlengths = [0.3, 0.25]\nmasses = [0.9, 0.6]\ngravity = 9.81\n"
        "rotor_inertia = [1e-4, 1e-4]\ngear_ratio = [6.0, -6.0]\n"
    )
    arm = load_robot(path).arm
    np.testing.assert_array_equal(arm.rotor_inertia, [1e-4, 1e-4])
    np.testing.assert_array_equal(arm.gear_ratio, [6.0, -6.0])
    rigid = phri.PlanarArm.uniform_rods([0.3, 0.25], [0.9, 0.6], gravity=9.81)
    assert arm == rigid.with_drives([1e-4, 1e-4], [6.0, -6.0])
    path.write_text(
        "[robot]\nlengths = [0.3, 0.25]\nmasses = [0.9, 0.6]\ngear_ratio = [6.0, 0.0]\n"
    )
    with pytest.raises(phri.PhriError, match=r"geared.toml: gear_ratio: gear_ratio\[1\] is 0"):
        load_robot(path)


def test_the_pymunk_world_refuses_drives():
    from phri.sim.world import World

    geared = small_arm().with_drives([ROTOR, ROTOR], [RATIO, RATIO])
    with pytest.raises(phri.PhriError, match=r"^arm: the pymunk world simulates the links only"):
        World(geared, dt=1e-3)
