"""Robot logs, column maps and robot files from crafted input: every refusal a PhriError naming
the file and the column, field or line; size caps before memory is spent; exports that leave
either nothing or a complete file, never a user's file replaced."""

from __future__ import annotations

import gzip
import os
import threading
from pathlib import Path

import numpy as np
import phri
import pytest
from phri import io
from phri.cli import main
from phri.io import tables

N = 2


def robot_log(steps: int = 200) -> io.RobotLog:
    rng = np.random.default_rng(0)
    return io.RobotLog(
        t=np.arange(steps) * 1e-3,
        q=rng.normal(0, 0.1, (steps, N)),
        qd=rng.normal(0, 0.1, (steps, N)),
        tau=rng.normal(0, 2.0, (steps, N)),
        torque="held",
    )


def refused(call, *words: str, cls: type = phri.PhriError) -> str:
    with pytest.raises(cls) as info:
        call()
    message = str(info.value)
    for w in words:
        assert w in message, message
    assert len(message) < 1000, len(message)
    return message


def run_main(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


# ------------------------------------------------------------------------------ sim export
@pytest.fixture
def quick_export(monkeypatch):
    """`phri sim export` with the simulation replaced by a small fixed log (the export path is
    what is tested); `during` runs while the 'simulation' computes."""
    from phri import sim

    hooks: dict = {"during": lambda: None}

    def fake_run(scenario):
        hooks["during"]()
        return None

    monkeypatch.setattr(sim, "run", fake_run)
    monkeypatch.setattr(
        io.RobotLog, "from_sim", classmethod(lambda cls, log, source="": robot_log(3000))
    )
    return hooks


@pytest.mark.parametrize("name", ["run.csv", "run.csv.gz", "run.parquet"])
def test_sim_export_keeps_a_file_created_during_the_run(tmp_path, capsys, quick_export, name):
    target = tmp_path / name
    quick_export["during"] = lambda: target.write_bytes(b"users data")
    code, err = run_main(capsys, "sim", "export", "held-contact", "--to", str(target))
    assert code != 0 and name in err and len(err.strip().splitlines()) == 1, err
    assert target.read_bytes() == b"users data"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_sim_export_of_a_bag_keeps_a_directory_created_during_the_run(
    tmp_path, capsys, quick_export
):
    target = tmp_path / "bag"
    quick_export["during"] = lambda: (target.mkdir(), (target / "mine.txt").write_text("x"))
    code, err = run_main(capsys, "sim", "export", "held-contact", "--to", str(target))
    assert code != 0 and "bag" in err
    assert sorted(p.name for p in target.iterdir()) == ["mine.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


@pytest.mark.parametrize("name", ["run.csv", "run.csv.gz", "run.parquet", "bag"])
@pytest.mark.parametrize("fault", [OSError(27, "File too large"), KeyboardInterrupt()])
def test_a_failed_or_interrupted_export_leaves_no_file(
    tmp_path, capsys, quick_export, monkeypatch, name, fault
):
    if name.endswith((".csv", ".gz")):
        real = tables._format_rows

        def failing(*a, **k):
            for k_, row in enumerate(real(*a, **k)):
                if k_ == 2000:
                    raise fault
                yield row

        monkeypatch.setattr(tables, "_format_rows", failing)
    elif name.endswith(".parquet"):
        import pyarrow.parquet as pq

        def failing_write(table, where, **k):
            Path(where).write_bytes(b"PAR1 half")
            raise fault

        monkeypatch.setattr(pq, "write_table", failing_write)
    else:
        from rosbags import rosbag2

        real_write = rosbag2.Writer.write
        count = {"n": 0}

        def failing_bag(self, *a, **k):
            count["n"] += 1
            if count["n"] == 2000:
                raise fault
            return real_write(self, *a, **k)

        monkeypatch.setattr(rosbag2.Writer, "write", failing_bag)
    target = tmp_path / name
    code, err = run_main(capsys, "sim", "export", "held-contact", "--to", str(target))
    assert code == (130 if isinstance(fault, KeyboardInterrupt) else 1), err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["run.bag", "run.db3"])
def test_sim_export_refuses_a_bag_name_it_could_not_read_back(tmp_path, capsys, name):
    code, err = run_main(capsys, "sim", "export", "held-contact", "--to", str(tmp_path / name))
    assert code == 2 and name in err and "without a suffix" in err, err
    assert list(tmp_path.iterdir()) == []


def test_write_csv_replaces_atomically_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "run.csv"
    target.write_text("old\n")
    io.write_csv(robot_log(), target)
    back = io.read_csv(target)
    assert len(back) == 200 and np.array_equal(back.q, robot_log().q)
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]
    refused(lambda: io.write_csv(robot_log(), target, overwrite=False), "run.csv", "exists")
    assert io.read_csv(target).n == 2


