"""Generated documents thrown at the readers: CSV and Parquet robot logs (with and without a
column map), URDF robots, TOML robots and column maps, and the options of `phri analyze` and
`phri sim export`. Only a valid result or one `phri.PhriError` naming the file may come out: no
other exception, no NaN or infinite sample called valid, a message of bounded length; an export
leaves exactly the file asked for, or nothing. Example counts follow the hypothesis profile
(tests/conftest.py: 50 per property by default, 200 under ``HYPOTHESIS_PROFILE=ci``)."""

from __future__ import annotations

import contextlib
import gzip
import io as _io
import math
import tempfile
from pathlib import Path

import numpy as np
import phri
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from phri import io
from phri.cli import build_parser, main

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

#: How long a refusal may be (the messages are bounded; a path adds at most this much).
MAX_MESSAGE = 1200


@contextlib.contextmanager
def workdir():
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


def check_log(log: io.RobotLog) -> None:
    """What a valid log promises."""
    assert len(log) >= 2 and log.n >= 1
    assert np.all(np.isfinite(log.t)) and np.all(np.diff(log.t) > 0)
    for a in (log.q, log.qd, log.tau, log.force, log.contact_distance):
        if a is not None:
            assert np.all(np.isfinite(a))
    assert math.isfinite(log.duration) and math.isfinite(log.period)
    event("read: a valid log")


def refusal(exc: BaseException, name: str) -> None:
    assert isinstance(exc, phri.PhriError), f"{type(exc).__name__}: {exc}"
    event(f"refused: {type(exc).__name__}")
    text = str(exc)
    assert len(text) < MAX_MESSAGE, len(text)
    # the file, or (for a column map given as text) the map's own field
    head = text.split(":", 1)[0].split(".", 1)[0]
    assert name in text or head in ("columns", "joints", "digits"), text


# ------------------------------------------------------------------------------------- CSV
NAMES = ["t", "q0", "q1", "qd0", "qd1", "tau0", "tau1", "force_x", "force_y", "contact_link"]

cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-10, 10).map(lambda x: f"{x:.6g}"),
    st.integers(-(2**70), 2**70).map(str),
    st.sampled_from(["", " ", "nan", "inf", "-inf", "1e400", "-1e-400", "0x10", "1_0", '"3"']),
    st.text(alphabet=st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=5),
)
headers = st.one_of(
    st.just(["t", "q0", "q1", "tau0", "tau1"]),
    st.lists(st.sampled_from(NAMES), min_size=1, max_size=8),
    st.lists(st.text(min_size=0, max_size=4), min_size=1, max_size=6),
)


@st.composite
def csv_documents(draw) -> bytes:
    """A third clean logs (valid), a third clean logs with a few cells changed, a third
    anything: headers, widths and cells of every kind."""
    mode = draw(st.sampled_from(["clean", "mutated", "wild"]))
    header = ["t", "q0", "q1", "tau0", "tau1"] if mode != "wild" else draw(headers)
    width = len(header) if mode != "wild" else draw(st.integers(0, len(header) + 2))
    rows = draw(st.integers(2, 12)) if mode != "wild" else draw(st.integers(0, 12))
    lines = []
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from(["# torque: held", "# torque: x", "#", "# joints: a,a"])))
    lines.append(",".join(header))
    ordered = mode != "wild" or draw(st.booleans())
    for k in range(rows):
        if mode == "wild":
            row = [draw(cells) for _ in range(width)]
        else:
            row = [repr(draw(st.floats(-10, 10))) for _ in range(width)]
            if mode == "mutated" and draw(st.integers(0, 3)) == 0:
                row[draw(st.integers(0, width - 1))] = draw(cells)
        if ordered and row:
            row[0] = repr(k * 1e-3)
        lines.append(",".join(row))
    text = "\n".join(lines) + draw(st.sampled_from(["", "\n", "\r\n", "\n\n"]))
    data = text.encode("utf-8")
    if mode == "wild" and draw(st.booleans()):  # bytes that are not UTF-8, a cut in the middle
        cut = draw(st.integers(0, len(data)))
        data = data[:cut] + draw(st.sampled_from([b"", b"\xff", b"\x00", b'"']))
    return data


column_maps = st.one_of(
    st.none(),
    st.sampled_from(
        [
            "q=q0,q1 tau=tau0,tau1",
            "q=q0,q0",
            "t=q0",
            "q=1,2 tau=3,4",
            "q=q0,q1 current=tau0,tau1 torque_constant=1e200 gear_ratio=1e200",
            "time_unit=ns angles=deg",
            "q=²,³",
            "force=force_x",
            "torque=held",
        ]
    ),
    st.text(max_size=20),
)


