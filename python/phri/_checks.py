"""Checks of a function's arguments, each a `phri.PhriError` naming the argument: a number in a
range, a whole number, one or more finite numbers, flags, sample times. A bool is not a number
here (``True`` is never a gain of 1 or a count of 1). `shown` is how a refused value is
quoted."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from phri._errors import PhriError

__all__ = ["flags", "number", "numbers", "shown", "times", "whole"]

_REAL = (int, float, np.integer, np.floating)


def shown(value: Any) -> str:
    """`repr(value)`, cut to 80 characters (a refused value may be huge)."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _range(low: float, high: float, low_open: bool, high_open: bool) -> str:
    """The range after "a finite number": "", " > 0", " ≥ 0" or " in [0, 1)"."""
    if high == math.inf:
        return "" if low == -math.inf else f" {'>' if low_open else '≥'} {low:g}"
    return f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def _inside(v: float, low: float, high: float, low_open: bool, high_open: bool) -> bool:
    return (
        math.isfinite(v)
        and (v > low if low_open else v >= low)
        and (v < high if high_open else v <= high)
    )


def number(
    name: str,
    value: Any,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """`value` as a finite float in the range from `low` to `high` (either end excluded when
    `low_open` / `high_open`), or a PhriError naming `name`."""
    if not (isinstance(value, _REAL) and not isinstance(value, (bool, np.bool_))) or not _inside(
        float(value), low, high, low_open, high_open
    ):
        raise PhriError(
            f"{name}: must be a finite number{_range(low, high, low_open, high_open)}, "
            f"got {shown(value)}",
            arg=name,
        )
    return float(value)


def whole(name: str, value: Any, *, low: int = 0) -> int:
    """`value` as an int ≥ `low` (a Python or NumPy integer, not a bool), or a PhriError naming
    `name`."""
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < low:
        raise PhriError(f"{name}: must be a whole number ≥ {low}, got {shown(value)}", arg=name)
    return int(value)


def numbers(
    name: str, values: Iterable[Any], *, low: float = -math.inf, low_open: bool = False
) -> np.ndarray:
    """`values` (read once: a generator is fine) as a 1-D float array of one or more finite
    numbers ≥ `low` (> `low` when `low_open`), or a PhriError naming `name`."""
    try:
        given = list(values)
    except TypeError:
        raise PhriError(f"{name}: expected numbers, got {shown(values)}", arg=name) from None
    ok = bool(given) and all(
        isinstance(v, _REAL)
        and not isinstance(v, (bool, np.bool_))
        and _inside(float(v), low, math.inf, low_open, False)
        for v in given
    )
    if not ok:
        raise PhriError(
            f"{name}: expected one or more numbers, each a finite number"
            f"{_range(low, math.inf, low_open, False)}, got {shown(given)}",
            arg=name,
        )
    return np.array([float(v) for v in given], dtype=np.float64)


def flags(name: str, values: Any) -> np.ndarray:
    """`values` as a 1-D bool array (bools, or numbers that are each 0 or 1), or a PhriError
    naming `name`."""
    try:
        a = np.asarray(values)
    except (TypeError, ValueError):
        a = np.asarray(None)
    ok = a.ndim == 1 and (
        a.dtype.kind == "b" or (a.dtype.kind in "iuf" and bool(np.all((a == 0) | (a == 1))))
    )
    if not ok:
        raise PhriError(f"{name}: expected one flag (bool) per tick, got {shown(values)}", arg=name)
    return a.astype(bool)


def times(name: str, values: Any, *, min_size: int = 1, strict: bool = False) -> np.ndarray:
    """`values` as a 1-D float array of at least `min_size` finite sample times (s) that do not
    decrease (that increase, when `strict`), or a PhriError naming `name`."""
    try:
        t = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise PhriError(
            f"{name}: expected sample times (s), got {type(values).__name__}", arg=name
        ) from None
    if t.ndim != 1 or t.size < min_size or not np.all(np.isfinite(t)):
        raise PhriError(
            f"{name}: expected {min_size} or more finite sample times (s), one per sample, got "
            f"shape {t.shape}",
            arg=name,
        )
    steps = np.diff(t)
    if np.any(steps <= 0.0) if strict else np.any(steps < 0.0):
        raise PhriError(
            f"{name}: the sample times (s) must {'increase' if strict else 'not decrease'}",
            arg=name,
        )
    return t
