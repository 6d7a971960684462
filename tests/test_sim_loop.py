"""The 1 kHz loop with phri's Rust controller in the simulated world (docs/simulation.md).

Measured figures are recorded with the `worst` fixture: `pytest --report-errors` prints them.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import phri
import pytest
from phri import calibration, replay, report, sim
from phri.experiments import sensor_quality_table
from python_world import run_in_python

if not hasattr(phri, "Controller"):  # pragma: no cover - only while the core is being built
    pytest.skip("phri.Controller is not available", allow_module_level=True)


REACTIONS = ("none", "stop", "reflex")


def hold_window(log: sim.Log, settle: float = 0.5) -> slice:
    """Ticks of the steady hold: hand phase "hold", after `settle` s."""
    hold = np.nonzero(log.hand_phase == sim.PHASES.index("hold"))[0]
    assert hold.size, "the hand never reached its hold"
    return slice(hold[0] + round(settle / log.meta["dt"]), hold[-1] + 1)


def test_free_motion_residual_floor(worst):
    """Ideal sensors, no friction, 10 substeps, 5 s of the note's sinusoid: ≤ 0.005 N·m."""
    log = sim.run(sim.free_motion(5.0), progress=False)
    peak = np.abs(log.r_momentum).max(axis=0)
    for j, v in enumerate(peak):
        worst(f"free motion max|r_momentum| joint {j} (N·m)", v)
    assert np.all(peak <= 0.005), peak
    assert not log.detected.any()  # default threshold: no detection in free motion
    tracking = np.abs(log.q_true - log.q_d).max(axis=0)
    assert np.all(tracking < 5e-3), tracking


def test_held_contact_force_sensor_matches_the_residuals(worst):
    """Arm holding (0, 0.6), hand pressing 10 N normal to the second link at 0.35 m, ideal
    sensors: in the hold, J_cᵀF and r_momentum agree within 0.5 % of |J_cᵀF|."""
    log = sim.run(sim.held_contact(force=10.0, distance=0.35), progress=False)
    w = hold_window(log)
    tau = log.contact_tau[w]
    assert np.all(log.contact_link[w] == 1)
    assert log.meta["parts"][int(log.contact_part[w][0])]["region"] == "hand"
    rel_mom = np.abs(log.r_momentum[w] - tau).max(axis=0) / np.abs(tau).min(axis=0)
    rel_err = np.abs(log.r_error[w] - tau).max(axis=0) / np.abs(tau).min(axis=0)
    for j in range(2):
        worst(f"held contact |r_momentum - J_c^T F| / |J_c^T F| joint {j}", rel_mom[j])
        worst(f"held contact |r_error - J_c^T F| / |J_c^T F| joint {j}", rel_err[j])
    assert np.all(rel_mom < 0.005), rel_mom
    assert np.all(rel_err < 0.005), rel_err  # static: M K_P (q − q_d) = tau_ext exactly
    fn = log.contact_normal_force[w]
    assert np.all(np.abs(fn - 10.0) < 0.5), (fn.min(), fn.max())
    assert np.all(np.abs(log.contact_distance[w] - 0.35) < 3e-3)
    np.testing.assert_allclose(log.hand_spring_force[w], fn, rtol=5e-3)
    # The released arm returns (no friction) and the contact ends. The default duration
    # leaves 1.5 s after the wrist is back: ~7 joint-1 time constants (ζ ω_n = 5 s⁻¹).
    assert log.contact_link[-1] == -1
    assert log.hand_phase[-1] == sim.PHASES.index("done")
    back = np.abs(log.q_true[-1] - log.q_d[-1]).max()
    worst("held contact |q - q_d| at the end, after release (rad)", back)
    assert back < 1e-4


