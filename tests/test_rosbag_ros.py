"""ROS conventions of phri's bags: a bag `phri sim export` wrote is read back by `phri analyze`
with no other option and gives the simulation's detections (MCAP file and sqlite3 directory);
its stamps, /tf_static and /robot_description; a wrench in a link or tip frame is rotated into
the base with the kinematics (checked against the rotation written out by hand), one in a frame
the robot does not name is refused by name."""

from __future__ import annotations

import json
import math

import numpy as np
import phri
import pytest
from phri import io, sim
from phri.cli import main

pytest.importorskip("rosbags")

#: 2026-01-31T12:00:00Z, ns since the Unix epoch.
STAMP = "2026-01-31T12:00:00Z"
STAMP_NS = 1_769_860_800 * 1_000_000_000


@pytest.fixture(scope="module")
def held_run():
    scenario = sim.held_contact()
    return scenario, sim.run(scenario)


def _onsets(detected: np.ndarray) -> np.ndarray:
    d = np.asarray(detected, dtype=np.int8)
    return np.flatnonzero(np.diff(d) == 1) + 1


@pytest.mark.parametrize("name", ["press.mcap", "press"])
def test_a_bag_phri_wrote_gives_the_simulations_detections(tmp_path, held_run, name, capsys):
    _, run = held_run
    bag = tmp_path / name
    assert main(["sim", "export", "held-contact", "--to", str(bag), "--stamp", STAMP]) == 0
    assert bag.is_file() == name.endswith(".mcap")
    out = tmp_path / "rep"
    assert main(["analyze", str(bag), "--out", str(out)]) == 0
    capsys.readouterr()
    metrics = json.loads((out / "metrics.json").read_text())
    got = metrics["detections"]

    t = run.time
    onsets = _onsets(run.detected)
    assert len(onsets) >= 1
    assert len(got) == len(onsets)
    dt = float(np.median(np.diff(t)))
    ends = np.flatnonzero(np.diff(np.asarray(run.detected, dtype=np.int8)) == -1)
    for k, end, d in zip(onsets, ends, got, strict=True):
        # judged at the recording controller's levels: the same samples, start and release
        assert abs(d["start"] - t[k]) <= dt + 1e-9, (d["start"], t[k])
        assert abs(d["end"] - t[end]) <= dt + 1e-9, (d["end"], t[end])
        assert d["link"] == int(run.detected_link[k])
    assert metrics["settings"]["levels"] == "recorded"
    assert "recorded the log" in metrics["calibration_window"]["how"]
    # the bag carries the window where its free part ends: the first true contact
    first = float(t[np.argmax(run.contact_link >= 0)])
    assert io.read_log(bag).meta["contact_free"] == [0.0, pytest.approx(first, abs=1e-9)]

    log = io.read_log(bag)
    # the force topic is found by itself and is the sensor's force, in phri's plane
    assert log.meta["force_topic"] == "/contact_wrench"
    np.testing.assert_allclose(log.force, run.contact_force, rtol=0, atol=1e-12)
    # stamps: the given start, not the Unix epoch
    assert log.meta["t0_ns"] == STAMP_NS
    np.testing.assert_allclose(log.t, t - t[0], rtol=0, atol=1e-9)


def test_the_bag_carries_tf_static_and_the_robot_description(tmp_path, held_run):
    from rosbags.highlevel import AnyReader

    scenario, _ = held_run
    bag = tmp_path / "press.mcap"
    assert main(["sim", "export", "held-contact", "--to", str(bag), "--stamp", STAMP]) == 0
    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics["/tf_static"] == "tf2_msgs/msg/TFMessage"
        assert topics["/robot_description"] == "std_msgs/msg/String"
        from rosbags.interfaces import QosDurability

        for c in reader.connections:  # latched, as ROS publishes them
            latched = c.topic in ("/tf_static", "/robot_description")
            durability = [p.durability for p in c.ext.offered_qos_profiles]
            assert (durability == [QosDurability.TRANSIENT_LOCAL]) == latched, c.topic
        (con,) = [c for c in reader.connections if c.topic == "/tf_static"]
        ((_, ns, raw),) = list(reader.messages(connections=[con]))
        tf = reader.deserialize(raw, con.msgtype).transforms[0]
        assert ns == STAMP_NS
        assert (tf.header.frame_id, tf.child_frame_id) == ("world", "base_link")
        assert tf.header.stamp.sec == STAMP_NS // 1_000_000_000
        assert tf.transform.rotation.w == 1.0
    robot = io.robot_from_description(io.read_robot_description(bag), source="bag", gravity=None)
    arm = scenario.robot.build()
    assert robot.is_identity
    for name in ("lengths", "masses", "com", "inertias"):
        np.testing.assert_allclose(getattr(robot.arm, name), getattr(arm, name), rtol=1e-12)
    assert robot.arm.gravity == arm.gravity == 0.0


