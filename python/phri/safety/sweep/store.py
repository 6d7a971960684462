"""The results store of a sweep: one SQLite database file (the standard library's `sqlite3`).

Layout (schema version `SCHEMA_VERSION`, docs/errors.md):

- ``meta(key TEXT PRIMARY KEY, value TEXT)``: ``format`` = "phri.sweep", ``format_version``,
  ``spec`` (the `SweepSpec` as JSON), ``thresholds`` (JSON: the detection thresholds per
  "sensors/friction"), ``columns`` (JSON: `ROW_FIELDS`);
- ``runs``: one row per finished run, keyed by its index (``"index" INTEGER PRIMARY KEY``),
  one typed column per entry of `ROW_FIELDS` (REAL columns store NaN as NULL).

Guarantees:

- **Transactions.** Each finished run is committed in its own transaction (WAL journal,
  ``synchronous = NORMAL``): a run is in the file completely or not at all, and a committed run
  survives a crash or a ``kill -9`` of the sweep (a power cut may lose the last commits, never
  corrupt the file).
- **One writer.** A writer holds an exclusive lock (an OS advisory lock on ``<file>.lock``,
  released by the OS when the process ends however it ends); a second writer is refused with a
  message naming the file, and the first keeps running. Readers (`read_rows`, `summarize`,
  `export`) need no lock.
- **Integrity on open.** A file that is not SQLite, is another application's database, has
  another schema, fails SQLite's ``quick_check`` or holds rows outside the sweep (an index
  outside 0 … n−1, an unknown status, a text field over `MAX_TEXT`) is refused with
  `phri.PhriError`, never appended to.
- **Resume.** The missing indices are computed by a query, in chunks (memory flat for any n).
- **Versions.** A database of an older schema is refused on open, naming `migrate`, which
  upgrades version 2 (before the detectability columns ``torque_ratio``, ``detectability``,
  ``through_noise``) and version 3 (before ``detectable_delay_ms``,
  ``isolated_link_confirmed``, ``isolation_confirmed_correct``) in place, the columns the old
  version lacks stored as not measured.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
import stat
import sys
import urllib.parse
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from phri import PhriError
from phri._files import atomic_file, bounded

from .spec import SweepSpec

__all__ = [
    "MAX_TEXT",
    "ROW_FIELDS",
    "SCHEMA_VERSION",
    "STATUSES",
    "Store",
    "migrate",
    "read_rows",
    "stored_spec",
    "stored_thresholds",
]

_FORMAT = "phri.sweep"
#: Version of the database layout (``PRAGMA user_version``).
SCHEMA_VERSION = 4
#: The columns added in schema version 3 (the detectability of a contact) and 4 (the
#: isolation at the confirmed tick, the delay from the tick a contact is detectable).
_ADDED_3 = ("torque_ratio", "detectability", "through_noise")
_ADDED_4 = ("detectable_delay_ms", "isolated_link_confirmed", "isolation_confirmed_correct")
#: The schema versions `migrate` upgrades, with the columns each lacks (appended since).
_MIGRATABLE = {2: _ADDED_3 + _ADDED_4, 3: _ADDED_4}
#: ``PRAGMA application_id`` of a phri sweep database ("phri" in ASCII).
_APPLICATION_ID = int.from_bytes(b"phri", "big")
#: The statuses a run may have.
STATUSES = ("ok", "error")
#: The longest text a row may hold (characters; an error message is cut to it).
MAX_TEXT = 2000
#: Seconds a connection waits for another's lock before reporting the file as locked.
_connect_timeout = 10.0
#: Runs per chunk of the resume query.
_CHUNK = 50_000

#: Columns of the results table, in order.
ROW_FIELDS = (
    "index",
    "status",
    "error",
    "kind",
    "reaction",
    "part",
    "region",
    "clamped",
    "link",
    "distance_m",
    "elbow_rad",
    "speed_m_s",
    "depth_m",
    "press_force_n",
    "sensors",
    "friction",
    "mismatch_mass_0",
    "mismatch_mass_1",
    "mismatch_inertia_0",
    "mismatch_inertia_1",
    "mismatch_com_0",
    "mismatch_com_1",
    "threshold_0",
    "threshold_1",
    "run_seed",
    "duration_s",
    "contact",
    "true_link",
    "first_contact_s",
    "detected",
    "detection_delay_ms",
    "isolated_link",
    "isolation_correct",
    "false_alarms",
    "free_time_s",
    "impact_speed_m_s",
    "peak_force_n",
    "peak_force_after_n",
    "mean_force_n",
    "final_force_n",
    "hold_force_n",
    "impulse_ns",
    "contact_duration_s",
    "max_penetration_m",
    "time_to_separation_s",
    "iso_passed",
    "iso_margin",
    "iso_peak_transient_n",
    "iso_peak_quasi_static_n",
    "iso_transient_limit_n",
    "iso_quasi_static_limit_n",
    "force_error_pct",
    "point_error_cm",
    "peak_ratio_free",
    "peak_ratio_contact",
    "contacts",
    "onsets",
    "torque_ratio",
    "detectability",
    "through_noise",
    "detectable_delay_ms",
    "isolated_link_confirmed",
    "isolation_confirmed_correct",
)

_INT = {
    "index",
    "link",
    "run_seed",
    "true_link",
    "isolated_link",
    "isolated_link_confirmed",
    "false_alarms",
    "contacts",
    "onsets",
}
_BOOL = {
    "clamped",
    "contact",
    "detected",
    "isolation_correct",
    "isolation_confirmed_correct",
    "iso_passed",
    "through_noise",
}
_STR = {
    "status",
    "error",
    "kind",
    "reaction",
    "part",
    "region",
    "sensors",
    "friction",
    "detectability",
}


def _kind(name: str) -> str:
    if name in _BOOL:
        return "bool"
    if name in _INT:
        return "int"
    if name in _STR:
        return "str"
    return "float"


def _column_sql(name: str) -> str:
    q = f'"{name}"'
    kind = _kind(name)
    if name == "index":
        return f"{q} INTEGER PRIMARY KEY CHECK ({q} >= 0)"
    if kind == "bool":
        return f"{q} INTEGER NOT NULL CHECK ({q} IN (0, 1))"
    if kind == "int":
        return f"{q} INTEGER NOT NULL CHECK (typeof({q}) = 'integer')"
    if kind == "str":
        check = f"length({q}) <= {MAX_TEXT}"
        if name == "status":
            check += f" AND {q} IN ({', '.join(repr(s) for s in STATUSES)})"
        return f"{q} TEXT NOT NULL CHECK ({check})"
    return f"{q} REAL CHECK ({q} IS NULL OR typeof({q}) = 'real')"


def _schema(fields: tuple[str, ...]) -> tuple[str, ...]:
    return (
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
        "CREATE TABLE runs (" + ", ".join(_column_sql(c) for c in fields) + ")",
    )


_SCHEMA = _schema(ROW_FIELDS)
_INSERT = (
    "INSERT INTO runs ("
    + ", ".join(f'"{c}"' for c in ROW_FIELDS)
    + ") VALUES ("
    + ", ".join("?" for _ in ROW_FIELDS)
    + ') ON CONFLICT("index") DO NOTHING'
)


def _fields(version: int) -> tuple[str, ...]:
    """The columns of a database of schema `version` (this one or a migratable one)."""
    if version == SCHEMA_VERSION:
        return ROW_FIELDS
    missing = set(_MIGRATABLE[version])
    return tuple(c for c in ROW_FIELDS if c not in missing)


def _to_sql(name: str, v: Any) -> Any:
    kind = _kind(name)
    if kind == "bool":
        return 1 if v else 0
    if kind == "int":
        return int(v)
    if kind == "str":
        return str(v)[:MAX_TEXT]
    x = float(v)
    return None if math.isnan(x) else x


def _from_sql(name: str, v: Any) -> Any:
    kind = _kind(name)
    if kind == "bool":
        return bool(v)
    if kind == "float":
        return math.nan if v is None else float(v)
    return v


def _refuse(path: Path, why: str) -> PhriError:
    return PhriError(f"{path}: {why}")


def _is_sqlite(path: Path) -> bool:
    """Whether `path` is a regular file starting with SQLite's header (a FIFO, a device or a
    directory is not opened at all, so that nothing blocks on it)."""
    if not _regular(path):
        return False
    try:
        with path.open("rb") as fh:
            return fh.read(16) == b"SQLite format 3\x00"
    except OSError:
        return False


def _regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False


def _uri(path: Path, readonly: bool) -> str:
    """The SQLite URI of `path`, every character SQLite's URI parser treats specially (``?``,
    ``#``, ``%``) percent-encoded, so that the file opened is the file named."""
    name = urllib.parse.quote(path.resolve().as_posix(), safe="/")
    return f"file:{name}{'?mode=ro' if readonly else ''}"


