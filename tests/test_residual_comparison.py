"""The residual generators of `phri.replay_residual` and their comparison on a sweep's runs
(`phri.experiments.residual_comparison`, `phri residuals compare`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import phri
import pytest
from phri import PhriError, sim
from phri.cli import main
from phri.experiments.residual_comparison import RESIDUALS, compare_residuals
from phri.report.residual_comparison import comparison_table, roc_figure
from phri.safety import sweep as sw

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def held_log():
    """A held arm pressed on link 1 (the paper's Experiment 1, short)."""
    sc = sim.held_contact(force=15.0, distance=0.2, link=1, hold_time=0.4, settle=0.2, seed=1)
    return sc.robot.build(), sim.Simulation(sc).run(progress=False)


def test_super_twisting_without_sliding_terms_is_the_momentum_observer(held_log) -> None:
    arm, log = held_log
    args = (log.q_meas, log.qd_meas, log.tau_applied)
    st = phri.replay_residual(arm, "super_twisting", *args, k1=150.0, k2=0.0, t1=0.0, t2=0.0)
    mo = phri.replay_observer(arm, *args, 150.0)
    scale = float(np.max(np.abs(mo)))
    assert scale > 1.0
    np.testing.assert_allclose(st, mo, rtol=0, atol=1e-9 * scale)


def test_dob_and_momentum_observer_agree_on_a_held_press(held_log) -> None:
    """Both estimate the same torque: their means over the last 0.2 s of the hold agree within
    2 % of the press torque (the filters differ, the torque they converge to does not)."""
    arm, log = held_log
    args = (log.q_meas, log.qd_meas, log.tau_applied)
    dob = np.asarray(phri.replay_residual(arm, "dob", *args))
    mo = np.asarray(phri.replay_observer(arm, *args, 200.0))
    phase = np.asarray(log.hand_phase)
    hold = np.flatnonzero(phase == 2)[-200:]
    a, b = dob[hold].mean(axis=0), mo[hold].mean(axis=0)
    assert np.max(np.abs(b)) > 1.0
    assert np.max(np.abs(a - b)) < 0.02 * np.max(np.abs(b))


def test_replay_residual_refuses_bad_input(held_log) -> None:
    arm, log = held_log
    args = (log.q_meas, log.qd_meas, log.tau_applied)
    with pytest.raises(PhriError, match="kind"):
        phri.replay_residual(arm, "kalman", *args)
    with pytest.raises(PhriError, match="bandwidth"):
        phri.replay_residual(arm, "dob", *args, bandwidth=5000.0)
    with pytest.raises(PhriError, match="k1"):
        phri.replay_residual(arm, "super_twisting", *args, k1=-1.0)
    with pytest.raises(PhriError, match="q"):
        phri.replay_residual(arm, "dob", log.q_meas[:, :1], log.qd_meas, log.tau_applied)


def test_detector_reports_onset_and_confirmed_link() -> None:
    det = phri.CollisionDetector([1.0, 0.4])
    assert det.onset_link is None and det.confirmed_link is None
    # Joint 1 above its noise level (0.2) but below its threshold: link 1 at once.
    det.update([1.1, 0.25])
    assert det.onset_link == 1 and det.confirmed_link is None
    for _ in range(5):
        det.update([1.3, 0.1])
    assert det.confirmed_link == 1


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("cmp")
    spec = sw.SweepSpec(n=16, seed=5, quick=True)
    thr = {f"{s}/{f}": [6.0, 2.0] for s in spec.sensors for f in spec.friction}
    sw.run_sweep(spec, base / "s.db", workers=2, thresholds=thr, log_dir=base / "logs")
    return base / "s.db", base / "logs"


@pytest.mark.slow
def test_comparison_lists_every_residual_on_the_same_runs(small_sweep, tmp_path) -> None:
    db, logs = small_sweep
    cmp = compare_residuals(db, logs)
    assert [r["residual"] for r in cmp.rows] == list(RESIDUALS)
    contacts = {r["contacts"] for r in cmp.rows}
    assert len(contacts) == 1 and contacts.pop() > 0, "the same contacts for every residual"
    hours = {r["free_hours"] for r in cmp.rows}
    assert len(hours) == 1 and hours.pop() > 0
    for r in cmp.rows:
        assert 0 <= r["missed"] <= r["contacts"]
        assert r["false_alarms_95"] >= r["false_alarms_per_hour"]
        # The Poisson bound with no event is −ln(0.05) ≈ 3.0 per exposure.
        if r["false_alarms"] == 0:
            assert math.isclose(
                r["false_alarms_95"] * r["free_hours"], -math.log(0.05), rel_tol=1e-6
            )
    for c in cmp.roc.values():
        rate = np.asarray(c["detection_rate"])
        assert np.all(np.diff(rate) <= 1e-12), "detection falls as the thresholds rise"
        assert np.all(np.diff(c["false_alarms_per_hour"]) <= 1e-9)
    text = comparison_table(cmp)
    assert all(name in text for name in RESIDUALS)
    assert roc_figure(cmp, tmp_path).exists()


@pytest.mark.slow
def test_cli_compares_and_refuses_a_missing_database(small_sweep, tmp_path, capsys) -> None:
    db, logs = small_sweep
    assert (
        main(["residuals", "compare", str(db), "--logs", str(logs), "--report", str(tmp_path)]) == 0
    )
    out = capsys.readouterr().out
    assert "momentum" in out and (tmp_path / "residual_roc.png").exists()
    assert main(["residuals", "compare", str(tmp_path / "none.db"), "--logs", str(logs)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "FILE.db" in err[0]