# ---------------------------------------------------------------------------------- parquet
def write_table(path: Path, columns: dict, meta: dict | None = None) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(columns)
    if meta is not None:
        table = table.replace_schema_metadata(meta)
    pq.write_table(table, path)
    return path


def plain_columns(steps: int = 50) -> dict:
    rng = np.random.default_rng(1)
    out = {f"{p}{i}": rng.normal(size=steps) for p in ("q", "tau") for i in range(N)}
    return out


@pytest.mark.parametrize("unit", ["s", "ms", "us", "ns"])
def test_parquet_timestamp_and_duration_time_columns_are_read_in_seconds(tmp_path, unit):
    import pyarrow as pa

    ticks = {"s": 1, "ms": 10**3, "us": 10**6, "ns": 10**9}[unit]
    seconds = np.arange(50) * 0.4 if unit != "s" else np.arange(50) * 2.0
    raw = np.round(seconds * ticks).astype(np.int64) + 1_700_000_000 * ticks
    for kind in (pa.timestamp(unit), pa.duration(unit)):
        cols = {"t": pa.array(raw, type=kind), **plain_columns()}
        log = io.read_parquet(write_table(tmp_path / f"{unit}.parquet", cols), torque="held")
        assert np.allclose(log.t, seconds - seconds[0], rtol=0, atol=1e-9)
        assert log.t[1] == pytest.approx(seconds[1])


def test_parquet_dates_strings_and_timestamps_elsewhere_are_refused_by_column(tmp_path):
    import datetime

    import pyarrow as pa

    cols = {"t": pa.array([datetime.date(2020, 1, d + 1) for d in range(20)]), **plain_columns(20)}
    p = write_table(tmp_path / "date.parquet", cols)
    refused(lambda: io.read_parquet(p, torque="held"), "date.parquet", "column 't'", "date32")
    cols = {"t": np.arange(20.0), **plain_columns(20)}
    cols["q1"] = pa.array(np.arange(20), type=pa.timestamp("ns"))
    p = write_table(tmp_path / "q.parquet", cols)
    refused(lambda: io.read_parquet(p, torque="held"), "q.parquet", "column 'q1'", "timestamp")
    cols = {"t": pa.array(np.arange(20), type=pa.timestamp("ms")), **plain_columns(20)}
    p = write_table(tmp_path / "unit.parquet", cols)
    cmap = io.ColumnMap(time_unit="ms")
    refused(lambda: io.read_parquet(p, cmap, torque="held"), "unit.parquet", "time_unit")


def test_parquet_schema_metadata_that_is_not_utf8_names_the_file(tmp_path):
    cols = {"t": np.arange(20.0), **plain_columns(20)}
    p = write_table(tmp_path / "meta.parquet", cols, {b"phri.torque": b"\xff\xfe"})
    refused(lambda: io.read_parquet(p), "meta.parquet", "phri.torque", "UTF-8")
    p = write_table(tmp_path / "key.parquet", cols, {b"phri.\xff": b"held"})
    refused(lambda: io.read_parquet(p), "key.parquet", "UTF-8")
    other = write_table(tmp_path / "other.parquet", cols, {b"\xff": b"\xfe"})
    assert len(io.read_parquet(other, torque="held")) == 20  # not phri's: ignored


# ------------------------------------------------------------------------------- column map
@pytest.mark.parametrize(
    ("spec", "column"),
    [("q=q0,q0", "'q0'"), ("tau=tau0,tau0", "'tau0'"), ("t=q0", "'q0'"), ("q=2,q1", "'q1'")],
)
def test_a_column_mapped_twice_is_refused(tmp_path, spec, column):
    p = io.write_csv(robot_log(), tmp_path / "run.csv")
    message = refused(lambda: io.read_csv(p, io.ColumnMap.parse(spec)), "run.csv", column)
    assert "twice" in message