def _busy(exc: sqlite3.Error) -> bool:
    """Whether an SQLite error says the file is locked by another connection (not damaged)."""
    return any(w in str(exc).lower() for w in ("locked", "busy"))


def _db_error(path: Path, exc: sqlite3.Error, doing: str = "read") -> PhriError:
    """An SQLite error as a refusal naming the file: a lock held by another process, a file
    that cannot be written, or damage."""
    if _busy(exc):
        return _refuse(path, f"the sweep database is locked by another process ({exc}); try again")
    text = str(exc).lower()
    if "readonly" in text or "read-only" in text or "unable to open" in text:
        return _refuse(path, f"cannot {doing} the sweep database ({exc})")
    return _refuse(path, f"the sweep database is corrupt ({exc})")


def _connect(path: Path, *, readonly: bool) -> sqlite3.Connection:
    try:
        conn = sqlite3.connect(
            _uri(path, readonly), uri=True, timeout=_connect_timeout, isolation_level=None
        )
    except sqlite3.Error as exc:
        raise _refuse(path, f"cannot open the sweep database ({exc})") from exc
    return conn


def _expected_schema(version: int = SCHEMA_VERSION) -> list[tuple[Any, ...]]:
    """The schema objects (``sqlite_master`` rows) of a fresh sweep database of `version`."""
    mem = sqlite3.connect(":memory:")
    try:
        for stmt in _schema(_fields(version)):
            mem.execute(stmt)
        return mem.execute(_MASTER).fetchall()
    finally:
        mem.close()


