"""`phri.Plant`, the exact-model RK4 plant: conservation laws, the external force's joint torque,
`run` against `step`, the integrator's order, and a pendulum whose period is known in closed form.
"""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import arm_states, arms, forces, points_on_link, vectors

DT = 1e-3  # s, the default control period


def energies(arm: phri.PlanarArm, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy (J) along a logged trajectory (rows of q, qd)."""
    kinetic = np.array([arm.kinetic_energy(a, b) for a, b in zip(q, qd, strict=True)])
    potential = np.array([arm.potential_energy(a) for a in q])
    return kinetic, potential


def rod_arm(lengths, masses, gravity=0.0) -> phri.PlanarArm:
    return phri.PlanarArm.uniform_rods(lengths, masses, gravity=gravity)


# ---------------------------------------------------------------------------------------------
# Conservation with tau = 0
# ---------------------------------------------------------------------------------------------

ENERGY_CASES = {
    # name: (arm, q0, qd0)
    "horizontal 2 links (the default robot)": (phri.PlanarArm.default(), [0.1, 0.6], [1.5, -2.0]),
    "horizontal 3 links": (rod_arm([0.4, 0.3, 0.2], [4.0, 2.0, 1.0]), [0, 0.5, -0.4], [1, -1, 2]),
    "horizontal 5 links": (
        phri.PlanarArm(
            [0.5, 0.4, 0.4, 0.3, 0.2],
            [6, 4, 3, 2, 1],
            [0.2, 0.2, 0.1, 0.15, 0.2],
            [0.2, 0.1, 0.05, 0.03, 0.01],
        ),
        [0.3, -0.2, 0.5, 0.1, -0.6],
        [0.8, -0.5, 0.4, 1.0, -1.2],
    ),
    "vertical 2 links, released at rest": (rod_arm([0.5, 0.4], [8, 3], 9.81), [0.0, 0.3], [0, 0]),
    "vertical 3 links, thrown": (
        rod_arm([0.5, 0.4, 0.3], [8, 3, 2], 9.81),
        [-0.5, 0.4, 0.2],
        [1.0, 0.5, -0.5],
    ),
}


@pytest.mark.parametrize("case", list(ENERGY_CASES), ids=list(ENERGY_CASES))
def test_energy_is_conserved_without_torque(worst, case):
    """10 s at dt = 1 ms with tau = 0: |E(t) − E(0)| < 1e-8 of the energy that moves around,
    i.e. the largest kinetic energy along the run (for a horizontal arm that is all of E; for a
    vertical one it is the swing between potential and kinetic, not an arbitrary offset of U)."""
    arm, q0, qd0 = ENERGY_CASES[case]
    plant = phri.Plant(arm, DT)
    plant.set_state(q0, qd0)
    q, qd = plant.run(np.zeros((10_000, arm.n)))
    assert plant.time == pytest.approx(10.0, rel=1e-12)
    kinetic, potential = energies(arm, q, qd)
    total = kinetic + potential
    moving = kinetic.max()
    assert moving > 0.1  # the case really moves (J)
    drift = np.max(np.abs(total - total[0])) / moving
    assert worst(f"energy drift: {case}", drift) < 1e-8


def test_base_angular_momentum_is_conserved_in_a_horizontal_plane(worst):
    """With g0 = 0 and tau = 0, q_0 is a cyclic coordinate (M does not depend on it), so its
    momentum p_0 = (M qd)_0 — the arm's angular momentum about the base — is constant."""
    arm, q0, qd0 = ENERGY_CASES["horizontal 3 links"]
    plant = phri.Plant(arm, DT)
    plant.set_state(q0, qd0)
    q, qd = plant.run(np.zeros((10_000, arm.n)))
    p0 = np.array([(arm.mass_matrix(a) @ b)[0] for a, b in zip(q, qd, strict=True)])
    drift = np.max(np.abs(p0 - p0[0])) / abs(p0[0])
    assert worst("base angular momentum drift (rel)", drift) < 1e-10


# ---------------------------------------------------------------------------------------------
# Physics with a known answer, and the integrator's order
# ---------------------------------------------------------------------------------------------


def test_single_link_pendulum_has_the_textbook_period(worst):
    """One link hanging under gravity: small oscillations of amplitude a have period
    2π sqrt((I + m c²) / (m g0 c)) · (1 + a²/16 + …). Independent of phri's dynamics code."""
    m, l, c, inertia, g0 = 2.0, 0.6, 0.35, 0.05, 9.81
    arm = phri.PlanarArm([l], [m], [c], [inertia], gravity=g0)
    amplitude = 1e-3
    plant = phri.Plant(arm, DT)
    plant.set_state([-math.pi / 2 + amplitude], [0.0])
    q, _ = plant.run(np.zeros((5000, 1)))
    x = q[:, 0] + math.pi / 2
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))  # upward zero crossings
    crossings = (up - x[up] / (x[up + 1] - x[up])) * DT  # linear interpolation within the step
    periods = np.diff(crossings)
    assert len(periods) >= 2
    expected = 2 * math.pi * math.sqrt((inertia + m * c * c) / (m * g0 * c))
    expected *= 1 + amplitude**2 / 16
    err = np.max(np.abs(periods - expected)) / expected
    assert worst("pendulum period (rel)", err) < 1e-8


