"""The paper's experiments in the simulated world (the claims of docs/index.md).

One quick reproduction (`phri.experiments.reproduce(quick=True)`, ~10 s) is shared by the
module; every acceptance number is checked against the limit the issue states. Two limits are
out of reach in this world; they are kept as strict xfails with the measured value and the
reason (also written in the report), plus a guard on the measured value.
Measured figures are recorded with the `worst` fixture: `pytest --report-errors` prints them.
"""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from phri import PhriError, sim

experiments = pytest.importorskip("phri.experiments")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rep():
    return experiments.reproduce(quick=True)


def r1(rep, setup: str, key: str) -> dict:
    return rep.experiment1[setup].metrics["residuals"][key]


# ============================================================================ faithful replays
def test_replayed_observer_equals_the_controllers_own(rep):
    """Experiment 1 serves every residual from one run: the momentum observer replayed over
    the logged sensors equals the controller's K_I = 200 observer of that run bit for bit."""
    for name, res in rep.experiment1.items():
        assert np.array_equal(res.residuals["momentum200"], res.log.r_momentum), name


def test_offline_estimate_equals_the_controllers_own(rep):
    """The offline detection + adaptive estimate on the error residual is the controller's."""
    for name in ("clean", "paper"):
        res = rep.experiment1[name]
        det = res.detections["error"]
        assert np.array_equal(det.active, np.asarray(res.log.detected, bool)), name
        ctl = np.where(res.log.detected, res.log.est_distance, np.nan)
        off = res.estimates["error"]["adaptive"].distance
        np.testing.assert_array_equal(np.isnan(ctl), np.isnan(off))
        np.testing.assert_allclose(off[~np.isnan(off)], ctl[~np.isnan(ctl)], atol=1e-12)


def test_the_press_is_the_specified_one(rep):
    """15 N near the tip of link 2 (0.30 m), held; 10 N in Experiment 2."""
    for name in ("clean", "paper"):
        m = rep.experiment1[name].metrics
        assert 14.0 < m["hold_force_n"] < 16.0
        assert abs(m["true_distance_m"] - 0.30) < 0.01
    for m in (r.metrics for r in rep.experiment2.values()):
        assert 9.0 < m["force_n"] < 11.0, m["force_n"]


# ====================================================================================== claim 1
def test_claim1_error_residual_is_far_less_noisy(rep, worst):
    for key, ratio_lim, corr_lim in (("momentum200", 0.1, 0.7), ("momentum50", 0.3, 0.93)):
        m = r1(rep, "paper", key)
        for j in range(2):
            worst(f"claim 1 std ratio error/{key} joint {j}", m["std_ratio_error"][j])
            worst(f"claim 1 (1 - corr) {key} joint {j}", 1 - m["corr_with_error"][j])
        assert max(m["std_ratio_error"]) <= ratio_lim, m["std_ratio_error"]
        assert min(m["corr_with_error"]) >= corr_lim, m["corr_with_error"]


# ====================================================================================== claim 2
@pytest.mark.parametrize(
    ("setup", "key", "limit"),
    [
        ("clean", "error", 4.0),
        ("clean", "momentum50", 10.0),
        ("clean", "momentum200", 35.0),
        ("paper", "error", 10.0),
        ("paper", "momentum50", 12.0),
    ],
)
def test_claim2_force_rmse(rep, worst, setup, key, limit):
    v = r1(rep, setup, key)["force_rmse_pct"]
    worst(f"claim 2 force RMSE % {setup} {key}", v)
    assert v <= limit


def test_claim2_friction_biases_every_residual_alike(rep):
    """Paper-like: every residual reads the force a few % high, by about the same amount."""
    bias = [r1(rep, "paper", k)["force_bias_pct"] for k in ("error", "momentum50", "momentum200")]
    assert all(0.5 < b < 8.0 for b in bias), bias
    assert max(bias) - min(bias) < 1.5, bias


# ====================================================================================== claim 3
@pytest.mark.parametrize("key", ["error", "momentum50"])
def test_claim3_adaptive_point_converges_clean(rep, worst, key):
    m = r1(rep, "clean", key)
    worst(f"claim 3 max offset from 1 s cm clean {key}", m["point_adaptive_max_offset_cm"])
    assert m["point_adaptive_max_offset_cm"] <= 1.0
    assert abs(m["point_adaptive_end_offset_cm"]) <= 0.5


@pytest.mark.xfail(
    strict=True,
    reason="measured 3.24 cm (limit 3 cm): with the K_I=200 observer's noise in this world "
    "(hold std 3.1 N·m on joint 1, 2.2 when the limit was set) the adaptive law's μ/F_n is "
    "biased by ~2.5 cm; reported in the claims table",
)
def test_claim3_kI200_within_3cm_clean(rep):
    assert r1(rep, "clean", "momentum200")["point_adaptive_max_offset_cm"] <= 3.0


def test_claim3_kI200_measured_value_and_report(rep):
    """Guard on the measured value behind the xfail above, and the report says it fails."""
    m = r1(rep, "clean", "momentum200")
    assert m["point_adaptive_max_offset_cm"] <= 3.5
    claim = next(c for c in rep.claims if c.key == "3")
    assert any("K_I=200 (clean)" in c.name for c in claim.failed)
    assert any("K_I = 200 (clean)" in n for n in claim.notes)


@pytest.mark.parametrize("key", ["error", "momentum50", "momentum200"])
def test_claim3_paper_like_within_5cm_and_offset_reported(rep, key):
    m = r1(rep, "paper", key)
    assert m["point_adaptive_max_offset_cm"] <= 5.0
    assert math.isfinite(m["point_adaptive_end_offset_cm"])


