"""Sensors of the simulated arm (phri.sim.sensors) and the human parts (phri.sim.human)."""

from __future__ import annotations

import cmath
import math

import numpy as np
import phri
import pytest
from phri import sim
from pymunk_reference import PostSolveSensor

DT = 1e-3


# ------------------------------------------------------------------------------------ encoder
def test_encoder_quantum_and_rounding():
    x4 = sim.Encoder(2)
    x1 = sim.Encoder(2, decoding=1)
    assert x4.quantum == pytest.approx(2 * math.pi / 76_800, rel=1e-15)
    assert x1.quantum == pytest.approx(2 * math.pi / 19_200, rel=1e-15)
    x4.prepare(1)
    q = [0.3 * x4.quantum, 1000.6 * x4.quantum]
    assert x4.measure(0, q) == [0.0, 1001 * x4.quantum]
    none = sim.Encoder(2, decoding=0)
    none.prepare(1)
    assert none.measure(0, [0.123, -4.5]) == [0.123, -4.5]
    # The sensors trust a validated scenario: bad settings are refused there, by field name.
    with pytest.raises(phri.PhriError, match=r"sensors.decoding"):
        sim.Scenario(sensors=sim.SensorConfig(decoding=3)).validate()
    with pytest.raises(phri.PhriError, match=r"sensors.jitter_counts"):
        sim.Scenario(sensors=sim.SensorConfig(jitter_counts=-1.0)).validate()


def test_encoder_jitter_is_seeded_and_sized():
    def readings(seed):
        enc = sim.Encoder(1, jitter_counts=0.5, rng=np.random.default_rng(seed))
        enc.prepare(20_000)
        q = 0.25 * enc.quantum  # a quarter count off the grid
        return np.array([enc.measure(i, [q])[0] for i in range(20_000)]) / enc.quantum

    a, b, c = readings(3), readings(3), readings(4)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    # P(round(0.25 + N(0, 0.5)) != 0) = P(N < -0.75) + P(N > 0.25) = 0.067 + 0.309.
    assert np.mean(a != 0) == pytest.approx(0.376, abs=0.015)


# ----------------------------------------------------------------------------------- velocity
@pytest.mark.parametrize("hz, zeta", [(50.0, 0.707), (100.0, 0.707), (20.0, 1.3)])
def test_tracking_loop_poles_are_matched(hz, zeta):
    tl = sim.TrackingLoop(1, DT, bandwidth_hz=hz, damping=zeta)
    a, b = tl._a, tl._b
    # The loop's state matrix for [θ̂, ω̂] with e = −θ̂ (zero input).
    mat = np.array([[1 - DT * a - b, DT], [-a, 1.0]])
    got = np.sort_complex(np.linalg.eigvals(mat))
    wn = 2 * math.pi * hz
    root = cmath.sqrt(zeta**2 - 1)
    want = np.sort_complex(
        np.array([cmath.exp((-zeta + root) * wn * DT), cmath.exp((-zeta - root) * wn * DT)])
    )
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_tracking_loop_follows_a_ramp_without_lag():
    tl = sim.TrackingLoop(2, DT)
    tl.reset([0.0, 1.0], [0.0, 0.0])
    for i in range(1, 400):
        v = tl.update([0.7 * i * DT, 1.0 - 2.0 * i * DT], [0.0, 0.0])
    np.testing.assert_allclose(v, [0.7, -2.0], rtol=1e-9)
    # θ̂ is the loop's prediction of the next sample.
    np.testing.assert_allclose(
        tl.native.state[0], [0.7 * 400 * DT, 1.0 - 2.0 * 400 * DT], atol=1e-12
    )


def test_lowpass_difference():
    lp = sim.LowPassDifference(1, DT, cutoff_hz=20.0)
    lp.reset([0.0], [0.0])
    v = [0.0]
    for i in range(1, 200):
        v = lp.update([1.5 * i * DT], [0.0])
    assert v[0] == pytest.approx(1.5, rel=1e-9)
    alpha = math.exp(-2 * math.pi * 20.0 * DT)
    lp.reset([0.0], [0.0])
    assert lp.update([DT], [0.0])[0] == pytest.approx(1 - alpha)  # first step of the unit ramp


def test_true_velocity_and_ideal_set():
    s = sim.SensorSet.ideal(2, DT)
    s.prepare(3)
    assert s.encoder.measure(0, [0.1, 0.2]) == [0.1, 0.2]
    assert s.velocity.update([0.1, 0.2], [3.0, 4.0]) == [3.0, 4.0]


