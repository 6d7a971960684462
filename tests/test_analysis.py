"""`phri.analysis.analyze`, `phri analyze` and `phri sim export`: the round trip through every
format gives the in-memory log's detections and estimates; identification on simulated free
motion with a hidden mismatch lowers the residual and the false alarms; the shipped sample
analyses in seconds; bad logs are one line and exit status 2. `pytest --report-errors`
prints the figures."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time

import numpy as np
import phri
import pytest
from phri import io, sim
from phri.analysis import analyze
from phri.cli import main
from test_identify import ARM, LIMITS


@pytest.fixture(scope="module")
def contact_log() -> io.RobotLog:
    """A press on a holding arm, paper-like sensors, LuGre friction (the sample's run with
    another seed and a shorter hold)."""
    from phri.analysis.sample import sample_scenario

    scenario = sample_scenario()
    hand = dataclasses.replace(scenario.hand, hold_time=0.8)
    scenario = scenario.replace(hand=hand, duration=scenario.duration - 0.7, seed=2)
    return io.RobotLog.from_sim(sim.run(scenario))


def test_analysis_of_a_press_finds_it(contact_log, worst):
    res = analyze(contact_log, ARM)
    assert res.used == "nominal" and res.identification is None
    tr = res.truth
    assert tr["detected"] == 1 and tr["missed"] == 0 and tr["false_detections"] == 0
    c = tr["contacts"][0]
    assert c["isolated_link"] == 1 == c["link"]
    worst("analyze: press, detection delay (s)", abs(c["delay"]))
    assert abs(c["delay"]) < 0.1
    worst(
        "analyze: press, force error RMS / measured RMS",
        tr["force_error_rms"] / tr["force_measured_rms"],
    )
    assert tr["force_error_rms"] < 0.3 * tr["force_measured_rms"]
    # The metrics are JSON (no NaN, no numpy).
    json.dumps(res.metrics(), allow_nan=False)


@pytest.mark.parametrize("name", ["log.csv", "log.parquet", "bag_sqlite3", "bag_mcap"])
def test_round_trip_gives_the_same_detections_and_estimates(tmp_path, contact_log, name, worst):
    """Written, read back and analysed with the same calibration window: the same detections
    (times and links) and estimates. CSV and Parquet are exact; a bag's time stamps are whole
    nanoseconds from the first sample."""
    window = (0.0, 1.2)
    ref = analyze(contact_log, ARM, window=window)
    path = tmp_path / name
    if name.startswith("bag"):
        io.write_bag(contact_log, path, storage=name.split("_")[1])
        back = io.read_log(path, force_topic="/contact_wrench")
    else:
        io.write_log(contact_log, path)
        back = io.read_log(path, n=2)
    res = analyze(back, ARM, window=window)
    assert len(res.detections) == len(ref.detections) >= 1
    for d, e in zip(res.detections, ref.detections, strict=True):
        assert d.link == e.link and abs(d.start - e.start) < 1e-9 and abs(d.end - e.end) < 1e-9
    a, b = ref.run.replay, res.run.replay
    assert np.array_equal(a["active"], b["active"]) and np.array_equal(a["link"], b["link"])
    d_force = float(np.abs(a["est_force"] - b["est_force"]).max())
    d_r = float(np.abs(ref.run.r - res.run.r).max())
    worst(f"round trip {name}: max |Δ estimated force| (N)", d_force)
    worst(f"round trip {name}: max |Δ residual| (N·m)", d_r)
    if name.endswith((".csv", ".parquet")):
        assert d_force == 0.0 and d_r == 0.0
    else:
        assert d_force < 1e-6 and d_r < 1e-6


def free_motion_with_mismatch(seed: int = 0) -> tuple[io.RobotLog, float]:
    """Simulated free motion in a world with every mass and inertia off by up to ±20 % (drawn
    as tests/test_identify.py draws them), LuGre friction, paper-like sensors: an exciting
    Fourier trajectory (the identification and calibration window), a 1 s minimum-jerk move,
    then 10 s of the package's validation sinusoid, its amplitude ramped in over 1 s."""
    rng = np.random.default_rng(1000 + seed)
    mm = tuple(float(x) for x in rng.uniform(0.8, 1.2, 2))
    mi = tuple(float(x) for x in rng.uniform(0.8, 1.2, 2))
    a = phri.fourier_trajectory(ARM, **LIMITS, seed=seed)
    dt = a.dt
    v = sim.TRAJECTORIES["validation"]
    move = sim.min_jerk(np.arange(round(1.0 / dt)) * dt, a.q[-1], v.offset, 0.0, 1.0)
    tv = np.arange(round(10.0 / dt)) * dt
    s, ds, dds = (x[:, :1] for x in sim.min_jerk(tv, [0.0], [1.0], 0.0, 1.0))
    qs, qds, qdds = sim.sinusoid(tv, v.offset, v.amplitude, v.omega, v.phase)
    dq = qs - np.asarray(v.offset)
    ramp = (v.offset + s * dq, ds * dq + s * qds, dds * dq + 2 * ds * qds + s * qdds)
    ref = tuple(np.concatenate(parts) for parts in zip((a.q, a.qd, a.qdd), move, ramp, strict=True))
    scenario = sim.Scenario(
        name="free motion, hidden mismatch",
        duration=len(ref[0]) * dt,
        seed=seed,
        world=sim.WorldConfig(mismatch_mass=mm, mismatch_inertia=mi),
        friction=sim.friction_preset("lugre"),
        sensors=sim.sensor_preset("paper"),
        controller=sim.ControllerConfig(residual="momentum", threshold=1e9),
        initial_q=tuple(ref[0][0]),
        initial_qd=(0.0, 0.0),
    )
    log = sim.Simulation(scenario).run(reference=ref)
    return io.RobotLog.from_sim(log), len(a.t) * dt