def test_a_vertical_arm_maps_phris_y_to_the_urdfs_z():
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    text = io.urdf_text(arm)
    assert '<axis xyz="0 -1 0"/>' in text
    frames = io.RobotFrames(text, source="t")
    np.testing.assert_allclose(frames.plane, [[1, 0, 0], [0, 0, 1]], atol=1e-15)
    # a positive joint angle lifts the link from x towards z (up), as in phri's plane
    r = frames.rotation("link0", {"joint0": np.array([0.3])})[0]
    np.testing.assert_allclose(r @ [1, 0, 0], [math.cos(0.3), 0, math.sin(0.3)], atol=1e-15)


def _frames_bag(path, arm, q, forces, frame, description=True, urdf=None):
    """A bag of joint states `q` and wrenches `forces` (T, 3) in `frame`; the description is
    `urdf` (default `arm`'s)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    ty = store.types
    js_t, ws_t = ty["sensor_msgs/msg/JointState"], ty["geometry_msgs/msg/WrenchStamped"]
    vec, head, stamp = (
        ty["geometry_msgs/msg/Vector3"],
        ty["std_msgs/msg/Header"],
        ty["builtin_interfaces/msg/Time"],
    )
    start = STAMP_NS
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.set_custom_data("phri.torque", "held")
        if description:
            s_t = ty["std_msgs/msg/String"]
            c = w.add_connection("/robot_description", s_t.__msgtype__, typestore=store)
            text = urdf or io.urdf_text(arm)
            w.write(c, start, store.serialize_cdr(s_t(data=text), s_t.__msgtype__))
        js = w.add_connection("/joint_states", js_t.__msgtype__, typestore=store)
        ws = w.add_connection("/ft", ws_t.__msgtype__, typestore=store)
        for k in range(len(q)):
            ns = start + k * 1_000_000
            h = head(stamp=stamp(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")
            m = js_t(
                header=h,
                name=["joint0", "joint1"],
                position=np.ascontiguousarray(q[k]),
                velocity=np.zeros(2),
                effort=np.zeros(2),
            )
            w.write(js, ns, store.serialize_cdr(m, js_t.__msgtype__))
            hf = head(stamp=h.stamp, frame_id=frame)
            f = vec(x=float(forces[k, 0]), y=float(forces[k, 1]), z=float(forces[k, 2]))
            wr = ty["geometry_msgs/msg/Wrench"](force=f, torque=vec(x=0.0, y=0.0, z=0.0))
            w.write(ws, ns, store.serialize_cdr(ws_t(header=hf, wrench=wr), ws_t.__msgtype__))
    return path


@pytest.mark.parametrize("gravity", [9.81, 0.0])
@pytest.mark.parametrize(("frame", "turns"), [("base_link", 0), ("link0", 1), ("tip", 2)])
def test_a_wrench_in_a_link_frame_is_rotated_into_the_base(tmp_path, gravity, frame, turns):
    rng = np.random.default_rng(7)
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=gravity)
    n = 50
    q = np.column_stack([np.linspace(-1.0, 2.0, n), np.linspace(0.5, -2.5, n)])
    f_frame = rng.normal(size=(n, 3)) * 10.0
    bag = _frames_bag(tmp_path / "ft", arm, q, f_frame, frame)
    log = io.read_bag(bag)
    # the frame turns by the sum of the joint angles between it and the base; the plane is
    # (x, z) of the frame for a vertical arm (joints about −y), (x, y) for a horizontal one
    theta = q[:, :turns].sum(axis=1)
    a, b = (f_frame[:, 0], f_frame[:, 2]) if gravity > 0 else (f_frame[:, 0], f_frame[:, 1])
    expected = np.column_stack(
        [a * np.cos(theta) - b * np.sin(theta), a * np.sin(theta) + b * np.cos(theta)]
    )
    np.testing.assert_allclose(log.force, expected, rtol=0, atol=1e-12)
    # the same wrench written in the base frame reads back the same
    base3 = np.zeros((n, 3))
    if gravity > 0:
        base3[:, 0], base3[:, 2] = expected[:, 0], expected[:, 1]
    else:
        base3[:, :2] = expected
    back = io.read_bag(_frames_bag(tmp_path / "base", arm, q, base3, "base_link"))
    np.testing.assert_allclose(back.force, log.force, rtol=0, atol=1e-12)


def test_a_tip_frame_turned_in_the_urdf_turns_the_wrench(tmp_path):
    """A tip frame whose origin is turned by rpy (0, φ, 0), a turn about +y, is the last link's
    frame turned by −φ in the plane of joints about −y."""
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    phi = 0.7
    plain = '<origin xyz="0.4 0 0" rpy="0 0 0"/>\n  </joint>\n  <link name="tip"/>'
    text = io.urdf_text(arm)
    assert plain in text
    turned = text.replace(plain, plain.replace('rpy="0 0 0"', f'rpy="0 {phi!r} 0"'))
    n = 20
    q = np.column_stack([np.linspace(-1.0, 1.0, n), np.linspace(0.3, 1.2, n)])
    f = np.random.default_rng(3).normal(size=(n, 3))
    log = io.read_bag(_frames_bag(tmp_path / "ft", arm, q, f, "tip", urdf=turned))
    theta = q.sum(axis=1) - phi
    expected = np.column_stack(
        [
            f[:, 0] * np.cos(theta) - f[:, 2] * np.sin(theta),
            f[:, 0] * np.sin(theta) + f[:, 2] * np.cos(theta),
        ]
    )
    np.testing.assert_allclose(log.force, expected, rtol=0, atol=1e-12)


def test_a_description_rooted_at_an_undefined_world_link_places_the_frames(tmp_path):
    """URDFs as people write them weld the base to a "world" link they never define."""
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    weld = (
        '<joint name="base_weld" type="fixed"><parent link="world"/>'
        '<child link="base_link"/></joint>\n</robot>'
    )
    text = io.urdf_text(arm).replace("</robot>", weld)
    n = 10
    q = np.column_stack([np.linspace(-1.0, 1.0, n), np.linspace(0.3, 1.2, n)])
    f = np.random.default_rng(9).normal(size=(n, 3))
    plain = io.read_bag(_frames_bag(tmp_path / "plain", arm, q, f, "link0"))
    welded = io.read_bag(_frames_bag(tmp_path / "welded", arm, q, f, "link0", urdf=text))
    np.testing.assert_allclose(welded.force, plain.force, rtol=0, atol=1e-12)
    in_world = io.read_bag(_frames_bag(tmp_path / "world", arm, q, f, "world", urdf=text))
    np.testing.assert_allclose(in_world.force, f[:, [0, 2]], rtol=0, atol=1e-12)


@pytest.mark.parametrize("description", [True, False])
def test_bags_of_earlier_phri_in_frame_base_read_as_the_plane(tmp_path, description):
    """Earlier phri labelled its wrench "base" and wrote the plane's x and y as x and y."""
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    n = 10
    q = np.column_stack([np.linspace(-1.0, 1.0, n), np.linspace(0.3, 1.2, n)])
    f = np.random.default_rng(5).normal(size=(n, 3))
    log = io.read_bag(_frames_bag(tmp_path / "old", arm, q, f, "base", description))
    np.testing.assert_array_equal(log.force, f[:, :2])