# -------------------------------------------------------------------------------------- motor
def test_motor_saturates_and_adds_seeded_noise():
    m = sim.Motor(2)
    m.prepare(1)
    assert m.apply(0, [300.0, -50.0]) == [250.0, -40.0]
    assert m.apply(0, [10.0, -5.0]) == [10.0, -5.0]
    noisy = [sim.Motor(2, noise_std=(1.0, 0.1), rng=np.random.default_rng(7)) for _ in range(2)]
    for mo in noisy:
        mo.prepare(1000)
    a = np.array([noisy[0].apply(i, [0.0, 0.0]) for i in range(1000)])
    b = np.array([noisy[1].apply(i, [0.0, 0.0]) for i in range(1000)])
    assert a.tobytes() == b.tobytes()
    np.testing.assert_allclose(a.std(axis=0), [1.0, 0.1], rtol=0.1)
    assert sim.Motor(2, limits=None).apply(0, [1e6, -1e6]) == [1e6, -1e6]
    with pytest.raises(phri.PhriError, match=r"sensors.torque_limit"):
        sim.Scenario(sensors=sim.SensorConfig(torque_limit=(250.0, 0.0))).validate()


# ------------------------------------------------------------------------------- force sensor
def press_against_held_arm(force=8.0, substeps=10, friction=0.0, seconds=1.5):
    """A hand presses a link whose joints are locked by stiff PD torques; no controller."""
    arm = phri.PlanarArm.default()
    world = sim.World(arm, substeps=substeps)
    sensor = sim.ForceSensor(world)
    q_hold = np.array([0.0, 0.6])
    hand = sim.Hand(
        world,
        sensor,
        link=1,
        distance=0.3,
        pose=q_hold,
        force=force,
        t_start=0.0,
        hold_time=10.0,
        approach_speed=0.2,
        gap=0.01,
        friction=friction,
    )
    world.set_state(q_hold, [0.0, 0.0])
    rows = []
    for i in range(round(seconds / DT)):
        q, qd = world.state()
        tau = 3000.0 * (q_hold - q) - 60.0 * np.array(qd)
        hand.update(i * DT, DT)
        world.step(tau.tolist())
        q, _ = world.state()
        rows.append((sensor.read(q), q, hand.spring_force(), hand.phase))
    return arm, world, hand, rows


def test_force_sensor_reads_the_spring_force_and_the_point():
    arm, world, _, rows = press_against_held_arm()
    reading, q, spring, phase = rows[-1]
    assert phase == 2
    assert reading.link == 1 and reading.pairs == 10  # one pair, every substep
    assert world.human_parts[reading.part].region == "hand"
    assert reading.normal_force == pytest.approx(spring, rel=2e-3)
    assert reading.normal_force == pytest.approx(8.0, rel=2e-2)
    assert reading.distance == pytest.approx(0.3, abs=2e-3)
    assert reading.lateral == pytest.approx(0.5 * world.link_width, abs=1e-4)
    # J_cᵀF: for a frictionless normal push the line of action crosses the axis at the point.
    tau_ref = arm.contact_torque(np.array(q), 1, reading.distance, np.array(reading.force))
    np.testing.assert_allclose(reading.tau, tau_ref, rtol=1e-4, atol=1e-6)
    # The force is normal to the link and pushes it to its −y side.
    theta = sum(q)
    normal = np.array([-math.sin(theta), math.cos(theta)])
    assert np.dot(reading.force, normal) == pytest.approx(-reading.normal_force, rel=1e-6)


def test_force_sensor_with_contact_friction_keeps_the_exact_wrench():
    """With friction the force has a tangential part at the surface (lateral = w/2): the
    joint torque must include its moment about the link axis."""
    arm, _, _, rows = press_against_held_arm(friction=0.8)
    reading, q, _, _ = rows[-1]
    theta = sum(q)
    x_axis = np.array([math.cos(theta), math.sin(theta)])
    y_axis = np.array([-x_axis[1], x_axis[0]])
    origin = arm.joint_positions(np.array(q))[1]
    p = origin + reading.distance * x_axis + reading.lateral * y_axis
    fx, fy = reading.force
    base = arm.joint_positions(np.array(q))
    manual = [(p - base[i])[0] * fy - (p - base[i])[1] * fx for i in range(2)]
    np.testing.assert_allclose(reading.tau, manual, rtol=1e-6, atol=1e-9)


def test_force_sensor_is_bit_identical_to_a_post_solve_reference_with_two_contact_points():
    """A fixed box lying flat on link 1 touches it along a face: two contact points per
    substep. The force sensor (Chipmunk's arbiters read in Rust, the core's kinematics) and a
    reference from a post_solve callback and Python kinematics give the same readings to
    rounding (the sums are associated differently); the point is the middle of the face contact."""
    arm = phri.PlanarArm.default()
    q = np.array([0.0, 0.6])
    x_k = np.array([math.cos(0.6), math.sin(0.6)])
    y_k = np.array([-x_k[1], x_k[0]])
    # Centred at 0.25 m on the +y face, overlapping it by 0.5 mm.
    centre = arm.joint_positions(q)[1] + 0.25 * x_k + (0.02 + 0.025 - 5e-4) * y_k
    readings, counts = [], []
    for reference in (False, True):
        world = sim.World(arm, substeps=5)
        sensor = sim.ForceSensor(world)
        sim.BodyObstacle(
            world,
            sensor,
            name="torso",
            region="chest",
            position=centre,
            shape="box",
            size=(0.1, 0.05),
            angle=0.6,
            mount="fixed",
        )
        if reference:
            sensor = PostSolveSensor(world)
            sensor.adopt()
        world.set_state(q, [0.0, 0.0])
        rows = []
        for _ in range(20):
            world.step([0.0, 0.0])
            if not reference:
                counts.append(sensor.last_contact_count)
            rows.append(sensor.collect(world.state()[0]))
        readings.append(np.array(rows))
    assert set(counts) == {2}
    np.testing.assert_allclose(readings[0], readings[1], rtol=1e-14, atol=1e-15)
    link, dist, lat = readings[0][0, :3]
    assert link == 1 and dist == pytest.approx(0.25, abs=1e-6)
    assert lat == pytest.approx(0.02, abs=5e-4)  # on the face (half the link width)
    assert np.all(readings[0][:, 7] > 0.0)  # pushing the link away from the box