def test_column_map_parse_odd_input(tmp_path):
    refused(
        lambda: io.read_csv(
            io.write_csv(robot_log(), tmp_path / "a.csv"), io.ColumnMap.parse("q=²,³")
        ),
        "'²'",
    )
    deep = tmp_path / "deep.toml"
    deep.write_text("columns = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n")
    refused(lambda: io.ColumnMap.parse(str(deep)), "deep.toml")
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'q = ["\xff"]\n')
    refused(lambda: io.ColumnMap.parse(str(bad)), "bad.toml", "UTF-8")
    five = tmp_path / "five.toml"
    five.write_text("columns = 5\n")
    refused(lambda: io.ColumnMap.parse(str(five)), "five.toml", "columns", "table")
    listed = tmp_path / "list.toml"
    listed.write_text("columns = [1, 2]\n")
    refused(lambda: io.ColumnMap.parse(str(listed)), "list.toml", "columns")
    huge = tmp_path / "huge.toml"
    huge.write_text(f"gear_ratio = {'9' * 400}\ncurrent = 'a,b'\ntorque_constant = 1\n")
    refused(lambda: io.ColumnMap.parse(str(huge)), "huge.toml", "gear_ratio")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_as_the_column_map_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "map.toml"
    os.mkfifo(fifo)
    out: list = []

    def parse():
        try:
            io.ColumnMap.parse(str(fifo))
        except phri.PhriError as exc:
            out.append(str(exc))

    t = threading.Thread(target=parse, daemon=True)
    t.start()
    t.join(30)
    if t.is_alive():
        with open(fifo, "wb"):
            pass
        pytest.fail("reading a FIFO column map blocked")
    assert out and "map.toml" in out[0] and "regular file" in out[0]


# ------------------------------------------------------------------------------ CSV caps
def test_csv_line_longer_than_the_cap_is_refused_by_line(tmp_path, monkeypatch):
    monkeypatch.setattr(tables, "MAX_LINE_CHARS", 1000)
    p = tmp_path / "long.csv"
    p.write_text("t,q0,tau0\n0,0,0\n1," + "9" * 5000 + ",0\n")
    refused(lambda: io.read_csv(p), "long.csv", "line 3", "1000", cls=phri.DomainError)


def test_a_csv_header_wider_than_the_cap_is_refused_before_the_body(tmp_path, monkeypatch):
    monkeypatch.setattr(tables, "MAX_COLUMNS", 50)
    p = tmp_path / "wide.csv"
    p.write_text(",".join(f"c{i}" for i in range(51)) + "\n" + ",".join("0" * 51) + "\n")
    refused(lambda: io.read_csv(p), "wide.csv", "51 columns", "50", cls=phri.DomainError)


def test_a_small_gzip_of_many_rows_is_refused_by_the_row_cap(tmp_path, monkeypatch):
    monkeypatch.setattr(tables, "MAX_ROWS", 100_000)
    p = tmp_path / "bomb.csv.gz"
    with gzip.open(p, "wt") as fh:
        fh.write("t,q0,tau0\n")
        for k in range(200_000):
            fh.write(f"{k},0,0\n")
    assert p.stat().st_size < 1_000_000
    refused(lambda: io.read_csv(p), "bomb.csv.gz", "100000", cls=phri.DomainError)


def test_csv_text_above_the_byte_cap_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(tables, "MAX_CSV_BYTES", 10_000)
    p = tmp_path / "big.csv"
    p.write_text("t,q0,tau0\n" + "".join(f"{k},0.25,0.5\n" for k in range(2000)))
    refused(lambda: io.read_csv(p), "big.csv", "10000 bytes", cls=phri.DomainError)


def test_the_real_caps_are_what_the_docs_say():
    assert tables.MAX_CSV_BYTES == 1 << 30
    assert tables.MAX_LINE_CHARS == 1 << 20
    assert tables.MAX_COLUMNS == 10_000
    assert tables.MAX_ROWS == 5_000_000
    assert tables.MAX_CELLS == 100_000_000


def test_csv_read_in_chunks_gives_the_same_numbers(tmp_path):
    log = robot_log(150_000)
    back = io.read_csv(io.write_csv(log, tmp_path / "many.csv"))
    assert np.array_equal(back.q, log.q) and np.array_equal(back.t, log.t)


def test_a_memory_error_while_reading_is_a_domain_error(tmp_path, monkeypatch):
    p = io.write_csv(robot_log(), tmp_path / "run.csv")

    def oom(*a, **k):
        raise MemoryError

    monkeypatch.setattr(tables, "_csv_body", oom)
    refused(lambda: io.read_csv(p), "run.csv", "memory", cls=phri.DomainError)


# ------------------------------------------------------------------------ units and times
def test_current_scaling_that_overflows_blames_the_column_and_the_factor(tmp_path):
    log = robot_log()
    p = tmp_path / "cur.csv"
    io.write_csv(log, p)
    with np.errstate(all="raise"):  # and no numpy warning on the way
        cmap = io.ColumnMap.parse("current=tau0,tau1 torque_constant=1e200 gear_ratio=1e200")
        message = refused(lambda: io.read_csv(p, cmap), cls=phri.DomainError)
        assert "torque_constant" in message and "gear_ratio" in message, message
        cmap = io.ColumnMap.parse("current=tau0,tau1 torque_constant=1e200 gear_ratio=1e108")
        message = refused(lambda: io.read_csv(p, cmap), "cur.csv", "'tau", cls=phri.DomainError)
    assert "torque_constant" in message and "overflows" in message


