"""phri.safety.collisions: collision scenarios, their metrics, and the reactions compared.

The acceptance figures: a free hand hit by the second link at 0.5 m/s is detected within
10 ms and isolated on link 1; without a reaction the arm pushes it past the hand's 140 N
quasi-static limit, with the paper's reaction or the reflex the peak stays below it; in the
clamping case "stop" keeps pressing while the paper's reaction and the reflex let go.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import phri
import pytest
from phri import PhriError
from phri.safety import collisions as col

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def hand_runs() -> dict[str, col.CaseResult]:
    return {r.case.reaction: r for r in col.compare_reactions(col.hand_collision())}


@pytest.fixture(scope="module")
def clamp_runs() -> dict[str, col.CaseResult]:
    reactions = ("none", "stop", "strategy", "reflex")
    return {r.case.reaction: r for r in col.compare_reactions(col.clamping(), reactions)}


def test_hand_at_half_a_metre_per_second_is_detected_fast_on_the_right_link(hand_runs) -> None:
    for reaction, r in hand_runs.items():
        m = r.metrics
        assert m["contact"] and m["true_link"] == 1, reaction
        assert m["detected"] and m["detection_delay_ms"] <= 10.0, (reaction, m)
        assert m["isolation_correct"], (reaction, m["isolated_link"])
        assert m["false_alarms"] == 0
        assert m["impact_speed_m_s"] == pytest.approx(0.5, rel=0.1)


def test_paper_reaction_and_reflex_stay_below_the_hand_limit_where_no_reaction_does_not(
    hand_runs,
) -> None:
    limit = phri.safety.default_limits()["hand"].quasi_static_force_n
    assert hand_runs["none"].metrics["peak_force_n"] > limit
    assert not hand_runs["none"].metrics["iso_passed"]
    for reaction in ("strategy", "reflex"):
        m = hand_runs[reaction].metrics
        assert m["peak_force_n"] < limit, (reaction, m["peak_force_n"])
        assert m["iso_passed"]
        assert m["impulse_ns"] < 0.5 * hand_runs["none"].metrics["impulse_ns"]


def test_clamping_stop_keeps_pressing_strategy_and_reflex_release(clamp_runs) -> None:
    none, stop = clamp_runs["none"].metrics, clamp_runs["stop"].metrics
    assert none["hold_force_n"] > 30.0  # the task presses through its dwell
    # stop: latched at the detection; still pressing at the end of the run (after the task
    # would have retreated), never free
    assert stop["final_force_n"] > 1.0 and math.isnan(stop["time_to_separation_s"])
    for reaction in ("strategy", "reflex"):
        m = clamp_runs[reaction].metrics
        assert m["final_force_n"] == 0.0, reaction
        assert math.isfinite(m["time_to_separation_s"]), reaction
    assert clamp_runs["reflex"].metrics["time_to_separation_s"] < 0.1
    assert clamp_runs["strategy"].metrics["hold_force_n"] < 0.5 * none["hold_force_n"]


def test_reference_meets_the_part_at_the_requested_speed() -> None:
    case = col.hand_collision(speed_m_s=0.3, distance_m=0.25)
    b = col.build_case(case)
    q_d, qd_d, _ = b.reference
    k = round(b.t_contact_s / 1e-3)
    arm = phri.PlanarArm.default()
    jac = arm.point_jacobian(q_d[k], 1, 0.25)[:2]
    theta = q_d[k].sum()
    normal = np.array([-np.sin(theta), np.cos(theta)])
    assert abs(normal @ jac @ qd_d[k]) == pytest.approx(0.3, rel=2e-3)
    assert b.stiffness_n_per_m == pytest.approx(1 / (1 / 75_000 + 1 / 3_000))
    assert col.build_case(replace(case, clamped=True)).stiffness_n_per_m == 75_000.0


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"part": "knee"}, "unknown body part"),
        ({"reaction": "dodge"}, "reaction"),
        ({"link": 2}, "links 0 and 1"),
        ({"distance_m": 0.45}, "distance_m"),
        ({"speed_m_s": 0.0}, "speed_m_s"),
        (
            {"part": "chest", "link": 0, "distance_m": 0.45, "elbow_rad": 1.5, "runup_rad": 0.2},
            "overlaps",
        ),
    ],
)
def test_bad_cases_are_refused_by_name(changes, match) -> None:
    with pytest.raises(PhriError, match=match):
        col.build_case(col.hand_collision(**changes))


def _fake_log(force: np.ndarray, detected: np.ndarray, link: int = 1):
    from phri.sim import Log, free_motion

    t = force.size
    contact_link = np.where(force > 0, link, -1)
    signals = {
        "time": np.arange(t) * 1e-3,
        "contact_normal_force": force,
        "contact_link": contact_link,
        "contact_distance": np.full(t, 0.2),
        "detected": detected,
        "detected_link": np.where(detected, link, -1),
        "contact": detected,
        "q_true": np.tile([0.0, 0.6], (t, 1)),
        "qd_true": np.tile([1.0, 0.0], (t, 1)),
    }
    return Log(signals, {"dt": 1e-3, "scenario": free_motion(1.0).to_dict()})


def test_metrics_of_a_known_force_history() -> None:
    f = np.zeros(1000)
    f[100:300] = 50.0  # 0.2 s at 50 N from t = 0.1 s
    det = np.zeros(1000, bool)
    det[20:25] = True  # a false alarm before the contact
    det[104:400] = True  # detected 4 ms after the first contact
    m = col.collision_metrics(_fake_log(f, det), region="hand")
    assert m["first_contact_s"] == pytest.approx(0.1)
    assert m["detection_delay_ms"] == pytest.approx(4.0)
    assert m["false_alarms"] == 1 and m["free_time_s"] == pytest.approx(0.095)
    assert m["isolation_correct"] and m["true_link"] == 1
    assert m["peak_force_n"] == 50.0 and m["mean_force_n"] == 50.0
    assert m["impulse_ns"] == pytest.approx(10.0)
    assert m["contact_duration_s"] == pytest.approx(0.2)
    assert m["time_to_separation_s"] == pytest.approx(0.2)
    assert m["final_force_n"] == 0.0 and m["iso_passed"]
    assert m["impact_speed_m_s"] == pytest.approx(0.5 * np.cos(0.6) + 0.2)


def test_metrics_without_contact_count_every_detection_as_false_alarm() -> None:
    det = np.zeros(500, bool)
    det[50:60] = det[200:210] = True
    m = col.collision_metrics(_fake_log(np.zeros(500), det), region="chest")
    assert not m["contact"] and m["false_alarms"] == 2 and m["free_time_s"] == 0.5
    assert math.isnan(m["detection_delay_ms"]) and m["iso_passed"]


def test_metrics_with_the_run_scenario_are_those_parsed_from_the_log(clamp_runs) -> None:
    r = clamp_runs["stop"]
    log = col.run_case(r.case, keep_log=True).log
    kw = dict(region="hand", clamped=True, centre=r.built.centre_m, radius_m=r.built.radius_m)
    parsed = col.collision_metrics(log, **kw)
    given = col.collision_metrics(log, **kw, scenario=r.built.scenario)
    assert parsed["contact"] and math.isfinite(parsed["torque_ratio"])
    assert math.isfinite(parsed["max_penetration_m"])
    assert json.dumps(given, sort_keys=True) == json.dumps(parsed, sort_keys=True)


def test_contact_level_flag_rises_no_later_than_the_detection() -> None:
    case = col.hand_collision(
        reaction="stop", controller=(("contact_threshold", (0.5, 0.1)),), dwell_s=0.2
    )
    m = col.run_case(case).metrics
    assert m["contact_flag_delay_ms"] <= m["detection_delay_ms"]


def test_cli_collide_writes_metrics_logs_and_plot(tmp_path, capsys) -> None:
    from phri.cli import main

    out = tmp_path / "c"
    assert main(["collide", "--reaction", "none,reflex", "--speed", "0.3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "reflex" in text and "ISO/TS 15066 limits for hand" in text
    data = json.loads((out / "metrics.json").read_text())
    assert set(data["runs"]) == {"none", "reflex"} and data["case"]["speed_m_s"] == 0.3
    assert (out / "forces.png").stat().st_size > 0 and (out / "collide_none.npz").exists()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["collide", "--reaction", "dodge"], "phri collide: error: --reaction"),
        (["collide", "--limits", "/nonexistent.json"], "phri collide: error: /nonexistent.json"),
        (["collide", "--distance", "0.45"], "phri collide: error: --distance"),
    ],
)
def test_cli_collide_errors_are_one_line(argv, match, capsys) -> None:
    from phri.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(match), err


def test_cli_help_has_examples(capsys) -> None:
    from phri.cli import main

    for cmd in ("collide", "sweep"):
        with pytest.raises(SystemExit) as info:
            main([cmd, "--help"])
        assert info.value.code == 0
        assert "examples:" in capsys.readouterr().out


def test_recommended_reaction_lets_a_clamped_hand_go_with_one_contact() -> None:
    """`phri collide --case clamping`: the recommended reaction stays within the hand's 140 N and
    below no reaction, touches the hand once and leaves it free."""
    runs = {
        r.case.reaction: r.metrics
        for r in col.compare_reactions(col.clamping(), ("none", col.RECOMMENDED_REACTION))
    }
    none, rec = runs["none"], runs[col.RECOMMENDED_REACTION]
    limit = phri.safety.default_limits()["hand"].quasi_static_force_n
    assert rec["peak_force_n"] <= limit < none["peak_force_n"]
    assert rec["peak_force_after_n"] < none["peak_force_after_n"]
    assert rec["contacts"] == 1
    assert rec["final_force_n"] == 0.0 and rec["time_to_separation_s"] < 0.1


def test_contact_count_separates_bounces_by_the_gap() -> None:
    dt = 1e-3
    c = np.zeros(100, dtype=bool)
    c[10:20] = c[22:30] = True  # a 2 ms gap: the same contact
    assert col.contact_count(c, dt) == 1
    c[40:50] = True  # after 10 ms free: a second contact
    assert col.contact_count(c, dt) == 2
    assert col.contact_count(np.zeros(5, dtype=bool), dt) == 0
    # With forces: a light touch after the impact (a part resting on a stopped arm) is no impact.
    f = np.where(c, 30.0, 0.0)
    f[40:50] = 0.5
    assert col.contact_count(c, dt, f) == 1
    f[45] = col.REIMPACT_FORCE_N
    assert col.contact_count(c, dt, f) == 2


def test_benchmark_judges_each_reaction_against_no_reaction() -> None:
    """A small grid of the benchmark: the recommended reaction passes, makes one contact per
    collision and never exceeds "none"; "none" keeps pressing the clamped hand and fails."""
    rows = col.collision_benchmark(
        parts=("hand",), speeds=(0.25,), reactions=("none", "strategy", col.RECOMMENDED_REACTION)
    )
    assert len(rows) == 6
    by = {(r["reaction"], r["clamped_case"]): r for r in rows}
    for clamped in (False, True):
        rec = by[(col.RECOMMENDED_REACTION, clamped)]
        assert rec["benchmark_pass"] and not rec["worse_than_none"], rec
        assert rec["contacts"] == 1
        assert not by[("none", clamped)]["benchmark_pass"]
        # The passive impact: the speed limit by the ISO/TS 15066 energy model.
        lim = phri.safety.default_limits()["hand"]
        assert rec["permissible_speed_m_s"] == pytest.approx(
            lim.permissible_speed(rec["robot_mass_kg"]), rel=1e-12
        )
        assert rec["robot_mass_kg"] > 0.0
    # The paper's strategy hammers the clamped hand.
    assert by[("strategy", True)]["contacts"] > 1
    impacts = col.first_impact_limits(rows)
    assert set(impacts) == {"hand_free", "hand_clamped"}
    for clamped in (False, True):
        none = by[("none", clamped)]
        e = impacts[f"hand_{'clamped' if clamped else 'free'}"]
        assert e["permissible_speed_m_s"] == none["permissible_speed_m_s"]
        assert e["measured_ok_up_to_m_s"] == (0.25 if none["first_impact_ok"] else None)
    summary = col.benchmark_summary(rows)
    assert summary[f"{col.RECOMMENDED_REACTION}_clamped"]["pass_rate"] == 1.0
    assert summary["none_clamped"]["pass_rate"] == 0.0


def test_cli_benchmark_refuses_options_of_one_case(capsys) -> None:
    from phri.cli import main

    assert main(["collide", "--benchmark", "--part", "hand"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--part" in err[0]


def test_the_contact_helpers_and_the_case_builders_refuse_bad_input_by_name() -> None:
    from phri.safety import transient_mask
    from phri.safety.collisions import clamping, contact_count, hand_collision

    contact = np.zeros(100, dtype=bool)
    contact[20:40] = True
    contact[70:80] = True
    assert contact_count(contact, 0.001) == 2
    assert contact_count(contact, 0.001, np.where(contact, 3.0, 0.0)) == 1  # re-impact < 5 N
    assert transient_mask(contact, 0.001, 0.005, 0.02).sum() == 10  # 5 ticks of each episode
    for call, name in (
        (lambda: contact_count(contact, float("nan")), "dt"),
        (lambda: contact_count(contact, -1.0), "dt"),
        (lambda: contact_count(contact, 0.001, np.ones(5)), "force"),
        (lambda: contact_count(contact, 0.001, gap_s=float("nan")), "gap_s"),
        (lambda: contact_count("abc", 0.001), "contact"),
        (lambda: transient_mask(contact, 0.0, 0.5, 0.02), "dt"),
        (lambda: transient_mask(contact, 0.001, -0.5, 0.02), "window_s"),
        (lambda: transient_mask(np.zeros((3, 3), bool), 0.001, 0.5, 0.02), "contact"),
        (lambda: hand_collision(speed=0.2), "speed"),  # the field is speed_m_s
        (lambda: clamping(depth=0.01), "depth"),
    ):
        with pytest.raises(phri.PhriError, match=name):
            call()
    assert hand_collision(speed_m_s=0.2).speed_m_s == 0.2


@pytest.mark.parametrize("fn", ["benchmark_summary", "first_impact_limits"])
@pytest.mark.parametrize(
    "rows, index, field",
    [
        ([{"reaction": "none", "part": "hand"}], 0, "clamped_case"),
        ([{"kind": "collision", "status": "ok"}], 0, "reaction"),  # a sweep's row
        ([None], 0, None),
        ("rows", None, None),
        (5, None, None),
    ],
)
def test_benchmark_readers_refuse_rows_that_are_not_the_benchmarks(fn, rows, index, field):
    with pytest.raises(phri.PhriError, match=r"^rows") as err:
        getattr(col, fn)(rows)
    assert err.value.arg == "rows"
    assert err.value.index == index
    if field is not None:
        assert err.value.field == field


def test_benchmark_readers_take_no_rows():
    assert col.benchmark_summary([]) == {}
    assert col.first_impact_limits([]) == {}