def test_same_scenario_twice_gives_bit_identical_logs(tmp_path):
    sc = sim.held_contact(force=10.0, sensors="paper", friction="lugre", duration=2.0)
    sc = replace(sc, sensors=replace(sc.sensors, torque_noise=(0.05, 0.01)), seed=11)
    a = sim.run(sc, progress=False)
    b = sim.run(sc, progress=False)
    assert a == b
    assert a.q_meas.tobytes() == b.q_meas.tobytes()
    c = sim.run(replace(sc, seed=12), progress=False)
    assert c != a  # the seed drives the jitter and the torque noise
    path = a.save(tmp_path / "held")
    assert sim.load(path) == a


@pytest.mark.parametrize("case", ["held paper-like", "obstacle spring", "obstacle fixed box"])
def test_the_loop_is_bit_identical_with_pymunks_public_api(case):
    """The loop runs in Rust and drives pymunk's C library by address; the same loop in Python
    with pymunk's public API (property writes, Space.step, a post_solve callback:
    tests/python_world.py) gives the same physics and sensor readings bit for bit, and the
    force sensor's geometry within rounding (its sums are associated differently)."""
    if case == "held paper-like":
        sc = sim.held_contact(sensors="paper", friction="lugre", duration=1.5)
    else:
        sc = sim.obstacle_collision(reaction="stop", duration=2.3)
        if case == "obstacle fixed box":
            box = replace(sc.obstacles[0], shape="box", size=(0.08, 0.08), mount="fixed")
            sc = replace(sc, obstacles=(box,))
    a, b = sim.run(sc, progress=False), run_in_python(sc)
    assert (a.contact_link >= 0).any()
    for name, old in b.items():
        if name == "est_reason_text":
            assert (np.array(a.meta["est_reasons"])[a.est_reason] == old).all()
        elif name in ("contact_distance", "contact_lateral", "contact_point", "contact_tau"):
            np.testing.assert_allclose(getattr(a, name), old, rtol=1e-14, atol=1e-15, err_msg=name)
        else:
            np.testing.assert_array_equal(getattr(a, name), old, err_msg=name)


def test_log_contains_every_signal():
    sc = sim.held_contact(force=5.0, duration=1.2, residual="error", threshold=(0.5, 0.2))
    log = sim.run(sc, progress=False)
    ticks = sc.ticks
    for name, shape in {
        "time": (ticks,),
        "q_true": (ticks, 2),
        "qd_true": (ticks, 2),
        "q_meas": (ticks, 2),
        "qd_meas": (ticks, 2),
        "q_d": (ticks, 2),
        "q_ref": (ticks, 2),
        "contact": (ticks,),
        "tau_cmd": (ticks, 2),
        "tau_applied": (ticks, 2),
        "tau_friction": (ticks, 2),
        "r_momentum": (ticks, 2),
        "r_error": (ticks, 2),
        "detected": (ticks,),
        "detected_link": (ticks,),
        "est_link": (ticks,),
        "est_force": (ticks, 2),
        "est_distance": (ticks,),
        "est_normal_force": (ticks,),
        "est_point": (ticks, 2),
        "est_moment": (ticks,),
        "est_valid": (ticks,),
        "est_reason": (ticks,),
        "contact_link": (ticks,),
        "contact_force": (ticks, 2),
        "contact_point": (ticks, 2),
        "contact_tau": (ticks, 2),
        "contact_distance": (ticks,),
        "contact_normal_force": (ticks,),
        "hand_wrist": (ticks, 2),
        "hand_position": (ticks, 2),
        "hand_spring_force": (ticks,),
        "hand_phase": (ticks,),
    }.items():
        assert log[name].shape == shape, name
    assert log.detected.dtype == bool and log.contact_link.dtype == np.int64
    assert log.detected.any() and set(log.detected_link[log.detected]) == {1}
    reasons = log.meta["est_reasons"]
    assert all(0 <= c < len(reasons) for c in np.unique(log.est_reason))
    np.testing.assert_array_equal(log.tau_applied, np.clip(log.tau_cmd, [-250, -40], [250, 40]))
    assert log.meta["versions"]["phri"] == phri.__version__


