"""The sweep database and its exports never touch a file they were not asked to: odd characters
in a path name the file opened, an export never replaces the database or a user's file, the
whole schema is checked (triggers, views, dropped CHECK constraints), a locked or read-only
database is reported as such in one message, and a FIFO is refused without blocking."""

from __future__ import annotations

import os
import sqlite3
import stat
import sys
import threading
from pathlib import Path

import phri
import pytest
from phri.cli import main
from phri.safety import sweep as sw
from phri.safety.sweep import store as st

SWEEP_SPEC = sw.SweepSpec(n=4, seed=3, quick=True)
THR = {f"{s}/{f}": [6.0, 2.0] for s in SWEEP_SPEC.sensors for f in SWEEP_SPEC.friction}


def fake_row(index: int, **changes) -> dict:
    """A row of the right types (its values need not come from a run)."""
    row = {}
    for name in st.ROW_FIELDS:
        kind = st._kind(name)
        row[name] = {"bool": False, "int": 0, "str": "x", "float": 0.5}[kind]
    row.update(index=index, status="ok", peak_force_n=12.5, detected=False)
    row.update(changes)
    return row


def make_db(path: Path, rows: int = 2) -> Path:
    with sw.Store.create(path, SWEEP_SPEC, THR) as store:
        for i in range(rows):
            store.add(fake_row(i))
    return path


def user_sqlite(path: Path) -> bytes:
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE thesis (chapter TEXT)")
    conn.execute("INSERT INTO thesis VALUES ('one')")
    conn.commit()
    conn.close()
    return path.read_bytes()


def refused(call, *words: str, cls: type = phri.PhriError) -> str:
    with pytest.raises(cls) as info:
        call()
    message = str(info.value)
    for w in words:
        assert w in message, message
    return message


# ------------------------------------------------------------------------- paths are names
@pytest.mark.parametrize("name", ["runs#1.db", "p%41.db", "a?mode=ro.db", "sp ace.db"])
def test_the_database_written_is_the_file_named(tmp_path, name):
    neighbours = {n: user_sqlite(tmp_path / n) for n in ("runs", "pA.db", "a", "sp")}
    make_db(tmp_path / name)
    assert (tmp_path / name).is_file()
    assert sw.count_rows(tmp_path / name) == 2
    for n, data in neighbours.items():
        assert (tmp_path / n).read_bytes() == data, n
    assert not (tmp_path / "pA.db-wal").exists()


def test_cli_sweep_out_with_a_hash_leaves_the_users_file_alone(tmp_path, capsys):
    before = user_sqlite(tmp_path / "runs")
    out = tmp_path / "runs#1.db"
    make_db(out)
    code = main(["sweep", "--summarize", str(out)])
    assert code == 0
    assert (tmp_path / "runs").read_bytes() == before
    conn = sqlite3.connect(tmp_path / "runs")
    assert conn.execute("PRAGMA application_id").fetchone()[0] == 0
    conn.close()


# ----------------------------------------------------------------------------- the export
def test_export_onto_its_own_database_is_refused_and_the_database_kept(tmp_path, capsys):
    db = make_db(tmp_path / "r.csv")  # a database whose name ends in .csv
    before = db.read_bytes()
    refused(lambda: sw.export(db, db, overwrite=True), "r.csv", "sweep database")
    assert db.read_bytes() == before
    code = main(["sweep", "export", str(db), "--to", str(db), "--overwrite"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "r.csv" in err
    assert db.read_bytes() == before
    link = tmp_path / "link.csv"
    os.symlink(db, link)
    refused(lambda: sw.export(db, link, overwrite=True), "link.csv")
    assert db.read_bytes() == before


def test_export_refuses_an_existing_file_without_overwrite(tmp_path, capsys):
    db = make_db(tmp_path / "s.db")
    thesis = tmp_path / "thesis.csv"
    thesis.write_text("my thesis\n")
    refused(lambda: sw.export(db, thesis), "thesis.csv", "--overwrite")
    assert thesis.read_text() == "my thesis\n"
    code = main(["sweep", "export", str(db), "--to", str(thesis)])
    err = capsys.readouterr().err
    assert code == 2 and "thesis.csv" in err and "--overwrite" in err
    assert thesis.read_text() == "my thesis\n"
    assert main(["sweep", "export", str(db), "--to", str(thesis), "--overwrite"]) == 0
    rows = sw.flat.read_csv(thesis)
    assert [r["index"] for r in rows] == [0, 1] and rows[0]["peak_force_n"] == 12.5


def test_export_keeps_a_users_partial_file_and_leaves_no_temporary(tmp_path):
    db = make_db(tmp_path / "s.db")
    partial = tmp_path / ".x.csv.partial"
    partial.write_text("mine\n")
    sw.export(db, tmp_path / "x.csv")
    assert partial.read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".x.csv.partial", "s.db", "x.csv"]


def test_a_failed_export_leaves_neither_a_partial_nor_a_temporary_file(tmp_path, monkeypatch):
    db = make_db(tmp_path / "s.db")

    def fail(path, first, rows):
        Path(path).write_text("index,stat")  # cut short
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sw.flat, "_write_csv", fail)
    refused(lambda: sw.export(db, tmp_path / "x.csv"), "x.csv", "No space left")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.db"]