def sample_robot() -> Path:
    from importlib.resources import files

    return Path(str(files("phri") / "data" / "sample_robot.toml"))


def test_a_time_span_that_overflows_is_refused(tmp_path, capsys):
    p = tmp_path / "span.csv"
    p.write_text("t,q0,q1,tau0,tau1\n-1.7e308,0,0,0,0\n1.7e308,0,0,0,0\n")
    with np.errstate(all="raise"):
        message = refused(
            lambda: io.read_csv(p, torque="held"), "span.csv", "'t'", cls=phri.DomainError
        )
    assert "1e+12" in message
    out = tmp_path / "out"
    code, err = run_main(
        capsys,
        "analyze",
        str(p),
        "--robot",
        str(sample_robot()),
        "--torque",
        "held",
        "--out",
        str(out),
    )
    assert code in (1, 2) and len(err.strip().splitlines()) == 1 and "span.csv" in err, err
    assert len(err) < 400
    assert not out.exists()


# ------------------------------------------------------------------------------ TOML robot
def robot_toml(tmp_path: Path, text: str | bytes, name: str = "robot.toml") -> Path:
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def test_toml_robot_has_the_scenario_parsers_guards(tmp_path):
    deep = robot_toml(tmp_path, "[robot]\nmasses = " + "[" * 5000 + "]" * 5000 + "\n", "d.toml")
    refused(lambda: io.load_robot(deep), "d.toml")
    bad = robot_toml(tmp_path, b'[robot]\nname = "\xff"\n', "u.toml")
    refused(lambda: io.load_robot(bad), "u.toml", "UTF-8")
    long = robot_toml(tmp_path, f"[robot]\ngravity = {'9' * 5000}\n", "n.toml")
    refused(lambda: io.load_robot(long), "n.toml", "robot.gravity", "line 2")
    big = robot_toml(tmp_path, "[robot]\n" + "# pad\n" * 200_000, "big.toml")
    refused(lambda: io.load_robot(big), "big.toml", str(1 << 20))


def test_scenario_with_a_5000_digit_duration_names_the_field(tmp_path):
    from phri import sim

    p = robot_toml(tmp_path, f"duration = {'1' * 5000}\n", "scenario.toml")
    refused(lambda: sim.Scenario.from_toml(p), "scenario.toml", "duration")
    refused(lambda: sim.Scenario.from_toml(f"duration = {'1' * 5000}\n"), "duration")


# ------------------------------------------------------------------------------------ bags
def small_bag(tmp_path: Path, storage: str = "sqlite3") -> Path:
    return io.write_bag(robot_log(50), tmp_path / "bag", storage=storage, joints=["ja", "jb"])


def db3_of(bag: Path) -> Path:
    return next(bag.glob("*.db3"))


def test_a_joint_listed_twice_in_a_message_is_refused(tmp_path):
    import sqlite3

    bag = small_bag(tmp_path)
    conn = sqlite3.connect(db3_of(bag))
    conn.execute("UPDATE messages SET data = CAST(replace(CAST(data AS TEXT), 'jb', 'ja') AS BLOB)")
    conn.commit()
    conn.close()
    message = refused(lambda: io.read_bag(bag), "bag", "message 0", "'ja'", "twice")
    assert "/joint_states" in message


def test_joints_given_twice_are_refused(tmp_path):
    bag = small_bag(tmp_path)
    refused(lambda: io.read_bag(bag, joints=["ja", "ja"]), "joints", "'ja'", "twice")
    refused(lambda: io.write_bag(robot_log(), tmp_path / "b2", joints=["j", "j"]), "joints", "'j'")
    assert not (tmp_path / "b2").exists()


@pytest.mark.parametrize(
    "data",
    [b"", b"\x00\x01\x00\x00" + b"\xff\xff\xff\x7f" * 8, b"\x00\x01\x00\x00\x01\x00\x00\x00"],
    ids=["empty", "huge-sequence", "truncated"],
)
def test_a_damaged_message_names_the_bag(tmp_path, data):
    import sqlite3

    bag = small_bag(tmp_path)
    conn = sqlite3.connect(db3_of(bag))
    conn.execute("UPDATE messages SET data = ? WHERE id = 7", (data,))
    conn.commit()
    conn.close()
    message = refused(lambda: io.read_bag(bag), str(bag), "cannot read the bag")
    assert "Error" in message  # the kind of failure is stated


