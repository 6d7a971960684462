"""phri.safety.sweep: seeded Monte Carlo runs in parallel (local processes and a local Dask cluster
of two workers give identical rows), committed to an SQLite database one transaction per run,
interrupted, killed and resumed, guarded against a second writer and against foreign or corrupt
files, exported to CSV and Parquet, and summarized.

Short runs (`quick=True`) and fixed thresholds keep this file to about a minute.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from phri import PhriError, report
from phri.safety import sweep as sw
from phri.safety.sweep import flat as ex

SWEEP = sw.SweepSpec(n=8, seed=3, quick=True)
#: Fixed thresholds (N·m) instead of the calibration, to keep the tests short.
THR = {f"{s}/{f}": [6.0, 2.0] for s in SWEEP.sensors for f in SWEEP.friction}

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _rows(path: Path) -> list[dict]:
    """Every row of a sweep database, in index order."""
    return list(sw.read_rows(path))


def _count(path: Path) -> int:
    """Rows committed so far (a plain query: cheap enough to poll while a sweep runs)."""
    if not path.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as conn:
            return int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except sqlite3.Error:
        return 0


def _same(a: list[dict], b: list[dict]) -> bool:
    """Whether two lists of rows are equal, NaN equal to NaN."""
    if len(a) != len(b):
        return False
    for ra, rb in zip(a, b, strict=True):
        for k in sw.ROW_FIELDS:
            x, y = ra[k], rb[k]
            if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
                continue
            if x != y:
                return False
    return True


@pytest.fixture(scope="module")
def local_db(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("local") / "local.db"
    res = sw.run_sweep(SWEEP, path, workers=2, thresholds=THR)
    assert res.done == SWEEP.n and res.ran == SWEEP.n and not res.interrupted
    return path


def test_samples_depend_only_on_spec_and_index() -> None:
    a = [sw.sample(SWEEP, i) for i in range(20)]
    b = [sw.sample(SWEEP, i) for i in reversed(range(20))][::-1]
    assert a == b
    assert len({s["run_seed"] for s in a}) == 20
    assert {s["kind"] for s in a} == {"collision", "press", "free"}
    assert sw.sample(sw.SweepSpec(seed=4), 0) != sw.sample(sw.SweepSpec(seed=3), 0)
    for s in a:
        if s["kind"] == "collision":
            assert 0.1 <= s["speed_m_s"] <= 0.5 and s["link"] in (0, 1)
        if s["kind"] == "press":
            assert s["reaction"] == "none" and 5.0 <= s["press_force_n"] <= 20.0


def test_rows_are_complete_and_survive_the_database(local_db) -> None:
    rows = _rows(local_db)
    assert [r["index"] for r in rows] == list(range(SWEEP.n))
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    direct = sw.run_index(2, SWEEP.to_dict(), THR)
    assert _same([direct], [rows[2]])
    # The spec and the thresholds live in the same file; at rest it is that one file.
    assert sw.stored_spec(local_db) == SWEEP and sw.stored_thresholds(local_db) == THR
    assert sorted(p.name for p in local_db.parent.iterdir()) == ["local.db"]
    with sqlite3.connect(local_db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert conn.execute('SELECT COUNT(DISTINCT "index") FROM runs').fetchone()[0] == 8


def test_dask_cluster_of_two_workers_gives_the_same_rows(local_db, tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        res = sw.run_sweep(SWEEP, tmp_path / "dask.db", scheduler=client, thresholds=THR)
        assert res.done == SWEEP.n
        # an address works as well as a client (first 3 runs)
        res3 = sw.run_sweep(
            sw.SweepSpec.from_dict({**SWEEP.to_dict(), "n": 3}),
            tmp_path / "dask3.db",
            scheduler=cluster.scheduler_address,
            thresholds=THR,
        )
        assert res3.done == 3
    assert _same(_rows(tmp_path / "dask.db"), _rows(local_db))
    assert _same(_rows(tmp_path / "dask3.db"), _rows(local_db)[:3])


_SCRIPT = textwrap.dedent(
    """
    import json, sys
    from phri.safety import sweep as sw
    if __name__ == "__main__":
        spec = sw.SweepSpec.from_dict(json.loads(sys.argv[1]))
        try:
            res = sw.run_sweep(spec, sys.argv[2], workers=int(sys.argv[3]),
                               thresholds=json.loads(sys.argv[4]), resume=sys.argv[5] == "1")
        except sw.PhriError as exc:
            print(str(exc), file=sys.stderr)
            sys.exit(2)
        print(json.dumps({"done": res.done, "interrupted": res.interrupted}))
        sys.exit(130 if res.interrupted else 0)
    """
)


def _start(
    tmp_path: Path, out: Path, workers: int, spec: sw.SweepSpec = SWEEP, resume: bool = False
) -> subprocess.Popen:
    script = tmp_path / "run_sweep.py"
    script.write_text(_SCRIPT.replace("sw.PhriError", "__import__('phri').PhriError"))
    args = [json.dumps(spec.to_dict()), str(out), str(workers), json.dumps(THR), str(int(resume))]
    return subprocess.Popen(
        [sys.executable, str(script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a Ctrl-C of our own: signal the group, not pytest
    )


def _wait_rows(path: Path, k: int, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if _count(path) >= k:
            return
        if proc.poll() is not None:
            pytest.fail(f"sweep ended early: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no rows appeared")


def test_ctrl_c_keeps_finished_rows_and_resume_runs_only_the_missing(local_db, tmp_path) -> None:
    out = tmp_path / "int.db"
    proc = _start(tmp_path, out, workers=1)
    _wait_rows(out, 2, proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the sweep and its workers
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr, stderr
    kept = _rows(out)
    assert 2 <= len(kept) < SWEEP.n
    full = {r["index"]: r for r in _rows(local_db)}
    assert _same(kept, [full[r["index"]] for r in kept])  # committed rows are complete
    res = sw.run_sweep(SWEEP, out, workers=2, resume=True)
    assert res.skipped == len(kept) and res.ran == SWEEP.n - len(kept)
    assert _same(_rows(out), _rows(local_db))


def _descendants(pid: int) -> list:
    psutil = pytest.importorskip("psutil")
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def test_kill_9_mid_run_then_resume_gives_exactly_the_uninterrupted_rows(tmp_path):
    """A sweep killed with SIGKILL keeps every committed row; its workers exit by themselves
    (no orphan 10 s later); --resume then gives exactly n unique rows, identical to an
    uninterrupted sweep. Forty runs, so that the kill lands mid-run."""
    psutil = pytest.importorskip("psutil")
    spec = sw.SweepSpec(n=40, seed=3, quick=True)
    out = tmp_path / "killed.db"
    proc = _start(tmp_path, out, workers=2, spec=spec)
    _wait_rows(out, 3, proc)
    children = _descendants(proc.pid)
    assert children, "the sweep has worker processes"
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 10.0
    alive = children
    while alive and time.monotonic() < deadline:
        time.sleep(0.2)
        alive = [c for c in alive if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert not alive, f"orphans 10 s after the parent died: {[c.cmdline() for c in alive]}"
    kept = _rows(out)  # the file was left mid-run: it still opens, its rows are whole
    assert 3 <= len(kept) < spec.n, "the kill did not land mid-run"
    res = sw.run_sweep(spec, out, workers=2, resume=True)
    assert res.skipped == len(kept) and res.ran == spec.n - len(kept) and res.done == spec.n
    rows = _rows(out)
    assert [r["index"] for r in rows] == list(range(spec.n))  # n unique rows
    reference = sw.run_sweep(spec, tmp_path / "whole.db", workers=2, thresholds=THR)
    assert reference.done == spec.n and not reference.interrupted
    assert _same(rows, _rows(tmp_path / "whole.db"))


def test_a_second_writer_is_refused_and_the_first_keeps_running(local_db, tmp_path) -> None:
    # Long enough that the first is still running while the second starts (its imports take
    # about a second): the first is stopped with Ctrl-C once the second has been refused.
    spec = sw.SweepSpec(n=400, seed=3, quick=True)
    out = tmp_path / "busy.db"
    first = _start(tmp_path, out, workers=1, spec=spec)
    _wait_rows(out, 1, first)
    second = _start(tmp_path, out, workers=1, spec=spec, resume=True)
    _, err = second.communicate(timeout=60)
    assert second.returncode == 2, err
    assert "another sweep is writing to it" in err and "busy.db" in err, err
    with pytest.raises(PhriError, match="another sweep is writing to it"):
        sw.run_sweep(spec, out, resume=True, thresholds=THR)
    assert first.poll() is None, "the first sweep ended before the second was refused"
    seen = _count(out)
    _wait_rows(out, seen + 1, first)  # and it keeps committing rows
    os.killpg(first.pid, signal.SIGINT)
    stdout, stderr = first.communicate(timeout=120)
    assert first.returncode == 130, (stdout, stderr)
    rows = _rows(out)
    assert len(rows) == len({r["index"] for r in rows}) >= seen + 1
    # A run's draw depends on the seed and its index only (not n): the rows the first sweep
    # committed are those of the uninterrupted eight-run sweep, bit for bit.
    ours = {r["index"]: r for r in rows}
    common = [r for r in _rows(local_db) if r["index"] in ours]
    assert common and _same([ours[r["index"]] for r in common], common)


def test_a_killed_worker_is_replaced_and_its_run_retried(local_db, tmp_path) -> None:
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "kill.db"
    proc = _start(tmp_path, out, workers=2)
    _wait_rows(out, 1, proc)
    workers = [
        c
        for c in psutil.Process(proc.pid).children()
        if "resource_tracker" not in " ".join(c.cmdline())
    ]
    assert workers
    workers[0].kill()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, (stdout, stderr)
    assert _same(_rows(out), _rows(local_db))


def _copy(db: Path, to: Path) -> Path:
    shutil.copy(db, to)
    return to


def test_foreign_and_corrupt_files_are_refused_never_appended_to(local_db, tmp_path) -> None:
    cases: dict[str, Path] = {}
    (tmp_path / "text.db").write_text("index,status\n0,ok\n")
    cases["not an SQLite file"] = tmp_path / "text.db"
    with sqlite3.connect(tmp_path / "other.db") as conn:
        conn.execute("CREATE TABLE runs (x)")
    cases["another application's SQLite file"] = tmp_path / "other.db"
    flipped = _copy(local_db, tmp_path / "flipped.db")
    data = bytearray(flipped.read_bytes())
    for k in range(4096 + 100, len(data), 997):  # bit flips across every page but the first
        data[k] ^= 0x5A
    flipped.write_bytes(bytes(data))
    cases["corrupt"] = flipped
    truncated = _copy(local_db, tmp_path / "truncated.db")
    truncated.write_bytes(truncated.read_bytes()[: 4096 + 10])
    cases["corrupt|malformed"] = truncated
    # Rows outside the sweep, written behind phri's back.
    for name, sql in {
        "index": 'UPDATE runs SET "index" = 999999 WHERE "index" = 7',
        "missing-key": "DELETE FROM meta WHERE key = 'thresholds'",
        "spec": "UPDATE meta SET value = '{\"n\": \"eight\"}' WHERE key = 'spec'",
    }.items():
        bad = _copy(local_db, tmp_path / f"{name}.db")
        with sqlite3.connect(bad) as conn:
            conn.execute(sql)
        cases[
            {"index": "outside 0…7", "missing-key": "lack the entry 'thresholds'"}.get(
                name, "settings are not valid"
            )
        ] = bad
    for match, path in cases.items():
        before = path.read_bytes()
        for call in (
            lambda p=path: sw.run_sweep(SWEEP, p, resume=True),
            lambda p=path: list(sw.read_rows(p)),
            lambda p=path: sw.summarize(p),
            lambda p=path: sw.export(p, tmp_path / "x.csv"),
        ):
            with pytest.raises(PhriError, match=match) as info:
                call()
            assert str(path) in str(info.value)
        assert path.read_bytes() == before, f"{path.name} was changed"
        assert not (tmp_path / "x.csv").exists()
    # --overwrite replaces a phri database, never another file.
    with pytest.raises(PhriError, match="refusing to overwrite"):
        sw.run_sweep(SWEEP, tmp_path / "other.db", overwrite=True, thresholds=THR)


def test_resume_and_overwrite_rules(local_db, tmp_path) -> None:
    with pytest.raises(PhriError, match="exists; use --resume"):
        sw.run_sweep(SWEEP, local_db, thresholds=THR)
    with pytest.raises(PhriError, match="nothing to resume"):
        sw.run_sweep(SWEEP, tmp_path / "none.db", resume=True)
    out = _copy(local_db, tmp_path / "other.db")
    with pytest.raises(PhriError, match="other settings"):
        sw.run_sweep(sw.SweepSpec(n=8, seed=99, quick=True), out, resume=True)
    # resuming a finished file with a larger n runs only the new indices
    res = sw.run_sweep(sw.SweepSpec.from_dict({**SWEEP.to_dict(), "n": 10}), out, resume=True)
    assert res.skipped == 8 and res.ran == 2 and res.done == 10
    assert sw.stored_spec(out).n == 10
    res = sw.run_sweep(SWEEP, out, overwrite=True, thresholds=THR, workers=2)
    assert res.done == 8 and _same(_rows(out), _rows(local_db))


def test_the_store_refuses_rows_outside_the_sweep(tmp_path) -> None:
    with sw.Store.create(tmp_path / "s.db", SWEEP, THR) as store:
        row = sw.run_index(0, SWEEP.to_dict(), THR)
        for bad, match in (
            ({"index": 999999}, "index: run 999999 is outside 0…7"),
            ({"index": -3}, "outside"),
            ({"status": "fine"}, "status"),
        ):
            with pytest.raises(PhriError, match=match):
                store.add({**row, **bad})
        store.add(row)
        store.add(row)  # the same run twice is one row
        store.add({**row, "index": 1, "error": "x" * 200_000})  # a huge field is cut
        assert store.done() == 2
        assert list(store.missing()) == list(range(2, 8))
    rows = _rows(tmp_path / "s.db")
    assert len(rows[1]["error"]) == 2000


def test_export_round_trips_through_csv_and_parquet(local_db, tmp_path) -> None:
    rows = _rows(local_db)
    assert any(isinstance(v, float) and math.isnan(v) for r in rows for v in r.values())
    csv_path = sw.export(local_db, tmp_path / "runs.csv")
    assert _same(ex.read_csv(csv_path), rows)
    pq = pytest.importorskip("pyarrow.parquet")
    pq_path = sw.export(local_db, tmp_path / "runs.parquet")
    table = pq.read_table(pq_path)
    assert table.column_names == list(sw.ROW_FIELDS)
    assert str(table.schema.field("index").type) == "int64"
    assert str(table.schema.field("detected").type) == "bool"
    assert _same(table.to_pylist(), rows)
    with pytest.raises(PhriError, match=r"\.csv or \.parquet"):
        sw.export(local_db, tmp_path / "runs.xlsx")


def test_parquet_without_pyarrow_is_a_clear_error(local_db, tmp_path, monkeypatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name.startswith("pyarrow"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    with pytest.raises(PhriError, match=r"pyarrow.*pip install 'phri\[sweep\]'"):
        sw.export(local_db, tmp_path / "runs.parquet")
    assert not (tmp_path / "runs.parquet").exists()


def test_bad_specs_are_refused_by_name() -> None:
    for changes, match in (
        ({"n": 0}, "n:"),
        ({"n": 10**12}, r"n: must be an integer in \[1, 10000000\]"),
        ({"reactions": ("dodge",)}, "reactions"),
        ({"parts": ("knee",)}, "parts"),
        ({"speed_m_s": (0.5, 0.1)}, "speed_m_s"),
        ({"kinds": (("walk", 1.0),)}, "kinds"),
        ({"mismatch": 0.7}, "mismatch"),
        ({"sensors": ("perfect",)}, "sensors"),
        ({"controller": (("contact_level", 0.5),)}, "controller: unknown setting 'contact_level'"),
    ):
        with pytest.raises(PhriError, match=match):
            sw.SweepSpec(**changes).validate()


def test_a_setting_the_thresholds_make_invalid_fails_before_any_file(tmp_path) -> None:
    spec = sw.SweepSpec(n=4, quick=True, controller=(("contact_threshold", (100.0, 100.0)),))
    with pytest.raises(PhriError, match=r"contact_threshold.*must not exceed threshold"):
        sw.run_sweep(spec, tmp_path / "c.db", thresholds=THR)
    assert list(tmp_path.iterdir()) == []


def test_memory_stays_flat_over_200_runs(tmp_path) -> None:
    psutil = pytest.importorskip("psutil")
    spec = sw.SweepSpec(n=200, seed=5, quick=True)
    me = psutil.Process()
    samples: list[tuple[int, float]] = []
    stop = threading.Event()
    out = tmp_path / "mem.db"

    # Processes an earlier test left running under pytest (a Dask cluster, a pool being torn
    # down) are not the sweep's: only the children that appear during the run are counted.
    before = {c.pid for c in me.children(recursive=True)}

    def watch() -> None:
        while not stop.is_set():
            total = me.memory_info().rss
            for c in me.children(recursive=True):
                if c.pid in before:
                    continue
                try:
                    total += c.memory_info().rss
                except psutil.Error:
                    pass
            samples.append((_count(out), total / 2**20))
            time.sleep(0.1)

    # The pytest process already holds whatever earlier tests loaded (module-scoped results,
    # matplotlib, dask): the sweep's own footprint is the workers plus what it adds to that.
    baseline = me.memory_info().rss / 2**20
    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        res = sw.run_sweep(spec, out, workers=2, thresholds=THR)
    finally:
        stop.set()
        thread.join()
    assert res.done == 200
    early = [m for r, m in samples if 20 <= r < 80]
    late = [m for r, m in samples if r >= 140]
    assert early and late
    assert max(late) < max(early) + 30.0, (max(early), max(late))
    assert max(m for _, m in samples) - baseline < 500.0, (baseline, max(m for _, m in samples))


def test_summary_and_report(local_db, tmp_path) -> None:
    s = sw.summarize(local_db)
    assert s["runs"]["total"] == SWEEP.n
    assert set(s) >= {
        "detection_delay_ms",
        "false_alarms",
        "isolation_accuracy",
        "force_error_pct",
        "point_error_cm",
        "iso_pass_rate",
        "roc",
    }
    roc = s["roc"]
    assert len(roc["scale"]) == len(roc["detection_rate"]) == len(roc["false_alarm_rate"])
    assert all(np.diff(roc["detection_rate"]) <= 0)  # higher thresholds detect less
    text = report.format_summary(s)
    assert "false alarms in free motion" in text and "ISO/TS 15066 pass rate" in text
    paths = report.write_sweep_report(s, tmp_path / "rep")
    assert {p.name for p in paths} == {
        "summary.json",
        "summary.txt",
        "roc.png",
        "detection_delay.png",
    }


def test_cli_sweep_runs_resumes_exports_and_summarizes(tmp_path, capsys) -> None:
    from phri.cli import main

    out = tmp_path / "cli.db"
    argv = ["sweep", "--n", "3", "--out", str(out), "--quick", "--workers", "2", "--no-progress"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "3 runs in" in text and "isolation accuracy" in text
    assert main([*argv[:2], "4", *argv[3:], "--resume"]) == 0
    assert "3 kept from before" in capsys.readouterr().out
    assert main(["sweep", "--summarize", str(out), "--report", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "roc.png").exists()
    assert main(["sweep", "export", str(out), "--to", str(tmp_path / "runs.csv")]) == 0
    assert "4 rows" in capsys.readouterr().out
    assert len(ex.read_csv(tmp_path / "runs.csv")) == 4
    for bad, match in (
        (["sweep", "--n", "3", "--out", str(out)], "exists; use --resume"),
        (["sweep", "--out", str(tmp_path / "x.db"), "--resume"], "no such sweep database"),
        (["sweep", "--summarize", str(tmp_path / "missing.db")], "no such sweep database"),
        (["sweep", "--n", "3"], "--out"),
        (["sweep", "export", str(tmp_path / "missing.db"), "--to", "a.csv"], "missing.db"),
    ):
        assert main(bad) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and match in err[0], err
    assert not (tmp_path / "x.db").exists() and not (tmp_path / "a.csv").exists()


def test_cli_sweep_whose_every_run_failed_exits_non_zero(tmp_path, capsys, monkeypatch) -> None:
    from phri.cli import main
    from phri.safety.sweep import runs

    def failing(spec, s, thr):
        raise RuntimeError("the physics diverged")

    monkeypatch.setattr(runs, "_simulate", failing)
    monkeypatch.setattr(
        "phri.safety.sweep.execution.calibrate", lambda spec, progress=False, executor=None: THR
    )
    # In-process (a scheduler-less run with workers would not see the patch): Dask's client
    # runs tasks in this process when it has no workers... use the synchronous local path.
    monkeypatch.setattr(
        "phri.safety.sweep.execution._local_rows",
        lambda todo, args, workers, pool=None: (runs.run_index(i, *args) for i in todo),
    )
    out = tmp_path / "bad.db"
    code = main(["sweep", "--n", "3", "--out", str(out), "--quick", "--no-progress"])
    captured = capsys.readouterr()
    assert code == 1, captured
    err = [ln for ln in captured.err.splitlines() if "error" in ln]
    assert len(err) == 1 and "every run of this call failed" in err[0], captured.err
    assert "the physics diverged" in err[0]
    assert sw.count_rows(out) == 3  # the failed rows are kept, for the record
