"""Identification of a geared arm and what the rotor term buys the detection of small pulses.

The world: a small two-link arm in the vertical plane with a quasi-direct-drive motor behind a
6:1 gear on each joint (rotor 7.5e-5 kg·m²), static joint friction (viscous and Coulomb), an
output encoder of 2^14 counts per turn, a 500 Hz loop tracking reaching motions. Torque pulses
of 0.5 N·m (Gaussian, σ 50–120 ms) are added to the motor torque but not to the logged command,
as an unknown contact would be. The model is identified from a Fourier excitation run, the
thresholds are calibrated on one free run, false alarms are counted on another, and the
momentum observer is replayed with the zero-phase velocity of the logged positions.

`python tests/test_identify_drives.py` prints the figures.
"""

from __future__ import annotations

import numpy as np
import phri
import pytest

DT = 2e-3  # s, a 500 Hz loop
ROTOR = 1e-4  # kg·m², before the gear
RATIO = 6.0
PULSE = 0.5  # N·m
GAIN = 25.0  # 1/s, the observer gain
COUNTS = 2**14  # encoder counts per turn
MOVE = (0.16, 0.4)  # s, the duration of a reaching move
VELOCITY_CUTOFF = 50.0  # Hz, the zero-phase velocity of the replay (the moves reach ~10 Hz)

TRUE_RIGID = phri.PlanarArm([0.3, 0.25], [0.9, 0.6], [0.14, 0.11], [6e-3, 3e-3], gravity=9.81)
TRUE_ARM = TRUE_RIGID.with_drives([ROTOR, ROTOR], [RATIO, RATIO])
TRUE_FRICTION = phri.JointFriction(viscous=[0.03, 0.02], coulomb=[0.06, 0.04])
# The model a user starts from: the right lengths and gear ratios, masses and inertias off by
# 10–20 %, no idea of the rotors.
NOMINAL_RIGID = phri.PlanarArm([0.3, 0.25], [1.0, 0.5], [0.15, 0.1], [7e-3, 2.5e-3], gravity=9.81)
NOMINAL_GEARED = NOMINAL_RIGID.with_drives(gear_ratio=[RATIO, RATIO])


def quantise(q: np.ndarray) -> np.ndarray:
    step = 2 * np.pi / COUNTS
    return np.round(q / step) * step