def test_reference_callable_and_arrays_match_the_scenario():
    sc = sim.free_motion(0.5)
    sim_a = sim.Simulation(sc)
    base = sim_a.run(progress=False)
    t = np.arange(sc.ticks) * sc.dt
    arrays = sc.trajectory.sample(t, 2)
    from_arrays = sim.Simulation(sc).run(progress=False, reference=arrays)

    def ref(time):
        q, qd, qdd = sc.trajectory.sample(np.array([time]), 2)
        return q[0], qd[0], qdd[0]

    from_callable = sim.Simulation(sc).run(progress=False, reference=ref)
    assert base == from_arrays
    np.testing.assert_array_equal(from_callable.q_true, base.q_true)
    np.testing.assert_array_equal(from_callable.q_d, base.q_d)
    with pytest.raises(phri.PhriError, match=r"reference"):
        sim.Simulation(sc).run(progress=False, reference=(t, t, t))


def test_obstacle_collision_is_sensed_detected_and_reacted_to(worst):
    """A moving arm (joint 0 at ~0.4 rad/s) runs into a spring-mounted lower arm; no reaction
    against the latched "stop" and the "reflex".

    The first contact is an impact: pymunk stops the relative motion of the link and the 2 kg
    obstacle within one substep, an impulse of ~0.47 N·s inside one 1 ms period (~470 N mean
    over it). The residual can only see it at the next tick (detection 1 ms later), so no
    reaction can change the impact itself: the runs are bit-identical up to the detection tick
    and share the peak. What a reaction changes is everything after it, and that is what is
    asserted: the impulse delivered after the impact tick (without a reaction the arm keeps
    driving towards its goal: ~170 N·s, with stop ~0.3 N·s), the quasi-static (clamping)
    force at the end (~77 N against ~0 N) and the time spent pressing harder than 1 N
    (~2.4 s against ~40 ms).
    """
    dt = 1e-3
    logs = {r: sim.run(sim.obstacle_collision(reaction=r), progress=False) for r in REACTIONS}
    for reaction, log in logs.items():
        touching = log.contact_link >= 0
        assert touching.any()
        first = int(np.argmax(touching))
        assert set(log.contact_link[touching]) == {1}
        assert {log.meta["parts"][p]["region"] for p in log.contact_part[touching]} == {"lower_arm"}
        assert log.detected[first:].any() and not log.detected[:first].any()
        delay = (int(np.argmax(log.detected)) - first) * dt
        worst(f"obstacle collision detection delay, reaction {reaction} (s)", delay)
        assert delay <= 0.002
    none = logs["none"]
    f_none = none.contact_normal_force
    first = int(np.argmax(none.contact_link >= 0))
    det = int(np.argmax(none.detected))
    after_none = f_none[first + 1 :].sum() * dt
    end_none = f_none[-500:].mean()
    worst("obstacle collision impact peak (N)", f_none.max())
    worst("obstacle collision impulse after the impact, no reaction (N·s)", after_none)
    worst("obstacle collision mean force over the last 0.5 s, no reaction (N)", end_none)
    assert int(np.argmax(f_none)) == first  # the peak is the impact tick
    assert after_none > 50.0 and end_none > 20.0  # the arm keeps clamping the body
    for reaction in ("stop", "reflex"):
        log = logs[reaction]
        f = log.contact_normal_force
        # Causality: nothing differs before the reaction engages.
        assert log.q_true[: det + 1].tobytes() == none.q_true[: det + 1].tobytes()
        assert log.tau_cmd[:det].tobytes() == none.tau_cmd[:det].tobytes()
        assert f.max() == f_none.max()
        after = f[first + 1 :].sum() * dt
        end = np.abs(f[-500:]).mean()
        pressing = np.count_nonzero(np.abs(f) > 1.0) * dt
        worst(f"obstacle collision impulse after the impact, {reaction} (N·s)", after)
        worst(f"obstacle collision mean force over the last 0.5 s, {reaction} (N)", end)
        worst(f"obstacle collision time above 1 N, {reaction} (s)", pressing)
        assert after < 0.02 * after_none, (after, after_none)
        assert end < 0.5, end
        assert pressing < 0.1, pressing
        # Latched: the hold outlives the detection, away from the nominal goal.
        assert not log.detected[-1]
        onset = int(np.nonzero(log.detected[1:] & ~log.detected[:-1])[0][-1]) + 1
        held = log.q_ref[onset + 100 :]
        assert np.all(held == held[0]) and abs(held[0, 0] - log.q_d[-1, 0]) > 0.3
    # The impact impulse is the perfectly inelastic one (pymunk's elasticity is 0): the reduced
    # mass of the arm at the point (along the link normal) and the obstacle, times the normal
    # approach speed at the start of the impact tick.
    arm = phri.PlanarArm.default()
    q, qd = none.q_true[first], none.qd_true[first]
    dist, lat = none.contact_distance[first], none.contact_lateral[first]
    theta = q.sum()
    x_k = np.array([math.cos(theta), math.sin(theta)])
    normal = np.array([-x_k[1], x_k[0]])
    # The point sits `lat` off the link axis: its velocity adds ω × (lat y_k) = −lat ω x_k.
    jac = np.asarray(arm.point_jacobian(q, 1, dist))[:2] - lat * np.outer(x_k, np.ones(2))
    m_arm = 1.0 / (normal @ jac @ np.linalg.solve(arm.mass_matrix(q), jac.T @ normal))
    m_obstacle = none.meta["scenario"]["obstacles"][0]["mass"]
    expected = m_arm * m_obstacle / (m_arm + m_obstacle) * abs(normal @ jac @ qd)
    worst(
        "obstacle impact impulse vs inelastic prediction (rel)", f_none[first] * dt / expected - 1
    )
    assert f_none[first] * dt == pytest.approx(expected, rel=0.02)
    assert none.obstacle_displacement.shape == (none.time.size, 1, 2)


