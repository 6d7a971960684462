"""`phri analyze` on logs as they come: a calibration window with contact in it refused (and
forced), calibration on another log, robot profiles (calibrate on one log, judge another), a
window past the log's end clipped, and the causal velocity estimate.

The world: a two-link geared arm in the vertical plane (6:1, rotor 1e-4 kg·m²) tracking slow
sinusoids with a PD on an encoder of 2^14 counts per turn, a 500 Hz loop with the drive's
torque ripple; torque pulses of 0.5 N·m (Gaussian, σ 80 ms) act on the arm but are not in the
logged command, as an unknown contact would be. The robot description is the true model, so
the residual between pulses is the sensors' noise alone.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import phri
import pytest
from phri import io
from phri.analysis import analyze, causal_velocity
from phri.cli import main

DT = 2e-3
RATIO, ROTOR = 6.0, 1e-4
PULSE, SIGMA = 0.5, 0.08
ARM = phri.PlanarArm([0.3, 0.25], [0.9, 0.6], [0.14, 0.11], [6e-3, 3e-3], gravity=9.81).with_drives(
    [ROTOR, ROTOR], [RATIO, RATIO]
)
ROBOT_TOML = (
    "[robot]\nlengths = [0.3, 0.25]\nmasses = [0.9, 0.6]\ncom = [0.14, 0.11]\n"
    "inertias = [6e-3, 3e-3]\ngravity = 9.81\nrotor_inertia = [1e-4, 1e-4]\n"
    "gear_ratio = [6.0, 6.0]\n"
)
#: Pulse times (s) and joints of the pulsed log: three in each half.
PULSES = ((2.0, 0), (3.5, 1), (5.0, 0), (8.0, 1), (9.5, 0), (11.0, 1))


def simulate(duration: float, pulses=(), seed: int = 0) -> io.RobotLog:
    steps = round(duration / DT)
    t = np.arange(steps) * DT
    w = 2 * np.pi * np.array([0.3, 0.45])
    q_ref = np.array([-1.2, 1.0]) + 0.4 * np.sin(w * t[:, None])
    qd_ref = 0.4 * w * np.cos(w * t[:, None])
    qdd_ref = -0.4 * w**2 * np.sin(w * t[:, None])
    extra = np.zeros((steps, 2))
    for tc, joint in pulses:
        extra[:, joint] += PULSE * np.exp(-0.5 * ((t - tc) / SIGMA) ** 2)
    plant = phri.Plant(ARM, dt=DT)
    plant.set_state(q_ref[0], qd_ref[0])
    step = 2 * np.pi / 2**14
    rng = np.random.default_rng(seed)
    q_log, tau_log = np.zeros((steps, 2)), np.zeros((steps, 2))
    q_prev, v = np.round(plant.q / step) * step, np.zeros(2)
    for k in range(steps):
        qm = np.round(plant.q / step) * step
        v += 0.15 * ((qm - q_prev) / DT - v)
        q_prev = qm
        tau = ARM.inverse_dynamics(q_ref[k], qd_ref[k], qdd_ref[k])
        tau = tau + [60.0, 30.0] * (q_ref[k] - qm) + [1.5, 0.6] * (qd_ref[k] - v)
        q_log[k], tau_log[k] = qm, tau
        plant.step(tau + rng.normal(0.0, 0.005, 2) + extra[k])
    return io.RobotLog(t=t, q=q_log, qd=None, tau=tau_log, torque="held", source=f"sim{seed}")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    free = simulate(12.0, seed=1)
    pulsed = simulate(12.0, PULSES, seed=2)
    paths = {"free": d / "free.csv", "pulsed": d / "pulsed.csv", "robot": d / "robot.toml"}
    io.write_csv(free, paths["free"])
    io.write_csv(pulsed, paths["pulsed"])
    paths["robot"].write_text(ROBOT_TOML)
    return {"free": free, "pulsed": pulsed, "paths": paths, "dir": d}


def detected(res, pulses=PULSES) -> int:
    """How many pulses a detection starts from 5σ before to 2σ after (with thresholds of a
    few % of the pulse, its rise crosses them about 3σ early)."""
    onsets = np.array([d.start for d in res.detections])
    return sum(
        bool(np.any((onsets > tc - 5 * SIGMA) & (onsets < tc + 2 * SIGMA))) for tc, _ in pulses
    )


def _cli(args, capsys) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_a_free_window_is_not_taken_for_contact(logs):
    res = analyze(logs["free"], ARM)
    assert res.warnings == []
    assert "assumed free of contact" in res.window_how


def test_pulses_in_the_default_window_are_refused_naming_the_joint(logs):
    with pytest.raises(phri.PhriError, match=r"looks like contact: joint 0's residual steps"):
        analyze(logs["pulsed"], ARM)


def test_a_forced_calibration_warns_and_its_thresholds_show_the_pulses(logs):
    forced = analyze(logs["pulsed"], ARM, force_calibration=True)
    clean = analyze(logs["pulsed"], ARM, calibrate_on=logs["free"])
    assert len(forced.warnings) == 1 and "looks like contact" in forced.warnings[0]
    # The pulses (0.5 N·m) inflate the thresholds beyond the clean ones by ≥ 2×.
    ratio = forced.run.calibration.thresholds / clean.run.calibration.thresholds
    assert np.all(ratio > 2.0), ratio
    assert detected(forced) < detected(clean)


def test_calibrated_on_another_log_every_pulse_is_found(logs):
    res = analyze(logs["pulsed"], ARM, calibrate_on=logs["free"])
    assert res.warnings == []
    assert res.settings["calibrated_on"] == "sim1"
    assert res.window_how.startswith("on sim1:")
    assert detected(res) == len(PULSES)
    false = [
        d
        for d in res.detections
        if not np.any(np.abs(d.start - np.array(PULSES)[:, 0]) < 5 * SIGMA)
    ]
    assert false == []


def test_the_command_line_refuses_the_default_window_in_one_line(logs, tmp_path, capsys):
    p = logs["paths"]
    code, _, err = _cli(
        [
            "analyze",
            p["pulsed"],
            "--robot",
            p["robot"],
            "--torque",
            "held",
            "--out",
            tmp_path / "a",
        ],
        capsys,
    )
    assert code == 2 and err.count("\n") == 1
    assert "looks like contact" in err and "--force-calibration" in err and "--calibrate-on" in err
    code, out, _ = _cli(
        [
            "analyze",
            p["pulsed"],
            "--robot",
            p["robot"],
            "--torque",
            "held",
            "--force-calibration",
            "--out",
            tmp_path / "b",
        ],
        capsys,
    )
    assert code == 0 and "warning: " in out and "looks like contact" in out


def test_profile_calibrated_on_one_log_judges_another(logs, tmp_path, capsys):
    p = logs["paths"]
    profile = tmp_path / "arm.toml"
    code, out, err = _cli(
        [
            "analyze",
            p["free"],
            "--robot",
            p["robot"],
            "--torque",
            "held",
            "--identify",
            "--gain",
            "25",
            "--save-profile",
            profile,
            "--torque-limits",
            "5,3",
            "--out",
            tmp_path / "calib",
        ],
        capsys,
    )
    assert code == 0, err
    assert f"profile written to {profile}" in out
    loaded = io.load_profile(profile)
    assert loaded.provenance["log"] == str(p["free"])
    assert loaded.provenance["model"] == "identified"
    assert loaded.torque_limits == (5.0, 3.0) and loaded.observer_gain == 25.0
    # The profile's model is the identified one (rotor inertias included), not the TOML's.
    ident = analyze(logs["free"], ARM, identify=True, gain=25.0).identification
    np.testing.assert_array_equal(loaded.robot.arm.rotor_inertia, ident.arm.rotor_inertia)
    np.testing.assert_array_equal(loaded.robot.arm.masses, ident.arm.masses)
    assert loaded.friction == ident.friction
    code, out, err = _cli(
        ["analyze", p["pulsed"], "--profile", profile, "--out", tmp_path / "judge"], capsys
    )
    assert code == 0, err
    # The Python API reads it the same: the thresholds are the profile's, every pulse found.
    res = analyze(logs["pulsed"], profile=loaded)
    np.testing.assert_array_equal(res.run.calibration.thresholds, loaded.thresholds)
    assert res.settings["observer_gain"] == 25.0 and res.used == "profile"
    assert detected(res) == len(PULSES)
    assert f"{len(res.detections)} detection(s)" in out


def test_profile_round_trip_keeps_every_value(logs, tmp_path):
    res = analyze(logs["free"], ARM, identify=True)
    prof = res.profile(torque_limits=4.0, date="2026-01-02")
    back = io.load_profile(io.save_profile(prof, tmp_path / "p.toml"))
    arm, got = prof.robot.arm, back.robot.arm
    for name in ("lengths", "masses", "com", "inertias", "rotor_inertia", "gear_ratio"):
        np.testing.assert_array_equal(getattr(got, name), getattr(arm, name))
    assert back.friction == prof.friction
    assert back.thresholds == prof.thresholds and back.bias == prof.bias
    assert back.provenance == prof.provenance and back.provenance["date"] == "2026-01-02"
    assert back.provenance["phri_version"] == phri.__version__


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace('format = "phri-profile"', 'format = "other"'), "profile.format"),
        (lambda s: s.replace("[joints]", "[joints]\nbogus = 1"), "joints: unknown key 'bogus'"),
        (lambda s: s.replace("thresholds = [", "thresholds = [-1.0, "), "thresholds has 3"),
        (lambda s: s.replace("masses = [", "masses = [-1.0, "), "robot: masses"),
        (lambda s: s.replace('velocity = "zero-phase"', 'velocity = "fast"'), "detection.velocity"),
    ],
)
def test_bad_profiles_name_the_file_and_key(logs, tmp_path, edit, message):
    prof = analyze(logs["free"], ARM).profile()
    path = io.save_profile(prof, tmp_path / "p.toml")
    path.write_text(edit(path.read_text()))
    with pytest.raises(phri.PhriError, match=message) as info:
        io.load_profile(path)
    assert str(path) in str(info.value)


def test_a_window_past_the_end_is_clipped_with_a_note(tmp_path, capsys):
    # The stumble: --window 0.5:10 on a 9.99984 s log.
    t = np.linspace(0.0, 9.99984, 4000)
    q = np.column_stack([0.1 * np.sin(t), 0.2 * np.cos(t)])
    log = io.RobotLog(t=t, q=q, qd=None, tau=np.zeros_like(q), torque="held")
    path = tmp_path / "short.csv"
    io.write_csv(log, path)
    robot = tmp_path / "r.toml"
    robot.write_text("[robot]\n")
    code, out, err = _cli(
        ["analyze", path, "--robot", robot, "--window", "0.5:10", "--out", tmp_path / "o"], capsys
    )
    assert code == 0, err
    assert "clipped its end to the log's end 9.99984 s" in out


def test_the_causal_velocity_is_the_simulated_controllers_loop():
    from phri.sim.sensors import TrackingLoop

    t = np.arange(3000) * 1e-3
    q = np.column_stack([np.sin(3 * t), np.round(np.cos(5 * t) * 1e3) / 1e3])
    loop = TrackingLoop(2, 1e-3)
    v0 = (q[1] - q[0]) / 1e-3
    loop.reset(list(q[0] + 1e-3 * v0), list(v0))  # the state after the estimator's first sample
    ref = np.array([loop.update(list(x), [0.0, 0.0]) for x in q[1:]])
    np.testing.assert_allclose(causal_velocity(t, q)[1:], ref, rtol=0, atol=1e-9)


def test_the_causal_velocity_follows_a_ramp_on_irregular_samples_without_lag():
    # Type II: no lag on a ramp, whatever the step (2–9 ms, as the drives log).
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(2e-3, 9e-3, 2000))
    q = np.column_stack([0.7 * t, -1.3 * t + 0.2])
    v = causal_velocity(t, q)
    np.testing.assert_allclose(v[500:], np.broadcast_to([0.7, -1.3], (1500, 2)), atol=1e-9)


def test_the_causal_velocity_lags_where_the_zero_phase_one_does_not():
    t = np.arange(5000) * 1e-3
    w = 2 * np.pi * 2.0
    q = np.column_stack([np.sin(w * t)])

    def lag(v: np.ndarray, tt: np.ndarray) -> float:
        # v ≈ A cos(w t − φ): least squares on cos and sin, the lag φ / w (s).
        c, s_ = np.linalg.lstsq(np.column_stack([np.cos(w * tt), np.sin(w * tt)]), v)[0]
        return float(np.arctan2(s_, c) / w)

    causal = causal_velocity(t, q)[1000:, 0]
    zero = np.asarray(phri.zero_phase_velocity(t, q))[1000:-1000, 0]
    # The loop is a 2nd-order low-pass of the derivative, 50 Hz, ζ = 0.707: phase
    # atan(2ζ x / (1 − x²)), x = ω/ω_n, about 2ζ/ω_n = 4.5 ms of lag.
    x = 2.0 / 50.0
    # The discrete loop's ω̂ after sample k is the slope it applies over the next step: half a
    # step (0.5 ms) ahead of the continuous filter.
    expected = np.arctan2(2 * 0.707 * x, 1 - x**2) / w - 0.5e-3
    assert lag(causal, t[1000:]) == pytest.approx(expected, abs=0.1e-3)
    assert abs(lag(zero, t[1000:-1000])) < 1e-5


def test_velocity_causal_on_the_command_line(logs, tmp_path, capsys):
    p = logs["paths"]
    code, out, err = _cli(
        [
            "analyze",
            p["pulsed"],
            "--robot",
            p["robot"],
            "--torque",
            "held",
            "--velocity",
            "causal",
            "--calibrate-on",
            p["free"],
            "--out",
            tmp_path / "c",
        ],
        capsys,
    )
    assert code == 0, err
    assert f"{len(PULSES)} detection(s)" in out


def test_the_io_package_imports_no_simulator():
    code = (
        "import sys, phri.io; bad = [m for m in sys.modules if m.startswith('phri.sim') "
        "or m == 'pymunk']; print(bad); sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_gain_guidance_is_the_calibrated_thresholds_against_the_contacts_rise(logs):
    from phri.analysis import GUIDE_GAINS

    res = analyze(logs["free"], ARM, contact_duration=0.1)
    g = res.gain_guidance
    assert tuple(g.gains) == GUIDE_GAINS  # 2 ms sampling takes every gain (K_I·dt < 2)
    # Each gain's thresholds are the analysis' own at that gain.
    for k in (10.0, 50.0):
        other = analyze(logs["free"], ARM, gain=k)
        np.testing.assert_allclose(
            g.thresholds[list(g.gains).index(k)], other.run.calibration.thresholds
        )
    # F_min = threshold / (1 − e^{−K_I T}); the chosen gain minimises the worst joint's.
    expected = g.thresholds / (1.0 - np.exp(-np.asarray(GUIDE_GAINS) * 0.1))[:, None]
    np.testing.assert_allclose(g.smallest, expected, rtol=1e-12)
    assert g.chosen == GUIDE_GAINS[int(np.argmin(expected.max(axis=1)))]
    # The noise grows with the gain (the velocity estimate's error times K_I M) above a floor
    # it reaches at the lowest gains (5 and 10 1/s within 1 %).
    assert np.all(np.diff(g.thresholds[1:, 0]) > 0)
    assert g.thresholds[0, 0] == pytest.approx(g.thresholds[1, 0], rel=0.02)
    # A briefer contact needs a gain at least as high.
    brief = analyze(logs["free"], ARM, contact_duration=0.01).gain_guidance
    assert brief.chosen >= g.chosen and brief.chosen > GUIDE_GAINS[0]


def test_the_command_line_reports_the_gain_guidance(logs, tmp_path, capsys):
    p = logs["paths"]
    code, out, err = _cli(
        [
            "analyze",
            p["free"],
            "--robot",
            p["robot"],
            "--torque",
            "held",
            "--contact-duration",
            "0.05",
            "--out",
            tmp_path / "g",
        ],
        capsys,
    )
    assert code == 0, err
    res = analyze(logs["free"], ARM, contact_duration=0.05)
    assert f"observer gain for a 0.05 s contact: K_I = {res.gain_guidance.chosen:g} 1/s" in out


def test_a_noisy_force_sensor_marks_contact_above_its_noise_only(logs):
    rng = np.random.default_rng(5)
    log = logs["pulsed"]
    t = log.t
    press = np.zeros(len(t))
    for tc, _ in PULSES:
        press += 4.0 * np.exp(-0.5 * ((t - tc) / SIGMA) ** 2)  # N, at the pulses
    force = np.column_stack([press, np.zeros(len(t))]) + rng.normal(0.0, 0.05, (len(t), 2))
    noisy = io.RobotLog(t=t, q=log.q, qd=None, tau=log.tau, torque="held", force=force)
    contact = noisy.contact
    # The noise (0.05 N per axis) is no contact; every press is, at its peak.
    assert 0.05 < noisy.force_floor < 1.0
    assert contact.mean() < 0.2
    assert all(contact[np.argmin(np.abs(t - tc))] for tc, _ in PULSES)
    # The window is chosen off the presses: no refusal, every pulse found.
    res = analyze(noisy, ARM)
    assert "contact-free stretch" in res.window_how
    assert detected(res) >= len(PULSES) - 1  # the first stretch ends before the first pulse


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_a_log_mostly_in_contact_still_marks_its_contact(logs, noise):
    """The noise floor is read off the quiet samples, not the median of a log in contact."""
    rng = np.random.default_rng(6)
    log = logs["pulsed"]
    t = log.t
    held = (t > 0.1 * t[-1]) & (t < 0.9 * t[-1])  # 80 % of the log pressed at 10 N
    force = np.column_stack([10.0 * held, np.zeros(len(t))])
    force = force + rng.normal(0.0, noise, (len(t), 2))
    pressed = io.RobotLog(t=t, q=log.q, qd=None, tau=log.tau, torque="held", force=force)
    np.testing.assert_array_equal(pressed.contact, held)


def _excitation_log(bang: bool) -> io.RobotLog:
    """An exciting Fourier motion with the model's torques (2^14-count encoder, 10 mN·m of
    noise); `bang`: joint 1's torque replaced by ±5 N·m switching at 0.7 Hz, which its motion
    does not follow (as behind a gear's backlash)."""
    tr = phri.fourier_trajectory(
        ARM,
        position_limits=([-2.2, 0.2], [-0.2, 2.2]),
        velocity_limits=[4.0, 5.0],
        acceleration_limits=[40.0, 60.0],
        base_frequency=0.1,
        harmonics=5,
        periods=1,
        dt=DT,
        seed=3,
    )
    t = np.arange(len(tr.q)) * DT
    tau = np.array(
        [ARM.inverse_dynamics(a, b, c) for a, b, c in zip(tr.q, tr.qd, tr.qdd, strict=True)]
    )
    rng = np.random.default_rng(0)
    if bang:
        tau[:, 1] = 5.0 * np.sign(np.sin(2 * np.pi * 0.7 * t + 0.3))
    step = 2 * np.pi / 2**14
    q = np.round(tr.q / step) * step
    return io.RobotLog(
        t=t,
        q=q,
        qd=None,
        tau=tau + rng.normal(0, 0.01, tau.shape),
        torque="held",
        source="bang.csv" if bang else "smooth.csv",
    )


def test_a_joint_driven_bang_bang_is_refused_by_name_before_the_fit():
    log = _excitation_log(bang=True)
    # Without the check, identify refuses with a message about masses the user never gave.
    with pytest.raises(phri.PhriError, match=r"masses: no arm with masses"):
        phri.identify(ARM, log.t, log.q, None, log.tau, torque="held")
    with pytest.raises(
        phri.PhriError,
        match=r"bang\.csv: identify: no rigid model fits: joint 1 is driven bang-bang "
        r"\(-5.02 / \+5.02 N·m in 100% of the samples\) and the residual follows the switching",
    ) as info:
        analyze(log, ARM, identify=True, window=(0.0, float(log.t[-1])))
    assert "joint 0" not in str(info.value)


def test_a_smoothly_driven_arm_is_identified():
    log = _excitation_log(bang=False)
    res = analyze(log, ARM, identify=True, window=(0.0, float(log.t[-1])))
    # Its fit explains the torques: the residual RMS is the torque noise (10 mN·m) within 2×.
    assert np.all(res.identification.residual_rms < 0.02)


def test_the_offset_key_gives_back_a_zero_that_hangs_down(logs, tmp_path):
    # The drive counts joint 0 from hanging down, phri from the base frame's x axis.
    hanging = {}
    for name in ("free", "pulsed"):
        log = logs[name]
        path = tmp_path / f"{name}.csv"
        io.write_csv(
            io.RobotLog(
                t=log.t, q=log.q + np.array([np.pi / 2, 0.0]), qd=None, tau=log.tau, torque="held"
            ),
            path,
        )
        hanging[name] = path
    base = "t=t q=q0,q1 tau=tau0,tau1"
    results = {}
    for key, spec in (("wrong zero", base), ("offset", base + " offset=-1.5707963267948966,0")):
        cmap = io.ColumnMap.parse(spec)
        free = io.read_csv(hanging["free"], columns=cmap)
        pulsed = io.read_csv(hanging["pulsed"], columns=cmap)
        results[key] = analyze(pulsed, ARM, calibrate_on=free)
    right = analyze(logs["pulsed"], ARM, calibrate_on=logs["free"])
    # Gravity a quarter turn off: thresholds of N·m where the pulses are 0.5, nothing found.
    wrong = results["wrong zero"]
    assert np.all(wrong.run.calibration.thresholds > 0.5) and detected(wrong) == 0
    fixed = results["offset"]
    np.testing.assert_allclose(
        fixed.run.calibration.thresholds, right.run.calibration.thresholds, rtol=1e-6
    )
    assert detected(fixed) == len(PULSES)


def test_the_causal_velocity_refuses_times_and_positions_it_cannot_track() -> None:
    t = np.arange(200) * 0.001
    q = np.column_stack([np.sin(t), np.cos(t)])
    v = causal_velocity(t, q)
    assert np.all(np.isfinite(v)) and v.shape == q.shape
    for tt, qq, name in (
        (np.zeros(200), q, "t"),  # equal stamps: a step of 0 s
        (t[::-1].copy(), q, "t"),
        (t[:1], q[:1], "t"),
        (t[:10], q, "q"),
        (t, np.where(t[:, None] > 0.1, np.nan, q), "q"),
        (t, np.where(np.arange(200)[:, None] % 2 == 0, 1e308, -1e308) * np.ones((1, 2)), "q"),
    ):
        with pytest.raises(phri.PhriError, match=name):
            causal_velocity(tt, qq)