def test_a_damaged_mcap_chunk_names_the_bag(tmp_path):
    bag = small_bag(tmp_path, "mcap")
    f = next(bag.glob("*.mcap"))
    data = bytearray(f.read_bytes())
    # the middle of the file is inside the chunk of joint states (rosbags' chunks carry no
    # CRC, so damage elsewhere can go unnoticed)
    for k in range(len(data) // 2, len(data) // 2 + 64):
        data[k] ^= 0x5A
    f.write_bytes(bytes(data))
    refused(lambda: io.read_bag(bag), str(bag))


def test_a_message_of_another_definition_names_the_bag(tmp_path, monkeypatch):
    from rosbags import highlevel

    bag = small_bag(tmp_path)
    monkeypatch.setattr(highlevel.AnyReader, "deserialize", lambda self, raw, t: object())
    message = refused(lambda: io.read_bag(bag), str(bag), "AttributeError")
    assert len(message) < 600


def test_a_corrupt_ros1_bz2_chunk_names_the_bag(tmp_path):
    from phri.io.rosbag import JOINT_TOPIC
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    js = store.types["sensor_msgs/msg/JointState"]
    header = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    path = tmp_path / "run.bag"
    writer = Writer(path)
    writer.set_compression(Writer.CompressionFormat.BZ2)
    with writer:
        con = writer.add_connection(JOINT_TOPIC, js.__msgtype__, typestore=store)
        for k in range(2000):
            msg = js(
                header=header(seq=k, stamp=time_t(sec=0, nanosec=k * 1000 + 1), frame_id="b"),
                name=["ja", "jb"],
                position=np.array([0.1 * k, 0.2]),
                velocity=np.array([0.0, 0.0]),
                effort=np.array([1.0, 2.0]),
            )
            writer.write(con, k * 1000 + 1, store.serialize_ros1(msg, js.__msgtype__))
    assert len(io.read_bag(path, torque="held")) == 2000
    data = bytearray(path.read_bytes())
    start = data.index(b"BZh")
    for k in range(start + 200, start + 260):
        data[k] ^= 0xFF
    path.write_bytes(bytes(data))
    refused(lambda: io.read_bag(path, torque="held"), "run.bag", "cannot read the bag")


# ------------------------------------------------------------------------------------ URDF
def inertial(mass: float = 1.0, izz: float = 0.02, ixx: float = 0.001, iyy: float = 0.02) -> str:
    return (
        f'<inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" '
        f'ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def joint(name: str, parent: str, child: str, kind: str = "revolute", x: float = 0.2) -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/></joint>'
    )


def chain_urdf(moving: int, fixed: int = 0, extra: str = "", link_extra: str = "") -> str:
    """A base, `moving` links on revolute joints, then `fixed` frames on fixed joints (the
    last one the tip)."""
    parts = ['<link name="base"/>']
    for k in range(moving):
        parts.append(f'<link name="l{k}">{inertial()}</link>')
        parts.append(
            joint(f"j{k}", "base" if k == 0 else f"l{k - 1}", f"l{k}", x=0 if k == 0 else 0.2)
        )
    last = f"l{moving - 1}"
    for k in range(max(fixed, 1)):
        parts.append(f'<link name="f{k}"/>')
        parts.append(
            joint(
                f"fj{k}", last if k == 0 else f"f{k - 1}", f"f{k}", "fixed", 0.2 if k == 0 else 0.0
            )
        )
    return f'<?xml version="1.0"?><robot name="r">{"".join(parts)}{link_extra}{extra}</robot>'


def urdf(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_valid_chain_loads(tmp_path):
    robot = io.load_robot(urdf(tmp_path, chain_urdf(3)))
    assert robot.n == 3 and list(robot.arm.masses) == [1.0, 1.0, 1.0]


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (
            '<link name="c0"/><link name="c1"/>'
            + joint("cj0", "c0", "c1")
            + joint("cj1", "c1", "c0"),
            ["'c0'", "cycle"],
        ),
        (joint("self", "l1", "l1"), ["'self'", "itself"]),
        (f'<link name="l1">{inertial(mass=100)}</link>', ["'l1'", "twice"]),
        (joint("j1", "f0", "extra") + '<link name="extra"/>', ["'j1'", "twice"]),
    ],
    ids=["cycle", "self-loop", "link-twice", "joint-twice"],
)
def test_urdf_graph_defects_are_refused(tmp_path, extra, words):
    p = urdf(tmp_path, chain_urdf(2, extra=extra))
    refused(lambda: io.load_robot(p), "arm.urdf", *words)