def test_force_sensor_reports_nothing_without_contact():
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    sensor = sim.ForceSensor(world)
    world.set_state([0.0, 0.6], [0.0, 0.0])
    world.step([0.0, 0.0])
    r = sensor.read(world.state()[0])
    assert r.link == -1 and r.part == -1 and r.tau == [0.0, 0.0] and r.force == (0.0, 0.0)


# -------------------------------------------------------------------------------------- human
def test_hand_script_phases_and_release():
    _, world, hand, rows = press_against_held_arm(seconds=0.6)
    phases = [r[3] for r in rows]
    assert phases[0] == 1 and phases[-1] == 2
    hand.hold_time = 0.0
    for i in range(600, 1600):
        hand.update(i * DT, DT)
        world.step([0.0, 0.0])
    assert hand.phase == sim.PHASES.index("done")
    assert hand.spring_force() == pytest.approx(0.0, abs=1e-6)


def test_hand_depth_mode_slide_and_validation():
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    hand = sim.Hand(
        world,
        None,
        link=1,
        distance=0.2,
        pose=[0.0, 0.6],
        mode="depth",
        depth=0.01,
        t_start=0.0,
        slide_distance=0.05,
        slide_speed=0.05,
        hold_time=2.0,
    )
    world.set_state([0.0, 0.6], [0.0, 0.0])
    start = np.array(hand.wrist_body.position)
    for i in range(2500):
        hand.update(i * DT, DT)
        world.step([0.0, 0.0])
    moved = np.array(hand.wrist_body.position) - start
    theta = 0.6
    along = moved @ [math.cos(theta), math.sin(theta)]
    assert along == pytest.approx(0.05, abs=1e-6)
    # The hand trusts a validated scenario: bad settings are refused there, by field name.
    for changes, match in (
        ({"distance": 0.5}, r"hand.distance"),
        ({"link": 2}, r"hand.link"),
        ({"region": "elbow_pit"}, r"hand.region"),
        ({"stiffness": -5.0}, r"hand.stiffness"),
    ):
        with pytest.raises(phri.PhriError, match=match):
            sim.Scenario(hand=sim.HandConfig(**changes)).validate()


def test_deflected_pose_is_the_static_equilibrium():
    arm = phri.PlanarArm.default()
    kp = np.array([500.0, 100.0])
    q_d = np.array([0.0, 0.6])
    q = sim.deflected_pose(arm, q_d, 1, 0.3, 15.0, kp=kp)
    _, u, _ = sim.approach_line(arm, q, 1, 0.3, link_width=0.04)
    tau = arm.contact_torque(q, 1, 0.3, 15.0 * u)
    np.testing.assert_allclose(arm.mass_matrix(q) @ (kp * (q - q_d)), tau, atol=1e-9)
    assert 0.2 < q_d[1] - q[1] < 0.4  # docs/simulation.md: ~0.3 rad at 15 N


def test_obstacle_mounts_and_regions():
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    sensor = sim.ForceSensor(world)
    ob = sim.BodyObstacle(
        world,
        sensor,
        name="torso",
        region="chest",
        position=(0.3, 0.5),
        shape="box",
        size=(0.3, 0.1),
        angle=0.2,
    )
    fixed = sim.BodyObstacle(
        world, sensor, name="head", region="skull_forehead", position=(-0.4, 0.4), mount="fixed"
    )
    assert [p.region for p in world.human_parts] == ["chest", "skull_forehead"]
    ob.body.apply_impulse_at_local_point((0.5, 0.0))
    for _ in range(200):
        world.step([0.0, 0.0])
    dx, _ = ob.displacement()
    assert abs(dx) < 0.01  # the spring mount pulls it back
    assert fixed.displacement() == (0.0, 0.0)
    # Obstacles trust a validated scenario: bad settings are refused there, by field name.
    for changes, match in (
        ({"mass": 0.0}, r"obstacles\[0\].mass"),
        ({"region": "belly"}, r"obstacles\[0\].region"),
    ):
        with pytest.raises(phri.PhriError, match=match):
            sim.Scenario(obstacles=(sim.ObstacleConfig(**changes),)).validate()
