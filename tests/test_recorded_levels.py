"""The detection levels a recording controller judged with, as a bag phri wrote carries them
(`phri.io.detector_levels`): checked field by field, and used by `phri.analysis.analyze` only
for a momentum residual with one observer gain."""

from __future__ import annotations

import json

import numpy as np
import phri
import pytest
from phri import io, sim
from phri.analysis import analyze
from phri.sim.loop import controller_levels

GOOD = {
    "residual": "momentum",
    "observer_gain": [200.0, 200.0],
    "threshold": [1.0, 0.5],
    "release": [0.5, 0.25],
    "release_delay": 0.05,
}


def test_the_levels_of_a_controller_are_its_settings():
    ctl = phri.Controller(phri.PlanarArm.default(), residual="momentum", threshold=[1.5, 0.7])
    got = controller_levels(ctl)
    assert got["residual"] == "momentum"
    assert got["threshold"] == [1.5, 0.7]
    assert got["release"] == list(ctl.settings["release"])
    assert controller_levels(object()) is None


def test_good_levels_read_back_from_json():
    assert io.detector_levels(json.dumps(GOOD), 2, "bag") == GOOD


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"threshold": [1.0]}, "threshold: 1 values for 2 joints"),
        ({"threshold": [1.0, float("nan")]}, "threshold: expected a list"),
        ({"release": [0.5, -1.0]}, "release: expected a list"),
        ({"release": [2.0, 0.25]}, "release: above the threshold"),
        ({"observer_gain": "fast"}, "observer_gain: expected a list"),
        ({"residual": 3}, "residual: expected a residual name"),
        ({"release_delay": -0.1}, "release_delay: expected a finite number"),
    ],
)
def test_bad_levels_are_refused_naming_the_field(change, field):
    with pytest.raises(phri.PhriError, match=f"bag: phri.detector.{field}"):
        io.detector_levels(json.dumps({**GOOD, **change}), 2, "bag")


def test_levels_that_are_not_json_are_refused():
    with pytest.raises(phri.PhriError, match=r"bag: phri\.detector: not JSON"):
        io.detector_levels("{", 2, "bag")


@pytest.fixture(scope="module")
def pressed():
    run = sim.run(sim.held_contact(duration=2.0))
    return run, io.RobotLog.from_sim(run)


def test_analyze_at_the_recorded_levels_gives_the_controllers_detection(pressed):
    run, log = pressed
    arm = phri.PlanarArm.default()
    res = analyze(log, arm, levels=run.meta["detector"])
    assert res.settings["levels"] == "recorded"
    np.testing.assert_array_equal(res.run.calibration.thresholds, run.meta["detector"]["threshold"])
    (d,) = res.detections
    onset = run.time[np.argmax(run.detected)]
    assert abs(d.start - onset) <= 1e-3 + 1e-9


def test_analyze_refuses_levels_of_a_residual_it_does_not_replay(pressed):
    _, log = pressed
    with pytest.raises(phri.PhriError, match="levels: the recording controller's residual"):
        analyze(log, phri.PlanarArm.default(), levels={**GOOD, "residual": "error"})
    with pytest.raises(phri.PhriError, match=r"levels\.observer_gain: differs per joint"):
        analyze(log, phri.PlanarArm.default(), levels={**GOOD, "observer_gain": [200.0, 50.0]})