@given(doc=csv_documents(), cmap=column_maps, gz=st.booleans(), n=st.sampled_from([None, 1, 2]))
def test_generated_csv_gives_a_valid_log_or_one_phri_error_naming_the_file(doc, cmap, gz, n):
    with workdir() as d:
        p = d / ("run.csv.gz" if gz else "run.csv")
        p.write_bytes(gzip.compress(doc) if gz else doc)
        try:
            columns = io.ColumnMap.parse(cmap) if cmap is not None else None
            log = io.read_csv(p, columns, n=n, torque="held")
        except Exception as exc:
            refusal(exc, "run.csv")
        else:
            check_log(log)


# ---------------------------------------------------------------------------------- Parquet
@st.composite
def parquet_tables(draw):
    import datetime

    import pyarrow as pa

    clean = draw(st.booleans())
    rows = draw(st.integers(2 if clean else 0, 8))
    names = (
        ["t", "q0", "tau0"]
        if clean
        else draw(st.lists(st.sampled_from(NAMES), min_size=1, max_size=5))
    )
    kinds = st.sampled_from(["f8", "i8", "bool", "ts", "dur", "date", "str", "null"])
    cols = {}
    for k, name in enumerate(names):
        kind = draw(kinds) if draw(st.integers(0, 3)) == 0 else "f8"
        wild = st.floats(allow_nan=True, allow_infinity=True)
        values = draw(st.lists(st.floats(-10, 10) if clean else wild, min_size=rows, max_size=rows))
        if k == 0 and (clean or draw(st.booleans())):
            values = [i * 1e-3 for i in range(rows)]
        ints = [int(v) if math.isfinite(v) and abs(v) < 1e15 else 0 for v in values]
        if kind == "f8":
            arr = pa.array(values, type=pa.float64())
        elif kind == "i8":
            arr = pa.array(ints, type=pa.int64())
        elif kind == "bool":
            arr = pa.array([v > 0 for v in values])
        elif kind == "ts":
            arr = pa.array(ints, type=pa.timestamp(draw(st.sampled_from(["s", "ms", "ns"]))))
        elif kind == "dur":
            arr = pa.array(ints, type=pa.duration("us"))
        elif kind == "date":
            arr = pa.array([datetime.date(2020, 1, 1)] * rows)
        elif kind == "str":
            arr = pa.array([repr(v) for v in values])
        else:
            arr = pa.nulls(rows)
        cols[f"{name}"] = arr
    meta = draw(
        st.sampled_from(
            [None, {b"phri.torque": b"held"}, {b"phri.torque": b"\xff"}, {b"\xfe": b"x"}]
        )
    )
    return cols, meta


@given(table=parquet_tables(), cmap=column_maps)
def test_generated_parquet_gives_a_valid_log_or_one_phri_error_naming_the_file(table, cmap):
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols, meta = table
    with workdir() as d:
        p = d / "run.parquet"
        try:
            t = pa.table(cols)
        except (pa.ArrowInvalid, ValueError):  # duplicate names: pyarrow itself refuses
            return
        if meta is not None:
            t = t.replace_schema_metadata(meta)
        pq.write_table(t, p)
        try:
            columns = io.ColumnMap.parse(cmap) if cmap is not None else None
            log = io.read_parquet(p, columns, torque="held")
        except Exception as exc:
            refusal(exc, "run.parquet")
        else:
            check_log(log)


# ------------------------------------------------------------------------------------- URDF
numbers = st.one_of(
    st.floats(-2, 2).map(lambda x: f"{x:.4g}"),
    st.sampled_from(["0", "1", "-1", "nan", "inf", "1e308", "-1e-300", "x", "", "1 2"]),
)


