"""Which column of a table (CSV, Parquet) holds which signal, in which unit: `ColumnMap`.

A column is named by its header name or by its 0-based index. Per-joint signals list one
column per joint in the arm's joint order (which is how the joint order is chosen). Without a
map, the names phri writes itself are used (`phri sim export`): ``t``, ``q0`` … ``q{n-1}``,
``qd0`` …, ``tau0`` …, ``force_x``, ``force_y``, ``contact_link``, ``contact_distance``.

On the command line a map is a string of ``key=value`` items separated by spaces, lists
separated by commas (``t=time q=j1_pos,j2_pos tau=j1_eff,j2_eff angles=deg``), or the path of
a TOML file with the same keys.

Logs as they come: after the columns are read, each signal is corrected in this order
(`ColumnMap.apply`), every step optional:

1. units: ``time_unit``, ``angles`` (q in rad, qd in rad/s), ``torque_constant`` ·
   ``gear_ratio`` for motor currents (tau in N·m);
2. ``scale.SIGNAL``: a factor per joint (one value or one per joint; two for ``force``);
3. ``sign``: +1 or −1 per joint, applied to q, qd and tau (a joint counted the other way);
4. ``offset``: added to q, rad per joint (a joint whose zero is elsewhere: phri's zero is
   along the base frame's x axis);
5. ``shift.SIGNAL``: a whole number of samples s, the value of row k taken from row k + s
   (``shift.tau=1`` when each row holds the torque commanded at the previous tick); the rows
   that have no source at either end are dropped;
6. ``clip.SIGNAL``: limits L (one or one per joint, > 0): the signal clipped to [−L, L] in
   phri's units (N·m for tau: a command beyond the motors' limits is not what they applied).

SIGNAL is one of q, qd, tau, force. On the command line: ``scale.tau=2,1 sign=1,-1
offset=-1.5708,0 shift.tau=1 clip.tau=5``; in TOML a table per key (``[columns.shift]
tau = 1``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from phri import DomainError, PhriError
from phri._files import read_toml

from .robot_log import TORQUE_SIGNALS, RobotLog

__all__ = ["ANGLE_UNITS", "TIME_UNITS", "ColumnMap"]

#: Seconds per unit of the time column.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
#: Radians per unit of the position (and, per second, velocity) columns.
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

Column = str | int
_PER_JOINT = ("q", "qd", "tau", "current")
_NUMBERS = ("torque_constant", "gear_ratio", "offset", "sign")
#: The per-signal corrections (a table keyed by signal) and the signals they apply to.
_CORRECTIONS = ("scale", "shift", "clip")
_CORRECTED = ("q", "qd", "tau", "force")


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
        scale, sign, offset, shift, clip: the corrections applied after the units, in that
            order (see the module): scale {signal: factors}, sign ±1 per joint, offset rad per
            joint, shift {signal: samples}, clip {signal: limits}.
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
    scale: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    sign: tuple[float, ...] | None = None
    offset: tuple[float, ...] | None = None
    shift: Mapping[str, int] = field(default_factory=dict)
    clip: Mapping[str, tuple[float, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_corrections()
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
        for name in ("torque_constant", "gear_ratio"):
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

    def _check_corrections(self) -> None:
        for key in _CORRECTIONS:
            table = getattr(self, key)
            if not isinstance(table, Mapping):
                raise PhriError(f"columns.{key}: expected a table of signals, got {_brief(table)}")
            for signal in table:
                if signal not in _CORRECTED:
                    raise PhriError(
                        f"columns.{key}.{signal}: unknown signal (expected one of "
                        f"{list(_CORRECTED)})"
                    )
        for signal, v in self.scale.items():
            if not v or not all(math.isfinite(x) and x != 0.0 for x in v):
                raise PhriError(
                    f"columns.scale.{signal}: factors must be finite and non-zero, got {list(v)}"
                )
        for signal, v in self.clip.items():
            if not v or not all(x > 0.0 for x in v):  # NaN fails too; inf: no limit
                raise PhriError(f"columns.clip.{signal}: limits must be > 0, got {list(v)}")
        for signal, k in self.shift.items():
            if isinstance(k, bool) or not isinstance(k, int) or abs(k) > _MAX_SHIFT:
                raise PhriError(
                    f"columns.shift.{signal}: expected a whole number of samples within "
                    f"±{_MAX_SHIFT}, got {_brief(k)}"
                )
        if self.sign is not None and not all(x in (1.0, -1.0) for x in self.sign):
            raise PhriError(f"columns.sign: expected +1 or −1 per joint, got {list(self.sign)}")
        if self.offset is not None and not all(math.isfinite(x) for x in self.offset):
            raise PhriError(f"columns.offset: must be finite (rad), got {list(self.offset)}")

    # ------------------------------------------------------------------------ corrections
    @property
    def corrects(self) -> bool:
        """Whether the map corrects the signals after their units (scale … clip)."""
        return bool(self.scale or self.shift or self.clip or self.sign is not None or self.offset)

    def apply(self, log: RobotLog) -> RobotLog:
        """`log` (already in phri's units) with the corrections of the map applied in their
        order: scale, sign, offset, shift, clip (see the module). Errors name the key."""
        if not self.corrects:
            return log
        n = log.n
        signals: dict[str, np.ndarray | None] = {s: getattr(log, s) for s in _CORRECTED}

        def width(signal: str) -> int:
            return 2 if signal == "force" else n

        def present(key: str, signal: str) -> np.ndarray:
            a = signals[signal]
            if a is None:
                raise PhriError(f"{log.source}: columns.{key}.{signal}: the log has no {signal}")
            return a

        for signal, factors in self.scale.items():
            f = _per_joint(factors, width(signal), f"scale.{signal}")
            with np.errstate(over="ignore"):
                out = present("scale", signal) * f
            if not np.isfinite(out).all():
                raise DomainError(f"{log.source}: columns.scale.{signal}: the result overflows")
            signals[signal] = out
        if self.sign is not None:
            s = _per_joint(self.sign, n, "sign")
            for signal in ("q", "qd", "tau"):
                if signals[signal] is not None:
                    signals[signal] = signals[signal] * s
        if self.offset is not None:
            signals["q"] = present("offset", "q") + _per_joint(self.offset, n, "offset")
        rows = slice(None)
        if self.shift:
            steps = len(log)
            lo = max(0, -min(self.shift.values()))
            hi = steps - max(0, max(self.shift.values()))
            if hi - lo < 2:
                raise PhriError(
                    f"{log.source}: columns.shift: shifts {dict(self.shift)} leave fewer than 2 "
                    f"of the log's {steps} samples"
                )
            for signal, k in self.shift.items():
                a = present("shift", signal)
                signals[signal] = a[lo + k : hi + k]
            for signal in _CORRECTED:
                a = signals[signal]
                if a is not None and signal not in self.shift:
                    signals[signal] = a[lo:hi]
            rows = slice(lo, hi)
        for signal, limits in self.clip.items():
            lim = _per_joint(limits, width(signal), f"clip.{signal}")
            signals[signal] = np.clip(present("clip", signal), -lim, lim)

        def trimmed(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[rows]

        meta = dict(log.meta)
        meta["corrections"] = self.describe()
        return replace(
            log,
            t=log.t[rows],
            contact_link=trimmed(log.contact_link),
            contact_distance=trimmed(log.contact_distance),
            meta=meta,
            **signals,
        )

    def describe(self) -> dict[str, Any]:
        """The corrections, JSON-ready (what `apply` did, for the report)."""
        out: dict[str, Any] = {}
        for key in ("scale", "sign", "offset", "shift", "clip"):
            v = getattr(self, key)
            if isinstance(v, Mapping) and v:
                out[key] = {k: list(x) if isinstance(x, tuple) else x for k, x in v.items()}
            elif v and not isinstance(v, Mapping):
                out[key] = list(v)
        return out

    # ------------------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, origin: str = "columns") -> ColumnMap:
        """A map from a dict (TOML-like); unknown keys and wrong types raise PhriError."""
        names = {f.name for f in fields(cls)}
        if not isinstance(data, Mapping):
            raise PhriError(f"{origin}: expected a table of column keys, got {_brief(data)}")
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if not isinstance(key, str) or key not in names:
                raise PhriError(
                    f"{origin}: unknown key {_brief(key)} (expected one of {sorted(names)})"
                )
            kwargs[key] = _convert(origin, key, value)
        try:
            return cls(**kwargs)
        except PhriError as exc:
            if origin == "columns":
                raise
            raise exc.restated(f"{origin}: {exc}") from None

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
            table, dot, signal = key.partition(".")
            if dot:
                # scale.tau=… : one entry of a per-signal table
                if table not in _CORRECTIONS or not signal:
                    raise PhriError(
                        f"columns: unknown key {key!r} (KEY.SIGNAL is for {list(_CORRECTIONS)})"
                    )
                entries = data.setdefault(table, {})
                if not isinstance(entries, dict) or signal in entries:
                    raise PhriError(f"columns: {key!r} given twice")
                entries[signal] = value
                continue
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

    def unit_factor(self, name: str, n: int) -> np.ndarray | float:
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


#: The largest shift of a signal (samples).
_MAX_SHIFT = 10_000


def _whole(where: str, value: Any) -> int:
    """A whole number of samples, from the command line's text or TOML."""
    if isinstance(value, str):
        text = value.strip()
        body = text[1:] if text[:1] in "+-" else text
        if body.isascii() and body.isdigit() and len(body) < 8:
            return int(text)
    elif isinstance(value, int) and not isinstance(value, bool):
        return value
    raise PhriError(f"{where}: expected a whole number of samples, got {_brief(value)}")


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
    if key in _CORRECTIONS:
        if not isinstance(value, Mapping):
            raise PhriError(
                f"{where}: expected a table of signals ({key}.tau = …), got {_brief(value)}"
            )
        out_table: dict[str, Any] = {}
        for signal, v in value.items():
            if key == "shift":
                out_table[str(signal)] = _whole(f"{where}.{signal}", v)
            else:
                out_table[str(signal)] = _convert(origin, f"{key}.{signal}", v)
        return out_table
    if key in _NUMBERS or key.partition(".")[0] in ("scale", "clip"):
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
