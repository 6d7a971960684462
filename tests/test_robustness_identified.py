"""Model error handled as a user would: a scenario states the true arm apart from the
controller's model, calibration takes per-link mismatch, replayed observers use the
controller's friction, and identify → calibrate → detect is one function."""

from __future__ import annotations

import importlib
from dataclasses import replace

import numpy as np
import phri
import pytest
from phri import PhriError, calibration, sim
from phri.calibration.simulated import _scaled_world
from phri.experiments.setups import setup as get_setup
from phri.replay import ResidualSpec, replay_residuals

rb = importlib.import_module("phri.experiments.robustness")


def _free(duration: float = 0.5, **kw) -> sim.Scenario:
    return sim.free_motion(duration, sensors="ideal", friction="lugre", threshold=1e9, **kw)


def test_a_plant_section_is_the_arm_the_world_simulates() -> None:
    # no joint friction: the LuGre bristle damping is sized on the plant before the world's
    # mismatch factors, so only without it are the two ways of stating the arm the same run
    sc = _free().replace(friction=sim.friction_preset("none")).validate()
    plant = rb.true_robot(sim.RobotConfig(), 1.2)
    nominal = sim.RobotConfig().build()
    np.testing.assert_allclose(plant.masses, 1.2 * np.asarray(nominal.masses), rtol=1e-12)
    np.testing.assert_allclose(plant.com, 1.2 * np.asarray(nominal.com), rtol=1e-12)
    by_plant = sim.run(sc.replace(plant=plant).validate(), progress=False)
    world = replace(sc.world, mismatch_mass=1.2, mismatch_inertia=1.2, mismatch_com=1.2)
    by_factors = sim.run(sc.replace(world=world).validate(), progress=False)
    # the same true arm either way: the same run, tick for tick
    np.testing.assert_array_equal(by_plant.q_true, by_factors.q_true)
    np.testing.assert_array_equal(by_plant.r_momentum, by_factors.r_momentum)
    assert by_plant.meta["world"]["masses"] == pytest.approx(list(plant.masses), rel=1e-12)
    # the controller keeps the model: its residual sees the mismatch
    same = sim.run(sc, progress=False)
    assert np.abs(by_plant.r_momentum - same.r_momentum).max() > 0.1


def test_the_plant_round_trips_and_is_validated_by_name() -> None:
    sc = _free().replace(plant=sim.RobotConfig(lengths=(0.5, 0.4), masses=(9.0, 2.0)))
    back = sim.Scenario.from_dict(sc.to_dict())
    assert back.plant == sc.plant
    toml = "duration = 1.0\n[plant]\nlengths = [0.5, 0.4]\nmasses = [9.0, 2.0]\n"
    assert sim.Scenario.from_toml(toml).plant.masses == (9.0, 2.0)
    with pytest.raises(PhriError, match=r"plant\.lengths"):
        sc.replace(plant=sim.RobotConfig(lengths=(0.5,), masses=(1.0,))).validate()
    with pytest.raises(PhriError, match=r"plant\.masses\[1\]"):
        sc.replace(plant=sim.RobotConfig(lengths=(0.5, 0.4), masses=(1.0, -1.0))).validate()
    with pytest.raises(PhriError, match=r"plant\.com\[0\]"):
        sc.replace(
            plant=sim.RobotConfig(lengths=(0.5, 0.4), masses=(1.0, 1.0), com=(0.6, 0.2))
        ).validate()


def test_calibration_mismatch_multiplies_per_link_factors() -> None:
    w = replace(sim.WorldConfig(), mismatch_mass=(0.9, 1.1), mismatch_com=1.02)
    s = _scaled_world(w, 1.05)
    assert s.mismatch_mass == pytest.approx((0.945, 1.155))
    assert s.mismatch_inertia == pytest.approx(1.05)
    assert s.mismatch_com == pytest.approx(1.071)
    v = _scaled_world(w, (0.8, 1.2))
    assert v.mismatch_mass == pytest.approx((0.72, 1.32))
    assert v.mismatch_com == pytest.approx((0.816, 1.224))
    apart = _scaled_world(w, sim.ModelMismatch(mass=1.1, inertia=(1.0, 0.5), com=1.0))
    assert apart.mismatch_mass == pytest.approx((0.99, 1.21))
    assert apart.mismatch_inertia == pytest.approx((1.0, 0.5))
    for bad in ((1.0, 1.0, 1.0), -1.0, float("nan"), "x"):
        with pytest.raises(PhriError, match="mismatch"):
            _scaled_world(w, bad)  # type: ignore[arg-type]


def test_calibration_runs_each_per_link_mismatch() -> None:
    sc = _free(0.3).replace(world=replace(sim.WorldConfig(), mismatch_mass=(0.9, 1.1)))
    cal = calibration.calibrate_thresholds(sc, mismatch=[1.0, (0.8, 1.25)])
    assert cal.runs == ["free motion ×1", "free motion ×(0.8, 1.25)"]
    alone = sim.run(
        sc.replace(
            world=_scaled_world(sc.world, (0.8, 1.25)),
            controller=replace(sc.controller, threshold=1e9),
        ),
        progress=False,
    )
    peak = np.max(np.abs(np.asarray(alone.r_momentum)), axis=0)
    np.testing.assert_allclose(cal.peaks[1]["momentum"], peak, rtol=0, atol=0)


