"""Robot logs as tables: CSV (stdlib and numpy) and Parquet (pyarrow, the `io` extra).

Reading maps columns to signals with a `ColumnMap` (names or indices, units, motor currents,
joint order) and returns a validated `RobotLog`. Writing uses phri's own column names, with the
torque convention stated in the file: a ``# torque: held`` line before the CSV header (lines
starting with ``#`` before the header are ``key: value`` metadata), a ``phri.torque`` entry in
the Parquet schema metadata. CSV values are written with 17 significant digits, so a float64
log reads back bit for bit.
"""

from __future__ import annotations

import csv
import gzip
import io as _io
import os
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

import numpy as np

from phri import PhriError

from .columns import ColumnMap
from .robot_log import RobotLog

__all__ = ["read_csv", "read_parquet", "write_csv", "write_parquet"]

_META_PREFIX = "phri."


# ====================================================================================== reading
def _open_text(path: Path) -> IO[str]:
    if path.suffix == ".gz":
        return _io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8", newline="")
    return path.open("r", encoding="utf-8", newline="")


def _build(
    data: dict[str, np.ndarray],
    columns: dict[str, list[int]],
    header: list[str],
    cmap: ColumnMap,
    meta: dict[str, str],
    source: str,
    torque: str | None,
) -> RobotLog:
    """A RobotLog from the table's columns (`data[name]` is column `name` as float64)."""
    n = len(columns["q"])

    def block(name: str) -> np.ndarray:
        return np.stack([data[header[i]] for i in columns[name]], axis=1)

    signals: dict[str, Any] = {"t": data[header[columns["t"][0]]] * cmap.scale("t", n)}
    signals["q"] = block("q") * cmap.scale("q", n)
    signals["qd"] = block("qd") * cmap.scale("qd", n) if "qd" in columns else None
    if "current" in columns:
        signals["tau"] = block("current") * cmap.scale("current", n)
    else:
        signals["tau"] = block("tau")
    signals["force"] = block("force") if "force" in columns else None
    link = data[header[columns["contact_link"][0]]] if "contact_link" in columns else None
    dist = data[header[columns["contact_distance"][0]]] if "contact_distance" in columns else None
    stated = cmap.torque or torque or meta.get("torque")
    names = {k: [header[i] for i in v] for k, v in columns.items()}
    if "current" in names:
        names["tau"] = names.pop("current")
    joint_names = cmap.joints or tuple(
        s.strip() for s in meta.get("joints", "").split(",") if s.strip()
    )
    return RobotLog(
        t=signals["t"],
        q=signals["q"],
        qd=signals["qd"],
        tau=signals["tau"],
        torque=stated,
        force=signals["force"],
        contact_link=link,
        contact_distance=dist,
        joint_names=joint_names,
        source=source,
        columns=names,
        meta={k: v for k, v in meta.items() if k not in ("torque", "joints")},
    )


def _csv_header(fh: IO[str], source: str) -> tuple[list[str], dict[str, str], int]:
    """Reads the metadata lines and the header: (header, metadata, lines read)."""
    meta: dict[str, str] = {}
    lines = 0
    for line in fh:
        lines += 1
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, sep, value = stripped[1:].partition(":")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        header = next(csv.reader([stripped]))
        return [h.strip() for h in header], meta, lines
    raise PhriError(f"{source}: no header line (the file is empty)")


def _csv_body(path: Path, skip: int, width: int, source: str) -> np.ndarray:
    """The numeric body as (T, width) float64; empty cells and "nan" are NaN (the log's
    validation then names them). A cell that is not a number, or a row of another width, is
    reported with its line."""
    with _open_text(path) as fh:
        for _ in range(skip):
            fh.readline()
        rows: list[list[float]] = []
        reader = csv.reader(fh)
        for k, row in enumerate(reader):
            line = skip + k + 1
            if not row or (len(row) == 1 and not row[0].strip()):
                continue
            if row[0].lstrip().startswith("#"):
                continue
            if len(row) != width:
                raise PhriError(f"{source}: line {line} has {len(row)} fields, the header {width}")
            try:
                rows.append([float(c) if c.strip() else float("nan") for c in row])
            except ValueError:
                bad = next(i for i, c in enumerate(row) if not _is_float(c))
                raise PhriError(
                    f"{source}: line {line}, column {bad + 1}: {row[bad]!r} is not a number"
                ) from None
    if not rows:
        raise PhriError(f"{source}: no data rows after the header")
    return np.asarray(rows, dtype=np.float64)


def _is_float(c: str) -> bool:
    if not c.strip():
        return True
    try:
        float(c)
    except ValueError:
        return False
    return True


def read_csv(
    path: str | os.PathLike,
    columns: ColumnMap | None = None,
    *,
    n: int | None = None,
    torque: str | None = None,
) -> RobotLog:
    """A robot log from a CSV file (optionally gzipped, ``.csv.gz``): a header line of column
    names, then one row per sample. `columns` says where each signal is (default: phri's own
    names, see `ColumnMap`); `n` is the robot's number of joints (for the default names);
    `torque` ("held" or "sampled") when neither the map nor the file states it. Every problem
    is a `phri.PhriError` naming the file and the column or line."""
    p = Path(path)
    source = str(p)
    cmap = columns or ColumnMap()
    if not p.is_file():
        raise PhriError(f"{source}: no such log file")
    try:
        with _open_text(p) as fh:
            header, meta, skip = _csv_header(fh, source)
        body = _csv_body(p, skip, len(header), source)
    except (OSError, UnicodeDecodeError, EOFError, gzip.BadGzipFile, csv.Error) as exc:
        raise PhriError(f"{source}: cannot read the CSV file ({exc})") from None
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise PhriError(f"{source}: duplicate column names {dup}")
    cols = cmap.resolve(header, n, source)
    data = {h: body[:, i] for i, h in enumerate(header)}
    return _build(data, cols, header, cmap, meta, source, torque)