@st.composite
def urdf_documents(draw) -> str:
    """Chains of up to four moving links: half of them clean (valid), half with any of the
    names, numbers, joint kinds, axes and the tip frame changed."""
    clean = draw(st.booleans())

    def pick(good, bad):
        """`good` in a clean document, else sometimes a draw from `bad`."""
        return good if clean or draw(st.integers(0, 3)) else draw(bad)

    moving = draw(st.integers(1 if clean else 0, 4))
    links = ['<link name="base"/>']
    joints = []
    names = ["base"]
    for k in range(moving + (0 if clean else draw(st.integers(0, 2)))):
        name = pick(f"l{k}", st.sampled_from(["l0", "base", ""]))
        if clean or draw(st.integers(0, 3)):
            t = {
                a: pick(v, numbers)
                for a, v in (
                    ("ixx", "0.001"),
                    ("iyy", "0.02"),
                    ("izz", "0.02"),
                    ("ixy", "0"),
                    ("ixz", "0"),
                    ("iyz", "0"),
                )
            }
            mass = pick(draw(st.sampled_from(["1.0", "0.5", "3"])), numbers)
            inertial = (
                f'<inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/><inertia '
                + " ".join(f'{a}="{v}"' for a, v in t.items())
                + "/></inertial>"
            )
        else:
            inertial = ""
        links.append(f'<link name="{name}">{inertial}</link>')
        parent = pick(names[-1], st.sampled_from(names))
        kind = pick(
            draw(st.sampled_from(["revolute", "continuous"])),
            st.sampled_from(["fixed", "prismatic", "?"]),
        )
        axis = pick(
            draw(st.sampled_from(["0 0 1", "0 0 -1"])),
            st.sampled_from(["0 1 0", "1 0 0", "0 0 0", "a"]),
        )
        x = pick("0" if k == 0 else "0.3", numbers)
        joints.append(
            f'<joint name="{pick(f"j{k}", st.just("j0"))}" type="{kind}">'
            f'<parent link="{parent}"/><child link="{name}"/><origin xyz="{x} 0 0"/>'
            f'<axis xyz="{axis}"/></joint>'
        )
        names.append(name)
    if clean or draw(st.booleans()):
        links.append('<link name="tip"/>')
        joints.append(
            f'<joint name="tipj" type="fixed"><parent link="{names[-1]}"/><child link="tip"/>'
            '<origin xyz="0.3 0 0"/></joint>'
        )
    body = "".join(links + joints)
    doc = f'<?xml version="1.0"?><robot name="r">{body}</robot>'
    if not clean and draw(st.integers(0, 5)) == 0:
        doc = doc[: draw(st.integers(0, len(doc)))]
    return doc


@given(doc=urdf_documents())
def test_generated_urdf_gives_a_valid_arm_or_one_phri_error_naming_the_file(doc):
    with workdir() as d:
        p = d / "robot.urdf"
        p.write_text(doc)
        try:
            robot = io.load_robot(p)
        except Exception as exc:
            refusal(exc, "robot.urdf")
        else:
            arm = robot.arm
            for k in ("lengths", "masses", "inertias"):
                v = np.asarray(getattr(arm, k))
                assert np.all(np.isfinite(v)) and np.all(v > 0), (k, v)
            assert np.all(np.isfinite(arm.com))
            event("read: a valid arm")


# ------------------------------------------------------------------------------------- TOML
toml_values = st.recursive(
    st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(10**30), 10**30).map(str),
        st.sampled_from(["true", '"x"', '"q0,q1"', "[]", "{}", "nan", "-inf"]),
        st.integers(4300, 6000).map(lambda k: "1" * k),  # too long for int()
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3).map(lambda v: "[" + ", ".join(v) + "]"),
        st.dictionaries(st.sampled_from(["a", "b", "q"]), inner, max_size=2).map(
            lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
        ),
    ),
    max_leaves=6,
)
ROBOT_KEYS = ["lengths", "masses", "com", "inertias", "gravity", "n", "name", "junk"]
MAP_KEYS = [
    "t",
    "q",
    "qd",
    "tau",
    "current",
    "torque_constant",
    "gear_ratio",
    "force",
    "angles",
    "time_unit",
    "torque",
    "joints",
    "columns",
    "zz",
]


#: Documents a generator starts from (then changes, or not): a valid robot, a valid map.
CLEAN_TOML = {
    "robot": {"lengths": "[0.5, 0.4]", "masses": "[8.0, 3.0]", "gravity": "9.81"},
    None: {"q": '"q0,q1"', "tau": '["tau0", "tau1"]', "angles": '"deg"'},
}


@st.composite
def toml_documents(draw, table: str | None, keys: list[str]) -> bytes:
    clean = draw(st.booleans())
    lines = [f"[{table}]"] if table and (clean or draw(st.integers(0, 5))) else []
    entries = dict(CLEAN_TOML[table]) if clean else {}
    for key in draw(st.lists(st.sampled_from(keys), max_size=2 if clean else 5, unique=True)):
        if not clean or draw(st.integers(0, 2)) == 0:
            entries[key] = draw(toml_values)
    lines += [f"{key} = {value}" for key, value in entries.items()]
    data = ("\n".join(lines) + "\n").encode()
    if not clean and draw(st.integers(0, 6)) == 0:
        data += draw(st.sampled_from([b"\xff", b"[[", b"x = ", b"[" * 3000]))
    return data