def test_replayed_observers_use_the_controllers_friction() -> None:
    friction = sim.ControllerFriction(viscous=(0.5, 0.1), coulomb=(0.5, 0.2))
    sc = _free(0.5, residual="momentum")
    sc = sc.replace(controller=replace(sc.controller, friction=friction)).validate()
    log = sim.run(sc, progress=False)
    arm = sc.robot.build()
    gain = float(phri.Controller(arm).settings["observer_gain"][0])
    spec = [ResidualSpec("replayed", "momentum", gain)]
    own = np.asarray(log.r_momentum)
    replayed = replay_residuals(arm, log, spec)["replayed"]
    np.testing.assert_allclose(replayed, own, rtol=0, atol=1e-9)
    # the observer without the friction model sees the friction as an external torque
    bare = replay_residuals(arm, log, spec, friction=None)["replayed"]
    assert np.abs(bare - own).max() > 0.1


@pytest.mark.slow
def test_identify_calibrate_detect_removes_the_false_alarms_of_a_20_percent_mismatch() -> None:
    cal = calibration.calibrate(get_setup("paper"), duration=10.0, hold_duration=2.0)
    plant = rb.true_robot(sim.RobotConfig(), 1.2)
    model = rb.identified_controller(cal, plant)
    true = phri.base_parameters(plant.build())
    for k, v in model.identification.base_parameters.items():
        assert v == pytest.approx(true[k], rel=0.01), k
    np.testing.assert_allclose(model.identification.friction.viscous, (0.5, 0.1), rtol=0.05)
    sc = model.scenario(_free())
    assert sc.plant == plant and sc.controller.friction == model.friction
    assert sc.robot.build().masses is not None
    cases = [c for c in rb.CASES if c.family in ("mismatch", rb.IDENTIFIED_FAMILY)]
    cases = [c for c in cases if c.value == 0.2]
    res = rb.robustness(cal, cases=cases, residuals=("error",), validation_s=10.0)
    nominal, identified = res.rows
    assert nominal["false_alarms_per_hour"] > 100.0  # the failure without identification
    assert identified["false_alarms_per_hour"] == 0.0
    assert identified["detection_delay_ms"] is not None
    assert "press_mismatch+20_identified" in res.identifications


@pytest.mark.slow
def test_robustness_in_groups_combines_to_the_run_of_all_cases_at_once() -> None:
    cal = calibration.calibrate(get_setup("clean"), duration=4.0, hold_duration=1.0)
    names = ("mismatch +0%", "mismatch +5%", "hand friction 0.25, sliding 6 cm")
    cases = [c for c in rb.CASES if c.name in names or (c.links == 3 and c.value == 0.0)]
    assert len(cases) == 4
    kw = {"residuals": ("error", "momentum200"), "validation_s": 2.0}
    whole = rb.robustness(cal, cases=cases, **kw)
    groups = rb.robustness_groups(cases)
    # the 3-link case apart from the three that share the nominal validation run
    assert [len(g) for g in groups] == [1, 3]
    parts = [rb.robustness(cal, cases=g, **kw) for g in groups]
    joined = rb.combine_robustness(parts, cases=cases, residuals=kw["residuals"])
    assert joined.rows == whole.rows
    assert [r["case"] for r in joined.rows[::2]] == [c.name for c in cases]
    assert joined.breaks == whole.breaks
    assert list(joined.logs) == list(whole.logs)
    for stem, log in whole.logs.items():
        np.testing.assert_array_equal(joined.logs[stem]["q_meas"], log["q_meas"])
    assert joined.metrics() == whole.metrics()
    with pytest.raises(PhriError, match="parts"):
        rb.combine_robustness([])
    with pytest.raises(PhriError, match="parts"):
        rb.combine_robustness([parts[0], replace(parts[1], validation_s=3.0)], cases=cases)


@pytest.mark.slow
def test_a_calibration_without_its_log_gives_the_same_robustness_runs() -> None:
    import pickle

    cal = calibration.calibrate(get_setup("clean"), duration=4.0, hold_duration=1.0)
    light = cal.without_log()
    assert light.log is None and cal.log is not None  # a copy: the original keeps its log
    for field in ("setup", "duration_s", "observer_gains", "seed", "hold_poses"):
        assert getattr(light, field) == getattr(cal, field)
    assert light.thresholds.keys() == cal.thresholds.keys()
    for key, thr in cal.thresholds.items():
        np.testing.assert_array_equal(light.thresholds[key], thr)
        np.testing.assert_array_equal(light.set_by_hold[key], cal.set_by_hold[key])
    # what `phri reproduce` sends each stage: the log is nearly all of a calibration's bytes
    assert len(pickle.dumps(light)) < 0.01 * len(pickle.dumps(cal))
    cases = [c for c in rb.CASES if c.name == "mismatch +5%"]
    kw = {"residuals": ("error",), "validation_s": 2.0}
    assert (
        rb.robustness(light, cases=cases, **kw).metrics()
        == rb.robustness(cal, cases=cases, **kw).metrics()
    )
