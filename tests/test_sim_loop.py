"""The 1 kHz loop with phri's Rust controller in the simulated world (acceptance of issue 4).

Measured figures are recorded with the `worst` fixture: `pytest --report-errors` prints them.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import phri
import pytest
from phri import sim

if not hasattr(phri, "Controller"):  # pragma: no cover - only while the core is being built
    pytest.skip("phri.Controller is not available", allow_module_level=True)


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
    # The released arm returns (no friction) and the contact ends.
    assert log.contact_link[-1] == -1
    assert np.abs(log.q_true[-1] - log.q_d[-1]).max() < 5e-3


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
    none = sim.run(sim.obstacle_collision(reaction="none"), progress=False)
    stop = sim.run(sim.obstacle_collision(reaction="stop"), progress=False)
    for log in (none, stop):
        touching = log.contact_link >= 0
        assert touching.any()
        first = int(np.argmax(touching))
        assert set(log.contact_link[touching]) == {1}
        assert {log.meta["parts"][p]["region"] for p in log.contact_part[touching]} == {"lower_arm"}
        assert log.detected[first:].any() and not log.detected[:first].any()
        delay = (int(np.argmax(log.detected)) - first) * log.meta["dt"]
        reaction = log.meta["scenario"]["controller"]["reaction"]
        worst(f"obstacle collision detection delay, reaction {reaction} (s)", delay)
        assert delay < 0.05
    f_none = np.abs(none.contact_normal_force).max()
    f_stop = np.abs(stop.contact_normal_force).max()
    worst("obstacle collision peak force, no reaction (N)", f_none)
    worst("obstacle collision peak force, stop (N)", f_stop)
    assert f_stop < 0.5 * f_none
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
        assert t is not None and t["total"] >= t["physics"] + t["controller"]
        worst(f"real-time factor, free motion, {substeps} substeps", t["real_time_factor"])
        for part in ("physics", "controller", "glue"):
            worst(f"us per tick {part}, {substeps} substeps", 1e6 * t[part] / t["ticks"])


@pytest.mark.slow
@pytest.mark.parametrize(
    "residual, gain", [("momentum", 200.0), ("momentum", 50.0), ("error", 200.0)]
)
def test_calibrated_thresholds_give_no_false_detections(residual, gain, worst):
    """SPEC §7: thresholds = 1.25 × the peak |residual| of a 60 s free-motion calibration run;
    then a different 60 s trajectory with quantization, jitter and LuGre friction: zero false
    detections."""
    kw = dict(sensors="paper", friction="lugre", residual=residual, observer_gain=gain)
    calib = sim.free_motion(60.0, trajectory="calibration", seed=1, **kw)
    thr = sim.calibrate_thresholds(calib)
    for j, v in enumerate(thr):
        worst(f"calibrated threshold {residual} K_I={gain:g} joint {j} (N·m)", v)
    assert np.all(np.isfinite(thr)) and np.all(thr > 0)
    check = sim.free_motion(60.0, trajectory="validation", seed=2, threshold=tuple(thr), **kw)
    log = sim.run(check, progress=False)
    r = log.r_momentum if residual == "momentum" else log.r_error
    worst(
        f"validation peak |r| / threshold {residual} K_I={gain:g}", float(np.max(np.abs(r) / thr))
    )
    assert sim.count_detections(log) == 0


def test_sensor_quality_table(worst):
    rows = sim.sensor_quality_table(duration=2.0, settle=0.5)
    table = {(r["sensors"], r["observer_gain"]): r for r in rows}
    assert len(rows) == 12
    for (name, gain), r in table.items():
        for j in range(2):
            worst(f"hold std r_momentum {name} K_I={gain:g} joint {j} (N·m)", r["momentum_std"][j])
            worst(f"hold std r_error {name} K_I={gain:g} joint {j} (N·m)", r["error_std"][j])
    ideal, x4, x1 = (table[(k, 200.0)]["momentum_std"][0] for k in ("ideal", "x4 TL50", "x1 TL50"))
    assert ideal < 0.01 * x4 < x4 < x1
    for name in ("x4 TL50", "x1 TL50", "x4 LPF20"):
        assert table[(name, 50.0)]["momentum_std"][0] < table[(name, 200.0)]["momentum_std"][0]
        assert table[(name, 200.0)]["error_std"][0] < table[(name, 200.0)]["momentum_std"][0]


def test_progress_bar_and_bad_dt_are_handled(capsys):
    sim.Simulation(sim.free_motion(0.05)).run(progress=True)
    assert "free_motion" in capsys.readouterr().err
    with pytest.raises(phri.PhriError, match=r"dt"):
        sim.Scenario(dt=0.0).validate()
    assert math.isfinite(sim.free_motion(0.01).ticks)