@given(doc=toml_documents("robot", ROBOT_KEYS))
def test_generated_toml_robot_gives_an_arm_or_one_phri_error_naming_the_file(doc):
    with workdir() as d:
        p = d / "robot.toml"
        p.write_bytes(doc)
        try:
            robot = io.load_robot(p)
        except Exception as exc:
            refusal(exc, "robot.toml")
        else:
            assert np.all(np.isfinite(robot.arm.masses))
            event("read: a valid arm")


@given(doc=toml_documents(None, MAP_KEYS))
def test_generated_toml_column_map_parses_or_is_one_phri_error_naming_the_file(doc):
    with workdir() as d:
        p = d / "map.toml"
        p.write_bytes(doc)
        try:
            io.ColumnMap.parse(str(p))
        except Exception as exc:
            refusal(exc, "map.toml")
        else:
            event("read: a valid map")


# ------------------------------------------------------------------------ CLI: analyze, sim
ANALYZE_OPTIONS = {
    "--gain": st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=4)
    ),
    "--window": st.one_of(
        st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)).map(
            lambda a: f"{a[0]!r}:{a[1]!r}"
        ),
        st.text(max_size=6),
    ),
    "--gravity": st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=4)
    ),
    "--joints": st.text(max_size=8),
    "--columns": column_maps.map(lambda c: c or ""),
    "--torque": st.sampled_from(["held", "sampled", "x", ""]),
}


@pytest.mark.parametrize("option", list(ANALYZE_OPTIONS))
@settings(suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_analyze_options_and_inputs_are_valid_or_one_line_exit_2(option, data):
    """Parsing, then reading the log and the robot (the analysis itself is tested elsewhere):
    a fuzzed option is accepted with a finite value, or refused in one line naming it or the
    file, exit status 2."""
    from phri.cli import analyze as analyze_cli
    from phri.cli.args import UsageError

    value = data.draw(ANALYZE_OPTIONS[option], label=option)
    with workdir() as d:
        log = io.write_csv(
            io.RobotLog(
                t=np.arange(300) * 1e-3,
                q=np.zeros((300, 2)),
                qd=np.zeros((300, 2)),
                tau=np.zeros((300, 2)),
                torque="held",
            ),
            d / "run.csv",
        )
        robot = Path(phri.__file__).parent / "data" / "sample_robot.toml"
        argv = [
            "analyze",
            str(log),
            "--robot",
            str(robot),
            f"{option}={value}",
            "--out",
            str(d / "o"),
        ]
        err = _io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                args = build_parser().parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 2
            lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
            assert len(lines) == 1 and option in lines[0], lines
            return
        for v in (args.gain, args.gravity, *(args.window or ())):
            assert v is None or math.isfinite(v)
        try:
            got, _ = analyze_cli._inputs(args)
        except UsageError as exc:
            assert len(str(exc)) < MAX_MESSAGE and "\n" not in str(exc).strip()
        else:
            check_log(got)
        assert not (d / "o").exists()


@pytest.fixture
def small_sim(monkeypatch):
    from phri import sim

    monkeypatch.setattr(sim, "run", lambda scenario: None)
    small = io.RobotLog(
        t=np.arange(50) * 1e-3,
        q=np.zeros((50, 2)),
        qd=np.zeros((50, 2)),
        tau=np.ones((50, 2)),
        torque="held",
    )
    monkeypatch.setattr(io.RobotLog, "from_sim", classmethod(lambda cls, log, source="": small))


TARGETS = st.one_of(
    st.sampled_from(
        [
            "run.csv",
            "run.csv.gz",
            "run.parquet",
            "bag",
            "run.bag",
            "run.db3",
            "run.mcap",
            "run.txt",
            "run",
            ".csv",
            "a b.csv",
            "runs#1.csv",
            "p%41.parquet",
            "sub/run.csv",
            "",
            ".",
        ]
    ),
    st.text(alphabet="abc.#%? _-", min_size=1, max_size=8),
)


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    target=TARGETS,
    digits=st.one_of(st.none(), st.integers(-3, 20).map(str), st.text(max_size=3)),
    storage=st.sampled_from(["sqlite3", "mcap", "zip"]),
)
def test_sim_export_writes_exactly_its_target_or_nothing(small_sim, target, digits, storage):
    with workdir() as d:
        argv = ["sim", "export", "held-contact", "--to", str(d / target), "--storage", storage]
        if digits is not None:
            argv += [f"--digits={digits}"]
        err = _io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(_io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code
        lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
        left = sorted(p.name for p in d.iterdir())
        if code == 0:
            written = d / target
            assert left == [written.name], left
            back = io.read_log(written, n=2)
            assert len(back) == 50
        else:
            assert code in (1, 2) and len(lines) == 1, (code, lines)
            assert not any(".partial" in name for name in left), left
            assert left == [], left