_MASTER = "SELECT type, name, tbl_name, sql FROM sqlite_master ORDER BY type, name"


def _check(
    conn: sqlite3.Connection, path: Path, *, version: int = SCHEMA_VERSION
) -> dict[str, Any]:
    """The integrity check on open (module docs) of a database of schema `version` (this
    one, or a migratable one for `migrate`); returns the meta entries, decoded."""
    fields = _fields(version)
    try:
        app, found = (
            conn.execute("PRAGMA application_id").fetchone()[0],
            conn.execute("PRAGMA user_version").fetchone()[0],
        )
        if app != _APPLICATION_ID:
            raise _refuse(path, "not a phri sweep database (another application's SQLite file)")
        if found != version:
            how = (
                "; upgrade it with `phri sweep --migrate FILE.db` (phri.safety.sweep.migrate)"
                if found in _MIGRATABLE and version == SCHEMA_VERSION
                else ""
            )
            raise _refuse(
                path,
                f"sweep database of schema version {found}; this phri reads version {version}{how}",
            )
        state = conn.execute("PRAGMA quick_check").fetchone()[0]
        if state != "ok":
            raise _refuse(path, f"the sweep database is corrupt ({state})")
        columns = [r[1] for r in conn.execute("PRAGMA table_info(runs)")]
        if tuple(columns) != fields:
            raise _refuse(path, "the runs table does not have the columns of a phri sweep")
        _check_schema(path, conn.execute(_MASTER).fetchall(), version)
        meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
    except sqlite3.DatabaseError as exc:
        raise _db_error(path, exc) from exc
    try:
        decoded = {
            "format": meta["format"],
            "format_version": int(meta["format_version"]),
            "spec": SweepSpec.from_dict(json.loads(meta["spec"])),
            "thresholds": json.loads(meta["thresholds"]),
            "columns": json.loads(meta["columns"]),
        }
    except KeyError as exc:
        raise _refuse(path, f"the sweep settings lack the entry {exc.args[0]!r}") from None
    except (ValueError, TypeError, RecursionError) as exc:
        raise _refuse(path, f"the sweep settings are not valid ({exc})") from None
    except PhriError as exc:
        raise _refuse(path, f"the stored sweep settings are not valid ({exc})") from None
    if decoded["format"] != _FORMAT or decoded["columns"] != list(fields):
        raise _refuse(path, "not a phri sweep database (format tag or columns)")
    _check_thresholds(path, decoded["thresholds"], decoded["spec"])
    n = decoded["spec"].n
    try:
        bad = conn.execute(
            'SELECT COUNT(*) FROM runs WHERE "index" < 0 OR "index" >= ? OR status NOT IN '
            f"({', '.join('?' for _ in STATUSES)})",
            (n, *STATUSES),
        ).fetchone()[0]
        long = conn.execute(
            "SELECT COUNT(*) FROM runs WHERE "
            + " OR ".join(f'length("{c}") > {MAX_TEXT}' for c in sorted(_STR)),
        ).fetchone()[0]
    except sqlite3.DatabaseError as exc:
        raise _db_error(path, exc) from exc
    if bad:
        raise _refuse(path, f"{bad} rows have an index outside 0…{n - 1} or an unknown status")
    if long:
        raise _refuse(path, f"{long} rows hold a text field over {MAX_TEXT} characters")
    return decoded


