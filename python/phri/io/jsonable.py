"""Results as JSON: numpy arrays and scalars as lists and numbers, inf and NaN as null; and
JSON read from a user's file with every failure a `phri.PhriError` naming the file."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from phri import PhriError, PhriFileNotFoundError
from phri._files import nesting

__all__ = ["MAX_JSON_BYTES", "MAX_JSON_DEPTH", "jsonable", "nesting", "read_json"]

#: The largest JSON file `read_json` reads (bytes) and its deepest nesting.
MAX_JSON_BYTES = 16 << 20
MAX_JSON_DEPTH = 32


def jsonable(x: Any) -> Any:
    """`x` with every dict key a string, tuples and arrays as lists, numpy scalars as Python
    numbers and non-finite floats as None: what `json.dumps(..., allow_nan=False)` accepts."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def read_json(path: str | os.PathLike, what: str) -> Any:
    """The JSON data in the file at `path` (`what` names it in messages: "the limits file").
    A missing or unreadable file, one over `MAX_JSON_BYTES`, text that is not UTF-8, nesting
    deeper than `MAX_JSON_DEPTH`, an integer too large for a float, or invalid JSON raises
    `phri.PhriError` naming the file."""
    p = Path(path)
    if p.exists() and not p.is_file():  # a FIFO or a device would block the read
        raise PhriError(f"{p}: {what} is not a regular file")
    try:
        size = p.stat().st_size
        if size > MAX_JSON_BYTES:
            raise PhriError(f"{p}: {what} is {size} bytes, more than {MAX_JSON_BYTES}")
        raw = p.read_bytes()
    except FileNotFoundError as exc:
        raise PhriFileNotFoundError(f"{p}: cannot read {what} ({exc.strerror})", file=p) from exc
    except OSError as exc:
        raise PhriError(f"{p}: cannot read {what} ({exc.strerror or exc})", file=p) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PhriError(
            f"{p}: {what} is not UTF-8 text (byte {exc.start}: {raw[exc.start : exc.start + 1]!r})"
        ) from None
    depth = nesting(text)
    if depth > MAX_JSON_DEPTH:
        raise PhriError(f"{p}: {what} is nested {depth} deep, more than {MAX_JSON_DEPTH}")

    def number(token: str) -> float | int:
        # An integer beyond a float's range is refused here rather than overflowing later.
        value = int(token)
        if abs(value) > 2**1023:
            raise PhriError(f"{p}: {what} holds the integer {token[:20]}…, too large")
        return value

    try:
        return json.loads(text, parse_int=number)
    except PhriError:
        raise
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise PhriError(f"{p}: invalid JSON in {what} ({exc})") from None
