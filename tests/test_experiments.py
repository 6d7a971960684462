"""The paper's experiments in the simulated world (the claims of docs/index.md).

One quick reproduction (`phri.experiments.reproduce(quick=True)`, ~5 s) is shared by the
module; every acceptance number is checked against the limit the claims table states, on the
method the report recommends (claim 3: the normalised adaptive law); the paper's own law is
checked as reported. Measured figures are recorded with the `worst` fixture: `pytest
--report-errors` prints them.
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
    for law in ("normalised", "adaptive"):
        worst(f"claim 3 max offset from 1 s cm clean {key} {law}", m[f"point_{law}_max_offset_cm"])
        assert m[f"point_{law}_max_offset_cm"] <= 1.0
        assert abs(m[f"point_{law}_end_offset_cm"]) <= 0.5


def test_claim3_kI200_within_3cm_clean_with_the_normalised_law(rep, worst):
    """K_I = 200 (clean): the normalised law meets 3 cm; the paper's ratio law, biased by the
    observer's noise on F_n, is reported as measured (and the report says why)."""
    m = r1(rep, "clean", "momentum200")
    worst("claim 3 max offset cm clean K_I=200 normalised", m["point_normalised_max_offset_cm"])
    assert m["point_normalised_max_offset_cm"] <= 3.0
    assert abs(m["point_normalised_end_offset_cm"]) <= 0.5
    # The paper's law: the bias of μ/F_n (≥ 1 cm at the end of the hold here).
    assert m["point_adaptive_end_offset_cm"] > 1.0
    claim = next(c for c in rep.claims if c.key == "3")
    assert claim.holds
    paper_law = [c for c in claim.checks if "paper's law" in c.name and "K_I=200 (clean)" in c.name]
    assert paper_law and all(c.limit is None for c in paper_law)
    assert paper_law[0].value == m["point_adaptive_max_offset_cm"]
    assert any("E[1/F]" in n for n in claim.notes)


@pytest.mark.parametrize("key", ["error", "momentum50", "momentum200"])
def test_claim3_paper_like_within_5cm_and_offset_reported(rep, key):
    m = r1(rep, "paper", key)
    assert m["point_normalised_max_offset_cm"] <= 5.0
    assert math.isfinite(m["point_normalised_end_offset_cm"])
    assert math.isfinite(m["point_adaptive_max_offset_cm"])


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
    # The paper's K_C with either residual: the reaction filter's stability bound admits it.
    bound = phri.max_stable_kc(
        phri.PlanarArm.default(), observer_gain=200.0, dt=0.001, reaction_filter=20.0
    )
    assert bound > 5.0 / 0.8
    assert m["kc"] == 5.0


def test_claim5_momentum_reaction_returns_within_1s(rep, worst):
    v = rep.experiment2["clean/momentum"].metrics["return_time_s"]
    worst("claim 5 return time s momentum", v)
    assert v <= 1.0


def test_claim5_error_reaction_returns_within_3_5s_with_one_detection(rep):
    m = rep.experiment2["clean/error"].metrics
    assert m["return_time_s"] <= 3.5
    assert m["detections"] == 1  # no toggling between the solved and the raw residual


@pytest.mark.parametrize("setup", ["clean", "paper"])
def test_claim5_one_engagement_per_press_and_ripple(rep, worst, setup):
    """Finding: the momentum reaction released and re-engaged >100 times per press. Now one
    engagement per press with either residual, and the force ripple over the hold within 3×
    the error-based reaction's."""
    e = rep.experiment2[f"{setup}/error"].metrics
    mo = rep.experiment2[f"{setup}/momentum"].metrics
    for m in (e, mo):
        assert m["detections"] == 1, m["detections"]
        assert m["engaged"]
        assert m["hold_detections"] == 0
    ratio = mo["force_std_n"] / e["force_std_n"]
    worst(f"claim 5 ripple ratio {setup}", ratio)
    assert ratio <= 3.0
    assert mo["force_std_n"] < 1.0  # was 2.58 N paper-like with the unfiltered reaction


@pytest.mark.parametrize(("setup", "limit"), [("clean", 10.0), ("paper", 15.0)])
@pytest.mark.parametrize("residual", ["error", "momentum"])
def test_claim5_force_follows_during_the_reaction(rep, worst, setup, limit, residual):
    """Paper Fig. 14: the estimate the reaction acts on against the force sensor, every tick
    in contact with the reaction engaged."""
    m = rep.experiment2[f"{setup}/{residual}"].metrics
    worst(f"Fig. 14 force RMSE % {setup} {residual}", m["force_rmse_reaction_pct"])
    assert m["force_rmse_reaction_pct"] <= limit
    assert m["force_corr_reaction"] >= 0.9