def test_identify_end_to_end_through_the_command_line(tmp_path, worst, capsys):
    """`phri analyze LOG --robot ROBOT --identify`: ≥ 5× less free-motion residual RMS with
    the identified model and friction than with the nominal model, and fewer false alarms at
    the thresholds each calibrates on the window."""
    log, window = free_motion_with_mismatch(0)
    path = io.write_parquet(log, tmp_path / "free.parquet")
    robot = tmp_path / "robot.toml"
    robot.write_text("[robot]\nlengths = [0.5, 0.4]\nmasses = [8.0, 3.0]\n")
    out = tmp_path / "report"
    code = main(
        [
            "analyze",
            str(path),
            "--robot",
            str(robot),
            "--identify",
            "--window",
            f"0:{window}",
            "--out",
            str(out),
        ]
    )
    assert code == 0, capsys.readouterr().err
    m = json.loads((out / "metrics.json").read_text())
    assert (out / "figures" / "identification.png").is_file()
    gain = m["identification_gain"]
    for j, ratio in enumerate(gain["residual_rms_ratio"]):
        worst(
            f"analyze --identify: residual RMS nominal / identified, joint {j} (inverse)", 1 / ratio
        )
    assert min(gain["residual_rms_ratio"]) >= 5.0, gain
    rate, false = gain["above_threshold_rate"], gain["false_detections"]
    worst("analyze --identify: above-threshold rate, nominal", rate["nominal"])
    worst("analyze --identify: above-threshold rate, identified", rate["identified"])
    worst("analyze --identify: false detections, nominal", false["nominal"])
    worst("analyze --identify: false detections, identified", false["identified"])
    assert rate["identified"] <= rate["nominal"] and false["identified"] <= false["nominal"]
    assert rate["identified"] < rate["nominal"] or false["identified"] < false["nominal"]
    assert m["runs"]["nominal"]["calibration"]["evaluated_seconds"] > 9.0
    ident = m["identification"]
    assert set(ident["base_parameters"]) == {"diag[0]", "diag[1]", "G[1]"}
    assert ident["condition_number"] < 10.0