@pytest.mark.parametrize(
    ("tensor", "words"),
    [
        (dict(izz=-0.02), ["positive semi-definite"]),
        (dict(ixx=0.02, iyy=0.02, izz=0.02, ixy=0.05), ["positive semi-definite"]),
        (dict(ixx=0.001, iyy=0.001, izz=0.02), ["triangle inequality"]),
        (dict(mass=-1.0), ["negative"]),
    ],
)
def test_unphysical_inertia_is_refused_also_in_a_merged_fixed_part(tmp_path, tensor, words):
    ixy = tensor.pop("ixy", 0)
    body = inertial(**tensor).replace('ixy="0"', f'ixy="{ixy}"')
    for text in (
        chain_urdf(2).replace(
            f'<link name="l1">{inertial()}</link>', f'<link name="l1">{body}</link>'
        ),
        chain_urdf(2).replace('<link name="f0"/>', f'<link name="f0">{body}</link>'),
    ):
        name = "l1" if '<link name="f0"/>' in text else "f0"
        p = urdf(tmp_path, text)
        refused(lambda p=p: io.load_robot(p), "arm.urdf", f"link '{name}'", *words)


@pytest.mark.parametrize(("moving", "fixed"), [(1000, 1), (2, 1200), (1000, 1200)])
def test_long_chains_within_the_caps_load_without_recursion(tmp_path, moving, fixed):
    robot = io.load_robot(urdf(tmp_path, chain_urdf(moving, fixed)))
    assert robot.n == moving


def test_a_chain_above_the_link_cap_is_a_domain_error_not_a_recursion_error(tmp_path):
    p = urdf(tmp_path, chain_urdf(1001))
    refused(lambda: io.load_robot(p), "arm.urdf", "1000", cls=phri.DomainError)


def test_a_million_unattached_links_give_one_short_message(tmp_path):
    def extra(k: int) -> str:
        return "".join(f'<link name="u{i}"/>' for i in range(k))

    p = urdf(tmp_path, chain_urdf(2, link_extra=extra(10**6)))
    message = refused(lambda: io.load_robot(p), "arm.urdf", "bytes", cls=phri.DomainError)
    assert len(message) < 400
    p = urdf(tmp_path, chain_urdf(2, link_extra=extra(10_001)))
    message = refused(lambda: io.load_robot(p), "arm.urdf", "links", "10000", cls=phri.DomainError)
    assert len(message) < 400
    p = urdf(tmp_path, chain_urdf(2, link_extra=extra(5000)))
    message = refused(lambda: io.load_robot(p), "arm.urdf", "root link", "5001", "more characters")
    assert len(message) < 600


def test_cli_analyze_prints_one_bounded_line_for_a_huge_urdf_message(tmp_path, capsys):
    p = urdf(
        tmp_path, chain_urdf(2, link_extra="".join(f'<link name="u{k}"/>' for k in range(5000)))
    )
    log = io.write_csv(robot_log(), tmp_path / "run.csv")
    code, err = run_main(
        capsys, "analyze", str(log), "--robot", str(p), "--out", str(tmp_path / "o")
    )
    assert code in (1, 2) and len(err.strip().splitlines()) == 1 and "arm.urdf" in err, err
    assert len(err) < 600


# ------------------------------------------------------------------ phri plot, crafted logs
@pytest.fixture(scope="module")
def experiment_log(tmp_path_factory) -> Path:
    """A short Experiment 1 log (calibration 1 s, hold 0.5 s)."""
    from phri import experiments

    res = experiments.experiment_1(hold_time=0.5, calibration_duration=1.0)
    return res.log.save(tmp_path_factory.mktemp("exp") / "experiment1.npz")