def test_stand_in_controller_can_be_injected():
    """The loop talks to the controller through a small interface (tests may inject one)."""

    class Zero:
        def __init__(self, n):
            z = np.zeros(n)
            self.momentum_residual = self.error_residual = self.residual = self.reference = z
            self.active, self.link, self.estimate = False, None, None

        def reset(self, q, qd):
            self.reference = np.array(q)

        def set_reference(self, q_d, qd_d=None, qdd_d=None):
            self.reference = np.array(q_d)

        def step(self, q, qd):
            return np.zeros(2)

    sc = sim.free_motion(0.2)
    log = sim.Simulation(sc, controller=Zero(2)).run(progress=False)
    assert np.all(log.tau_cmd == 0.0) and np.all(log.est_link == -1)


def test_profile_reports_the_time_split(worst):
    for substeps in (1, 10):
        s = sim.Simulation(sim.free_motion(3.0, substeps=substeps))
        s.run(progress=False, profile=True)
        t = s.timing
        assert t is not None
        assert t["total"] >= t["world"] > 0 and t["python"] == pytest.approx(
            t["total"] - t["world"]
        )
        assert t["ticks"] == 3000 and t["real_time_factor"] == pytest.approx(3.0 / t["total"])
        worst(f"real-time factor, free motion, {substeps} substeps", t["real_time_factor"])
        for part in ("world", "python"):
            worst(f"us per tick {part}, {substeps} substeps", 1e6 * t[part] / t["ticks"])


