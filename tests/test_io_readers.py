"""Recorded robot logs (`phri.io`): the `RobotLog` and its validation, CSV with a column map
(names or indices, units, motor currents, joint order), Parquet, ROS 1 and ROS 2 bags (sqlite3
and MCAP) by joint name, and the errors that name the file and the column or topic."""

from __future__ import annotations

import math

import numpy as np
import pytest
from phri import PhriError, io

N = 2


def robot_log(steps: int = 200, *, force: bool = True) -> io.RobotLog:
    """A small log with every signal, values that need all 17 digits."""
    rng = np.random.default_rng(0)
    t = np.arange(steps) * 1e-3 + 0.1234567890123
    q = np.cumsum(rng.normal(0, 1e-3, (steps, N)), axis=0) + np.array([0.1, 0.7])
    link = np.where((t > t[steps // 4]) & (t < t[steps // 2]), 1, -1)
    return io.RobotLog(
        t=t,
        q=q,
        qd=rng.normal(0, 0.1, (steps, N)),
        tau=rng.normal(0, 2.0, (steps, N)),
        torque="held",
        force=rng.normal(0, 5.0, (steps, 2)) * (link >= 0)[:, None] if force else None,
        contact_link=link,
        contact_distance=np.where(link >= 0, 0.3, 0.0),
    )


def same(
    a: io.RobotLog, b: io.RobotLog, fields=("t", "q", "qd", "tau", "force", "contact_distance")
) -> None:
    for k in fields:
        x, y = getattr(a, k), getattr(b, k)
        assert (x is None) == (y is None), k
        if x is not None:
            assert np.array_equal(x, y), k


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz", "log.parquet"])
def test_tables_round_trip_bit_for_bit(tmp_path, name):
    log = robot_log()
    path = io.write_log(log, tmp_path / name)
    back = io.read_log(path, n=N)
    same(log, back)
    assert np.array_equal(back.contact_link, log.contact_link)
    assert back.torque == "held" and back.source == str(path)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag_round_trip(tmp_path, storage):
    log = robot_log()
    path = io.write_bag(log, tmp_path / "bag", storage=storage, joints=["shoulder", "elbow"])
    back = io.read_log(path, force_topic="/contact_wrench")
    # Stamps are whole nanoseconds from the first sample.
    assert np.abs(back.t - (log.t - log.t[0])).max() < 1e-9
    same(log, back, ("q", "qd", "tau", "force"))
    assert back.joint_names == ("shoulder", "elbow") and back.torque == "held"
    # By name, in another order.
    swapped = io.read_bag(path, joints=["elbow", "shoulder"])
    assert np.array_equal(swapped.q, log.q[:, ::-1])


def test_ros1_bag_by_joint_name(tmp_path):
    """A ROS 1 bag whose messages list the joints in varying order, with an extra joint."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    js = store.types["sensor_msgs/msg/JointState"]
    header, stamp = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    log = robot_log(50)
    path = tmp_path / "run.bag"
    with Writer(path) as w:
        c = w.add_connection("/arm/joint_states", js.__msgtype__, typestore=store)
        for k in range(len(log)):
            ns = 1_000_000_000 + k * 2_000_000
            order = [0, 1] if k % 2 else [1, 0]
            names = [["a", "b"][i] for i in order] + ["gripper"]
            msg = js(
                header=header(seq=k, stamp=stamp(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
                name=names,
                position=np.array([*log.q[k][order], 0.0]),
                velocity=np.array([*log.qd[k][order], 0.0]),
                effort=np.array([*log.tau[k][order], 0.0]),
            )
            w.write(c, ns, store.serialize_ros1(msg, js.__msgtype__))
    back = io.read_bag(path, joints=["a", "b"], torque="sampled")
    assert np.array_equal(back.q, log.q) and np.array_equal(back.tau, log.tau)
    assert np.allclose(np.diff(back.t), 2e-3) and back.torque == "sampled"
    with pytest.raises(
        PhriError, match=r"run.bag: topic /arm/joint_states, message 0: no joint 'c'"
    ):
        io.read_bag(path, joints=["a", "c"])


def test_a_bag_without_joint_states_is_refused(tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    string = store.types["std_msgs/msg/String"]
    path = tmp_path / "chatter"
    with Writer(path, version=9) as w:
        c = w.add_connection("/chatter", string.__msgtype__, typestore=store)
        w.write(c, 1, store.serialize_cdr(string(data="hi"), string.__msgtype__))
    with pytest.raises(
        PhriError,
        match=r"chatter: no sensor_msgs/JointState topic "
        r"\(topics: /chatter \[std_msgs/msg/String\]\)",
    ):
        io.read_log(path)


def test_a_column_map_with_names_indices_units_and_currents(tmp_path):
    """Time in ms, angles in degrees, motor currents through torque constants and gear ratios,
    the joints in the file's other order; a column by index."""
    log = robot_log(100, force=False)
    kt, gear = np.array([0.05, 0.08]), np.array([100.0, 50.0])
    header = "stamp_ms,elbow_deg,shoulder_deg,elbow_dps,shoulder_dps,i_elbow,i_shoulder"
    rows = np.column_stack(
        [
            log.t * 1e3,
            np.degrees(log.q[:, 1]),
            np.degrees(log.q[:, 0]),
            np.degrees(log.qd[:, 1]),
            np.degrees(log.qd[:, 0]),
            log.tau[:, 1] / (kt[1] * gear[1]),
            log.tau[:, 0] / (kt[0] * gear[0]),
        ]
    )
    path = tmp_path / "lab.csv"
    path.write_text(
        header + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n"
    )
    cmap = io.ColumnMap.parse(
        "t=stamp_ms time_unit=ms q=shoulder_deg,1 qd=shoulder_dps,elbow_dps angles=deg "
        "current=i_shoulder,i_elbow torque_constant=0.05,0.08 gear_ratio=100,50 torque=sampled "
        "joints=shoulder,elbow"
    )
    back = io.read_csv(path, cmap)
    for k in ("t", "q", "qd", "tau"):
        assert np.allclose(getattr(back, k), getattr(log, k), rtol=1e-13, atol=1e-15), k
    assert back.torque == "sampled" and back.joint_names == ("shoulder", "elbow")
    assert back.columns["q"] == ("shoulder_deg", "elbow_deg")
    toml = tmp_path / "map.toml"
    toml.write_text(
        '[columns]\nt = "stamp_ms"\ntime_unit = "ms"\nq = ["shoulder_deg", 1]\nangles = "deg"\n'
        'current = ["i_shoulder", "i_elbow"]\ntorque_constant = [0.05, 0.08]\n'
        "gear_ratio = [100, 50]\n"
    )
    again = io.read_csv(path, io.ColumnMap.parse(str(toml)), torque="sampled")
    assert np.array_equal(again.tau, back.tau) and again.qd is None


def _csv(tmp_path, text: str):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "t,q0,q1,tau0\n0,0,0,0\n",
            r"bad.csv: no column 'tau1' for tau \(columns: t, q0, q1, tau0\)",
        ),
        (
            "t,q0,q1,tau0,tau1\n0,0,0,0,0\n0.002,0,0,0,0\n0.001,0,0,0,0\n",
            r"bad.csv: time \(column 't'\) goes backwards at row 2: 0.001 s after 0.002 s",
        ),
        (
            "t,q0,q1,tau0,tau1\n0,0,0,0,0\n0.001,0,,0,0\n0.002,0,nan,0,0\n",
            r"bad.csv: column 'q1' is NaN at rows 1, 2: drop or fill",
        ),
        (
            "t,q0,q1,tau0,tau1\n0,0,0,0,0\n0.001,0,0,0\n",
            r"bad.csv: line 3 has 4 fields, the header 5",
        ),
        ("t,q0,q1,tau0,tau1\n0,0,0,0,x\n", r"bad.csv: line 2, column 5: 'x' is not a number"),
        ("", r"bad.csv: no header line"),
        ("t,q0,q1,tau0,tau1\n", r"bad.csv: no data rows"),
        ("t,q0,q1,tau0,tau1\n0,0,0,0,0\n", r"bad.csv: the log has 1 sample\(s\)"),
    ],
)
def test_bad_csv_logs_name_the_file_and_the_column(tmp_path, text, message):
    with pytest.raises(PhriError, match=message):
        io.read_csv(_csv(tmp_path, text), n=2)