def _pyarrow() -> Any:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet as pq
    except ImportError:
        raise PhriError(
            "reading or writing Parquet needs pyarrow: pip install 'phri[io]'"
        ) from None
    return pq


def read_parquet(
    path: str | os.PathLike,
    columns: ColumnMap | None = None,
    *,
    n: int | None = None,
    torque: str | None = None,
) -> RobotLog:
    """A robot log from a Parquet file (needs pyarrow: ``pip install 'phri[io]'``). Columns,
    `n` and `torque` as in `read_csv`; the torque convention may also come from the schema
    metadata (``phri.torque``)."""
    pq = _pyarrow()
    p = Path(path)
    source = str(p)
    if not p.is_file():
        raise PhriError(f"{source}: no such log file")
    try:
        table = pq.read_table(p)
    except Exception as exc:  # pyarrow raises its own ArrowInvalid, OSError, ...
        raise PhriError(f"{source}: cannot read the Parquet file ({exc})") from None
    header = [str(c) for c in table.column_names]
    raw_meta = table.schema.metadata or {}
    meta = {
        k.decode()[len(_META_PREFIX) :]: v.decode()
        for k, v in raw_meta.items()
        if k.decode(errors="replace").startswith(_META_PREFIX)
    }
    cmap = columns or ColumnMap()
    cols = cmap.resolve(header, n, source)
    used = sorted({i for v in cols.values() for i in v})
    data: dict[str, np.ndarray] = {}
    for i in used:
        name = header[i]
        try:
            data[name] = np.asarray(
                table.column(i).to_numpy(zero_copy_only=False), dtype=np.float64
            )
        except (TypeError, ValueError) as exc:
            raise PhriError(f"{source}: column {name!r} is not numeric ({exc})") from None
    return _build(data, cols, header, cmap, meta, source, torque)


# ====================================================================================== writing
def _layout(log: RobotLog) -> tuple[list[str], list[np.ndarray]]:
    """phri's column names and the matching (T,) arrays of `log`."""
    n = log.n
    names = ["t"]
    cols = [log.t]
    for prefix, a in (("q", log.q), ("qd", log.qd), ("tau", log.tau)):
        if a is None:
            continue
        names += [f"{prefix}{i}" for i in range(n)]
        cols += [a[:, i] for i in range(n)]
    if log.force is not None:
        names += ["force_x", "force_y"]
        cols += [log.force[:, 0], log.force[:, 1]]
    if log.contact_link is not None:
        names.append("contact_link")
        cols.append(np.asarray(log.contact_link))
    if log.contact_distance is not None:
        names.append("contact_distance")
        cols.append(log.contact_distance)
    return names, cols


def _metadata(log: RobotLog) -> dict[str, str]:
    meta = {"format": "phri robot log", "angles": "rad", "time_unit": "s"}
    if log.torque is not None:
        meta["torque"] = log.torque
    if log.joint_names:
        meta["joints"] = ",".join(log.joint_names)
    return meta


def _format_rows(cols: Iterable[np.ndarray], ints: set[int], digits: int | None) -> Iterable[str]:
    arrays = list(cols)
    fmt = repr if digits is None else (lambda x: f"{x:.{digits}g}")
    for k in range(len(arrays[0])):
        yield ",".join(
            str(int(a[k])) if j in ints else fmt(float(a[k])) for j, a in enumerate(arrays)
        )


def write_csv(log: RobotLog, path: str | os.PathLike, *, digits: int | None = None) -> Path:
    """Writes `log` as CSV with phri's column names and ``# key: value`` metadata lines (the
    torque convention among them); ``.gz`` compresses. By default every float is written in
    full (the shortest text that reads back to the same float64); `digits` significant digits
    make a smaller file."""
    if digits is not None and not (isinstance(digits, int) and 1 <= digits <= 17):
        raise PhriError(f"digits: expected a whole number from 1 to 17, got {digits!r}")
    p = Path(path)
    names, cols = _layout(log)
    ints = {names.index("contact_link")} if "contact_link" in names else set()
    lines = [f"# {k}: {v}" for k, v in _metadata(log).items()]
    lines.append(",".join(names))
    try:
        opener = (
            gzip.open(p, "wt", encoding="utf-8", newline="")
            if p.suffix == ".gz"
            else p.open("w", encoding="utf-8", newline="")
        )
        with opener as fh:
            fh.write("\n".join(lines) + "\n")
            for row in _format_rows(cols, ints, digits):
                fh.write(row + "\n")
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the log ({exc})") from None
    return p


def write_parquet(log: RobotLog, path: str | os.PathLike) -> Path:
    """Writes `log` as Parquet (needs pyarrow) with phri's column names; the metadata (the
    torque convention among them) in the schema as ``phri.*`` entries."""
    pq = _pyarrow()
    import pyarrow as pa

    p = Path(path)
    names, cols = _layout(log)
    arrays = [
        pa.array(np.asarray(c, dtype=np.int64 if n == "contact_link" else np.float64))
        for n, c in zip(names, cols, strict=True)
    ]
    table = pa.table(dict(zip(names, arrays, strict=True)))
    meta = {f"{_META_PREFIX}{k}".encode(): v.encode() for k, v in _metadata(log).items()}
    table = table.replace_schema_metadata(meta)
    try:
        pq.write_table(table, p)
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the log ({exc})") from None
    return p