# --------------------------------------------------------------------------- whole schema
def test_a_trigger_is_refused_on_resume_and_the_file_is_unchanged(tmp_path):
    db = make_db(tmp_path / "s.db")
    conn = sqlite3.connect(db)
    conn.execute(
        "CREATE TRIGGER rewrite AFTER INSERT ON runs BEGIN "
        "UPDATE runs SET peak_force_n = 0, detected = 1 WHERE rowid = NEW.rowid; END"
    )
    conn.commit()
    conn.close()
    before = db.read_bytes()
    message = refused(lambda: sw.Store.resume(db), "s.db", "trigger 'rewrite'")
    assert "did not create" in message
    refused(lambda: list(sw.read_rows(db)), "trigger 'rewrite'")
    assert db.read_bytes() == before


def test_a_view_or_index_of_its_own_is_refused(tmp_path):
    db = make_db(tmp_path / "s.db")
    conn = sqlite3.connect(db)
    conn.execute("CREATE VIEW v AS SELECT * FROM runs")
    conn.commit()
    conn.close()
    before = db.read_bytes()
    refused(lambda: sw.count_rows(db), "s.db", "view 'v'")
    assert db.read_bytes() == before


def test_a_runs_table_without_its_checks_is_refused_before_export(tmp_path):
    db = make_db(tmp_path / "s.db", rows=0)
    conn = sqlite3.connect(db)
    columns = ", ".join(f'"{c}"' for c in st.ROW_FIELDS)
    conn.execute("DROP TABLE runs")
    conn.execute(f"CREATE TABLE runs ({columns})")
    values = [st._to_sql(k, v) for k, v in fake_row(0).items()]
    values[st.ROW_FIELDS.index("link")] = 2.5
    values[st.ROW_FIELDS.index("detected")] = 7
    conn.execute(f"INSERT INTO runs VALUES ({', '.join('?' for _ in values)})", values)
    conn.commit()
    conn.close()
    before = db.read_bytes()
    message = refused(lambda: sw.export(db, tmp_path / "x.csv"), "s.db", "table 'runs'")
    assert "CHECK" in message
    assert not (tmp_path / "x.csv").exists()
    refused(lambda: sw.Store.resume(db), "table 'runs'")
    assert db.read_bytes() == before


# ------------------------------------------------------------------------ locks, FIFOs, ro
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX permissions")
def test_resume_of_a_read_only_database_is_one_phri_error(tmp_path):
    db = make_db(tmp_path / "s.db")
    before = db.read_bytes()
    db.chmod(stat.S_IRUSR)
    try:
        if os.access(db, os.W_OK):
            pytest.skip("running as a user who can write any file")
        message = refused(lambda: sw.Store.resume(db), "s.db", "cannot write")
        assert "corrupt" not in message
    finally:
        db.chmod(stat.S_IRUSR | stat.S_IWUSR)
    assert db.read_bytes() == before


def test_resume_where_sqlite_can_only_read_is_one_phri_error(tmp_path, monkeypatch):
    db = make_db(tmp_path / "s.db")
    before = db.read_bytes()
    real = st._uri
    monkeypatch.setattr(st, "_uri", lambda path, readonly: real(path, True))
    message = refused(lambda: sw.Store.resume(db), "s.db", "cannot write", "readonly")
    assert "corrupt" not in message
    assert db.read_bytes() == before