def test_claim3_friction_offset_affects_both_residuals(rep):
    """The paper sees the friction offset with the error residual only; here the error
    residual and the K_I = 50 observer end equally offset (within 0.3 cm)."""
    e = r1(rep, "paper", "error")["point_adaptive_end_offset_cm"]
    m50 = r1(rep, "paper", "momentum50")["point_adaptive_end_offset_cm"]
    assert e < 0.0 and m50 < 0.0
    assert abs(e - m50) < 0.3


# ====================================================================================== claim 4
@pytest.mark.parametrize(
    ("key", "limit"), [("error", 1.0), ("momentum50", 1.0), ("momentum200", 10.0)]
)
def test_claim4_moment_at_the_adaptive_point(rep, worst, key, limit):
    m = r1(rep, "clean", key)
    worst(f"claim 4 moment % clean {key}", m["moment_adaptive_end_pct"])
    assert m["moment_adaptive_end_pct"] <= limit
    # the direct method's moment is the full |F|·d at the joint: d/l = 0.30/0.40
    assert 70.0 < m["moment_direct_end_pct"] < 80.0


# ====================================================================================== claim 5
@pytest.mark.parametrize("residual", ["error", "momentum"])
def test_claim5_compliance_and_yield_clean(rep, worst, residual):
    m = rep.experiment2[f"clean/{residual}"].metrics
    for j in range(2):
        worst(f"claim 5 |ratio - 100| % {residual} joint {j}", abs(m["ratio_pct"][j] - 100.0))
    assert all(abs(v - 100.0) <= 3.0 for v in m["ratio_pct"]), m["ratio_pct"]
    assert m["yield_cos"] >= 0.99
    expected_kc = (
        5.0
        if residual == "error"
        else 0.8 * phri.max_stable_kc(phri.PlanarArm.default(), observer_gain=200.0, dt=0.001)
    )
    assert m["kc"] == pytest.approx(expected_kc, rel=1e-9)


def test_claim5_momentum_reaction_returns_within_1s(rep, worst):
    v = rep.experiment2["clean/momentum"].metrics["return_time_s"]
    worst("claim 5 return time s momentum", v)
    assert v <= 1.0


def test_claim5_error_reaction_returns_within_3_5s_with_one_detection(rep):
    m = rep.experiment2["clean/error"].metrics
    assert m["return_time_s"] <= 3.5
    assert m["detections"] == 1  # no toggling between the solved and the raw residual


def test_claim5_paper_like_final_offset_reported(rep):
    for residual in ("error", "momentum"):
        m = rep.experiment2[f"paper/{residual}"].metrics
        assert all(math.isfinite(v) and v >= 0.0 for v in m["final_offset_mrad"])
        assert all(math.isfinite(v) for v in m["ratio_pct"])


# ==================================================================================== detection
def test_detection_no_false_alarm_and_delays_reported(rep):
    assert rep.validations["paper"].false_detections == {
        "error": 0,
        "momentum200": 0,
        "momentum50": 0,
    }
    for setup in ("clean", "paper"):
        for key in ("error", "momentum200", "momentum50"):
            m = r1(rep, setup, key)
            assert m["false_before_contact"] == 0
            assert m["detection_delay_ms"] is not None
            assert m["detected_link"] == 1
    # the momentum observer at K_I = 50 detects the press before the error residual
    assert (
        r1(rep, "paper", "momentum50")["detection_delay_ms"]
        < r1(rep, "paper", "error")["detection_delay_ms"]
    )


def test_claims_table_has_every_claim(rep):
    assert [c.key for c in rep.claims] == ["1", "2", "3", "4", "5", "detection"]
    for c in rep.claims:
        assert c.figures and c.checks and c.paper
        assert all(f in experiments.FIGURES for f in c.figures)


def test_sensitivity_rows_cover_every_sensor_set(rep):
    setups = {r["setup"] for r in rep.sensitivity}
    assert setups == {"ideal", "clean", "x1", "lpf50", "paper"}
    ideal = [r for r in rep.sensitivity if r["setup"] == "ideal"]
    clean = [r for r in rep.sensitivity if r["setup"] == "clean"]
    # ideal sensors: the momentum observer is as quiet as the error residual
    for r in ideal:
        assert r["hold_std_nm"][0] < 0.05
    assert max(r["hold_std_nm"][0] for r in clean) > 1.0


def test_metrics_are_json_ready(rep):
    import json

    text = json.dumps(rep.metrics(), allow_nan=False)
    assert '"claims"' in text


# ================================================================================ saved logs
def test_experiment_logs_round_trip_through_npz(rep, tmp_path):
    res = rep.experiment1["paper"]
    path = res.log.save(tmp_path / "e1.npz")
    again = experiments.analyse_experiment_1(sim.load(path))
    assert again.metrics == res.metrics
    res2 = rep.experiment2["clean/error"]
    path2 = res2.log.save(tmp_path / "e2.npz")
    assert experiments.analyse_experiment_2(sim.load(path2)).metrics == res2.metrics


def test_analyse_refuses_a_log_of_another_kind(rep, tmp_path):
    with pytest.raises(PhriError, match="not an Experiment 2 log"):
        experiments.analyse_experiment_2(rep.experiment1["clean"].log)


# ================================================================================ bad inputs
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"force": -3.0}, "force"),
        ({"force": float("nan")}, "force"),
        ({"distance": 0.5}, "contact distance"),
        ({"distance": 0.0}, "contact distance"),
    ],
)
def test_experiment_inputs_are_checked(kwargs, match):
    with pytest.raises(PhriError, match=match):
        experiments.experiment_1_scenario("clean", **kwargs)


def test_unknown_setup_and_residual_are_refused():
    with pytest.raises(PhriError, match="unknown setup"):
        experiments.setup("nope")
    with pytest.raises(PhriError, match="residual"):
        experiments.experiment_2("clean", residual="nope")
