"""Column-map corrections of logs as they come: scale, sign, offset, shift and clip, applied in
that order after the units, each error naming its key."""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from phri import io


def _table(path, rows: int = 50) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(4)
    cols = {
        "time_ms": np.arange(rows) * 2.0,
        "p1": rng.uniform(-90, 90, rows),
        "p2": rng.uniform(-90, 90, rows),
        "e1": rng.uniform(-8, 8, rows),
        "e2": rng.uniform(-8, 8, rows),
    }
    header = ",".join(cols)
    body = "\n".join(",".join(repr(float(cols[c][k])) for c in cols) for k in range(rows))
    path.write_text(header + "\n" + body + "\n")
    return cols


BASE = "t=time_ms time_unit=ms q=p1,p2 tau=e1,e2 angles=deg torque=held"


def test_the_corrections_apply_in_their_documented_order(tmp_path):
    path = tmp_path / "log.csv"
    raw = _table(path)
    spec = BASE + " scale.tau=2,0.5 sign=1,-1 offset=-1.5708,0.25 shift.tau=1 clip.tau=6,3"
    log = io.read_csv(path, columns=io.ColumnMap.parse(spec))
    # Independent: units, then scale, sign, offset (q), then tau from the next row, then clip.
    q = np.column_stack([raw["p1"], raw["p2"]]) * math.pi / 180.0
    q = q * [1.0, -1.0] + [-1.5708, 0.25]
    tau = np.column_stack([raw["e1"], raw["e2"]]) * [2.0, 0.5] * [1.0, -1.0]
    tau = np.clip(tau[1:], [-6.0, -3.0], [6.0, 3.0])
    assert len(log) == 49  # the last row has no next torque
    np.testing.assert_allclose(log.t, raw["time_ms"][:-1] * 1e-3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(log.q, q[:-1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(log.tau, tau, rtol=0, atol=1e-14)
    assert np.abs(log.tau[:, 0]).max() == pytest.approx(6.0)  # the clip bit (e1·2 reaches 16)
    assert log.meta["corrections"]["shift"] == {"tau": 1}


def test_a_negative_shift_drops_the_first_rows(tmp_path):
    path = tmp_path / "log.csv"
    raw = _table(path)
    log = io.read_csv(path, columns=io.ColumnMap.parse(BASE + " shift.q=-2"))
    assert len(log) == 48
    np.testing.assert_allclose(log.q[:, 0], np.deg2rad(raw["p1"][:-2]), atol=1e-14)
    np.testing.assert_allclose(log.tau[:, 0], raw["e1"][2:], atol=1e-14)


def test_the_offset_of_the_stumble_is_a_key_now():
    # `--columns "... offset=-1.57,0"` was "unknown key 'offset'".
    m = io.ColumnMap.parse("q=a,b tau=c,d offset=-1.57,0")
    assert m.offset == (-1.57, 0.0)


def test_corrections_from_a_toml_file(tmp_path):
    path = tmp_path / "log.csv"
    raw = _table(path)
    spec = tmp_path / "map.toml"
    spec.write_text(
        '[columns]\nt = "time_ms"\ntime_unit = "ms"\nq = ["p1", "p2"]\ntau = ["e1", "e2"]\n'
        'angles = "deg"\ntorque = "held"\nsign = [-1, 1]\n'
        "[columns.shift]\ntau = 1\n[columns.clip]\ntau = [4.0]\n"
    )
    log = io.read_csv(path, columns=io.ColumnMap.parse(str(spec)))
    np.testing.assert_allclose(log.tau[:, 0], np.clip(-raw["e1"][1:], -4, 4), atol=1e-14)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("offset=nan,0", "columns.offset"),
        ("sign=1,2", "columns.sign"),
        ("shift.tau=0.5", "columns.shift.tau"),
        ("clip.tau=-1", "columns.clip.tau"),
        ("scale.tau=0", "columns.scale.tau"),
        ("scale.torque=2", "columns.scale.torque: unknown signal"),
        ("bias.tau=2", "unknown key 'bias.tau'"),
        ("shift.tau=1 shift.tau=2", "'shift.tau' given twice"),
    ],
)
def test_bad_corrections_name_the_key(extra, message):
    with pytest.raises(phri.PhriError, match=message.replace(".", r"\.")):
        io.ColumnMap.parse(BASE + " " + extra)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("offset=1,2,3", "columns.offset: expected 1 value or 2"),
        ("shift.qd=1", "columns.shift.qd: the log has no qd"),
        ("shift.tau=30 shift.q=-30", "leave fewer than 2"),
    ],
)
def test_corrections_the_log_cannot_take_name_the_file_and_key(tmp_path, extra, message):
    path = tmp_path / "log.csv"
    _table(path)
    with pytest.raises(phri.PhriError, match=message):
        io.read_csv(path, columns=io.ColumnMap.parse(BASE + " " + extra))
