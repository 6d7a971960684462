"""`phri.PlanarArm` through the Python API, against formulas written out here (docs/conventions.md,
docs/dynamics.md).

Each check compares phri with something computed independently in the test: finite differences,
the Jacobian-sum definition of M, the Christoffel symbols of M, the n = 2 closed form, or the
cumulative-angle kinematics. Tolerances are relative to the natural scale of the quantity
(stated in each test); `pytest --report-errors` prints the largest error each check saw.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import phri
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import (
    accelerations,
    arm_parameters,
    arm_states,
    arms,
    floats_in,
    forces,
    points_on_link,
    positions,
    states,
)

FD_STEP = 1e-6  # rad, central differences (truncation ~h², round-off ~eps/h: both << 1e-6)


def max_abs(*arrays: np.ndarray) -> float:
    return max(float(np.max(np.abs(a), initial=0.0)) for a in arrays)


def rel_err(actual: np.ndarray, expected: np.ndarray, scale: float) -> float:
    """max |actual − expected| / scale."""
    assert np.shape(actual) == np.shape(expected)
    return max_abs(np.asarray(actual) - np.asarray(expected)) / scale


def central_difference(f, q: np.ndarray, direction: np.ndarray, h: float = FD_STEP):
    """d/dt f(q + t·direction) at t = 0."""
    return (f(q + h * direction) - f(q - h * direction)) / (2.0 * h)


def lower_ones(n: int) -> np.ndarray:
    """T with theta = T q (absolute angles are prefix sums of the joint angles)."""
    return np.tril(np.ones((n, n)))


def reference_joint_positions(arm: phri.PlanarArm, q: np.ndarray) -> np.ndarray:
    """Base, joints and tip by accumulating absolute angles: p_{k+1} = p_k + l_k (cos, sin)θ_k."""
    theta = np.cumsum(q)
    steps = arm.lengths[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def reference_point(arm: phri.PlanarArm, q: np.ndarray, link: int, distance: float) -> np.ndarray:
    theta = np.cumsum(q)[link]
    origin = reference_joint_positions(arm, q)[link]
    return origin + distance * np.array([math.cos(theta), math.sin(theta)])


# ---------------------------------------------------------------------------------------------
# Mass matrix
# ---------------------------------------------------------------------------------------------


@given(arm_states())
def test_mass_matrix_is_symmetric_positive_definite(worst, state):
    arm, q, _ = state
    n = arm.n
    M = arm.mass_matrix(q)
    assert M.shape == (n, n)
    assert M.dtype == np.float64
    # Symmetric to the last bit (the general path copies the upper triangle; n = 2 is closed form).
    assert np.array_equal(M, M.T)
    np.linalg.cholesky(M)  # raises LinAlgError unless positive definite
    # Stronger than definiteness: M − Tᵀ diag(I) T is the translational part Σ m Jvᵀ Jv and
    # must itself be positive semi-definite, so M is at least the links' rotational inertia.
    T = lower_ones(n)
    rotational = T.T @ np.diag(arm.inertias) @ T
    lowest = np.linalg.eigvalsh(M - rotational).min() / max_abs(M)
    worst("M - T'IT lowest eigenvalue (negative part, rel)", max(-lowest, 0.0))
    assert lowest >= -1e-12


@given(arm_states(), floats_in(-math.pi, math.pi))
def test_mass_matrix_does_not_depend_on_the_first_joint(worst, state, shift):
    """Rotating the whole arm about the base changes no inertia: M, C are independent of q_0."""
    arm, q, qd = state
    rotated = q.copy()
    rotated[0] += shift
    M = arm.mass_matrix(q)
    err = rel_err(arm.mass_matrix(rotated), M, max_abs(M))
    assert worst("M(q0 + s) vs M(q0) (rel)", err) <= 1e-12
    C = arm.coriolis_matrix(q, qd)
    scale = max_abs(M) * max(max_abs(qd), 1.0)
    err = rel_err(arm.coriolis_matrix(rotated, qd), C, scale)
    assert worst("C(q0 + s) vs C(q0) (rel)", err) <= 1e-12


@given(arm_states())
def test_mass_matrix_equals_jacobian_sum_definition(worst, state):
    """M = Σ_k m_k Jv_kᵀ Jv_k + I_k jw_kᵀ jw_k with the Jacobians of each link's centre of mass."""
    arm, q, _ = state
    expected = np.zeros((arm.n, arm.n))
    for k in range(arm.n):
        J = arm.point_jacobian(q, k, float(arm.com[k]))
        Jv, jw = J[:2], J[2:3]
        expected += arm.masses[k] * Jv.T @ Jv + arm.inertias[k] * jw.T @ jw
    M = arm.mass_matrix(q)
    err = rel_err(M, expected, max_abs(expected))
    assert worst("M vs Jacobian-sum definition (rel)", err) <= 1e-10


