"""The pymunk plant (phri.sim.world) and joint friction (phri.sim.friction).

The plant is checked against the arm's own model (Rust) with a small numpy computed-torque
controller and momentum observer written here, independent of phri.Controller.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import phri
import pytest
from phri import sim
from phri.sim.world import ARM_GROUP, CT_LINK
from pymunk_reference import public_step


def three_link_arm(gravity: float = 0.0) -> phri.PlanarArm:
    lengths = np.array([0.4, 0.3, 0.2])
    masses = np.array([4.0, 2.0, 1.0])
    return phri.PlanarArm(lengths, masses, 0.5 * lengths, masses * lengths**2 / 12, gravity=gravity)


def one_link_arm(gravity: float = 0.0) -> phri.PlanarArm:
    return phri.PlanarArm(
        np.array([0.5]), np.array([2.0]), np.array([0.2]), np.array([0.05]), gravity=gravity
    )


# ------------------------------------------------------------------- stand-in control (test only)
class NumpyObserver:
    """Momentum observer (docs/residuals.md, trapezoid on β) from the arm's M, C, g: a reference
    that does not depend on phri.Controller."""

    def __init__(self, arm, gain: float, dt: float, q, qd) -> None:
        self.arm, self.k, self.dt = arm, gain, dt
        self.p0 = arm.mass_matrix(q) @ qd
        self.integral = np.zeros(arm.n)
        self.r = np.zeros(arm.n)
        self.beta_prev = self._beta(q, qd)
        self.tau_prev = np.zeros(arm.n)

    def _beta(self, q, qd):
        return self.arm.coriolis_matrix(q, qd).T @ qd - self.arm.gravity_torque(q)

    def update(self, q, qd, tau_prev):
        beta = self._beta(q, qd)
        self.integral += self.dt * (tau_prev + self.r) + 0.5 * self.dt * (self.beta_prev + beta)
        self.beta_prev = beta
        self.r = self.k * (self.arm.mass_matrix(q) @ qd - self.p0 - self.integral)
        return self.r


def computed_torque(arm, q, qd, q_d, qd_d, qdd_d, kp, kd):
    m = arm.mass_matrix(q)
    return (
        m @ (qdd_d + kd * (qd_d - qd) + kp * (q_d - q))
        + arm.coriolis_matrix(q, qd) @ qd
        + arm.gravity_torque(q)
    )


def track_sinusoid(world: sim.World, seconds: float, *, kp, kd, q_d, qd_d, qdd_d):
    """Free-motion tracking with the stand-in controller; returns the max |r| per joint."""
    arm, dt = world.arm, world.dt
    world.set_state(q_d[0], qd_d[0])
    q, qd = (np.array(v) for v in world.state())
    obs = NumpyObserver(arm, 200.0, dt, q, qd)
    tau = np.zeros(arm.n)
    worst = np.zeros(arm.n)
    for i in range(round(seconds / dt)):
        r = obs.update(q, qd, tau) if i else np.zeros(arm.n)
        worst = np.maximum(worst, np.abs(r))
        tau = computed_torque(arm, q, qd, q_d[i], qd_d[i], qdd_d[i], kp, kd)
        world.step(tau.tolist())
        q, qd = (np.array(v) for v in world.state())
    return worst


# ---------------------------------------------------------------------------------------- tests
def test_import_phri_does_not_import_pymunk():
    code = "import sys, phri; assert 'pymunk' not in sys.modules, 'phri imported pymunk'"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("arm_factory", [one_link_arm, phri.PlanarArm.default, three_link_arm])
def test_set_state_and_state_round_trip(arm_factory):
    arm = arm_factory()
    world = sim.World(arm)
    rng = np.random.default_rng(1)
    q = rng.uniform(-2, 2, arm.n)
    qd = rng.uniform(-3, 3, arm.n)
    world.set_state(q, qd)
    q_out, qd_out = world.state()
    np.testing.assert_allclose(q_out, q, atol=1e-12)
    np.testing.assert_allclose(qd_out, qd, atol=1e-12)
    # Bodies are consistent: the joint anchors coincide and the tip is where the model says.
    assert world.joint_gap() < 1e-12
    tip = world.bodies[-1].local_to_world((world.lengths[-1] - world.com[-1], 0.0))
    np.testing.assert_allclose(tip, arm.joint_positions(q)[-1], atol=1e-12)
    # COM velocity from the model's Jacobian.
    k = arm.n - 1
    v_model = arm.point_jacobian(q, k, arm.com[k])[:2] @ qd
    np.testing.assert_allclose(world.bodies[k].velocity, v_model, atol=1e-12)


def test_bodies_carry_model_parameters_and_mismatch():
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    for k, body in enumerate(world.bodies):
        assert body.mass == pytest.approx(arm.masses[k], rel=1e-15)
        assert body.moment == pytest.approx(arm.inertias[k], rel=1e-15)
        assert world.shapes[k].filter.group == ARM_GROUP
        assert world.shapes[k].collision_type == CT_LINK
    mm = sim.ModelMismatch(mass=(1.1, 0.9), inertia=1.2, com=(1.0, 0.8))
    world = sim.World(arm, mismatch=mm)
    np.testing.assert_allclose([b.mass for b in world.bodies], arm.masses * [1.1, 0.9])
    np.testing.assert_allclose([b.moment for b in world.bodies], arm.inertias * 1.2)
    np.testing.assert_allclose(world.com, arm.com * [1.0, 0.8])
    world.set_state([0.3, 0.5], [0.0, 0.0])
    assert world.joint_gap() < 1e-12  # joints stay at the link ends with a shifted COM


def test_bad_world_settings_are_refused_by_the_scenario():
    """The world trusts a validated scenario: its settings are checked there, by field name."""
    for changes, match in (
        ({"world": sim.WorldConfig(substeps=0)}, r"world.substeps"),
        ({"dt": -1e-3}, r"^dt"),
        ({"world": sim.WorldConfig(mismatch_com=3.0)}, r"world.mismatch_com\[0\]"),
        ({"world": sim.WorldConfig(mismatch_mass=(1.0, -1.0))}, r"world.mismatch_mass\[1\]"),
        ({"friction": sim.FrictionConfig(coulomb=(0.5, -0.2))}, r"friction.coulomb\[1\]"),
        ({"friction": sim.FrictionConfig(viscous=(0.5,))}, r"friction.viscous"),
    ):
        with pytest.raises(phri.PhriError, match=match):
            sim.Scenario(**changes).validate()


def test_links_never_collide_with_each_other():
    arm = phri.PlanarArm.default()
    world = sim.World(arm, substeps=2)
    world.set_state([0.0, 0.1], [0.0, 0.0])
    for i in range(1500):  # fold the elbow through the overlapping range
        world.step([0.0, 2.0 * math.sin(0.01 * i)])
    hits = []
    for body in world.bodies:
        body.each_arbiter(lambda arb: hits.append(arb))
    assert hits == []


def test_free_motion_floor_against_the_model():
    """The note's trajectory with the stand-in CT + observer: max|r| ~0.003 N·m at 10 substeps,
    ~10x more at 1 step (O(h) plant error)."""
    arm = phri.PlanarArm.default()
    t = np.arange(3000) * 1e-3
    refs = sim.sinusoid(t, (0.0, 1.2), (0.8, 0.7), (math.pi, 1.6 * math.pi), (0.0, 0.0))
    kw = dict(kp=np.array([500.0, 100.0]), kd=np.array([50.0, 10.0]))
    fine = track_sinusoid(
        sim.World(arm, substeps=10), 3.0, q_d=refs[0], qd_d=refs[1], qdd_d=refs[2], **kw
    )
    coarse = track_sinusoid(
        sim.World(arm, substeps=1), 3.0, q_d=refs[0], qd_d=refs[1], qdd_d=refs[2], **kw
    )
    assert np.all(fine < 0.005), fine
    assert np.all(coarse > 3 * fine), (coarse, fine)


def test_vertical_plane_three_links_hold_under_gravity():
    arm = three_link_arm(gravity=9.81)
    world = sim.World(arm, substeps=10)
    q0 = np.array([0.3, 0.4, -0.2])
    world.set_state(q0, np.zeros(3))
    for _ in range(500):  # gravity compensation alone keeps the arm still
        q, _ = world.state()
        world.step(arm.gravity_torque(np.array(q)).tolist())
    q, qd = world.state()
    assert np.max(np.abs(np.array(q) - q0)) < 1e-3
    assert np.max(np.abs(qd)) < 1e-2


def test_pendulum_period_matches_the_model():
    """n = 1 under gravity: small swings have period 2π sqrt((I + m c²) / (m g c))."""
    arm = one_link_arm(gravity=9.81)
    world = sim.World(arm, substeps=10)
    q0 = -math.pi / 2 + 0.05  # hanging down, 0.05 rad off
    world.set_state([q0], [0.0])
    crossings, prev = [], q0 + math.pi / 2
    for i in range(4000):
        world.step([0.0])
        x = world.state()[0][0] + math.pi / 2
        if prev < 0.0 <= x:
            crossings.append(i * world.dt)
        prev = x
    period = np.diff(crossings).mean()
    m, c, inertia = arm.masses[0], arm.com[0], arm.inertias[0]
    expected = 2 * math.pi * math.sqrt((inertia + m * c**2) / (m * 9.81 * c))
    assert period == pytest.approx(expected, rel=2e-3)


# ---------------------------------------------------------------------------------- friction
def test_lugre_steady_sliding_torque_is_the_stribeck_curve():
    fr = sim.LuGre(2, inertia=(2.07, 0.16))
    for v in (0.002, 0.01, 0.05, 1.0, -0.3):
        fr.reset()
        for _ in range(20000):
            tf = fr.torques([v, v], 1e-4)
        for k in range(2):
            fc, fs = fr.coulomb[k], fr.static[k]
            g = fc + (fs - fc) * math.exp(-((v / fr.stribeck_velocity) ** 2))
            assert tf[k] == pytest.approx(math.copysign(g, v) + fr.viscous[k] * v, rel=1e-9)


def test_lugre_defaults_follow_the_note():
    fr = sim.LuGre(2, inertia=(2.0719, 0.16))
    np.testing.assert_allclose(fr.static, [0.6, 0.24])
    quarter_count = 2 * math.pi / 76_800 / 4
    np.testing.assert_allclose(fr.stiffness, [0.6 / quarter_count, 0.24 / quarter_count])
    np.testing.assert_allclose(fr.stiffness, [2.93e4, 1.17e4], rtol=3e-3)
    np.testing.assert_allclose(fr.damping, [49.3, 8.66], rtol=3e-3)


def test_lugre_sticks_below_breakaway_and_slides_above():
    arm = one_link_arm()
    for substeps in (1, 10):
        fr = sim.LuGre(1, viscous=0.5, coulomb=0.5, inertia=arm.mass_matrix([0.0])[0, 0])
        world = sim.World(arm, substeps=substeps, friction=fr)
        world.set_state([0.0], [0.0])
        for i in range(1000):
            # Ramped (a step would overshoot the bristle past breakaway) to 0.5 < F_s = 0.6 N·m.
            world.step([0.5 * min(1.0, i / 500)])
        q, qd = world.state()
        # Presliding: dz/dq = 1 − z/z_max, so q = −z_max ln(1 − T/F_s) with z_max = F_s/σ0.
        z_max = 0.6 / fr.stiffness[0]
        assert abs(q[0]) < 1.2 * -z_max * math.log(1 - 0.5 / 0.6) and abs(qd[0]) < 1e-3
        for _ in range(3000):  # above F_s: slides; terminal speed (0.9 − 0.5) / 0.5, τ = 0.26 s
            world.step([0.9])
        _, qd = world.state()
        assert qd[0] == pytest.approx(0.8, rel=2e-2)


def test_lugre_is_stable_at_reversals_and_bounded():
    """Bristle damping at 10 % of critical: no ~2 N·m spikes at velocity reversals."""
    arm = phri.PlanarArm.default()
    inertia = np.diag(arm.mass_matrix([0.0, 0.6]))
    world = sim.World(arm, substeps=10, friction=sim.LuGre(2, inertia=inertia))
    world.set_state([0.0, 0.6], [0.0, 0.0])
    peak = np.zeros(2)
    for i in range(3000):
        tau = [8.0 * math.sin(2 * math.pi * i / 1000), 1.5 * math.sin(2 * math.pi * i / 700)]
        peak = np.maximum(peak, np.abs(world.step(tau)))
    assert np.all(peak < [0.6 + 0.5 * 4 + 0.3, 0.24 + 0.1 * 12 + 0.3]), peak


def test_viscous_coulomb_and_none():
    fr = sim.ViscousCoulomb(2, viscous=(0.5, 0.1), coulomb=(0.5, 0.2))
    tf = fr.torques([1.0, -2.0], 1e-4)
    assert tf[0] == pytest.approx(0.5 + 0.5 * math.tanh(100.0))
    assert tf[1] == pytest.approx(-0.2 - 0.2 * math.tanh(200.0))
    assert sim.NoFriction(2).torques([1.0, 1.0], 1e-4) == [0.0, 0.0]


@pytest.mark.parametrize("friction", ["none", "lugre"])
@pytest.mark.parametrize("arm", ["two", "three"])
def test_world_step_is_bit_identical_to_pymunks_public_api(friction, arm):
    """The world drives pymunk through its C binding (`phri.sim.chipmunk`); a reference written
    with pymunk's public API (body properties, Space.step) gives the same trajectory, bit for
    bit, with and without joint friction, on two and three links."""
    model = phri.PlanarArm.default() if arm == "two" else three_link_arm()
    n = int(model.n)
    results = []
    for step in (sim.World.step, public_step):
        fr = sim.LuGre(n, inertia=[1.0] * n) if friction == "lugre" else sim.NoFriction(n)
        world = sim.World(model, substeps=5, friction=fr)
        world.set_state([0.1, 0.5, -0.2][:n], [0.5, -0.5, 0.3][:n])
        trace = []
        for i in range(400):
            q, qd = world.state()
            tau = [3.0 * math.sin(0.02 * i), 0.4, -0.1][:n]
            trace.append(step(world, tau) + q + qd)
        results.append(np.array(trace))
    assert results[0].tobytes() == results[1].tobytes()