@pytest.mark.slow
@pytest.mark.parametrize(
    "residual, gain", [("momentum", 200.0), ("momentum", 50.0), ("error", 200.0)]
)
def test_calibrated_thresholds_give_no_false_detections(residual, gain, worst):
    """docs/calibration.md: thresholds = 1.25 × the peak |residual| of a 60 s free-motion
    calibration run; then a different 60 s trajectory with quantization, jitter and LuGre friction:
    zero false detections."""
    kw = dict(sensors="paper", friction="lugre", residual=residual, observer_gain=gain)
    calib = sim.free_motion(60.0, trajectory="calibration", seed=1, **kw)
    thr = calibration.calibrate_thresholds(calib).threshold
    for j, v in enumerate(thr):
        worst(f"calibrated threshold {residual} K_I={gain:g} joint {j} (N·m)", v)
    assert np.all(np.isfinite(thr)) and np.all(thr > 0)
    check = sim.free_motion(60.0, trajectory="validation", seed=2, threshold=tuple(thr), **kw)
    log = sim.run(check, progress=False)
    r = log.r_momentum if residual == "momentum" else log.r_error
    margin = float(np.max(np.abs(r) / thr))
    worst(f"validation peak |r| / threshold {residual} K_I={gain:g}", margin)
    for j, v in enumerate(r.std(axis=0)):
        worst(f"validation std r {residual} K_I={gain:g} joint {j} (N·m)", v)
    assert np.abs(log.tau_friction).max() > 0.5  # the paper-like friction is on
    assert replay.count_detections(log) == 0 and not log.detected.any()
    assert margin < 1.0


def test_sensor_quality_table(worst):
    """Residual noise at the experiment pose without contact: 7 sensor sets × K_I = 200, 50."""
    rows = sensor_quality_table(duration=2.0, settle=0.5)
    table = {(r["sensors"], r["observer_gain"]): r for r in rows}
    assert len(rows) == 14 and len(table) == 14
    for (name, gain), r in table.items():
        for j in range(2):
            worst(
                f"hold std r_momentum {name} K_I={gain:g} joint {j} (N·m)", r["momentum_std_nm"][j]
            )
            worst(f"hold std r_error {name} K_I={gain:g} joint {j} (N·m)", r["error_std_nm"][j])
    std = {k: np.array(r["momentum_std_nm"]) for k, r in table.items()}
    # A still arm with exact sensors: both residuals exactly 0 (no friction, no contact).
    assert table[("ideal", 200.0)]["momentum_peak_nm"] == [0.0, 0.0]
    assert table[("ideal", 200.0)]["error_peak_nm"] == [0.0, 0.0]
    # Coarser counts and a wider velocity bandwidth are noisier; jitter adds noise.
    for gain in (200.0, 50.0):
        assert np.all(std[("x4 TL50", gain)] < std[("x1 TL50", gain)])
        assert np.all(std[("x4 TL50", gain)] < std[("x4 TL100", gain)])
        assert np.all(std[("x4 LPF20", gain)] < std[("x4 LPF50", gain)])
        assert np.all(std[("x4 TL50", gain)] < std[("paper", gain)])
    for name in ("x4 TL50", "paper", "x1 TL50", "x4 TL100", "x4 LPF20", "x4 LPF50"):
        # docs/residuals.md: the observer's noise scales with K_I (4x gain: 3-4.5x noise here) ...
        ratio = std[(name, 200.0)] / std[(name, 50.0)]
        assert np.all((ratio > 3.0) & (ratio < 4.5)), (name, ratio)
        # ... and the error residual (no velocity, no torque signal) is far quieter.
        err = np.array(table[(name, 200.0)]["error_std_nm"])
        assert np.all(err < 0.1 * std[(name, 50.0)]), (name, err)
        np.testing.assert_array_equal(err, table[(name, 50.0)]["error_std_nm"])  # K_I-free
    # The 50 Hz tracking loop is ~2x quieter than a 50 Hz low-passed difference
    # (docs/simulation.md).
    assert np.all(std[("x4 LPF50", 200.0)] > 1.5 * std[("x4 TL50", 200.0)])
    text = report.format_quality_table(rows)
    assert text.count("\n") == 15 and "| x1 TL50 | 50 |" in text


