"""The reader and writer for a path: CSV (``.csv``, ``.csv.gz``), Parquet (``.parquet``,
``.pq``), ROS 1 bag (``.bag``), ROS 2 bag (a directory, or its ``.db3``/``.mcap`` file's
directory, or a single ``.mcap`` file)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from phri import PhriError

from .columns import ColumnMap
from .robot_log import RobotLog
from .rosbag import read_bag, write_bag
from .tables import read_csv, read_parquet, write_csv, write_parquet

__all__ = ["log_format", "read_log", "write_log"]


def log_format(path: str | os.PathLike) -> str:
    """The format of a log path: "csv", "parquet" or "bag" (a directory, or a ``.db3`` or
    ``.mcap`` file in one, is a ROS 2 bag; ``.bag`` a ROS 1 bag)."""
    p = Path(path)
    name = p.name.lower()
    if name.endswith((".csv", ".csv.gz")):
        return "csv"
    if name.endswith((".parquet", ".pq")):
        return "parquet"
    if name.endswith(".bag") or p.is_dir():
        return "bag"
    if name.endswith((".db3", ".mcap")):
        return "bag"
    raise PhriError(
        f"{p}: unknown log format (expected .csv, .csv.gz, .parquet, a ROS 1 .bag or a ROS 2 "
        "bag directory)"
    )


def read_log(
    path: str | os.PathLike,
    *,
    columns: ColumnMap | None = None,
    n: int | None = None,
    joints: Sequence[str] | None = None,
    torque: str | None = None,
    topic: str | None = None,
    force_topic: str | None = None,
    robot_description: str | None = None,
) -> RobotLog:
    """A `RobotLog` from `path`, with the reader its format needs. Tables take `columns` and
    `n`; bags take `joints` (names in the arm's order), `topic`, `force_topic` and
    `robot_description` (the URDF text placing the wrench's frame). `torque`
    ("held" or "sampled") when the file does not state it."""
    p = Path(path)
    kind = log_format(p)
    if kind == "bag":
        if columns is not None:
            raise PhriError(f"{p}: a column map is for CSV and Parquet logs; a bag has topics")
        if p.suffix.lower() in (".db3", ".mcap") and (p.parent / "metadata.yaml").is_file():
            p = p.parent  # a storage file of a bag directory: the directory
        return read_bag(
            p,
            joints=joints,
            topic=topic,
            force_topic=force_topic,
            torque=torque,
            robot_description=robot_description,
        )
    if topic is not None or force_topic is not None:
        raise PhriError(f"{p}: topics are for bags; a table has columns")
    reader = read_csv if kind == "csv" else read_parquet
    return reader(p, columns, n=n, torque=torque)


def write_log(log: RobotLog, path: str | os.PathLike, *, storage: str | None = None) -> Path:
    """Writes `log` in the format of `path`: ``.csv`` or ``.csv.gz``, ``.parquet`` or ``.pq``, or
    a ROS 2 bag directory for a name without a suffix; `storage` ("sqlite3" or "mcap") for a
    bag."""
    p = Path(path)
    name = p.name.lower()
    if name.endswith((".csv", ".csv.gz")):
        return write_csv(log, p)
    if name.endswith((".parquet", ".pq")):
        return write_parquet(log, p)
    if "." not in name:
        return write_bag(log, p, storage=storage or "sqlite3")
    raise PhriError(
        f"{p}: cannot tell the format (write .csv, .csv.gz, .parquet, or a ROS 2 bag to a "
        "directory name without a suffix)"
    )