def _check_schema(path: Path, found: list[tuple[Any, ...]], version: int = SCHEMA_VERSION) -> None:
    """The whole schema must be phri's, statement for statement: a table without its CHECK
    constraints, or a trigger, view or index phri did not create, is refused."""
    expected = _expected_schema(version)
    if found == expected:
        return
    extra = [f"{t} {n!r}" for t, n, *_ in found if (t, n) not in {(e[0], e[1]) for e in expected}]
    if extra:
        raise _refuse(
            path,
            "not a phri sweep database: it holds "
            + bounded(", ".join(extra), 200)
            + " that phri did not create",
        )
    changed = [f"{e[0]} {e[1]!r}" for e in expected if e not in found] or ["its tables"]
    raise _refuse(
        path,
        f"not a phri sweep database: the definition of {', '.join(changed)} is not phri's "
        "(missing, or its columns, types or CHECK constraints differ)",
    )


def _check_thresholds(path: Path, thresholds: Any, spec: SweepSpec) -> None:
    keys = {f"{s}/{f}" for s in spec.sensors for f in spec.friction}
    ok = isinstance(thresholds, dict) and set(thresholds) == keys
    ok = ok and all(
        isinstance(v, list)
        and len(v) == 2
        and all(isinstance(x, (int, float)) and math.isfinite(x) and x > 0 for x in v)
        for v in thresholds.values()
    )
    if not ok:
        raise _refuse(path, "the stored thresholds do not match the sweep's sensors and friction")


def _open_read(path: str | os.PathLike) -> tuple[sqlite3.Connection, dict[str, Any], Path]:
    p = Path(path)
    if os.path.lexists(p) and not _regular(p):
        raise _refuse(p, "not a regular file, so not a sweep database")
    if not p.is_file():
        raise _refuse(p, "no such sweep database")
    if not _is_sqlite(p):
        raise _refuse(p, "not a phri sweep database (not an SQLite file)")
    conn = _connect(p, readonly=True)
    try:
        meta = _check(conn, p)
    except BaseException:
        conn.close()
        raise
    return conn, meta, p


class _Lock:
    """The writer's lock: an OS advisory lock on ``<file>.lock`` (POSIX ``flock``, Windows
    ``msvcrt.locking``), taken without waiting and released by the OS with the process. The
    lock file is removed by the writer that holds it when it closes; a lock taken on a file
    that was removed meanwhile is retried, so two writers never hold two different files."""

    def __init__(self, db: Path) -> None:
        self.db = db
        self.path = db.with_name(db.name + ".lock")
        self.fh: Any = None

    def acquire(self) -> None:
        for _ in range(100):
            try:
                fh = self.path.open("a+b")
            except OSError as exc:
                raise PhriError(
                    f"{self.path}: cannot create the lock file ({exc.strerror or exc})"
                ) from exc
            try:
                _lock_file(fh)
            except OSError:
                fh.close()
                raise PhriError(
                    f"{self.db}: another sweep is writing to it (its lock {self.path.name} is "
                    f"held); wait for it to finish, or write to another file"
                ) from None
            try:
                same = os.fstat(fh.fileno()).st_ino == os.stat(self.path).st_ino
            except OSError:
                same = False  # removed between the open and the lock: take the new one
            if same or sys.platform == "win32":
                self.fh = fh
                return
            fh.close()
        raise PhriError(f"{self.path}: the lock file keeps changing; is another sweep starting?")

    def release(self) -> None:
        if self.fh is None:
            return
        if sys.platform != "win32":
            with contextlib.suppress(OSError):
                self.path.unlink()
        with contextlib.suppress(OSError):
            self.fh.close()
        self.fh = None


