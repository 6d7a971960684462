"""The calibration room and the replay room: every residual generator the core replays is a
`ResidualSpec`, each read or replayed once by `replay_residuals`; the rule is one function for
every calibration; the rooms that need no simulated world load without pymunk."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import phri
import pytest
from phri import calibration, replay, sim


@pytest.fixture(scope="module")
def held():
    """A short held press, its controller's model and its log."""
    sc = sim.held_contact(force=8.0, duration=1.5)  # the hand touches at 0.6 s, then holds
    return sc.robot.build(), sim.run(sc, progress=False)


def test_every_generator_the_core_replays_is_a_spec(held):
    arm, log = held
    specs = [replay.ResidualSpec(k, k) for k in replay.RESIDUAL_KINDS]
    res = replay.replay_residuals(arm, log, specs, friction=None)
    assert sorted(res) == sorted(phri.RESIDUALS)
    n = int(log.meta["n"])
    assert all(r.shape == (len(log), n) and np.all(np.isfinite(r)) for r in res.values())
    # The controller's own residuals are the logged ones; the others the core's replays.
    assert np.array_equal(res["error"], log.r_error)
    assert np.array_equal(res["momentum"], log.r_momentum)
    dt = float(log.meta["dt"])
    for kind in ("dob", "super_twisting"):
        core = phri.replay_residual(arm, kind, log.q_meas, log.qd_meas, log.tau_applied, dt)
        assert np.array_equal(res[kind], core)
    # The replayed observers see the press: over the last 100 ms (the torque still changing,
    # which a first-order estimate follows with a lag) every joint's residual is within 20 %
    # of the largest true contact torque (zeros would be 100 % off).
    hold = slice(len(log) - 100, len(log))
    tau = log.contact_tau[hold]
    assert np.max(np.abs(tau)) > 5.0
    for kind in ("momentum", "dob", "super_twisting"):
        assert np.max(np.abs(res[kind][hold] - tau)) < 0.2 * np.max(np.abs(tau)), kind


def test_a_momentum_gain_is_replayed(held):
    arm, log = held
    spec = replay.ResidualSpec("momentum50", "momentum", 50.0)
    r = replay.replay_residuals(arm, log, [spec], friction=None)["momentum50"]
    dt = float(log.meta["dt"])
    want = phri.replay_observer(arm, log.q_meas, log.qd_meas, log.tau_applied, 50.0, dt)
    assert np.array_equal(r, want)
    assert spec.label == "momentum K_I=50"


@pytest.mark.parametrize(
    "kind,gain,field", [("sliding", None, "kind"), ("dob", 3.0, "gain"), ("error", 1.0, "gain")]
)
def test_a_spec_names_a_known_generator(kind, gain, field):
    with pytest.raises(phri.PhriError, match=field) as info:
        replay.ResidualSpec("x", kind, gain)
    assert info.value.field == field


def test_the_experiments_residuals_are_the_replay_rooms():
    from phri import experiments

    assert experiments.residual_specs is replay.residual_specs
    arm = phri.PlanarArm.default()
    assert experiments.PAPER_GAIN == phri.Controller(arm).settings["observer_gain"][0]
    keys = [s.key for s in replay.residual_specs((200.0, 50.0))]
    assert keys == ["error", "momentum200", "momentum50"]


def test_one_rule_for_every_calibration():
    peaks = [np.array([1.0, 4.0]), np.array([2.0, 3.0])]
    assert np.array_equal(calibration.peak_thresholds(peaks), [2.5, 5.0])
    assert calibration.THRESHOLD_FACTOR == 1.25
    t = np.arange(2000) * 1e-3
    r = np.stack([np.sin(t), 0.5 * np.cos(3 * t)], axis=1)
    cal = calibration.calibrate_window(t, r, (0.0, 1.0), factor=1.25, release_fraction=0.5)
    inside = t < 1.0
    bias = r[inside].mean(axis=0)
    want = calibration.peak_thresholds([np.abs(r[inside] - bias).max(axis=0)])
    assert np.array_equal(cal.thresholds, want)


def test_rooms_without_the_simulated_world_load_without_pymunk():
    code = (
        "import sys; import phri.calibration.window, phri.calibration.sweep, "
        "phri.safety.sweep; from phri.calibration import peak_thresholds, choose_window; "
        "assert 'pymunk' not in sys.modules and 'phri.sim' not in sys.modules, "
        "[m for m in sys.modules if m.startswith(('pymunk', 'phri.sim'))]"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        calibration.nothing  # noqa: B018