def test_bad_maps_and_mismatched_lengths():
    for spec, message in [
        ("q=a,b tau=c", r"columns: one column per joint in each of \['q', 'tau'\]"),
        ("angles=grad", r'columns.angles: expected "rad" or "deg"'),
        ("current=a,b", r"columns.torque_constant: required with current"),
        ("q", r"columns: expected key=value, got 'q'"),
        ("speed=a", r"columns: unknown key 'speed'"),
    ]:
        with pytest.raises(PhriError, match=message):
            io.ColumnMap.parse(spec)
    log = robot_log(20)
    with pytest.raises(
        PhriError, match=r"log: qd has shape \(19, 2\), expected \(20, 2\) \(samples"
    ):
        io.RobotLog(t=log.t, q=log.q, qd=log.qd[:-1], tau=log.tau)
    with pytest.raises(PhriError, match=r"log: torque: expected \"held\" or \"sampled\""):
        io.RobotLog(t=log.t, q=log.q, qd=None, tau=log.tau, torque="measured")
    with pytest.raises(PhriError, match=r"contact_link must be −1 \(none\) or a link 0..1"):
        io.RobotLog(t=log.t, q=log.q, qd=None, tau=log.tau, contact_link=np.full(20, 2))
    with pytest.raises(PhriError, match=r"log: time \(t\) repeats at row 5"):
        t = log.t.copy()
        t[5] = t[4]
        io.RobotLog(t=t, q=log.q, qd=None, tau=log.tau)
    with pytest.raises(PhriError, match=r"unknown log format"):
        io.read_log("log.txt")
    assert math.isclose(log.period, 1e-3)