def test_reaction_estimate_is_recomputed_from_the_log(rep):
    """The estimate the reaction acted on, and the controller's own contact estimate on it,
    are recomputed exactly from the logged residual and detections (`reaction_estimate`)."""
    for key in ("clean/momentum", "paper/error"):
        res = rep.experiment2[key]
        det = np.asarray(res.log.detected, bool)
        off = res.estimates["adaptive"]
        np.testing.assert_allclose(off.force[det], np.asarray(res.log.est_force)[det], atol=1e-9)
        np.testing.assert_allclose(
            off.distance[det], np.asarray(res.log.est_distance)[det], atol=1e-12
        )
    # Without a filter (or with the error residual) the estimate is the residual itself.
    r = np.ones((4, 2))
    assert experiments.reaction_estimate(r, np.ones(4, bool), "momentum", 0.0, 1e-3) is r
    tau_bar = experiments.reaction_estimate(r, np.ones(4, bool), "momentum", 20.0, 1e-3)
    a = 1.0 - math.exp(-20.0 * 1e-3)
    np.testing.assert_allclose(tau_bar[:, 0], [0.0, a, a + a * (1 - a), 1 - (1 - a) ** 3])
    with pytest.raises(PhriError, match="reaction_filter"):
        phri._core.replay_reaction_estimate(r, np.ones(4, bool), -1.0)
    with pytest.raises(PhriError, match="detected"):
        phri._core.replay_reaction_estimate(r, np.ones(3, bool), 20.0)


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
        "momentum10": 0,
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


def test_claim1_matched_bandwidth_row(rep):
    """At K_I = 10 (the error residual's bandwidth) the observer is about as smooth and as
    accurate as the error residual (paper-like), and detects far sooner."""
    for setup in ("paper",):
        m = r1(rep, setup, "momentum10")
        assert all(0.5 < v < 1.2 for v in m["std_ratio_error"]), m["std_ratio_error"]
        assert all(0.5 < v < 2.0 for v in m["error_std_ratio_error"]), m["error_std_ratio_error"]
        assert m["detection_delay_ms"] < 0.5 * r1(rep, setup, "error")["detection_delay_ms"]
    for key in ("momentum200", "momentum50"):
        m = r1(rep, "paper", key)
        assert all(math.isfinite(v) for v in m["std_ratio_error_whole_hold"])
    claim = next(c for c in rep.claims if c.key == "1")
    assert any("matched bandwidth" in c.name for c in claim.checks)
    assert any("Window:" in n for n in claim.notes) and any("Trade-off" in n for n in claim.notes)


def test_calibration_is_out_of_sample(rep):
    """The thresholds come from runs the experiments never replay: another noise seed and static
    holds away from the experiment pose; their sensor signals differ from Experiment 1's."""
    exp_pose = tuple(sim.EXPERIMENT_POSE)
    for name in ("clean", "paper"):
        cal = rep.calibrations[name]
        assert cal.seed != 0 and cal.seed != 1  # the experiments' and the validation's seeds
        assert cal.hold_poses and all(
            max(abs(a - b) for a, b in zip(p, exp_pose, strict=True)) > 0.1 for p in cal.hold_poses
        )
        q_cal = np.asarray(cal.log.q_meas)[:600]
        q_exp = np.asarray(rep.experiment1[name].log.q_meas)[:600]
        assert not np.array_equal(q_cal, q_exp)
    meta = rep.metrics()["calibration"]["paper"]
    assert meta["seed"] == rep.calibrations["paper"].seed and meta["hold_poses_rad"]


def test_vs_the_paper_follows_the_verdicts(rep):
    """The "vs the paper" text is the verdict of the measured checks, not fixed text."""
    import copy

    claim = copy.deepcopy(next(c for c in rep.claims if c.key == "5"))
    assert claim.paper.startswith("Agrees") == claim.holds
    claim.checks[0] = experiments.Check("a failing check", 2.0, 1.0)
    assert not claim.holds and claim.paper.startswith("Disagrees on 1 of")
    assert "a failing check" in claim.paper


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
    for key in ("clean/error", "paper/momentum"):
        res2 = rep.experiment2[key]
        path2 = res2.log.save(tmp_path / "e2.npz")
        # The momentum reaction's τ̄ is recomputed from the log and its reaction_filter.
        assert experiments.analyse_experiment_2(sim.load(path2)).metrics == res2.metrics, key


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


# ================================================================================== robustness
def test_robustness_covers_every_case_and_metric(rep):
    for setup in ("clean", "paper"):
        res = rep.robustness[setup]
        cases = {r["case"] for r in res.rows}
        assert cases == {c.name for c in experiments.CASES}
        for r in res.rows:
            assert r["false_alarms_per_hour"] >= 0.0
            if r["detection_delay_ms"] is not None:
                assert all(
                    math.isfinite(r[k])
                    for k in (
                        "force_error_pct",
                        "force_vector_error_pct",
                        "force_normal_error_pct",
                        "point_max_cm",
                        "point_end_cm",
                    )
                )
                # The 3-link arm's last link (k = 2) is judged on the full vector, link 2 of
                # the two-link arm (k = 1, normal force only) on the normal component.
                want = "vector" if r["family"] == "3-link arm" else "normal"
                assert r["force_compared"] == want
                assert r["force_error_pct"] == r[f"force_{want}_error_pct"]
        # The breaks follow from the rows: the first case (smallest |value|) that breaks.
        for family, per in res.breaks.items():
            for key, first in per.items():
                rows = [r for r in res.rows if r["family"] == family and r["residual"] == key]
                broken = sorted((r for r in rows if r["breaks"]), key=lambda r: abs(r["value"]))
                if broken:
                    assert first.startswith(broken[0]["label"]), (first, broken[0])
                    assert all(reason in first for reason in broken[0]["reasons"])
                else:
                    assert first is None
    assert "robustness" in rep.metrics()