@given(arm_states())
def test_kinetic_energy_is_half_qd_m_qd(worst, state):
    arm, q, qd = state
    M = arm.mass_matrix(q)
    expected = 0.5 * qd @ M @ qd
    scale = 0.5 * max_abs(M) * arm.n * max(float(qd @ qd), 1e-12)  # >= the largest possible KE
    err = abs(arm.kinetic_energy(q, qd) - expected) / scale
    assert worst("kinetic energy vs ½ qdᵀ M qd (rel)", err) <= 1e-12


# ---------------------------------------------------------------------------------------------
# Coriolis matrix
# ---------------------------------------------------------------------------------------------


@given(arm_states())
def test_mdot_minus_2c_is_skew_symmetric(worst, state):
    """Ṁ by central differences along qd; Ṁ − 2C must be skew (tolerance 1e-6 of M·|qd|)."""
    arm, q, qd = state
    Mdot = central_difference(arm.mass_matrix, q, qd)
    N = Mdot - 2.0 * arm.coriolis_matrix(q, qd)
    scale = max_abs(arm.mass_matrix(q)) * max(max_abs(qd), 1.0)
    err = max_abs(N + N.T) / scale
    assert worst("Mdot - 2C symmetric part (rel)", err) <= 1e-6


@given(arm_states(max_n=6))
def test_coriolis_matrix_is_the_christoffel_matrix(worst, state):
    """C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) qd_k, with ∂M by central differences.
    (Skew-symmetry alone fixes C only up to a skew term; this pins it down.)"""
    arm, q, qd = state
    n = arm.n
    eye = np.eye(n)
    dM = np.stack([central_difference(arm.mass_matrix, q, eye[k]) for k in range(n)])  # [k,i,j]
    christoffel = 0.5 * (
        np.einsum("kij->ijk", dM) + np.einsum("jik->ijk", dM) - np.einsum("ijk->ijk", dM)
    )
    expected = christoffel @ qd
    scale = max_abs(arm.mass_matrix(q)) * max(max_abs(qd), 1.0)
    err = rel_err(arm.coriolis_matrix(q, qd), expected, scale)
    assert worst("C vs Christoffel symbols of FD M (rel)", err) <= 1e-6


# ---------------------------------------------------------------------------------------------
# Gravity
# ---------------------------------------------------------------------------------------------


def reference_potential(arm: phri.PlanarArm, q: np.ndarray) -> float:
    """U = Σ m_k g0 y_com,k, with the centre of mass a fraction c_k / l_k of the way from joint k
    to joint k + 1 (positions from `joint_positions`, which is checked separately below)."""
    p = arm.joint_positions(q)
    y_com = p[:-1, 1] + (arm.com / arm.lengths) * (p[1:, 1] - p[:-1, 1])
    return float(np.sum(arm.masses * arm.gravity * y_com))


def gravity_scale(arm: phri.PlanarArm) -> float:
    """An upper bound of |g_i| (N·m): all the weight at the full reach."""
    return arm.gravity * float(np.sum(arm.masses)) * float(np.sum(arm.lengths))


@given(arm_states(gravity=True))
def test_gravity_torque_is_the_gradient_of_the_potential(worst, state):
    arm, q, _ = state
    n = arm.n
    eye = np.eye(n)
    g = arm.gravity_torque(q)
    scale = gravity_scale(arm)
    # U itself: phri's potential_energy against the formula above (N·m = J at 1 m of reach).
    u_err = abs(arm.potential_energy(q) - reference_potential(arm, q)) / scale
    assert worst("potential_energy vs reference U (rel)", u_err) <= 1e-12
    # g against the finite-difference gradient of phri's U, and of the reference U.
    for name, U in (
        ("phri", arm.potential_energy),
        ("reference", lambda x: reference_potential(arm, x)),
    ):
        grad = np.array([central_difference(U, q, eye[i]) for i in range(n)])
        err = rel_err(g, grad, scale)
        assert worst(f"g vs FD gradient of {name} U (rel)", err) <= 1e-6, name