def test_sensor_quality_in_free_motion():
    """The same figures while tracking the calibration sinusoid: the ideal residual is the
    ~0.003 N·m plant floor; quantization noise dominates with the ×4 encoder."""
    x4 = sim.sensor_preset("x4")
    rows = sensor_quality_table(
        duration=2.0,
        settle=0.5,
        trajectory="calibration",
        variants=[("ideal", sim.sensor_preset("ideal")), ("x4 TL50", x4)],
    )
    peak = {(r["sensors"], r["observer_gain"]): np.array(r["momentum_peak_nm"]) for r in rows}
    assert np.all(peak[("ideal", 200.0)] < 0.005) and np.all(peak[("ideal", 50.0)] < 0.005)
    assert np.all(peak[("x4 TL50", 200.0)] > 100 * peak[("ideal", 200.0)])
    assert np.all(peak[("x4 TL50", 50.0)] < 0.5 * peak[("x4 TL50", 200.0)])


def test_progress_bar_and_bad_dt_are_handled(capsys):
    sim.Simulation(sim.free_motion(0.05)).run(progress=True)
    assert "free_motion" in capsys.readouterr().err
    sim.Simulation(sim.free_motion(1.0)).run()  # short: no bar by default
    assert capsys.readouterr().err == ""
    with pytest.raises(phri.PhriError, match=r"dt"):
        sim.Scenario(dt=0.0).validate()
    assert math.isfinite(sim.free_motion(0.01).ticks)


def test_detector_options_reach_the_controller_and_the_contact_flag_is_logged():
    """A contact level below the collision threshold: the log's `contact` flag rises during the
    press while `detected` stays off; the options pass through ControllerConfig."""
    sc = sim.held_contact(force=5.0, duration=1.5, residual="error", threshold=(50.0, 20.0))
    sc = replace(sc, controller=replace(sc.controller, contact_threshold=(0.5, 0.2)))
    log = sim.run(sc, progress=False)
    hold = log.hand_phase == sim.PHASES.index("hold")
    assert log.contact[hold].all() and not log.detected.any()
    assert not log.contact[: int(np.argmax(log.contact_link >= 0))].any()
    with pytest.raises(phri.PhriError, match=r"controller.contact_threshold"):
        replace(sc, controller=replace(sc.controller, contact_threshold=(0.5, -1.0))).validate()


def test_reuse_runs_gives_the_log_of_a_new_run():
    """Inside `reuse_runs`, a scenario equal but for its name gets a copy of the earlier run's
    log (the same signals, its own scenario in meta); another seed is simulated anew; outside
    the block nothing is kept."""
    sc = sim.held_contact(force=10.0, sensors="paper", duration=1.0, seed=3)
    fresh = sim.run(sc.replace(name="renamed"), progress=False)
    calls = []
    original = sim.Simulation.run

    def counted(self, **kw):
        calls.append(self.scenario.name)
        return original(self, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sim.Simulation, "run", counted)
        with sim.loop.reuse_runs():
            first = sim.run(sc, progress=False)
            with sim.loop.reuse_runs():  # an inner block shares the outer one's runs
                again = sim.run(sc.replace(name="renamed"), progress=False)
            other = sim.run(sc.replace(seed=4), progress=False)
        after = sim.run(sc, progress=False)
    assert calls == [sc.name, sc.name, sc.name]  # first, other seed, after the block
    assert again.meta["scenario"]["name"] == "renamed"
    assert again.meta == fresh.meta
    assert set(again.signals) == set(fresh.signals)
    for k, v in fresh.signals.items():
        np.testing.assert_array_equal(again.signals[k], v, err_msg=k)
        assert again.signals[k] is not first.signals[k]  # a copy, not the same arrays
    assert not np.array_equal(other.q_meas, first.q_meas)  # the seed drives the jitter
    np.testing.assert_array_equal(after.q_true, first.q_true)
