"""The run log (phri.io, format tag "phri.sim.log"): save + load is identity; damaged files raise
PhriError."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import phri
import pytest
from phri import sim


def make_log(ticks: int = 500) -> sim.Log:
    rng = np.random.default_rng(0)
    signals = {
        "time": np.arange(ticks) * 1e-3,
        "q_true": rng.normal(size=(ticks, 2)),
        "detected": rng.random(ticks) > 0.9,
        "contact_link": rng.integers(-1, 2, ticks),
        "obstacle_displacement": rng.normal(size=(ticks, 1, 2)),
    }
    meta = {
        "scenario": sim.held_contact().to_dict(),
        "dt": 1e-3,
        "parts": [{"name": "hand", "region": "hand"}],
        "note": "x" * 10,
        "inf": None,
    }
    return sim.Log(signals, meta)


def test_save_load_is_identity(tmp_path):
    log = make_log()
    for compress in (True, False):
        path = log.save(tmp_path / f"run{compress}", compress=compress)
        assert path.suffix == ".npz" and path.exists()
        back = sim.load(path)
        assert back == log
        for name in log:
            assert back[name].dtype == log[name].dtype
            assert back[name].tobytes() == log[name].tobytes()
        assert back.meta == log.meta
        assert back.meta["scenario"]["hand"]["distance"] == 0.35
        assert sim.Log.load(path) == log


def test_log_access_and_inequality():
    log = make_log()
    assert log.q_true is log["q_true"]
    assert len(log) == 500 and "detected" in log and log.names[0] == "time"
    with pytest.raises(AttributeError):
        _ = log.nothing
    other = make_log()
    other.signals["q_true"][3, 1] += 1e-15
    assert other != log
    with pytest.raises(phri.PhriError, match=r"same number of ticks"):
        sim.Log({"a": np.zeros(3), "b": np.zeros(4)})
    with pytest.raises(phri.PhriError, match=r"JSON"):
        sim.Log({"a": np.zeros(3)}, {"bad": object()})


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.npz"
    with pytest.raises(phri.PhriError, match=r"nope.npz: no such log file"):
        sim.load(missing)


def test_truncated_file(tmp_path):
    path = make_log(5000).save(tmp_path / "run.npz")
    data = path.read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 100):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(phri.PhriError, match=rf"cut{cut}.npz"):
            sim.load(bad)


def test_corrupt_file(tmp_path):
    path = make_log(5000).save(tmp_path / "run.npz", compress=False)
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(64)  # zeroed block inside a signal: CRC mismatch
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(phri.PhriError, match=r"corrupt.npz"):
        sim.load(bad)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all" * 10)
    with pytest.raises(phri.PhriError, match=r"junk.npz: corrupt or truncated"):
        sim.load(junk)


def rewrite(path, tmp_path, name, edit):
    """Copies the npz at `path` to `name`, letting `edit(dict of arrays)` change entries."""
    with np.load(path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    edit(arrays)
    out = tmp_path / name
    np.savez(out, **arrays)
    return out


def test_missing_and_inconsistent_entries(tmp_path):
    path = make_log().save(tmp_path / "run.npz")
    cases = {
        "no_signal.npz": (lambda a: a.pop("q_true"), r"missing signal\(s\) \['q_true'\]"),
        "no_meta.npz": (lambda a: a.pop("__meta__"), "missing the '__meta__'"),
        "extra.npz": (lambda a: a.update(extra=np.zeros(500)), "unexpected entries"),
        "short.npz": (lambda a: a.update(q_true=a["q_true"][:-1]), "signal 'q_true' has shape"),
        "badjson.npz": (lambda a: a.update(__meta__=np.array("{not json")), ".*not valid JSON"),
        "wrongtag.npz": (
            lambda a: a.update(__meta__=np.array(json.dumps({"format": "x"}))),
            "not a phri.sim.log file",
        ),
        "numbers.npz": (lambda a: a.update(__meta__=np.arange(3)), ".*not a JSON string"),
    }
    for name, (edit, message) in cases.items():
        bad = rewrite(path, tmp_path, name, edit)
        with pytest.raises(phri.PhriError, match=rf"{name}: {message}"):
            sim.load(bad)


def test_pickled_entry_is_refused(tmp_path):
    path = make_log().save(tmp_path / "run.npz")
    bad = rewrite(
        path,
        tmp_path,
        "pickled.npz",
        lambda a: a.update(q_true=np.array([{"x": 1}] * 500, dtype=object)),
    )
    with pytest.raises(phri.PhriError, match=r"pickled.npz"):
        sim.load(bad)


def test_zip_without_npy_members(tmp_path):
    bad = tmp_path / "plainzip.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("hello.txt", "hi")
    with pytest.raises(phri.PhriError, match=r"plainzip.npz"):
        sim.load(bad)


def test_simulated_log_round_trips_with_unlimited_torques(tmp_path):
    """A real run of a 3-link arm (no motor limit: inf in the scenario metadata) saves and
    loads back identical, and its scenario rebuilds from the file."""
    sc = sim.Scenario.from_dict(
        {"robot": {"lengths": [0.3, 0.3, 0.2], "masses": [3.0, 2.0, 1.0]}, "duration": 0.3}
    )
    log = sim.run(sc, progress=False)
    back = sim.load(log.save(tmp_path / "three"))
    assert back == log
    assert back.meta["scenario"]["controller"]["torque_limit"] == float("inf")
    assert sim.Scenario.from_dict(back.meta["scenario"]) == sc
