"""Which column of a table (CSV, Parquet) holds which signal, in which unit: `ColumnMap`.

A column is named by its header name or by its 0-based index. Per-joint signals list one
column per joint in the arm's joint order (which is how the joint order is chosen). Without a
map, the names phri writes itself are used (`phri sim export`): ``t``, ``q0`` … ``q{n-1}``,
``qd0`` …, ``tau0`` …, ``force_x``, ``force_y``, ``contact_link``, ``contact_distance``.

On the command line a map is a string of ``key=value`` items separated by spaces, lists
separated by commas (``t=time q=j1_pos,j2_pos tau=j1_eff,j2_eff angles=deg``), or the path of
a TOML file with the same keys.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from phri import DomainError, PhriError
from phri._files import read_toml

from .robot_log import TORQUE_SIGNALS

__all__ = ["ANGLE_UNITS", "TIME_UNITS", "ColumnMap"]

#: Seconds per unit of the time column.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
#: Radians per unit of the position (and, per second, velocity) columns.
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

Column = str | int
_PER_JOINT = ("q", "qd", "tau", "current")
_NUMBERS = ("torque_constant", "gear_ratio")


def _column(text: str) -> Column:
    """A column given on the command line: digits are an index, anything else a name."""
    text = text.strip()
    # ASCII digits only: str.isdigit also accepts superscripts and other digit characters
    return int(text) if text.isascii() and text.isdigit() and len(text) < 20 else text


@dataclass(frozen=True)
class ColumnMap:
    """Where each signal is and in which unit. None: phri's own column name (see the module).

    Attributes:
        t: the time column; `time_unit` "s", "ms", "us" or "ns".
        q, qd: joint positions and velocities, one column per joint; `angles` "rad" or "deg"
            (velocities then in deg/s). `qd` may be absent from the file (the analysis then
            differentiates q).
        tau: joint torques (N·m), one column per joint. Or `current` (A) with
            `torque_constant` (N·m/A, motor side) and `gear_ratio` (motor turns per joint turn):
            tau = current · torque_constant · gear_ratio, per joint (one value or one per joint).
        force: the measured contact force (N, base frame): two columns, x then y.
        contact_link, contact_distance: the true contact (link, −1 for none; m along it).
        torque: what a torque sample means, "held" or "sampled" (docs/residuals.md); None:
            what the file says, if anything.
        joints: names of the joints, in order (for the report).
    """

    t: Column | None = None
    q: tuple[Column, ...] | None = None
    qd: tuple[Column, ...] | None = None
    tau: tuple[Column, ...] | None = None
    current: tuple[Column, ...] | None = None
    torque_constant: tuple[float, ...] | None = None
    gear_ratio: tuple[float, ...] | None = None
    force: tuple[Column, ...] | None = None
    contact_link: Column | None = None
    contact_distance: Column | None = None
    time_unit: str = "s"
    angles: str = "rad"
    torque: str | None = None
    joints: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.time_unit not in TIME_UNITS:
            raise PhriError(
                f"columns.time_unit: expected one of {list(TIME_UNITS)}, got {self.time_unit!r}"
            )
        if self.angles not in ANGLE_UNITS:
            raise PhriError(f'columns.angles: expected "rad" or "deg", got {self.angles!r}')
        if self.torque is not None and self.torque not in TORQUE_SIGNALS:
            raise PhriError(f'columns.torque: expected "held" or "sampled", got {self.torque!r}')
        if self.tau is not None and self.current is not None:
            raise PhriError(
                "columns: give tau (joint torques) or current (motor currents), not both"
            )
        if self.current is not None and self.torque_constant is None:
            raise PhriError("columns.torque_constant: required with current (N·m/A)")
        if self.current is None and (self.torque_constant or self.gear_ratio):
            raise PhriError("columns.torque_constant, gear_ratio: only with current")
        for name in _NUMBERS:
            v = getattr(self, name)
            if v is not None and not all(math.isfinite(x) and x != 0.0 for x in v):
                raise PhriError(f"columns.{name}: must be finite and non-zero, got {list(v)}")
        if self.force is not None and len(self.force) != 2:
            raise PhriError(f"columns.force: expected two columns (x, y), got {list(self.force)}")
        lengths = {k: len(getattr(self, k)) for k in _PER_JOINT if getattr(self, k) is not None}
        if len(set(lengths.values())) > 1:
            raise PhriError(
                f"columns: one column per joint in each of {list(lengths)}, got {lengths}"
            )

    # ------------------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, origin: str = "columns") -> ColumnMap:
        """A map from a dict (TOML-like); unknown keys and wrong types raise PhriError."""
        names = {f.name for f in fields(cls)}
        if not isinstance(data, Mapping):
            raise PhriError(f"{origin}: expected a table of column keys, got {_brief(data)}")
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key not in names:
                raise PhriError(
                    f"{origin}: unknown key {_brief(key)} (expected one of {sorted(names)})"
                )
            kwargs[key] = _convert(origin, key, value)
        return cls(**kwargs)

    @classmethod
    def parse(cls, spec: str) -> ColumnMap:
        """A map from a command-line string (``key=value`` items separated by spaces, lists by
        commas) or from the path of a TOML file."""
        text = spec.strip()
        if text.endswith(".toml") and "=" not in text:
            path = Path(text)
            data = read_toml(path, "column map")  # regular file, size cap, UTF-8, nesting
            table = data.get("columns", data)
            origin = f"{path}: columns" if "columns" in data else str(path)
            return cls.from_dict(table, origin=origin)
        data: dict[str, Any] = {}
        for item in text.split():
            key, sep, value = item.partition("=")
            if not sep or not key or not value:
                raise PhriError(f"columns: expected key=value, got {item!r}")
            if key in data:
                raise PhriError(f"columns: {key!r} given twice")
            data[key] = value
        return cls.from_dict(data)

    # ------------------------------------------------------------------------------ lookup
    def resolve(self, header: Sequence[str], n: int | None, source: str) -> dict[str, list[int]]:
        """The column indices of every signal present, for a table with `header`: {"t": [i],
        "q": [i0, …], …}. `n` (the arm's joints) sizes phri's default names; a map that lists
        another number of joints is refused."""
        given = next(
            (len(getattr(self, k)) for k in _PER_JOINT if getattr(self, k) is not None), None
        )
        if n is None:
            n = given if given is not None else _count_prefix(header, "q")
        if given is not None and given != n:
            raise PhriError(f"{source}: the column map lists {given} joints, the robot has {n}")
        if n == 0:
            raise PhriError(
                f"{source}: no joint position columns q0, q1, … (columns: {_shown(header)}): "
                "give a column map"
            )
        index = {name: i for i, name in enumerate(header)}

        def find(c: Column, what: str) -> int:
            if isinstance(c, int):
                if not 0 <= c < len(header):
                    raise PhriError(
                        f"{source}: column index {c} for {what} is out of range "
                        f"(the table has {len(header)} columns)"
                    )
                return c
            if c not in index:
                raise PhriError(f"{source}: no column {c!r} for {what} (columns: {_shown(header)})")
            return index[c]

        def joints(prefix: str) -> list[str]:
            return [f"{prefix}{i}" for i in range(n)]

        out: dict[str, list[int]] = {"t": [find(self.t if self.t is not None else "t", "the time")]}
        out["q"] = [find(c, "q") for c in (self.q or joints("q"))]
        if self.qd is not None:
            out["qd"] = [find(c, "qd") for c in self.qd]
        elif all(c in index for c in joints("qd")):
            out["qd"] = [index[c] for c in joints("qd")]
        if self.current is not None:
            out["current"] = [find(c, "current") for c in self.current]
        else:
            out["tau"] = [find(c, "tau") for c in (self.tau or joints("tau"))]
        if self.force is not None:
            out["force"] = [find(c, "the force") for c in self.force]
        elif "force_x" in index and "force_y" in index:
            out["force"] = [index["force_x"], index["force_y"]]
        for key in ("contact_link", "contact_distance"):
            c = getattr(self, key)
            if c is not None:
                out[key] = [find(c, key)]
            elif key in index:
                out[key] = [index[key]]
        used: dict[int, str] = {}
        for key, cols in out.items():
            for j, i in enumerate(cols):
                what = key if len(cols) == 1 else f"{key}[{j}]"
                if i in used:
                    raise PhriError(
                        f"{source}: column {header[i]!r} is mapped twice ({used[i]} and {what}); "
                        "each signal needs its own column"
                    )
                used[i] = what
        return out

    def scale(self, name: str, n: int) -> np.ndarray | float:
        """The factor from the file's unit to phri's (SI, rad) for signal `name`."""
        if name == "t":
            return TIME_UNITS[self.time_unit]
        if name in ("q", "qd"):
            return ANGLE_UNITS[self.angles]
        if name == "current":
            kt = _per_joint(self.torque_constant or (1.0,), n, "torque_constant")
            gear = _per_joint(self.gear_ratio or (1.0,), n, "gear_ratio")
            with np.errstate(over="ignore", under="ignore"):
                factor = kt * gear
            bad = ~np.isfinite(factor) | (factor == 0.0)
            if bad.any():
                j = int(np.argmax(bad))
                raise DomainError(
                    f"columns.torque_constant · gear_ratio: {kt[j]!r} · {gear[j]!r} for joint "
                    f"{j} is not a finite non-zero factor"
                )
            return factor
        return 1.0


def _per_joint(values: Sequence[float], n: int, name: str) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.size == 1:
        return np.full(n, float(v[0]))
    if v.size != n:
        raise PhriError(f"columns.{name}: expected 1 value or {n} (one per joint), got {v.size}")
    return v


def _count_prefix(header: Sequence[str], prefix: str) -> int:
    """How many of q0, q1, … (consecutive from 0) the header has."""
    names = set(header)
    k = 0
    while f"{prefix}{k}" in names:
        k += 1
    return k


def _shown(header: Sequence[str], limit: int = 12) -> str:
    cols = ", ".join(str(h) for h in header[:limit])
    return cols + (f", … ({len(header)} in all)" if len(header) > limit else "")


def _brief(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _convert(origin: str, key: str, value: Any) -> Any:
    """One value of a map (a string from the command line, or TOML data) to its field type."""
    where = f"{origin}.{key}"
    if key in _PER_JOINT or key == "force":
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)) or not items:
            raise PhriError(f"{where}: expected a list of columns, got {_brief(value)}")
        out = []
        for c in items:
            if isinstance(c, str):
                out.append(_column(c))
            elif isinstance(c, int) and not isinstance(c, bool):
                out.append(c)
            else:
                raise PhriError(f"{where}: expected column names or indices, got {_brief(c)}")
        return tuple(out)
    if key in _NUMBERS:
        items = value.split(",") if isinstance(value, str) else value
        if isinstance(items, (int, float)) and not isinstance(items, bool):
            items = [items]
        try:
            return tuple(float(x) for x in items)
        except (TypeError, ValueError, OverflowError):
            raise PhriError(f"{where}: expected numbers, got {_brief(value)}") from None
    if key in ("t", "contact_link", "contact_distance"):
        if isinstance(value, str):
            return _column(value)
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise PhriError(f"{where}: expected a column name or index, got {_brief(value)}")
    if key == "joints":
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            raise PhriError(f"{where}: expected a list of names, got {_brief(value)}")
        return tuple(str(x).strip() for x in items)
    if not isinstance(value, str):
        raise PhriError(f"{where}: expected a string, got {_brief(value)}")
    return value