@given(arm_states(gravity=False))
def test_no_gravity_no_gravity_torque(state):
    arm, q, _ = state
    assert np.array_equal(arm.gravity_torque(q), np.zeros(arm.n))
    assert arm.potential_energy(q) == 0.0


# ---------------------------------------------------------------------------------------------
# Inverse and forward dynamics
# ---------------------------------------------------------------------------------------------


@st.composite
def arm_state_accel(draw):
    arm, q, qd = draw(arm_states())
    return arm, q, qd, draw(accelerations(arm.n))


@given(arm_state_accel())
def test_inverse_dynamics_equals_the_explicit_matrices(worst, case):
    """tau = M qdd + C qd + g: the O(n) products against the explicit matrices."""
    arm, q, qd, qdd = case
    tau = arm.inverse_dynamics(q, qd, qdd)
    M, C, g = arm.mass_matrix(q), arm.coriolis_matrix(q, qd), arm.gravity_torque(q)
    expected = M @ qdd + C @ qd + g
    # C qd is a sum of terms of size ~|M| |qd|², which cancel exactly when the links are
    # aligned or folded (sin(θ_a − θ_b) = 0): scale by the terms, not by their sum.
    coriolis_scale = max_abs(M) * float(np.sum(np.abs(qd))) ** 2
    scale = max(max_abs(M @ qdd, g, np.ones(1) * 1e-9), coriolis_scale)
    err = rel_err(tau, expected, scale)
    assert worst("inverse_dynamics vs M qdd + C qd + g (rel)", err) <= 1e-12


@given(arm_state_accel())
def test_forward_dynamics_inverts_inverse_dynamics(worst, case):
    arm, q, qd, qdd = case
    tau = arm.inverse_dynamics(q, qd, qdd)
    back = arm.forward_dynamics(q, qd, tau)
    err = rel_err(back, qdd, max(max_abs(qdd), 1.0))
    assert worst("forward(inverse(qdd)) vs qdd (rel)", err) <= 1e-9
    # And the other way round, from the torque side.
    tau2 = arm.inverse_dynamics(q, qd, arm.forward_dynamics(q, qd, qdd))
    err = rel_err(tau2, qdd, max(max_abs(qdd), 1.0))
    assert worst("inverse(forward(tau)) vs tau (rel)", err) <= 1e-9


# ---------------------------------------------------------------------------------------------
# n = 2: the closed form of docs/dynamics.md, written out again here
# ---------------------------------------------------------------------------------------------


def closed_form_two_link(p: dict, q, qd):
    """docs/dynamics.md (0-based): returns M, C, g for a 2-link arm with parameters p."""
    l0 = p["lengths"][0]
    m0, m1 = p["masses"]
    c0, c1 = p["com"]
    i0, i1 = p["inertias"]
    g0 = p["gravity"]
    c = math.cos(q[1])
    m00 = i0 + i1 + m0 * c0**2 + m1 * (l0**2 + c1**2 + 2 * l0 * c1 * c)
    m01 = i1 + m1 * (c1**2 + l0 * c1 * c)
    m11 = i1 + m1 * c1**2
    h = -m1 * l0 * c1 * math.sin(q[1])
    M = np.array([[m00, m01], [m01, m11]])
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    c01 = math.cos(q[0] + q[1])
    g = g0 * np.array([(m0 * c0 + m1 * l0) * math.cos(q[0]) + m1 * c1 * c01, m1 * c1 * c01])
    return M, C, g


@given(arm_parameters(2, 2), states(2), accelerations(2))
def test_two_links_match_the_closed_form(worst, params, state, qdd):
    arm = phri.PlanarArm(**params)
    q, qd = state
    M, C, g = closed_form_two_link(params, q, qd)
    M_scale = max_abs(M)
    C_scale = M_scale * max(max_abs(qd), 1.0)
    checks = {
        "M": (arm.mass_matrix(q), M, M_scale),
        "C": (arm.coriolis_matrix(q, qd), C, C_scale),
        "g": (arm.gravity_torque(q), g, max(max_abs(g), 1e-300)),
    }
    tau = M @ qdd + C @ qd + g
    # The size of the terms that are summed (they may cancel: C qd = 0 at q1 = 0 in the closed
    # form, while the general path sums absolute-angle terms of size |M| |qd|²).
    tau_scale = M_scale * (max_abs(qdd) + max_abs(qd) ** 2) + max_abs(g) + 1e-300
    checks["inverse_dynamics"] = (arm.inverse_dynamics(q, qd, qdd), tau, tau_scale)
    checks["forward_dynamics"] = (arm.forward_dynamics(q, qd, tau), qdd, max(max_abs(qdd), 1.0))
    # Solving M qdd = tau amplifies the rounding of tau (computed here in floating point) by up
    # to the condition number of M: an arm with a light inner link and a heavy, long outer one
    # has cond(M) ~ 1e4 near q1 = 0, where any solver is off by ~1e-12 (1.25 eps cond(M) at
    # worst on such arms, with the explicit inverse or with its reciprocal alike).
    bounds = {"forward_dynamics": max(1e-12, 8 * np.finfo(float).eps * np.linalg.cond(M))}
    for name, (actual, expected, scale) in checks.items():
        err = rel_err(actual, expected, scale)
        assert worst(f"n=2 closed form: {name} (rel)", err) <= bounds.get(name, 1e-12), name