def crafted(experiment_log: Path, out: Path, edit) -> Path:
    import copy

    from phri import sim

    log = io.load(experiment_log)
    meta = copy.deepcopy(log.meta)
    edit(meta)
    for k in ("format", "format_version", "signals", "ticks", "versions"):
        meta.pop(k, None)
    return sim.Log(dict(log.signals), meta).save(out)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (
            lambda m: m["phri_experiment"]["thresholds"].pop("momentum50"),
            ["phri_experiment.thresholds", "'momentum50'"],
        ),
        (
            lambda m: m["phri_experiment"]["thresholds"].update(error=[1.0]),
            ["phri_experiment.thresholds.error"],
        ),
        (lambda m: m["hand"].update(link=9), ["hand.link", "9"]),
        (lambda m: m["scenario"]["hand"].update(link=9), ["scenario.hand.link", "9"]),
    ],
    ids=["no-threshold", "short-threshold", "hand-link", "scenario-hand-link"],
)
def test_plot_of_an_inconsistent_experiment_log_is_one_line(
    tmp_path, capsys, experiment_log, edit, words
):
    bad = crafted(experiment_log, tmp_path / "bad.npz", edit)
    before = bad.read_bytes()
    refused(lambda: io.load(bad), "bad.npz", *words)
    code, err = run_main(capsys, "plot", str(bad), "--out", str(tmp_path / "figs"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "bad.npz" in err, err
    for w in words:
        assert w in err
    assert not (tmp_path / "figs").exists()
    assert bad.read_bytes() == before


@pytest.mark.slow
def test_plot_backstop_names_the_file_for_what_the_checks_do_not_foresee(
    tmp_path, capsys, experiment_log, monkeypatch
):
    from phri import experiments

    def broken(log):
        raise IndexError("index 9 is out of bounds for axis 1 with size 3")

    monkeypatch.setattr(experiments, "analyse_log", broken)
    code, err = run_main(capsys, "plot", str(experiment_log), "--out", str(tmp_path / "f"))
    assert code == 2 and "experiment1.npz" in err and "IndexError" in err, err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_plot_draws_a_robustness_validation_log(tmp_path, capsys, experiment_log):
    """`phri reproduce` writes validation logs without a time signal; plot draws them (the
    residuals replayed against the thresholds), and refuses a broken one in one line."""
    from phri import sim

    src = io.load(experiment_log)
    keys = ["error", "momentum200"]
    exp = src.meta["phri_experiment"]
    vm = {
        "role": "validation",
        "duration_s": len(src) * src.meta["dt"],
        "startup_s": 0.5,
        "observer_gains": [200.0],
        "residuals": keys,
        "thresholds": {k: exp["thresholds"][k] for k in keys},
        "release": {k: [0.5 * x for x in exp["thresholds"][k]] for k in keys},
    }
    signals = {k: src[k] for k in ("q_meas", "qd_meas", "tau_applied", "q_ref", "r_error")}
    meta = {"dt": src.meta["dt"], "n": src.meta["n"], "scenario": src.meta["scenario"]}
    good = sim.Log(signals, {**meta, "phri_robustness": vm}).save(tmp_path / "validation_a.npz")
    code, err = run_main(capsys, "plot", str(good), "--out", str(tmp_path / "figs"))
    assert code == 0, err
    assert [p.name for p in (tmp_path / "figs").iterdir()] == ["validation_a_validation.png"]
    broken = {**vm, "thresholds": {"error": exp["thresholds"]["error"]}}
    bad = sim.Log(signals, {**meta, "phri_robustness": broken}).save(tmp_path / "validation_b.npz")
    code, err = run_main(capsys, "plot", str(bad), "--out", str(tmp_path / "figs2"))
    assert code == 2 and "validation_b.npz" in err and "'momentum200'" in err, err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["bag?x", "runs#1", "p%41"])
def test_an_sqlite3_bag_path_the_bag_library_would_misread_is_refused(tmp_path, name):
    target = tmp_path / name
    refused(lambda: io.write_bag(robot_log(), target), name, "sqlite3", "mcap")
    assert list(tmp_path.iterdir()) == []
    mcap = io.write_bag(robot_log(), target, storage="mcap")
    assert len(io.read_bag(mcap)) == 200
    good = io.write_bag(robot_log(), tmp_path / "plain")
    moved = good.rename(tmp_path / (name + "_moved"))
    refused(lambda: io.read_bag(moved), name, "sqlite3")


def test_parquet_timestamps_with_nulls_or_a_huge_span_are_refused_by_column(tmp_path):
    import pyarrow as pa

    for name, values in (
        ("nulls.parquet", [0, None, 2000]),
        ("span.parquet", [-(2**63) + 1, 0, 2**63 - 1]),
    ):
        cols = {"t": pa.array(values, type=pa.timestamp("ms")), "q0": np.zeros(3)}
        cols["tau0"] = np.zeros(3)
        p = write_table(tmp_path / name, cols)
        refused(lambda p=p: io.read_parquet(p, torque="held"), name, "column 't'")


@pytest.mark.parametrize(
    "prolog",
    [
        '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>',
        '<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
        '<!DOCTYPE robot SYSTEM "http://example.invalid/robot.dtd">',
    ],
    ids=["entity-expansion", "external-entity", "external-dtd"],
)
def test_a_urdf_with_a_document_type_is_refused(tmp_path, prolog):
    text = chain_urdf(2).replace('<?xml version="1.0"?>', f'<?xml version="1.0"?>{prolog}')
    p = urdf(tmp_path, text.replace('name="r"', 'name="&b;"') if "&a;" in prolog else text)
    refused(lambda: io.load_robot(p), "arm.urdf", "DOCTYPE")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_as_a_bag_or_in_one_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "run.bag"
    os.mkfifo(fifo)
    bag = small_bag(tmp_path)
    db3 = db3_of(bag)
    db3.unlink()
    os.mkfifo(db3)
    for path, name in ((fifo, "run.bag"), (bag, db3.name)):
        out: list = []

        def read(path=path, out=out):
            try:
                io.read_bag(path, torque="held")
            except phri.PhriError as exc:
                out.append(str(exc))

        t = threading.Thread(target=read, daemon=True)
        t.start()
        t.join(30)
        if t.is_alive():
            with open(path if path == fifo else db3, "wb"):
                pass
            pytest.fail(f"reading {name} blocked")
        assert out and name in out[0] and "regular file" in out[0], out


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs POSIX resource limits")
@pytest.mark.parametrize("name", ["run.csv", "run.csv.gz", "run.parquet"])
def test_a_real_file_size_limit_during_sim_export_leaves_no_file(tmp_path, name):
    import subprocess
    import sys

    script = (
        "import resource, sys\n"
        "import numpy as np\n"
        "from phri import io, sim\n"
        "from phri.cli import main\n"
        "n = 200_000\n"
        "rng = np.random.default_rng(0)\n"
        "x = rng.normal(size=(n, 2))\n"
        "log = io.RobotLog(t=np.arange(n) * 1e-3, q=x, qd=x, tau=x, torque='held')\n"
        "sim.run = lambda scenario: None\n"
        "io.RobotLog.from_sim = classmethod(lambda cls, l, source='': log)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20))\n"
        "sys.exit(main(['sim', 'export', 'held-contact', '--to', sys.argv[1]]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / name)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 1, (out.returncode, out.stderr)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in out.stderr, lines
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs POSIX signals")
def test_ctrl_c_while_sim_export_writes_exits_130_and_leaves_no_file(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import sys\n"
        "import numpy as np\n"
        "from phri import io, sim\n"
        "from phri.cli import main\n"
        "n = 3_000_000\n"
        "x = np.random.default_rng(0).normal(size=(n, 2))\n"
        "log = io.RobotLog(t=np.arange(n) * 1e-3, q=x, qd=x, tau=x, torque='held')\n"
        "sim.run = lambda scenario: None\n"
        "io.RobotLog.from_sim = classmethod(lambda cls, l, source='': log)\n"
        "print('ready', flush=True)\n"
        "sys.exit(main(['sim', 'export', 'held-contact', '--to', sys.argv[1]]))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(tmp_path / "run.csv")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "ready"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        partial = [p for p in tmp_path.iterdir() if p.name.startswith(".run.csv.")]
        if partial and partial[0].stat().st_size > 3_000_000:
            break
        time.sleep(0.01)
    else:
        proc.kill()
        pytest.fail("the export never started writing")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (proc.returncode, err)
    assert "Traceback" not in err and "interrupted" in err
    assert list(tmp_path.iterdir()) == []


def test_a_huge_option_value_is_echoed_in_one_bounded_line(capsys):
    with pytest.raises(SystemExit) as info:
        main(["analyze", "x.csv", "--gain", "9" * 100_000 + "x"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and len(err.strip().splitlines()) == 1 and "--gain" in err
    assert len(err) < 700 and "more characters" in err


def test_the_real_line_and_column_caps_refuse_before_holding_the_text(tmp_path):
    long = tmp_path / "long.csv"
    long.write_text("t,q0,tau0\n0,0,0\n1," + "9" * (tables.MAX_LINE_CHARS + 10) + ",0\n")
    refused(lambda: io.read_csv(long), "long.csv", "line 3", cls=phri.DomainError)
    wide = tmp_path / "wide.csv"
    n = tables.MAX_COLUMNS + 1
    wide.write_text(",".join(f"c{i}" for i in range(n)) + "\n" + ",".join("0" * n) + "\n")
    refused(lambda: io.read_csv(wide), "wide.csv", f"{n} columns", cls=phri.DomainError)
    gz = tmp_path / "huge_header.csv.gz"
    gz.write_bytes(gzip.compress(b"t," + b"q" * (3 << 20) + b"\n0,0\n"))
    refused(lambda: io.read_csv(gz), "huge_header.csv.gz", "line 1", cls=phri.DomainError)