def test_rk4_converges_at_fourth_order(worst):
    """Halving dt divides the error of the final state (after 0.5 s, vertical 2-link arm with a
    constant torque) by 2⁴ = 16, measured against a run at dt/32."""
    arm = rod_arm([0.5, 0.4], [8, 3], 9.81)
    q0, qd0, tau = [0.2, 0.6], [0.5, -1.0], [20.0, 2.0]

    def final_state(dt: float) -> np.ndarray:
        plant = phri.Plant(arm, dt)
        plant.set_state(q0, qd0)
        q, qd = plant.run(np.tile(tau, (round(0.5 / dt), 1)))
        return np.concatenate([q[-1], qd[-1]])

    reference = final_state(DT / 32)
    errors = [np.max(np.abs(final_state(dt) - reference)) for dt in (4 * DT, 2 * DT, DT)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    worst("RK4 error at dt = 1 ms (rad or rad/s)", errors[2])
    for r in ratios:
        assert 14.0 < r < 18.0, ratios
    assert errors[2] < 1e-9


# ---------------------------------------------------------------------------------------------
# The external force
# ---------------------------------------------------------------------------------------------


@st.composite
def plant_point_force(draw, gravity=None):
    arm, q, _ = draw(arm_states(gravity=gravity))
    link, distance = draw(points_on_link(arm))
    return arm, q, link, distance, draw(forces())


@settings(max_examples=25)
@given(plant_point_force())
def test_force_balanced_by_minus_jacobian_transpose_keeps_the_arm_at_rest(worst, case):
    """The plant applies exactly J[:2]ᵀ F: with tau = g(q) − J[:2]ᵀ F the arm does not move
    over 200 periods beyond what rounding leaves. The torques cancel to a few ulps of the
    larger of |g| and |J[:2]ᵀ F|; that residue over the smallest eigenvalue of M is the
    acceleration rounding can leave, and the bounds are 16 ulps of it integrated over the run
    (3e-15 rad and 3e-14 rad/s for the default arm at 10 N; a wrong sign or transpose leaves
    errors of order 1e-2)."""
    arm, q, link, distance, force = case
    jt_f = arm.contact_torque(q, link, distance, force)
    g = arm.gravity_torque(q)
    tau = g - jt_f
    plant = phri.Plant(arm, DT)
    plant.set_state(q, np.zeros(arm.n))
    steps = 200
    qs, qds = plant.run(np.tile(tau, (steps, 1)), np.tile(force, (steps, 1)), link, distance)
    duration = steps * DT
    torque = max(float(np.max(np.abs(g))), float(np.max(np.abs(jt_f))), 1e-9)
    accel = (
        64 * np.finfo(float).eps * torque / float(np.min(np.linalg.eigvalsh(arm.mass_matrix(q))))
    )
    q_err, qd_err = np.max(np.abs(qs - q)), np.max(np.abs(qds))
    worst("balanced force: |q - q0| / rounding bound", q_err / (accel * duration**2 / 2))
    worst("balanced force: |qd| / rounding bound", qd_err / (accel * duration))
    assert q_err <= accel * duration**2 / 2
    assert qd_err <= accel * duration
    scale = max(float(np.max(np.abs(force))), 1e-9) * float(np.sum(arm.lengths))
    err = np.max(np.abs(plant.external_torque - jt_f)) / scale
    assert worst("balanced force: external_torque vs J'F (rel)", err) <= 1e-12


def one_period(arm, q0, qd0, tau, force, link, distance, dt):
    """(qd after one period with the force applied by the plant) − (qd after one period with
    the torque J(q0)ᵀF held constant instead), and the same for q."""
    with_force = phri.Plant(arm, dt)
    with_force.set_state(q0, qd0)
    with_force.step(tau, force, link, distance)
    held = phri.Plant(arm, dt)
    held.set_state(q0, qd0)
    held.step(np.asarray(tau) + arm.contact_torque(q0, link, distance, force))
    return with_force.q - held.q, with_force.qd - held.qd


TRAJECTORY_ARM = rod_arm([0.5, 0.4, 0.3], [8.0, 3.0, 1.0], 9.81)
TRAJECTORY_CASES = [
    # (link, distance, force, q0, qd0, tau)
    (0, 0.35, [3.0, -7.0], [0.2, 0.6, -0.4], [1.0, -0.8, 1.5], [5.0, -2.0, 1.0]),
    (1, 0.2, [-20.0, 10.0], [-1.0, 1.2, 0.3], [-2.0, 1.0, 0.5], [0.0, 0.0, 0.0]),
    (2, 0.3, [15.0, 25.0], [2.5, -0.7, 1.1], [0.5, 2.5, -2.0], [1.0, 1.0, -1.0]),
]


@pytest.mark.parametrize("case", TRAJECTORY_CASES, ids=["link0", "link1", "link2"])
def test_one_period_agrees_with_held_jacobian_torque_to_second_order(worst, case):
    """Over one period, the plant (which moves the force's point with the link and re-evaluates
    J(q)ᵀF at every RK4 stage) and a plant driven by J(q_k)ᵀF held over the period differ by
    Δqd = M⁻¹ (d/dt JᵀF) dt²/2 + O(dt³): the leading term is predicted from a finite difference
    of contact_torque along qd, and halving dt divides Δqd by 4 and Δq by 8."""
    link, distance, force, q0, qd0, tau = case
    arm = TRAJECTORY_ARM
    q0, qd0 = np.array(q0), np.array(qd0)
    h = 1e-6
    torque_rate = (
        arm.contact_torque(q0 + h * qd0, link, distance, force)
        - arm.contact_torque(q0 - h * qd0, link, distance, force)
    ) / (2 * h)
    dq, dqd = one_period(arm, q0, qd0, tau, force, link, distance, DT)
    predicted = np.linalg.solve(arm.mass_matrix(q0), torque_rate) * DT**2 / 2
    lead_err = np.max(np.abs(dqd - predicted)) / np.max(np.abs(predicted))
    assert worst("one period: Δqd vs M⁻¹ τ̇ dt²/2 (rel)", lead_err) < 0.1  # the O(dt³) rest
    dq2, dqd2 = one_period(arm, q0, qd0, tau, force, link, distance, DT / 2)
    qd_ratio = np.max(np.abs(dqd)) / np.max(np.abs(dqd2))
    q_ratio = np.max(np.abs(dq)) / np.max(np.abs(dq2))
    assert 3.6 < qd_ratio < 4.4, qd_ratio
    assert 7.0 < q_ratio < 9.0, q_ratio


def drive_with_held_torque(arm, q0, qd0, force, link, distance, dt, steps, lead):
    """A force-free plant driven each period by J(q_k + lead·dt·qd_k)ᵀF (held over the period).
    Returns the final (q, qd)."""
    plant = phri.Plant(arm, dt)
    plant.set_state(q0, qd0)
    for _ in range(steps):
        at = plant.q + lead * dt * plant.qd
        plant.step(arm.contact_torque(at, link, distance, force))
    return plant.q, plant.qd


@pytest.mark.parametrize(("lead", "order"), [(0.0, 1), (0.5, 2)], ids=["at q_k", "at midpoint"])
def test_trajectory_agrees_with_a_plant_driven_by_held_jacobian_torque(worst, lead, order):
    """Over 0.5 s (from a moving state, gravity on, a force on link 1): the plant with the force
    against a plant driven by J(q_k)ᵀF computed each period. The per-period difference is
    O(dt²) (test above), so over a fixed time the held torque's half-period lag accumulates to
    O(dt): halving dt halves the gap. Evaluating J half a period ahead removes the lag and the
    gap becomes O(dt²) (quartered by halving dt)."""
    arm = TRAJECTORY_ARM
    link, distance, force = 1, 0.3, np.array([-10.0, 12.0])
    q0, qd0 = np.array([0.3, 0.8, -0.5]), np.array([0.5, -1.0, 1.0])
    gaps = []
    for dt in (2 * DT, DT):
        steps = round(0.5 / dt)
        exact = phri.Plant(arm, dt)
        exact.set_state(q0, qd0)
        exact.run(np.zeros((steps, 3)), np.tile(force, (steps, 1)), link, distance)
        q, _ = drive_with_held_torque(arm, q0, qd0, force, link, distance, dt, steps, lead)
        gaps.append(np.max(np.abs(exact.q - q)))
    ratio = gaps[0] / gaps[1]
    worst(f"0.5 s trajectory gap at dt = 1 ms, torque {order}. order (rad)", gaps[1])
    assert 2**order * 0.85 < ratio < 2**order * 1.15, ratio
    assert gaps[1] < (1e-2 if order == 1 else 1e-5)


def test_external_torque_is_that_of_the_start_of_the_last_step(worst):
    arm = TRAJECTORY_ARM
    plant = phri.Plant(arm, DT)
    q0, qd0 = np.array([0.3, 0.8, -0.5]), np.array([0.5, -1.0, 1.0])
    plant.set_state(q0, qd0)
    assert np.array_equal(plant.external_torque, np.zeros(3))
    force = np.array([4.0, -9.0])
    for _ in range(3):
        start = plant.q
        plant.step([0.0, 0.0, 0.0], force, 2, 0.25)
        expected = arm.contact_torque(start, 2, 0.25, force)
        err = np.max(np.abs(plant.external_torque - expected))
        assert worst("external_torque after step (N·m)", err) <= 1e-12
    plant.step([0.0, 0.0, 0.0])  # no force: nothing external
    assert np.array_equal(plant.external_torque, np.zeros(3))
    # run: the torque of the last row's force at the state the last period started from.
    forces_log = np.array([[1.0, 2.0], [3.0, -4.0], [-5.0, 6.0]])
    q, _ = plant.run(np.zeros((3, 3)), forces_log, 0, 0.1)
    expected = arm.contact_torque(q[-2], 0, 0.1, forces_log[-1])
    assert np.max(np.abs(plant.external_torque - expected)) <= 1e-12
    assert plant.external_torque[1:].tolist() == [0.0, 0.0]  # a force on link 0 moves joint 0 only
    plant.set_state(q0, qd0)
    assert np.array_equal(plant.external_torque, np.zeros(3))


# ---------------------------------------------------------------------------------------------
# run against step; state and clock
# ---------------------------------------------------------------------------------------------


@st.composite
def torque_logs(draw):
    arm, q, qd = draw(arm_states(max_n=5))
    steps = draw(st.integers(0, 30))
    tau = draw(vectors(steps * arm.n, -5.0, 5.0)).reshape(steps, arm.n)
    with_force = draw(st.booleans())
    point = draw(points_on_link(arm)) if with_force else None
    force_log = draw(vectors(steps * 2, -20.0, 20.0)).reshape(steps, 2) if with_force else None
    return arm, q, qd, tau, point, force_log


@settings(max_examples=30)
@given(torque_logs())
def test_run_equals_repeated_step(log):
    """Bit for bit: `run` is `step` in a loop (rows 0..T of the logs, row 0 = start)."""
    arm, q0, qd0, tau, point, force_log = log
    batch = phri.Plant(arm, DT)
    batch.set_state(q0, qd0)
    if point is None:
        q_log, qd_log = batch.run(tau)
    else:
        q_log, qd_log = batch.run(tau, force_log, *point)
    steps = tau.shape[0]
    assert q_log.shape == qd_log.shape == (steps + 1, arm.n)
    single = phri.Plant(arm, DT)
    single.set_state(q0, qd0)
    assert np.array_equal(q_log[0], q0) and np.array_equal(qd_log[0], qd0)
    for k in range(steps):
        if point is None:
            single.step(tau[k])
        else:
            single.step(tau[k], force_log[k], *point)
        assert np.array_equal(single.q, q_log[k + 1]), k
        assert np.array_equal(single.qd, qd_log[k + 1]), k
    assert np.array_equal(single.external_torque, batch.external_torque)
    assert single.time == batch.time


@given(arms(max_n=4), st.integers(1, 50))
def test_clock_and_state(arm, steps):
    plant = phri.Plant(arm)
    assert plant.dt == 1e-3  # the default period
    assert np.array_equal(plant.q, np.zeros(arm.n)) and np.array_equal(plant.qd, np.zeros(arm.n))
    assert plant.time == 0.0
    plant.run(np.zeros((steps, arm.n)))
    assert plant.time == pytest.approx(steps * 1e-3, rel=1e-12)
    q = plant.q
    q[:] = 99.0  # getters return copies
    assert not np.any(plant.q == 99.0)
    plant.set_state(np.full(arm.n, 0.5), np.full(arm.n, -0.5))
    assert plant.time == 0.0
    assert np.array_equal(plant.q, np.full(arm.n, 0.5))
    assert np.array_equal(plant.qd, np.full(arm.n, -0.5))
    # At rest in a horizontal plane with no torque nothing moves.
    if arm.gravity == 0.0:
        plant.set_state(np.full(arm.n, 0.5), np.zeros(arm.n))
        plant.step(np.zeros(arm.n))
        assert np.array_equal(plant.q, np.full(arm.n, 0.5))


@pytest.mark.parametrize("magnitude", [1e50, 1e300])
def test_a_failed_step_leaves_the_state_unchanged(magnitude):
    """A torque too large for dt makes the state non-finite: refused, state and clock kept.
    (Which message comes out depends on where the overflow shows first; test_errors.py checks
    that it names the torque.)"""
    arm = phri.PlanarArm.default()
    plant = phri.Plant(arm, DT)
    plant.set_state([0.1, 0.2], [0.3, 0.4])
    plant.step([1.0, 1.0])
    q, qd, t = plant.q, plant.qd, plant.time
    with pytest.raises(phri.PhriError):
        plant.step([magnitude, -magnitude])
    with pytest.raises(phri.PhriError):
        plant.run(np.array([[magnitude, -magnitude]]))
    assert np.array_equal(plant.q, q) and np.array_equal(plant.qd, qd) and plant.time == t
    plant.step([1.0, 1.0])  # and it goes on from there
    assert plant.time == pytest.approx(2 * DT, rel=1e-12)


def test_semi_implicit_euler_is_first_order_and_named(worst):
    """The "euler" integrator converges to the RK4 solution at first order in dt, and keeps
    the energy of a free arm bounded (symplectic: no secular drift over 2 s)."""
    arm = phri.PlanarArm.default()
    q0, qd0 = [0.3, 0.6], [1.0, -2.0]
    ref = phri.Plant(arm, 1e-4)
    ref.set_state(q0, qd0)
    ref.run(np.zeros((5000, 2)))
    gaps = []
    for dt in (1e-3, 5e-4):
        p = phri.Plant(arm, dt, integrator="euler")
        assert p.integrator == "euler"
        p.set_state(q0, qd0)
        p.run(np.zeros((round(0.5 / dt), 2)))
        gaps.append(np.abs(p.q - ref.q).max())
    order = math.log2(gaps[0] / gaps[1])
    worst("euler: observed order", abs(order - 1.0))
    assert 0.8 < order < 1.2, gaps
    p = phri.Plant(arm, 1e-3, integrator="euler")
    p.set_state(q0, qd0)
    e0 = arm.kinetic_energy(q0, qd0)
    q, qd = p.run(np.zeros((2000, 2)))
    energy = np.array([arm.kinetic_energy(a, b) for a, b in zip(q, qd, strict=True)])
    assert np.abs(energy / e0 - 1).max() < 0.02
    with pytest.raises(phri.PhriError, match=r"^integrator: expected \"rk4\" or \"euler\""):
        phri.Plant(arm, 1e-3, integrator="rk5")