# ---------------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------------


@given(arm_states())
def test_joint_positions_match_cumulative_angles(worst, state):
    arm, q, _ = state
    p = arm.joint_positions(q)
    assert p.shape == (arm.n + 1, 2)
    assert np.array_equal(p[0], [0.0, 0.0])
    reach = float(np.sum(arm.lengths))
    err = rel_err(p, reference_joint_positions(arm, q), reach)
    assert worst("joint_positions vs cumulative angles (rel reach)", err) <= 1e-12
    # Geometry without any formula: segment k has length l_k and points along theta_k.
    seg = np.diff(p, axis=0)
    err = rel_err(np.hypot(seg[:, 0], seg[:, 1]), arm.lengths, reach)
    assert worst("segment lengths (rel reach)", err) <= 1e-12
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    wrapped = np.angle(np.exp(1j * (heading - np.cumsum(q))))
    assert worst("segment headings (rad)", max_abs(wrapped)) <= 1e-12


@st.composite
def arm_state_point(draw, min_n=1, max_n=8):
    arm, q, qd = draw(arm_states(min_n, max_n))
    link, distance = draw(points_on_link(arm))
    return arm, q, qd, link, distance


@given(arm_state_point())
def test_point_jacobian_matches_finite_differences(worst, case):
    arm, q, _, link, distance = case
    n = arm.n
    J = arm.point_jacobian(q, link, distance)
    assert J.shape == (3, n)
    eye = np.eye(n)
    for i in range(n):
        dp = central_difference(lambda x: reference_point(arm, x, link, distance), q, eye[i])
        dtheta = central_difference(lambda x: np.cumsum(x)[link], q, eye[i])
        fd = np.array([dp[0], dp[1], dtheta])
        err = rel_err(J[:, i], fd, float(np.sum(arm.lengths)))
        assert worst("point_jacobian vs FD (rel reach)", err) <= 1e-6, i
    # A point on link k does not move with joints above k: exactly zero columns.
    assert np.array_equal(J[:, link + 1 :], np.zeros((3, n - link - 1)))


@given(arm_state_point(min_n=2))
def test_point_jacobian_is_continuous_across_a_joint(worst, case):
    """The end of link k and the start of link k + 1 are the same point: same linear velocity."""
    arm, q, _, link, _ = case
    link = min(link, arm.n - 2)
    end = arm.point_jacobian(q, link, float(arm.lengths[link]))
    start = arm.point_jacobian(q, link + 1, 0.0)
    err = rel_err(end[:2], start[:2], float(np.sum(arm.lengths)))
    assert worst("Jv at joint from both sides (rel reach)", err) <= 1e-12


@given(arm_state_point(), forces())
def test_contact_torque_is_jacobian_transpose_force(worst, case, force):
    arm, q, _, link, distance = case
    tau = arm.contact_torque(q, link, distance, force)
    expected = arm.point_jacobian(q, link, distance)[:2].T @ force
    scale = max(max_abs(force), 1e-9) * float(np.sum(arm.lengths))
    err = rel_err(tau, expected, scale)
    assert worst("contact_torque vs J[:2]ᵀ F (rel)", err) <= 1e-12