def test_the_sample_analyses_in_seconds(tmp_path, worst):
    """`phri analyze sample` as a user runs it (a new interpreter: imports included)."""
    out = tmp_path / "sample"
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "phri", "analyze", "sample", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - t0
    assert done.returncode == 0, done.stderr
    worst("phri analyze sample: wall time (s)", wall)
    assert wall < 10.0
    for name in ("report.md", "report.html", "metrics.json", "figures/residuals.png"):
        assert (out / name).is_file()
    m = json.loads((out / "metrics.json").read_text())
    assert m["truth"]["detected"] == 1 and m["truth"]["missed"] == 0


def _run(args: list[str], capsys) -> tuple[int, str]:
    code = main(args)
    return code, capsys.readouterr().err


def test_bad_logs_are_one_line_and_exit_2(tmp_path, capsys):
    robot = tmp_path / "robot.toml"
    robot.write_text("[robot]\n")
    cases = {
        "missing.csv": ("t,q0,q1,tau0\n0,0,0,0\n0.001,0,0,0\n", r"no column 'tau1' for tau"),
        "backwards.csv": (
            "t,q0,q1,tau0,tau1\n0,0,0,0,0\n0.002,0,0,0,0\n0.001,0,0,0,0\n",
            r"time (column 't') goes backwards at row 2",
        ),
        "nan.csv": (
            "t,q0,q1,tau0,tau1\n0,0,0,0,0\n0.001,nan,0,0,0\n",
            r"column 'q0' is NaN at row 1",
        ),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        code, err = _run(["analyze", str(tmp_path / name), "--robot", str(robot)], capsys)
        assert code == 2 and err.count("\n") == 1 and message in err, err
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    string = store.types["std_msgs/msg/String"]
    with Writer(tmp_path / "chatter", version=9) as w:
        c = w.add_connection("/chatter", string.__msgtype__, typestore=store)
        w.write(c, 1, store.serialize_cdr(string(data="hi"), string.__msgtype__))
    code, err = _run(["analyze", str(tmp_path / "chatter"), "--robot", str(robot)], capsys)
    assert code == 2 and err.count("\n") == 1 and "no sensor_msgs/JointState topic" in err
    # Options out of range and a log without its torque convention.
    (tmp_path / "plain.csv").write_text(
        "t,q0,q1,tau0,tau1\n" + "\n".join(f"{k * 1e-3},0,0,0,0" for k in range(3000)) + "\n"
    )
    for args, message in [
        (["--gain", "-1"], "--gain: must be > 0"),
        (["--window", "2:1"], "--window: expected START:END with 0 ≤ START < END"),
        ([], "does not say what its torque samples mean"),
        (
            ["--torque", "held", "--window", "5:9"],
            "calibration window: [5, 9] s is not inside the log",
        ),
    ]:
        with pytest.raises(SystemExit) if message.startswith("--") else _nothing():
            code, err = _run(
                ["analyze", str(tmp_path / "plain.csv"), "--robot", str(robot), *args], capsys
            )
            assert code == 2 and err.count("\n") == 1 and message in err, err
        if message.startswith("--"):
            assert message in capsys.readouterr().err
    code, err = _run(["analyze", str(tmp_path / "plain.csv")], capsys)
    assert code == 2 and "--robot: required" in err


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_sim_export_writes_every_format(tmp_path, capsys):
    for target in ("run.csv.gz", "run.parquet", "bag"):
        code, err = _run(["sim", "export", "held-contact", "--to", str(tmp_path / target)], capsys)
        assert code == 0, err
        log = io.read_log(tmp_path / target, n=2)
        assert log.torque == "held" and log.n == 2 and len(log) > 1000
    code, err = _run(["sim", "export", "held-contact", "--to", str(tmp_path / "run.txt")], capsys)
    assert code == 2 and "unknown log format" in err
    code, err = _run(["sim", "export", "nothing", "--to", str(tmp_path / "x.csv")], capsys)
    assert code == 2 and "expected a scenario .toml file or one of" in err
