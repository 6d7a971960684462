"""Flat files from a sweep database, for pandas, polars or a spreadsheet: CSV (standard library)
or Parquet (pyarrow, in the ``sweep`` extra). Rows are streamed in index order, so memory stays
flat for any number of runs."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

from phri import PhriError
from phri._files import atomic_file, same_file

from .store import ROW_FIELDS, _kind, read_rows

__all__ = ["FORMATS", "export", "read_csv"]

#: The formats `export` writes, by file suffix.
FORMATS = (".csv", ".parquet")
_BATCH = 10_000


def export(db: str | os.PathLike, to: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Writes every row of the sweep database `db` to `to`, a ``.csv`` or ``.parquet`` file
    (chosen by its suffix), with the columns of `ROW_FIELDS`. CSV: floats in their shortest
    round-trip form (``nan``, ``inf`` as such), bools as 0/1. Parquet: int64, bool, string and
    float64 columns (NaN kept). An existing `to` is refused unless `overwrite` (and `to` may
    never be the database itself or one of its files). The file is written under a temporary
    name beside `to`, synced and renamed into place, so a failed or interrupted export leaves
    no partial file. Returns the path written."""
    out = Path(to)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise PhriError(f"{out}: --to must end in .csv or .parquet, got {out.suffix or 'none'!r}")
    if out.exists() and out.is_dir():
        raise PhriError(f"{out}: is a directory")
    dbp = Path(db)
    companions = [dbp.with_name(dbp.name + x) for x in ("", "-wal", "-shm", "-journal", ".lock")]
    if any(same_file(out, c) for c in companions) or any(
        out.absolute() == c.absolute() for c in companions
    ):
        raise PhriError(f"{out}: --to names the sweep database {dbp} itself; nothing written")
    if os.path.lexists(out) and not overwrite:
        raise PhriError(f"{out}: already exists; use --overwrite to replace it")
    if suffix == ".parquet":
        _pyarrow()  # a clear message before anything is read or written
    rows = read_rows(db)  # checks the database before anything is written
    first = next(rows, None)
    try:
        with atomic_file(out, overwrite=overwrite) as tmp:
            if suffix == ".csv":
                _write_csv(tmp, first, rows)
            else:
                _write_parquet(tmp, first, rows)
    except OSError as exc:
        raise PhriError(f"{out}: cannot write the export ({exc.strerror or exc})") from exc
    except MemoryError:
        raise PhriError(f"{out}: out of memory while writing the export") from None
    return out


def _cells(row: dict[str, Any]) -> list[str]:
    out = []
    for k in ROW_FIELDS:
        v = row[k]
        kind = _kind(k)
        out.append(
            ("1" if v else "0") if kind == "bool" else repr(float(v)) if kind == "float" else str(v)
        )
    return out


def _write_csv(path: Path, first: dict | None, rows: Any) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(ROW_FIELDS)
        if first is None:
            return
        writer.writerow(_cells(first))
        for row in rows:
            writer.writerow(_cells(row))


def read_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of a CSV written by `export`, parsed back to the database's types (for tests and
    for a quick look without pandas)."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or tuple(header) != ROW_FIELDS:
            raise PhriError(f"{path}: not a phri sweep export (unexpected columns)")
        out = []
        for rec in reader:
            row: dict[str, Any] = {}
            for k, text in zip(ROW_FIELDS, rec, strict=True):
                kind = _kind(k)
                row[k] = (
                    text == "1"
                    if kind == "bool"
                    else int(text)
                    if kind == "int"
                    else float(text)
                    if kind == "float"
                    else text
                )
            out.append(row)
        return out


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise PhriError(
            "--to: Parquet needs pyarrow, which is not installed; pip install 'phri[sweep]' "
            "(or export to a .csv file)"
        ) from None
    return pyarrow


def _write_parquet(path: Path, first: dict | None, rows: Any) -> None:
    pa = _pyarrow()
    import pyarrow.parquet as pq

    types = {"bool": pa.bool_(), "int": pa.int64(), "str": pa.string(), "float": pa.float64()}
    schema = pa.schema([(k, types[_kind(k)]) for k in ROW_FIELDS])
    with pq.ParquetWriter(path, schema) as writer:
        batch: list[dict] = [] if first is None else [first]
        for row in rows:
            batch.append(row)
            if len(batch) >= _BATCH:
                writer.write_table(pa.Table.from_pylist(batch, schema=schema))
                batch = []
        if batch or first is None:
            writer.write_table(pa.Table.from_pylist(batch, schema=schema))