@given(arms(), floats_in(0.1, 100.0))
def test_upward_push_on_the_tip_turns_every_joint_positively(arm, fy):
    """At q = 0 the arm lies along +x; a +y force at the tip is a counter-clockwise moment about
    every joint: tau_i = F_y · (distance from joint i to the tip) > 0. A force along +x (along
    the arm) gives no torque."""
    q = np.zeros(arm.n)
    tip = arm.n - 1
    tau = arm.contact_torque(q, tip, float(arm.lengths[tip]), [0.0, fy])
    assert np.all(tau > 0.0)
    reach_from_joint = np.cumsum(arm.lengths[::-1])[::-1]
    np.testing.assert_allclose(tau, fy * reach_from_joint, rtol=1e-12)
    along = arm.contact_torque(q, tip, float(arm.lengths[tip]), [fy, 0.0])
    assert np.array_equal(np.abs(along), np.zeros(arm.n))


# ---------------------------------------------------------------------------------------------
# Construction, defaults, equality, pickling
# ---------------------------------------------------------------------------------------------


def test_default_is_the_spec_robot():
    """The default robot (docs/conventions.md): uniform rods l = (0.5, 0.4) m, m = (8, 3) kg, c =
    l/2, I = m l²/12, g0 = 0."""
    arm = phri.PlanarArm.default()
    l = np.array([0.5, 0.4])
    m = np.array([8.0, 3.0])
    assert arm.n == 2
    np.testing.assert_allclose(arm.lengths, l, rtol=1e-15, atol=0)
    np.testing.assert_allclose(arm.masses, m, rtol=1e-15, atol=0)
    np.testing.assert_allclose(arm.com, l / 2, rtol=1e-15, atol=0)
    np.testing.assert_allclose(arm.inertias, m * l**2 / 12, rtol=1e-15, atol=0)
    np.testing.assert_allclose(arm.inertias, [1 / 6, 0.04], rtol=1e-15, atol=0)
    assert arm.gravity == 0.0
    assert arm == phri.PlanarArm(l, m, l / 2, m * l**2 / 12)
    assert arm == phri.PlanarArm(l, m, l / 2, m * l**2 / 12, gravity=0.0)


@given(arm_parameters())
def test_parameters_round_trip_and_uniform_rods(params):
    arm = phri.PlanarArm(**params)
    assert arm.n == len(params["lengths"])
    for name in ("lengths", "masses", "com", "inertias"):
        value = getattr(arm, name)
        assert value.dtype == np.float64
        assert np.array_equal(value, params[name]), name
    assert arm.gravity == params["gravity"]
    l, m = params["lengths"], params["masses"]
    rods = phri.PlanarArm.uniform_rods(l, m, gravity=params["gravity"])
    assert rods == phri.PlanarArm(l, m, l / 2, m * l * l / 12, params["gravity"])


@given(arms())
def test_pickle_round_trip(arm):
    clone = pickle.loads(pickle.dumps(arm))
    assert clone == arm
    assert clone is not arm
    assert repr(clone) == repr(arm)
    q = np.linspace(-1.0, 1.0, arm.n)
    assert np.array_equal(clone.mass_matrix(q), arm.mass_matrix(q))


@given(arm_parameters(), st.integers(0, 3), floats_in(1.01, 2.0))
def test_equality_compares_every_parameter(params, which, factor):
    arm = phri.PlanarArm(**params)
    assert arm != "not an arm"
    assert arm != None  # noqa: E711 (the __eq__ under test, not identity)
    name = ("lengths", "masses", "com", "inertias")[which]
    changed = {k: np.array(v, copy=True) for k, v in params.items() if k != "gravity"}
    changed["gravity"] = params["gravity"]
    if name == "com":  # stay within [0, l]
        c, l = changed["com"][0], changed["lengths"][0]
        # (a subnormal com divided by 1.01–2 can round back to itself)
        changed["com"][0] = c / factor if c > 1e-300 else l / factor
    else:
        changed[name][0] *= factor  # a longer link keeps com <= l
    assert phri.PlanarArm(**changed) != arm
    other_gravity = dict(params, gravity=params["gravity"] + 1.0)
    assert phri.PlanarArm(**other_gravity) != arm


def test_arm_is_immutable_and_unhashable():
    arm = phri.PlanarArm.default()
    with pytest.raises(AttributeError):
        arm.n = 3  # type: ignore[misc]
    lengths = arm.lengths
    lengths[0] = 99.0  # a copy: the arm is unchanged
    assert arm.lengths[0] == 0.5
    with pytest.raises(TypeError):
        hash(arm)


@given(arms(), positions(8))
def test_outputs_are_fresh_float64_arrays(arm, q8):
    q = q8[: arm.n]
    for out in (arm.mass_matrix(q), arm.gravity_torque(q), arm.joint_positions(q)):
        assert out.dtype == np.float64
        assert out.flags.c_contiguous and out.flags.writeable
