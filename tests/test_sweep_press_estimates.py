"""The sweep's press estimates: taken with the recommended adaptive law, and what remains of
their error with joint friction in the arm is the friction's share of the load (the plant's
`tau_friction`), which the residual cannot see."""

from __future__ import annotations

import numpy as np
import pytest
from phri import RECOMMENDED_ESTIMATOR_LAW, PlanarArm, sim
from phri.cli.safety import _detector
from phri.replay.contact import estimate_contact
from phri.safety import sweep as sw

#: Presses of paper-like sensors only (the sweep's draws: index 150 is a 19.2 N press without
#: joint friction, 153 a 16.3 N press with LuGre friction). The thresholds are given, near the
#: calibrated ones, rather than calibrated, to keep the test short.
PRESSES = sw.SweepSpec(n=1300, kinds=(("press", 1.0),), sensors=("paper",))
THRESHOLDS = {"paper/none": [14.37, 3.07], "paper/lugre": [14.56, 3.13]}


def _row(index: int, spec: sw.SweepSpec, log_dir=None) -> dict:
    row = sw.run_index(index, spec.to_dict(), THRESHOLDS, None if log_dir is None else str(log_dir))
    assert row["status"] == "ok", row["error"]
    return row


def test_sweep_runs_take_the_recommended_law_by_default() -> None:
    assert dict(sw.SweepSpec().controller)["estimator_law"] == RECOMMENDED_ESTIMATOR_LAW
    assert RECOMMENDED_ESTIMATOR_LAW == "normalised"
    assert sw.SweepSpec.from_dict(sw.SweepSpec().to_dict()) == sw.SweepSpec()


def test_the_cli_keeps_the_default_law_beside_detector_options() -> None:
    import argparse

    args = argparse.Namespace(contact_threshold=None, velocity_gain=None, bias_window=0.2)
    pairs = sw.DEFAULT_CONTROLLER + _detector(args)
    assert dict(pairs) == {"estimator_law": RECOMMENDED_ESTIMATOR_LAW, "bias_window": 0.2}


def test_the_law_moves_only_the_point_estimate() -> None:
    """Without joint friction the normalised law's point is within 0.1 cm, the paper's ratio
    law's biased by the residual noise; the detection and the motion are the same run."""
    s = PRESSES.validate()
    assert sw.sample(s, 150)["friction"] == "none"
    new = _row(150, s)
    old = _row(150, sw.SweepSpec(**{**vars(s), "controller": ()}))
    assert new["point_error_cm"] < 0.1
    assert old["point_error_cm"] > 0.3
    for key in ("detection_delay_ms", "peak_force_n", "mean_force_n", "isolated_link"):
        assert new[key] == old[key], key
    assert new["force_error_pct"] == pytest.approx(old["force_error_pct"], abs=1e-9)
    assert new["force_error_pct"] < 0.5


def test_a_friction_press_error_is_the_plants_friction(tmp_path) -> None:
    """Replaying the controller's estimator over the logged residual gives the row's errors;
    over the residual plus the plant's joint friction torque (what a sensor beyond the
    friction would read) the force error falls from ~5.7 % to under 0.5 % and the point's to
    under 0.1 cm."""
    s = PRESSES.validate()
    assert sw.sample(s, 153)["friction"] == "lugre"
    row = _row(153, s, tmp_path)
    assert row["force_error_pct"] > 3.0
    log = sim.load(tmp_path / "run000153.npz")
    dt = float(log.meta["dt"])
    det = np.asarray(log.detected, dtype=bool)
    start = int(np.argmax(det)) + round(0.3 / dt)
    ticks = np.flatnonzero(np.asarray(log.hand_phase) == 2)
    ticks = ticks[ticks >= start]
    ticks = ticks[np.asarray(log.est_valid, dtype=bool)[ticks]]
    true_f = float(np.mean(np.asarray(log.contact_normal_force)[ticks]))
    true_d = float(np.mean(np.asarray(log.contact_distance)[ticks]))
    q, r = np.asarray(log.q_meas), np.asarray(log.r_momentum)
    friction = np.asarray(log.tau_friction)
    link = np.where(det, 1, -1)

    def errors(residual: np.ndarray) -> tuple[float, float]:
        tr = estimate_contact(
            PlanarArm.default(), q, residual, link, law=RECOMMENDED_ESTIMATOR_LAW, dt=dt
        )
        f = abs(float(np.mean(tr.normal_force[ticks])))
        d = float(np.mean(tr.distance[ticks]))
        return 100 * abs(f - true_f) / true_f, 100 * abs(d - true_d)

    assert errors(r) == pytest.approx((row["force_error_pct"], row["point_error_cm"]), rel=1e-9)
    force, point = errors(r + friction)
    assert force < 0.5
    assert point < 0.1
    # the residual is the contact torque less the friction, to within 0.05 N·m over the hold
    gap = np.mean(r[ticks] - (np.asarray(log.contact_tau)[ticks] - friction[ticks]), axis=0)
    assert np.max(np.abs(gap)) < 0.05


def test_the_summary_names_the_law_of_its_point_estimates(tmp_path) -> None:
    from phri.safety.sweep.summary import _estimator_law

    for controller, law in ((sw.DEFAULT_CONTROLLER, "normalised"), ((), "ratio")):
        path = tmp_path / f"{law}.db"
        spec = sw.SweepSpec(n=2, sensors=("paper",), controller=controller).validate()
        sw.Store.create(path, spec, THRESHOLDS).close()
        assert _estimator_law(path) == law