@pytest.mark.parametrize("description", [True, False])
def test_a_wrench_in_an_unknown_frame_is_refused_by_name(tmp_path, description):
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    q = np.zeros((5, 2))
    bag = _frames_bag(tmp_path / "ft", arm, q, np.ones((5, 3)), "camera_optical", description)
    with pytest.raises(phri.PhriError, match="camera_optical") as info:
        io.read_bag(bag)
    assert "/ft" in str(info.value)
    # the CLI: one line, exit status 2
    robot = tmp_path / "arm.urdf"
    robot.write_text(io.urdf_text(arm))
    code = main(["analyze", str(bag), "--robot", str(robot), "--out", str(tmp_path / "r")])
    assert code == 2


def test_stamps_default_to_the_logs_start_or_the_time_of_writing(tmp_path, held_run):
    import time

    _, run = held_run
    log = io.RobotLog.from_sim(run)
    before = time.time_ns()
    now = io.read_bag(io.write_bag(log, tmp_path / "a"))
    assert before <= now.meta["t0_ns"] <= time.time_ns()
    # a log read from a bag keeps its start when written again
    again = io.read_bag(io.write_bag(now, tmp_path / "b.mcap"))
    assert again.meta["t0_ns"] == now.meta["t0_ns"]
    # one MCAP file, no temporary left beside it, never replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b.mcap"]
    with pytest.raises(phri.PhriError, match="already exists"):
        io.write_bag(log, tmp_path / "b.mcap")
    with pytest.raises(phri.PhriError, match="start_ns"):
        io.write_bag(log, tmp_path / "c", start_ns=-5)