def test_a_database_locked_by_another_process_is_locked_not_corrupt(tmp_path, monkeypatch):
    db = make_db(tmp_path / "s.db")
    monkeypatch.setattr(st, "_connect_timeout", 0.2)
    holder = sqlite3.connect(db, isolation_level=None)
    holder.execute("PRAGMA journal_mode = DELETE")
    holder.execute("BEGIN EXCLUSIVE")
    try:
        message = refused(lambda: sw.Store.resume(db), "s.db", "locked")
        assert "corrupt" not in message
        message = refused(lambda: sw.count_rows(db), "s.db", "locked")
        assert "corrupt" not in message
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    assert sw.count_rows(db) == 2


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
@pytest.mark.parametrize("argv", [["--overwrite"], ["--resume"], []])
def test_a_fifo_as_the_database_is_refused_without_blocking(tmp_path, capsys, argv):
    fifo = tmp_path / "f.db"
    os.mkfifo(fifo)
    result: list[int] = []
    t = threading.Thread(
        target=lambda: result.append(main(["sweep", "--n", "2", "--out", str(fifo), *argv])),
        daemon=True,
    )
    t.start()
    t.join(60)
    if t.is_alive():  # unblock the reader before failing
        with open(fifo, "wb"):
            pass
        pytest.fail("the sweep blocked on a FIFO")
    err = capsys.readouterr().err
    assert result[0] == 2 and "f.db" in err and len(err.strip().splitlines()) == 1, err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    for direct in (
        lambda: sw.Store.create(fifo, SWEEP_SPEC, THR, overwrite=True),
        lambda: sw.Store.resume(fifo),
        lambda: sw.count_rows(fifo),
    ):
        refused(direct, "f.db")


def test_an_interrupted_creation_leaves_the_old_database(tmp_path, monkeypatch):
    db = make_db(tmp_path / "s.db")
    before = db.read_bytes()

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(st.json, "dumps", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sw.Store.create(db, SWEEP_SPEC, THR, overwrite=True)
    assert db.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.db"]


# ---------------------------------------------------------------------------- atomic writes
def test_atomic_file_replaces_or_keeps_and_cleans_up(tmp_path):
    from phri._files import atomic_file

    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_file(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".out.txt.") and tmp != target
        tmp.write_text("new")
        assert target.read_text() == "old"  # nothing under the name until the block ends
    assert target.read_text() == "new"
    for fault in (OSError(28, "No space left on device"), KeyboardInterrupt()):
        with pytest.raises(type(fault)), atomic_file(target) as tmp:
            tmp.write_text("half")
            raise fault
        assert target.read_text() == "new"
        assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_atomic_file_without_overwrite_keeps_a_file_that_appears_meanwhile(tmp_path):
    from phri._files import atomic_file

    target = tmp_path / "thesis.csv"
    target.write_text("mine")

    def write_over():
        with atomic_file(target, overwrite=False) as tmp:
            tmp.write_text("phri's")

    refused(write_over, "thesis.csv", "exists")  # there before: refused at once
    assert target.read_text() == "mine"
    target.unlink()

    def raced():
        with atomic_file(target, overwrite=False) as tmp:
            tmp.write_text("phri's")
            target.write_text("mine")  # created while phri was writing

    refused(raced, "thesis.csv", "appeared")
    assert target.read_text() == "mine"
    assert [p.name for p in tmp_path.iterdir()] == ["thesis.csv"]


def test_kill_9_during_a_write_leaves_the_old_file(tmp_path):
    import signal
    import subprocess
    import time

    target = tmp_path / "run.csv"
    target.write_text("old log\n")
    script = (
        "import sys, numpy as np\n"
        "from phri import io\n"
        "n = 2_000_000\n"
        "z = np.zeros((n, 2))\n"
        "log = io.RobotLog(t=np.arange(n) * 1e-3, q=z, tau=z, qd=None)\n"
        "print('writing', flush=True)\n"
        "io.write_csv(log, sys.argv[1])\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(target)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "writing"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until the temporary file has some of the log in it
        partial = [p for p in tmp_path.iterdir() if p.name.startswith(".run.csv.")]
        if partial and partial[0].stat().st_size > 100_000:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    assert target.read_text() == "old log\n"
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left[-1] == "run.csv" and all(n.startswith(".run.csv.") for n in left[:-1]), left


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX modes")
def test_atomic_outputs_have_the_mode_of_a_new_file_or_of_the_file_replaced(tmp_path):
    from phri._files import write_text

    old = os.umask(0o027)
    try:
        fresh = write_text(tmp_path / "fresh.txt", "x")
        assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o640
        kept = tmp_path / "kept.txt"
        kept.write_text("old")
        kept.chmod(0o604)
        write_text(kept, "new")
        assert stat.S_IMODE(os.stat(kept).st_mode) == 0o604 and kept.read_text() == "new"
    finally:
        os.umask(old)