def reaching_reference(seed: int, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point-to-point moves (minimum-jerk, 0.22–0.45 s each, with rests) between random
    targets: accelerations up to ~150 rad/s², a brisk pick-and-place task."""
    rng = np.random.default_rng(seed)
    steps = round(duration / DT)
    q = np.zeros((steps, 2))
    qd = np.zeros((steps, 2))
    qdd = np.zeros((steps, 2))
    current = np.array([-1.2, 1.0])
    k = 0
    while k < steps:
        target = np.array([rng.uniform(-2.0, -0.4), rng.uniform(0.3, 1.9)])
        move = rng.uniform(MOVE[0], MOVE[1])
        rest = rng.uniform(0.1, 0.4)
        m = round(move / DT)
        s = np.arange(m) / m
        shape = 10 * s**3 - 15 * s**4 + 6 * s**5
        dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / move
        ddshape = (60 * s - 180 * s**2 + 120 * s**3) / move**2
        d = target - current
        for i in range(m):
            if k >= steps:
                break
            q[k] = current + shape[i] * d
            qd[k] = dshape[i] * d
            qdd[k] = ddshape[i] * d
            k += 1
        current = target
        for _ in range(round(rest / DT)):
            if k >= steps:
                break
            q[k] = current
            k += 1
    return q, qd, qdd


def run(reference, pulses=(), seed=0):
    """Tracks `reference` (q, qd, qdd) with a PD + model feedforward on the nominal arm; the
    world is the true geared arm with friction, plus `pulses` ((t_c, σ, joint), …) of PULSE
    N·m. Returns t, the encoder's q and the commanded torque (held over each period)."""
    q_ref, qd_ref, qdd_ref = reference
    steps = len(q_ref)
    plant = phri.Plant(TRUE_ARM, dt=DT)
    plant.set_state(q_ref[0], qd_ref[0])
    kp, kd = np.array([80.0, 40.0]), np.array([2.0, 0.8])
    t = np.arange(steps) * DT
    q_log = np.zeros((steps, 2))
    tau_log = np.zeros((steps, 2))
    extra = np.zeros((steps, 2))
    for tc, sigma, joint in pulses:
        extra[:, joint] += PULSE * np.exp(-0.5 * ((t - tc) / sigma) ** 2)
    rng = np.random.default_rng(seed)
    q_prev = quantise(plant.q)
    v_est = np.zeros(2)
    for k in range(steps):
        qm = quantise(plant.q)
        # The controller's velocity: a filtered difference of the encoder (what a drive has).
        v_est += 0.15 * ((qm - q_prev) / DT - v_est)
        q_prev = qm
        ff = NOMINAL_RIGID.inverse_dynamics(q_ref[k], qd_ref[k], qdd_ref[k])
        tau = ff + kp * (q_ref[k] - qm) + kd * (qd_ref[k] - v_est)
        tau += rng.normal(0.0, 0.005, 2)  # the drive's torque ripple, not in the log
        q_log[k] = qm
        tau_log[k] = tau
        applied = tau + extra[k] - TRUE_FRICTION.torque(plant.qd)
        plant.step(applied)
    return t, q_log, tau_log


def excitation():
    tr = phri.fourier_trajectory(
        NOMINAL_RIGID,
        position_limits=([-2.2, 0.2], [-0.2, 2.2]),
        velocity_limits=[4.0, 5.0],
        acceleration_limits=[40.0, 60.0],
        base_frequency=0.1,
        harmonics=5,
        periods=2,
        dt=DT,
        seed=3,
    )
    return run((tr.q, tr.qd, tr.qdd), seed=100)


def residual(ident: phri.Identification, t, q, tau):
    v = phri.zero_phase_velocity(t, q, cutoff_hz=VELOCITY_CUTOFF)
    return phri.replay_observer(ident.arm, q, v, tau, GAIN, dt=DT, friction=ident.friction)


def alarms(r: np.ndarray, thr: np.ndarray) -> np.ndarray:
    """Start indices of alarms: some |r_i| rises above its threshold."""
    above = (np.abs(r) > thr).any(axis=1)
    return np.flatnonzero(above & ~np.concatenate([[False], above[:-1]]))


def experiment(model: phri.PlanarArm, figures: dict | None = None) -> dict:
    t, q, tau = excitation()
    ident = phri.identify(model, t, q, None, tau, torque="held")
    edge = int(0.5 / DT)  # the replay's start-up and the filter's ends
    # Calibrate on one free run, judge false alarms on another (one minute).
    tc, qc, tauc = run(reaching_reference(1, 60.0), seed=1)
    thr = 1.25 * np.abs(residual(ident, tc, qc, tauc)[edge:-edge]).max(axis=0)
    tf, qf, tauf = run(reaching_reference(2, 60.0), seed=2)
    false = len(alarms(residual(ident, tf, qf, tauf)[edge:-edge], thr))
    # Pulses: 40 of them, 1.5 s apart, on either joint, during the same kind of motion.
    rng = np.random.default_rng(7)
    count = 40
    pulses = [
        (1.0 + 1.5 * i, rng.uniform(0.05, 0.12), int(rng.integers(0, 2))) for i in range(count)
    ]
    tp, qp, taup = run(reaching_reference(3, 1.5 * count + 1.0), pulses, seed=3)
    rp = residual(ident, tp, qp, taup)
    detected = 0
    per_joint = np.zeros((2, 2), int)  # [joint] = (detected, pulses)
    for tc_, sigma, joint in pulses:
        window = (tp >= tc_ - 3 * sigma) & (tp <= tc_ + 3 * sigma + 0.15)
        hit = bool((np.abs(rp[window, joint]) > thr[joint]).any())
        detected += hit
        per_joint[joint] += (hit, 1)
    out = {
        "per_joint": per_joint,
        "ident": ident,
        "thresholds": thr,
        "false_alarms_per_minute": false / ((len(tf) - 2 * edge) * DT / 60.0),
        "detection": detected / count,
    }
    if figures is not None:
        figures.update(out)
    return out


@pytest.fixture(scope="module")
def geared():
    return experiment(NOMINAL_GEARED)


@pytest.fixture(scope="module")
def rigid():
    return experiment(NOMINAL_RIGID)


def test_identification_recovers_the_rotor_inertia(geared):
    ident = geared["ident"]
    got = ident.base_parameters["rotor_inertia[1]"]
    assert abs(got / ROTOR - 1) < 0.05, got
    # The reflected inertia of joint 1 (I_r N²) in the identified arm, and the standard error
    # covering the actual error (within 3 s.e.).
    assert ident.arm.rotor_inertia[1] * RATIO**2 == pytest.approx(ROTOR * RATIO**2, rel=0.05)
    assert abs(got - ROTOR) < 3 * ident.base_standard_errors["rotor_inertia[1]"] + 1e-7
    # The identified arm's mass matrix, rotors included, is the true one to a few per cent.
    for q in ([-1.0, 0.5], [0.3, 2.0]):
        m, m_true = ident.arm.mass_matrix(q), TRUE_ARM.mass_matrix(q)
        np.testing.assert_allclose(m, m_true, rtol=0.03)


def test_detection_with_the_rotor_term(geared):
    assert geared["false_alarms_per_minute"] == 0
    assert geared["detection"] >= 0.9, geared["detection"]


def test_detection_without_the_rotor_term_shows_the_loss(geared, rigid):
    assert rigid["false_alarms_per_minute"] == 0
    assert rigid["detection"] <= geared["detection"] - 0.2, (
        rigid["detection"],
        geared["detection"],
    )
    assert (rigid["thresholds"] > 1.3 * geared["thresholds"]).any()


if __name__ == "__main__":
    for name, model in (("with the rotor term", NOMINAL_GEARED), ("rigid", NOMINAL_RIGID)):
        res = experiment(model)
        ident = res["ident"]
        print(name)
        print("  base", ident.base_parameters)
        print("  s.e.", ident.base_standard_errors)
        print("  condition", ident.condition_number, "residual rms", ident.residual_rms)
        print("  thresholds", res["thresholds"])
        print("  detection", res["detection"], "false/min", res["false_alarms_per_minute"])
        print("  per joint (detected, pulses)", res["per_joint"].tolist())
    print("truth", phri.base_parameters(TRUE_ARM))


@pytest.fixture(scope="module")
def excitation_log():
    return excitation()


def test_a_campaign_of_logs_with_their_own_time_bases(excitation_log, geared):
    t, q, tau = excitation_log
    half = len(t) // 2
    # Two logs: the halves, the second on a clock that starts 100 s later.
    ts, qs, taus = [t[:half], t[half:] + 100.0], [q[:half], q[half:]], [tau[:half], tau[half:]]
    ident = phri.identify(NOMINAL_GEARED, ts, qs, None, taus, torque="held")
    got = ident.base_parameters["rotor_inertia[1]"]
    assert abs(got / ROTOR - 1) < 0.05, got
    # Close to the fit on the whole log (it loses only the filter's ends at the cut).
    single = geared["ident"].base_parameters
    for k, v in ident.base_parameters.items():
        assert v == pytest.approx(single[k], rel=0.03), k
    assert ident.samples == len(t)
    with pytest.raises(phri.ShapeError, match=r"^tau: expected 2 logs \(as t\), got 1"):
        phri.identify(NOMINAL_GEARED, ts, qs, None, [tau], torque="held")
    with pytest.raises(phri.PhriError, match=r"^t: log 1: must be strictly increasing"):
        phri.identify(NOMINAL_GEARED, [t[:half], t[half:][::-1]], qs, None, taus, torque="held")


def test_weighting_by_the_torque_noise(excitation_log):
    t, q, tau = excitation_log
    ident = phri.identify(
        NOMINAL_GEARED, t, q, None, tau, torque="held", torque_noise=[0.02, 0.005]
    )
    assert abs(ident.base_parameters["rotor_inertia[1]"] / ROTOR - 1) < 0.05
    assert ident.condition_number < 20
    with pytest.raises(phri.PhriError, match=r"^torque_noise\[1\]: must be > 0"):
        phri.identify(NOMINAL_GEARED, t, q, None, tau, torque="held", torque_noise=[0.02, 0.0])


def test_a_barely_driven_joint_is_refused_by_name(excitation_log):
    t, q, tau = excitation_log
    # Joint 1 held still but for one short twitch: its speed exceeds min_speed only briefly.
    q_still = q.copy()
    q_still[:, 1] = 1.0
    k = len(t) // 2
    q_still[k : k + 40, 1] += 0.02 * np.sin(np.linspace(0, np.pi, 40))
    with pytest.raises(phri.PhriError, match=r"^q: the log does not excite joint 1: it moves"):
        phri.identify(NOMINAL_GEARED, t, q_still, None, tau, torque="held")


def test_held_out_logs_are_predicted(excitation_log):
    t, q, tau = excitation_log
    third = len(t) // 3
    ts = [t[:third], t[third : 2 * third], t[2 * third :]]
    qs = [q[:third], q[third : 2 * third], q[2 * third :]]
    taus = [tau[:third], tau[third : 2 * third], tau[2 * third :]]
    geared = phri.identify(NOMINAL_GEARED, ts, qs, None, taus, torque="held", holdout=[2])
    rigid = phri.identify(NOMINAL_RIGID, ts, qs, None, taus, torque="held", holdout=[2])
    assert geared.holdout_rms is not None and rigid.holdout_rms is not None
    # The held-out log is predicted about as well as the fitted ones are fitted...
    assert (geared.holdout_rms < 2.0 * geared.residual_rms + 1e-3).all(), (
        geared.holdout_rms,
        geared.residual_rms,
    )
    # ...and the rigid model's missing coupling shows on the elbow.
    assert rigid.holdout_rms[1] > 2.0 * geared.holdout_rms[1]
    assert phri.identify(NOMINAL_GEARED, t, q, None, tau, torque="held").holdout_rms is None
    with pytest.raises(phri.PhriError, match=r"^holdout: log 3 does not exist: there are 3 logs"):
        phri.identify(NOMINAL_GEARED, ts, qs, None, taus, torque="held", holdout=[3])
    with pytest.raises(phri.PhriError, match=r"^holdout: every one of the 3 logs is held out"):
        phri.identify(NOMINAL_GEARED, ts, qs, None, taus, torque="held", holdout=[0, 1, 2])