@pytest.mark.parametrize("text", ["yesterday", "0", "-3", "1e300"])
def test_a_bad_stamp_is_refused_by_the_cli(tmp_path, text, capsys):
    with pytest.raises(SystemExit) as info:
        main(["sim", "export", "held-contact", "--to", str(tmp_path / "x.mcap"), "--stamp", text])
    assert info.value.code == 2
    assert "--stamp" in capsys.readouterr().err


def test_analyze_without_robot_needs_a_bag_with_a_description(tmp_path, held_run, capsys):
    _, run = held_run
    bag = io.write_bag(io.RobotLog.from_sim(run), tmp_path / "bare")  # no arm: no URDF
    assert io.read_robot_description(bag) is None
    assert main(["analyze", str(bag), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--robot" in err and "/robot_description" in err


def test_a_robot_given_places_the_frames_of_a_bag_without_a_description(tmp_path):
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [2.0, 1.5], gravity=9.81)
    n = 10
    q = np.column_stack([np.linspace(0.0, 1.0, n), np.full(n, 0.5)])
    f = np.tile([3.0, 0.0, 0.0], (n, 1))  # along the tip frame's x
    bag = _frames_bag(tmp_path / "ft", arm, q, f, "tip", description=False)
    with pytest.raises(phri.PhriError, match="'tip'"):
        io.read_bag(bag)
    log = io.read_log(bag, robot_description=io.urdf_text(arm))
    theta = q.sum(axis=1)
    np.testing.assert_allclose(
        log.force, 3.0 * np.column_stack([np.cos(theta), np.sin(theta)]), atol=1e-12
    )
    # through the CLI: --robot a URDF places the frame
    from phri.cli import build_parser
    from phri.cli.analyze import _inputs

    robot = tmp_path / "arm.urdf"
    robot.write_text(io.urdf_text(arm))
    args = build_parser().parse_args(["analyze", str(bag), "--robot", str(robot)])
    cli_log, _ = _inputs(args)
    np.testing.assert_array_equal(cli_log.force, log.force)


def test_the_round_trip_of_docs_ros_runs_as_written(tmp_path, monkeypatch, held_run, capsys):
    """docs/ros.md's first shell block, run as written, and the detection it states."""
    import re
    import shlex
    from pathlib import Path

    page = (Path(__file__).resolve().parent.parent / "docs" / "ros.md").read_text("utf-8")
    block = re.search(r"```bash\n(.*?)```", page, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    commands = [shlex.split(line) for line in block.splitlines() if line.strip()]
    assert [c[:2] for c in commands] == [["phri", "sim"], ["phri", "analyze"]]
    for argv in commands:
        assert main(argv[1:]) == 0, argv
    capsys.readouterr()
    (d,) = json.loads((tmp_path / "rep" / "metrics.json").read_text())["detections"]
    stated = re.search(r"\((\d\.\d{3})–(\d\.\d{3}) s, link (\d)", page)
    assert (f"{d['start']:.3f}", f"{d['end']:.3f}") == stated.group(1, 2)
    assert d["link"] == int(stated.group(3))
