"""The results table of a sweep on disk: one CSV row per run (`ROW_FIELDS`) and the sweep's
settings in ``<file>.meta.json`` beside it."""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from phri import PhriError

from .spec import SweepSpec

__all__ = ["ROW_FIELDS", "read_rows", "stored_spec"]

_META_FORMAT = "phri.sweep"


_META_VERSION = 1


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
)


_INT = {
    "index",
    "link",
    "run_seed",
    "true_link",
    "isolated_link",
    "false_alarms",
}


_BOOL = {
    "clamped",
    "contact",
    "detected",
    "isolation_correct",
    "iso_passed",
}


_STR = {"status", "error", "kind", "reaction", "part", "region", "sensors", "friction"}


def _format(key: str, v: Any) -> str:
    if key in _BOOL:
        return "1" if v else "0"
    if key in _INT:
        return str(int(v))
    if key in _STR:
        return str(v)
    return repr(float(v))


def format_row(row: dict[str, Any]) -> list[str]:
    """A row as the CSV cells of `ROW_FIELDS`, each in its column's text form."""
    return [_format(k, row[k]) for k in ROW_FIELDS]


def _parse(key: str, text: str) -> Any:
    if key in _BOOL:
        return text == "1"
    if key in _INT:
        return int(text)
    if key in _STR:
        return text
    return float(text)


def _meta_path(path: Path) -> Path:
    return path.with_name(path.name + ".meta.json")


def write_meta(path: Path, spec: SweepSpec, thresholds: dict[str, list[float]]) -> None:
    """Writes the settings file of a sweep: its spec, the thresholds and the columns."""
    meta = {
        "format": _META_FORMAT,
        "format_version": _META_VERSION,
        "spec": spec.to_dict(),
        "thresholds": thresholds,
        "columns": list(ROW_FIELDS),
    }
    path.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")


def _repair(path: Path) -> None:
    """Drops a partial last line (a sweep killed while writing it)."""
    with path.open("rb+") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)


def read_rows(path: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """The rows of a results file, parsed (floats, ints, bools, strings), one at a time.
    Malformed lines (e.g. a partial last line) are skipped."""
    p = Path(path)
    try:
        fh = p.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise PhriError(f"{p}: cannot read the results ({exc.strerror or exc})") from exc
    with fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return
        if tuple(header) != ROW_FIELDS:
            raise PhriError(f"{p}: not a phri sweep results file (unexpected columns)")
        for rec in reader:
            if len(rec) != len(ROW_FIELDS):
                continue
            try:
                yield {k: _parse(k, v) for k, v in zip(ROW_FIELDS, rec, strict=True)}
            except ValueError:
                continue


def _done_indices(path: Path) -> set[int]:
    done: set[int] = set()
    for row in read_rows(path):
        done.add(int(row["index"]))
    return done


def stored_spec(path: str | os.PathLike) -> SweepSpec:
    """The settings a results file was made with (from ``<path>.meta.json``)."""
    return SweepSpec.from_dict(_read_meta(_meta_path(Path(path)))["spec"])


def _read_meta(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise PhriError(f"{path}: cannot read the sweep settings ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != _META_FORMAT:
        raise PhriError(f"{path}: not a phri sweep settings file")
    return meta