def _lock_file(fh: Any) -> None:
    """An exclusive lock on an open file, without waiting (OSError when another holds it)."""
    if sys.platform == "win32":  # pragma: no cover - exercised on Windows only
        import msvcrt

        msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)
    else:
        import fcntl

        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


class Store:
    """A sweep database opened for writing: the lock held, the integrity checked.

    Use `Store.create` (a new file, or one replaced with ``overwrite``) or `Store.resume` (an
    existing one), then `add` each finished row, and `close` (or a ``with`` block).
    """

    def __init__(self, path: Path, conn: sqlite3.Connection, lock: _Lock, meta: dict) -> None:
        self.path = path
        self._conn = conn
        self._lock = lock
        self.spec: SweepSpec = meta["spec"]
        self.thresholds: dict[str, list[float]] = meta["thresholds"]

    # ------------------------------------------------------------------ opening
    @classmethod
    def create(
        cls,
        path: str | os.PathLike,
        spec: SweepSpec,
        thresholds: dict[str, list[float]],
        *,
        overwrite: bool = False,
    ) -> Store:
        """A new database at `path` holding `spec` and `thresholds`. An existing file is
        refused, or with `overwrite` replaced if it is a phri sweep database (another file is
        never touched)."""
        p = Path(path)
        if os.path.lexists(p) and not _regular(p):
            raise _refuse(p, "not a regular file; refusing to write a sweep database there")
        lock = _Lock(p)
        lock.acquire()
        try:
            if os.path.lexists(p):
                if not overwrite:
                    raise _refuse(
                        p, "exists; use --resume to continue it or --overwrite to start over"
                    )
                cls._check_replaceable(p)
            # built under a temporary name and renamed into place: an interruption leaves the
            # old file (or none), never a half-made database under the name
            with atomic_file(p, overwrite=overwrite) as tmp:
                conn = _connect(tmp, readonly=False)
                try:
                    conn.execute("BEGIN")
                    conn.execute(f"PRAGMA application_id = {_APPLICATION_ID}")
                    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
                    for stmt in _SCHEMA:
                        conn.execute(stmt)
                    conn.executemany(
                        "INSERT INTO meta (key, value) VALUES (?, ?)",
                        [
                            ("format", _FORMAT),
                            ("format_version", str(SCHEMA_VERSION)),
                            ("spec", json.dumps(spec.to_dict())),
                            ("thresholds", json.dumps(thresholds)),
                            ("columns", json.dumps(list(ROW_FIELDS))),
                        ],
                    )
                    conn.execute("COMMIT")
                except sqlite3.Error as exc:
                    raise _refuse(p, f"cannot create the sweep database ({exc})") from exc
                finally:
                    conn.close()
                for extra in (p.with_name(p.name + "-wal"), p.with_name(p.name + "-shm")):
                    with contextlib.suppress(FileNotFoundError):
                        extra.unlink()  # the old file's journal must not apply to the new one
            conn = _connect(p, readonly=False)
            try:
                conn.execute("PRAGMA journal_mode = WAL")
                conn.execute("PRAGMA synchronous = NORMAL")
                meta = _check(conn, p)
            except sqlite3.Error as exc:
                conn.close()
                raise _db_error(p, exc, "write") from exc
            except BaseException:
                conn.close()
                raise
            return cls(p, conn, lock, meta)
        except BaseException:
            lock.release()
            raise

    @staticmethod
    def _check_replaceable(p: Path) -> None:
        if not _is_sqlite(p):
            raise _refuse(p, "not a phri sweep database; refusing to overwrite it")
        conn = _connect(p, readonly=True)
        try:
            app = conn.execute("PRAGMA application_id").fetchone()[0]
        except sqlite3.DatabaseError:
            app = None  # a corrupt phri file cannot say: its header was SQLite's
        finally:
            conn.close()
        if app not in (_APPLICATION_ID, None):
            raise _refuse(p, "not a phri sweep database; refusing to overwrite it")

    @classmethod
    def resume(cls, path: str | os.PathLike) -> Store:
        """The database at `path` opened for more rows (its integrity checked first)."""
        p = Path(path)
        if not p.exists():
            raise _refuse(p, "nothing to resume (no such sweep database)")
        if not _regular(p):
            raise _refuse(p, "not a regular file, so not a sweep database")
        lock = _Lock(p)
        lock.acquire()
        try:
            if not _is_sqlite(p):
                raise _refuse(p, "not a phri sweep database (not an SQLite file)")
            conn = _connect(p, readonly=False)
            try:
                meta = _check(conn, p)  # before anything is written to the file
                conn.execute("PRAGMA journal_mode = WAL")
                conn.execute("PRAGMA synchronous = NORMAL")
                conn.execute("BEGIN IMMEDIATE")  # can it be written at all (read-only, locked)?
                conn.execute("ROLLBACK")
            except sqlite3.Error as exc:
                conn.close()
                raise _db_error(p, exc, "write") from exc
            except BaseException:
                conn.close()
                raise
            return cls(p, conn, lock, meta)
        except BaseException:
            lock.release()
            raise

    # ------------------------------------------------------------------ writing
    def set_n(self, n: int) -> None:
        """Raises the sweep's number of runs to `n` (a resume that asks for more)."""
        if n < self.spec.n:
            raise _refuse(self.path, f"n: cannot lower the number of runs from {self.spec.n}")
        spec = SweepSpec.from_dict({**self.spec.to_dict(), "n": n})
        with self._transaction():
            self._conn.execute(
                "UPDATE meta SET value = ? WHERE key = 'spec'", (json.dumps(spec.to_dict()),)
            )
        self.spec = spec

    def add(self, row: dict[str, Any]) -> None:
        """Commits one finished run (its own transaction). A row whose index is already
        stored is ignored (runs are deterministic: it is the same row)."""
        index = row.get("index")
        if not isinstance(index, int) or not 0 <= index < self.spec.n:
            raise _refuse(self.path, f"index: run {index!r} is outside 0…{self.spec.n - 1}")
        if row.get("status") not in STATUSES:
            raise _refuse(self.path, f"status: {row.get('status')!r} is not one of {STATUSES}")
        values = [_to_sql(k, row[k]) for k in ROW_FIELDS]
        with self._transaction():
            self._conn.execute(_INSERT, values)

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        try:
            self._conn.execute("BEGIN IMMEDIATE")
            try:
                yield
            except BaseException:
                self._conn.execute("ROLLBACK")
                raise
            self._conn.execute("COMMIT")
        except sqlite3.Error as exc:
            raise _db_error(self.path, exc, "write") from exc

    # ------------------------------------------------------------------ reading
    def done(self) -> int:
        """Runs stored."""
        return int(self._conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def missing(self) -> Iterator[int]:
        """The indices 0 … n−1 not stored yet, ascending, queried chunk by chunk."""
        n = self.spec.n
        for start in range(0, n, _CHUNK):
            stop = min(start + _CHUNK, n)
            stored = {
                r[0]
                for r in self._conn.execute(
                    'SELECT "index" FROM runs WHERE "index" >= ? AND "index" < ?', (start, stop)
                )
            }
            yield from (i for i in range(start, stop) if i not in stored)

    def close(self) -> None:
        """Closes the database and releases the lock. At rest the database is one file: the
        WAL is checkpointed into it and the journal set back to a rollback journal (unless a
        reader has it open; the next writer sets WAL again)."""
        try:
            with contextlib.suppress(sqlite3.Error):
                self._conn.execute("PRAGMA busy_timeout = 100")
                self._conn.execute("PRAGMA journal_mode = DELETE")
            with contextlib.suppress(sqlite3.Error):
                self._conn.close()
        finally:
            self._lock.release()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_rows(path: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """The rows of a sweep database in index order, parsed (floats with NaN, ints, bools,
    strings), one at a time; the file's integrity is checked first."""
    conn, _, p = _open_read(path)
    columns = ", ".join(f'"{c}"' for c in ROW_FIELDS)
    try:
        cur = conn.execute(f'SELECT {columns} FROM runs ORDER BY "index"')
        while True:
            batch = cur.fetchmany(1000)
            if not batch:
                break
            for rec in batch:
                yield {k: _from_sql(k, v) for k, v in zip(ROW_FIELDS, rec, strict=True)}
    except sqlite3.DatabaseError as exc:
        raise _db_error(p, exc) from exc
    finally:
        conn.close()


def stored_spec(path: str | os.PathLike) -> SweepSpec:
    """The settings a sweep database was made with."""
    conn, meta, _ = _open_read(path)
    conn.close()
    return meta["spec"]


def stored_thresholds(path: str | os.PathLike) -> dict[str, list[float]]:
    """The detection thresholds a sweep database was run with, per "sensors/friction"."""
    conn, meta, _ = _open_read(path)
    conn.close()
    return meta["thresholds"]


def count_rows(path: str | os.PathLike) -> int:
    """Runs stored in a sweep database (its integrity checked first)."""
    conn, _, _ = _open_read(path)
    try:
        return int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    finally:
        conn.close()


#: What `migrate` stores in the columns an older database lacks: not measured.
_NOT_MEASURED = {
    "torque_ratio": math.nan,
    "detectability": "",
    "through_noise": False,
    "detectable_delay_ms": math.nan,
    "isolated_link_confirmed": -1,
    "isolation_confirmed_correct": False,
}


def migrate(path: str | os.PathLike) -> int:
    """Upgrades a sweep database of an older schema (`_MIGRATABLE`: versions 2 and 3) to this
    one in place and returns its rows. The columns the old version lacks are stored as not
    measured (the detectability columns: NaN, "", false, `summarize` counts such contacts as
    "unclassified"; the delay from detectability NaN; the confirmed link −1 and false,
    `summarize` reports the confirmed isolation as not measured when no row has one); every
    other value is kept exactly. The old file is checked as on open,
    the new one is written beside it and renamed over it only when complete (an interruption
    leaves the old file), under the writer's lock. A database already of this version is left
    as it is."""
    p = Path(path)
    if not _is_sqlite(p):
        raise _refuse(p, "not a phri sweep database (not an SQLite file)")
    lock = _Lock(p)
    lock.acquire()
    try:
        conn = _connect(p, readonly=True)
        try:
            version = conn.execute("PRAGMA user_version").fetchone()[0]
            if version == SCHEMA_VERSION:
                _check(conn, p)
                return int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
            if version not in _MIGRATABLE:
                raise _refuse(
                    p, f"sweep database of schema version {version}: phri cannot upgrade it"
                )
            meta = _check(conn, p, version=version)
            old = _fields(version)
            cols = ", ".join(f'"{c}"' for c in old)
            tmp = p.with_name(p.name + ".migrating")
            for stale in (tmp, tmp.with_name(tmp.name + "-wal"), tmp.with_name(tmp.name + "-shm")):
                with contextlib.suppress(FileNotFoundError):
                    stale.unlink()
            new = Store.create(tmp, meta["spec"], meta["thresholds"])
            rows = 0
            try:
                with new._transaction():
                    cur = conn.execute(f'SELECT {cols} FROM runs ORDER BY "index"')
                    while batch := cur.fetchmany(1000):
                        for rec in batch:
                            row = {k: _from_sql(k, v) for k, v in zip(old, rec, strict=True)}
                            row.update({k: _NOT_MEASURED[k] for k in _MIGRATABLE[version]})
                            new._conn.execute(_INSERT, [_to_sql(k, row[k]) for k in ROW_FIELDS])
                            rows += 1
            finally:
                new.close()
        except sqlite3.DatabaseError as exc:
            raise _db_error(p, exc) from exc
        finally:
            conn.close()
        os.replace(tmp, p)
        return rows
    finally:
        lock.release()