def test_robustness_nominal_case_is_experiment_1(rep):
    """The +0 % mismatch case is Experiment 1 itself: the same world, seed and thresholds."""
    for setup in ("clean", "paper"):
        nominal = [r for r in rep.robustness[setup].rows if r["case"] == "mismatch +0%"]
        for r in nominal:
            m = r1(rep, setup, r["residual"])
            assert r["detection_delay_ms"] == m["detection_delay_ms"]
            assert r["force_magnitude_rmse_pct"] == pytest.approx(m["force_rmse_pct"], rel=1e-12)
            assert r["point_max_cm"] == m["point_normalised_max_offset_cm"]


def test_robustness_hand_friction_gives_its_tangential_force(rep):
    """The sliding hand with friction μ pushes with a tangential force of μ × the normal one
    (its rotation is locked: a free circle would roll and leave none)."""
    for r in rep.robustness["clean"].rows:
        if r["family"] in ("hand friction", "3-link arm"):
            assert r["tangential_ratio"] == pytest.approx(r["value"], abs=0.03), r


def test_robustness_k_at_least_2_estimates_the_tangential_force(rep):
    """μ = 0.5, sliding (clean): the two-link estimator (normal-force premise) reads the
    tangential force as a shift of the point; on the last link of a 3-link arm (k = 2) the full
    force vector is estimated and the point holds."""
    rows = rep.robustness["clean"].rows

    def point(family, key):
        (r,) = [
            x for x in rows if x["family"] == family and x["value"] == 0.5 and x["residual"] == key
        ]
        return r["point_max_cm"]

    for key in ("error", "momentum50"):
        assert point("hand friction", key) > 4.0
        assert point("3-link arm", key) < 2.0


def test_robustness_force_vector_error_shows_the_tangential_force(rep):
    """μ = 0.5, sliding (clean), error residual: on the two-link arm the normal-force estimate
    leaves out μ F_n, so the vector error is at least the tangential share (~μ/√(1 + μ²) of the
    peak, 45 %); on the 3-link arm's last link the full vector is estimated (a few %)."""
    rows = rep.robustness["clean"].rows

    def row(family):
        (r,) = [
            x
            for x in rows
            if x["family"] == family and x["value"] == 0.5 and x["residual"] == "error"
        ]
        return r

    assert row("hand friction")["force_vector_error_pct"] > 35.0
    assert row("3-link arm")["force_vector_error_pct"] < 5.0


def test_robustness_force_is_the_same_for_both_adaptive_laws(rep):
    """The force the robustness table judges is the ratio law's; the normalised law changes
    only the point, so its force is the same (k = 1 and k = 2)."""
    for stem in ("press_hand_mu0.5", "press_3links_mu0.5"):
        res = experiments.analyse_experiment_1(rep.robustness["clean"].logs[stem])
        for key, est in res.estimates.items():
            np.testing.assert_allclose(
                est["normalised"].force, est["adaptive"].force, rtol=0, atol=1e-9, err_msg=key
            )


def test_analysis_with_fewer_estimates_keeps_the_others_metrics(rep):
    """`analyse_experiment_1(estimates=...)` (the robustness cases run two of the three
    estimates) gives the same numbers for what it runs and leaves the others out."""
    from phri.experiments.exp1 import analyse_experiment_1

    full = rep.experiment1["paper"]
    part = analyse_experiment_1(full.log, estimates=("normalised",))
    for key, m in part.metrics["residuals"].items():
        ref = full.metrics["residuals"][key]
        assert set(part.estimates[key]) == {"adaptive", "normalised"}
        assert not any(k.startswith(("point_direct", "moment_direct")) for k in m), key
        assert m == {k: v for k, v in ref.items() if k in m}, key
        assert len(m) == len(ref) - sum(
            k.startswith(("point_direct", "moment_direct")) for k in ref
        ), key
    with pytest.raises(PhriError, match="estimates"):
        analyse_experiment_1(full.log, estimates=("sideways",))


def test_a_residual_name_experiment_1_does_not_know_is_refused_before_any_run():
    from phri.experiments import experiment_1

    for residuals in (("nope",), ("error", "momentun50"), ()):
        with pytest.raises(PhriError, match="residuals"):
            # a calibration of 1000 s would take minutes: the name is refused first
            experiment_1(residuals=residuals, calibration_duration=1000.0)
