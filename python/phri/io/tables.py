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
import math
import os
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from phri import DomainError, PhriError, PhriFileNotFoundError
from phri._files import atomic_file, bounded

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

    def scaled(name: str) -> np.ndarray:
        raw = data[header[columns["t"][0]]][:, None] if name == "t" else block(name)
        factor = np.broadcast_to(
            np.asarray(cmap.unit_factor(name, n), dtype=np.float64), raw.shape[1:]
        )
        with np.errstate(over="ignore", invalid="ignore"):
            out = raw * factor
        over = np.isfinite(raw) & ~np.isfinite(out)
        if over.any():
            row, j = (int(x[0]) for x in np.nonzero(over))
            what = {"t": "time_unit", "q": "angles", "qd": "angles"}.get(
                name, "torque_constant · gear_ratio"
            )
            raise DomainError(
                f"{source}: column {header[columns[name][j]]!r}, row {row}: "
                f"{raw[row, j]!r} times the unit factor ({what} = {float(factor[j])!r}) "
                "overflows"
            )
        return out[:, 0] if name == "t" else out

    signals: dict[str, Any] = {"t": scaled("t")}
    signals["q"] = scaled("q")
    signals["qd"] = scaled("qd") if "qd" in columns else None
    if "current" in columns:
        signals["tau"] = scaled("current")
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
    # The map's corrections (scale, sign, offset, shift, clip) on the validated log.
    return cmap.apply(
        RobotLog(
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
    )


#: Caps of the table readers: bytes of CSV text (after decompression), characters of one
#: line, columns and rows of a table, and cells (rows × columns) read.
MAX_CSV_BYTES = 1 << 30
MAX_LINE_CHARS = 1 << 20
MAX_COLUMNS = 10_000
MAX_ROWS = 5_000_000
MAX_CELLS = 100_000_000
_CHUNK_ROWS = 65_536
_CHUNK_CELLS = 1 << 22  # 32 MiB of float64 per chunk, whatever the width


def _lines(fh: IO[str], source: str, first_line: int = 1) -> Iterator[str]:
    """The lines of `fh`, each read with a bounded `readline`, the text counted against
    `MAX_CSV_BYTES`: a line or a file above its cap is refused before it is held whole."""
    total = 0
    k = first_line
    while True:
        line = fh.readline(MAX_LINE_CHARS + 1)
        if not line:
            return
        if len(line) > MAX_LINE_CHARS:
            raise DomainError(
                f"{source}: line {k} is longer than {MAX_LINE_CHARS} characters (the cap)"
            )
        total += len(line)
        if total > MAX_CSV_BYTES:
            raise DomainError(
                f"{source}: more than {MAX_CSV_BYTES} bytes of CSV text (the cap), at line {k}"
            )
        yield line
        k += 1


def _csv_header(fh: IO[str], source: str) -> tuple[list[str], dict[str, str], int]:
    """Reads the metadata lines and the header: (header, metadata, lines read)."""
    meta: dict[str, str] = {}
    lines = 0
    for line in _lines(fh, source):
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
        if len(header) > MAX_COLUMNS:
            raise DomainError(
                f"{source}: the header has {len(header)} columns, more than the cap {MAX_COLUMNS}"
            )
        return [h.strip() for h in header], meta, lines
    raise PhriError(f"{source}: no header line (the file is empty)")


def _csv_body(path: Path, skip: int, width: int, source: str) -> np.ndarray:
    """The numeric body as (T, width) float64; empty cells and "nan" are NaN (the log's
    validation then names them). A cell that is not a number, or a row of another width, is
    reported with its line. Rows are converted in chunks (memory: 8 bytes per cell), and the
    row and cell caps are checked as they come."""
    max_rows = min(MAX_ROWS, MAX_CELLS // max(width, 1))
    chunk_rows = max(1, min(_CHUNK_ROWS, _CHUNK_CELLS // max(width, 1)))
    with _open_text(path) as fh:
        for _ in range(skip):
            fh.readline(MAX_LINE_CHARS + 1)
        chunks: list[np.ndarray] = []
        chunk = np.empty((chunk_rows, width))
        filled = 0
        total = 0
        reader = csv.reader(_lines(fh, source, skip + 1))
        for row in reader:
            line = skip + reader.line_num
            if not row or (len(row) == 1 and not row[0].strip()):
                continue
            if row[0].lstrip().startswith("#"):
                continue
            if len(row) != width:
                raise PhriError(f"{source}: line {line} has {len(row)} fields, the header {width}")
            if total >= max_rows:
                raise DomainError(
                    f"{source}: more than {max_rows} data rows of {width} columns (the cap: "
                    f"{MAX_ROWS} rows, {MAX_CELLS} cells)"
                )
            try:
                chunk[filled] = [float(c) if c.strip() else math.nan for c in row]
            except ValueError:
                bad = next(i for i, c in enumerate(row) if not _is_float(c))
                raise PhriError(
                    f"{source}: line {line}, column {bad + 1}: {bounded(repr(row[bad]), 80)} "
                    "is not a number"
                ) from None
            filled += 1
            total += 1
            if filled == chunk_rows:
                chunks.append(chunk)
                chunk = np.empty((chunk_rows, width))
                filled = 0
    if total == 0:
        raise PhriError(f"{source}: no data rows after the header")
    chunks.append(chunk[:filled])
    return chunks[0] if len(chunks) == 1 else np.concatenate(chunks)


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
        missing = PhriError if p.exists() else PhriFileNotFoundError
        raise missing(f"{source}: no such log file", file=p)
    try:
        with _open_text(p) as fh:
            header, meta, skip = _csv_header(fh, source)
        body = _csv_body(p, skip, len(header), source)
    except (
        OSError,
        UnicodeDecodeError,
        EOFError,
        gzip.BadGzipFile,
        csv.Error,
        zlib.error,
    ) as exc:
        raise PhriError(f"{source}: cannot read the CSV file ({bounded(str(exc), 200)})") from None
    except MemoryError:
        raise DomainError(f"{source}: out of memory reading the CSV file") from None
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
        missing = PhriError if p.exists() else PhriFileNotFoundError
        raise missing(f"{source}: no such log file", file=p)
    try:
        pf = pq.ParquetFile(p)
        schema = pf.schema_arrow
        rows = int(pf.metadata.num_rows)
    except Exception as exc:  # pyarrow raises its own ArrowInvalid, OSError, ...
        why = bounded(str(exc), 200)
        raise PhriError(f"{source}: cannot read the Parquet file ({why})") from None
    header = [str(c) for c in schema.names]
    if len(header) > MAX_COLUMNS:
        raise DomainError(f"{source}: {len(header)} columns, more than the cap {MAX_COLUMNS}")
    if rows > MAX_ROWS:
        raise DomainError(f"{source}: {rows} rows, more than the cap {MAX_ROWS}")
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise PhriError(f"{source}: duplicate column names {bounded(str(dup), 200)}")
    meta = _parquet_meta(schema.metadata or {}, source)
    cmap = columns or ColumnMap()
    cols = cmap.resolve(header, n, source)
    used = sorted({i for v in cols.values() for i in v})
    if rows * len(used) > MAX_CELLS:
        raise DomainError(
            f"{source}: {rows} rows of {len(used)} columns, more than the cap of {MAX_CELLS} cells"
        )
    time_col = cols["t"][0]
    for i in used:
        _check_parquet_type(schema.field(i).type, header[i], i == time_col, cmap, source)
    try:
        table = pf.read(columns=[header[i] for i in used])
    except MemoryError:
        raise DomainError(f"{source}: out of memory reading the Parquet file") from None
    except Exception as exc:
        why = bounded(str(exc), 200)
        raise PhriError(f"{source}: cannot read the Parquet file ({why})") from None
    data: dict[str, np.ndarray] = {}
    for i in used:
        name = header[i]
        try:
            data[name] = _parquet_column(table.column(name))
        except (TypeError, ValueError) as exc:
            raise PhriError(f"{source}: column {name!r} is not numeric ({exc})") from None
        except MemoryError:
            raise DomainError(f"{source}: out of memory reading column {name!r}") from None
    return _build(data, cols, header, cmap, meta, source, torque)


def _parquet_meta(raw: dict, source: str) -> dict[str, str]:
    """The ``phri.*`` entries of a Parquet schema's metadata (UTF-8; others are ignored)."""
    out = {}
    for k, v in raw.items():
        if not k.startswith(_META_PREFIX.encode()):
            continue
        try:
            out[k.decode("utf-8")[len(_META_PREFIX) :]] = v.decode("utf-8")
        except UnicodeDecodeError:
            raise PhriError(
                f"{source}: schema metadata {bounded(repr(k), 80)} is not UTF-8 text"
            ) from None
    return out


def _check_parquet_type(tp: Any, name: str, is_time: bool, cmap: ColumnMap, source: str) -> None:
    """Numbers (integers, floats, booleans) anywhere; a timestamp or a duration only as the time
    column, whose unit it then states itself; any other type refused, naming the column."""
    import pyarrow as pa

    if pa.types.is_integer(tp) or pa.types.is_floating(tp) or pa.types.is_boolean(tp):
        return
    if pa.types.is_timestamp(tp) or pa.types.is_duration(tp):
        if not is_time:
            raise PhriError(f"{source}: column {name!r} is a {tp}, not a number")
        if cmap.time_unit != "s":
            raise PhriError(
                f"{source}: column {name!r} is a {tp}, which states its unit: leave "
                f"columns.time_unit out (it is {cmap.time_unit!r})"
            )
        return
    raise PhriError(f"{source}: column {name!r} is of type {tp}, not a number")


def _parquet_column(col: Any) -> np.ndarray:
    """A Parquet column as float64; a timestamp or duration as seconds since its first value
    (from exact integer ticks of its unit)."""
    import pyarrow as pa

    tp = col.type
    if pa.types.is_timestamp(tp) or pa.types.is_duration(tp):
        ints = col.cast(pa.int64())
        missing = np.asarray(ints.is_null().to_numpy(zero_copy_only=False), dtype=bool)
        ticks = np.asarray(ints.fill_null(0).to_numpy(zero_copy_only=False), dtype=np.int64)
        per = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[tp.unit]
        out = np.full(len(ticks), np.nan)
        present = np.flatnonzero(~missing)
        if present.size:
            first = int(ticks[present[0]])
            # differences of exact integers, as Python integers where int64 could overflow
            span = max(
                abs(int(ticks[present].max()) - first), abs(int(ticks[present].min()) - first)
            )
            if span < 2**62:
                out[present] = (ticks[present] - first).astype(np.float64) * per
            else:
                out[present] = [float(int(v) - first) * per for v in ticks[present]]
        return out  # a null stays NaN, which the log's validation names
    return np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64)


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


def _format_rows(
    cols: Iterable[np.ndarray], ints: set[int], digits: int | None, full: set[int]
) -> Iterable[str]:
    """CSV rows: the columns `ints` as integers, `full` (the time) always in full, the others
    with `digits` significant digits (None: in full)."""
    arrays = list(cols)
    short = repr if digits is None else (lambda x: f"{x:.{digits}g}")
    fmts = [repr if j in full else short for j in range(len(arrays))]
    for k in range(len(arrays[0])):
        yield ",".join(
            str(int(a[k])) if j in ints else fmts[j](float(a[k])) for j, a in enumerate(arrays)
        )


def write_csv(
    log: RobotLog, path: str | os.PathLike, *, digits: int | None = None, overwrite: bool = True
) -> Path:
    """Writes `log` as CSV with phri's column names and ``# key: value`` metadata lines (the
    torque convention among them); ``.gz`` compresses. By default every float is written in
    full (the shortest text that reads back to the same float64); `digits` significant digits
    for the signals make a smaller file (the time column stays in full, so that the samples
    keep their order and spacing). The file is written under a temporary name and renamed into
    place (an interrupted write leaves no partial log); `overwrite` False refuses an existing
    file, also one created while writing."""
    if digits is not None and not (isinstance(digits, int) and 1 <= digits <= 17):
        raise PhriError(
            f"digits: expected a whole number from 1 to 17, got {digits!r}", arg="digits"
        )
    p = Path(path)
    names, cols = _layout(log)
    ints = {names.index("contact_link")} if "contact_link" in names else set()
    lines = [f"# {k}: {v}" for k, v in _metadata(log).items()]
    lines.append(",".join(names))
    try:
        with atomic_file(p, overwrite=overwrite) as tmp:
            opener = (
                gzip.open(tmp, "wt", encoding="utf-8", newline="")
                if p.suffix == ".gz"
                else tmp.open("w", encoding="utf-8", newline="")
            )
            with opener as fh:
                fh.write("\n".join(lines) + "\n")
                for row in _format_rows(cols, ints, digits, {names.index("t")}):
                    fh.write(row + "\n")
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the log ({exc.strerror or exc})") from None
    return p


def write_parquet(log: RobotLog, path: str | os.PathLike, *, overwrite: bool = True) -> Path:
    """Writes `log` as Parquet (needs pyarrow) with phri's column names; the metadata (the
    torque convention among them) in the schema as ``phri.*`` entries. Written under a
    temporary name and renamed into place; `overwrite` as in `write_csv`."""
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
        with atomic_file(p, overwrite=overwrite) as tmp:
            pq.write_table(table, tmp)
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the log ({exc.strerror or exc})") from None
    return p
