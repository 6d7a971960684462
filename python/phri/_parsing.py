"""Typed, frozen dataclasses from TOML/JSON-like data: each value converted to its field's
annotated type, unknown keys and wrong types refused with `phri.PhriError` naming the field
(``hand.distance: expected a number, got 'far'``).

Before anything is built from them, every number must be NaN-free with a magnitude of at most
`MAX_MAGNITUDE` (±inf passes, for the limits where it means "none"; each field's own range is
checked by `phri.sim.validation`), every integer at most `MAX_INT`, every list at most
`MAX_ENTRIES` long and every string at most `MAX_STRING` characters."""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

from phri import PhriError
from phri._checks import shown
from phri._core import MAX_LINKS

__all__ = ["MAX_ENTRIES", "MAX_INT", "MAX_MAGNITUDE", "MAX_STRING", "build", "drop_none"]

#: The largest finite magnitude of a number in a scenario (far beyond any physical value, far
#: below where products of two of them overflow).
MAX_MAGNITUDE = 1e12
#: The largest integer (seeds, counts).
MAX_INT = 2**63 - 1
#: The longest list (one entry per link, or per obstacle).
MAX_ENTRIES = MAX_LINKS
#: The longest string (names).
MAX_STRING = 200


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@functools.cache
def _fields(cls: type) -> tuple[dict[str, Any], list[str]]:
    """The resolved annotations and the field names of dataclass `cls` (resolving the string
    annotations is the costly part of building a scenario, and a class's never change)."""
    return typing.get_type_hints(cls), [f.name for f in dataclasses.fields(cls)]


def _convert(path: str, value: Any, tp: Any) -> Any:
    """Converts a TOML/JSON value to the annotated type `tp`, or raises PhriError at `path`."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            if len(args) < len(typing.get_args(tp)):
                return None
            raise PhriError(f"{path}: must not be empty", field=path)
        # Pick the member matching the value's kind, so that its own error is the one reported.
        if isinstance(value, (list, tuple)):
            fits = [a for a in args if typing.get_origin(a) is tuple]
        elif isinstance(value, Mapping):
            fits = [a for a in args if dataclasses.is_dataclass(a)]
        else:
            fits = [
                a
                for a in args
                if typing.get_origin(a) is not tuple and not dataclasses.is_dataclass(a)
            ]
        if len(fits) == 1:
            return _convert(path, value, fits[0])
        if len(args) == 1:
            return _convert(path, value, args[0])
        expected = " or ".join(_describe(a) for a in args)
        raise PhriError(f"{path}: expected {expected}, got {shown(value)}", field=path)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise PhriError(f"{path}: expected a list, got {shown(value)}", field=path)
        if len(value) > MAX_ENTRIES:
            raise PhriError(f"{path}: at most {MAX_ENTRIES} entries, got {len(value)}", field=path)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(f"{path}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise PhriError(f"{path}: expected {len(args)} entries, got {len(value)}", field=path)
        return tuple(
            _convert(f"{path}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise PhriError(
                f"{path}: expected a table of {_type_name(tp)} fields, got {shown(value)}",
                field=path,
            )
        return build(tp, value, path)
    if tp is float:
        if not _is_number(value):
            raise PhriError(f"{path}: expected a number, got {shown(value)}", field=path)
        try:
            x = float(value)
        except OverflowError:
            raise PhriError(f"{path}: too large, got {shown(value)}", field=path) from None
        if math.isnan(x) or (math.isfinite(x) and abs(x) > MAX_MAGNITUDE):
            raise PhriError(
                f"{path}: must be a number of magnitude at most {MAX_MAGNITUDE:g}, got {x!r}",
                field=path,
            )
        return x
    if tp is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            raise PhriError(f"{path}: expected an integer, got {shown(value)}", field=path)
        if abs(value) > MAX_INT:
            raise PhriError(
                f"{path}: an integer of magnitude at most 2**63 - 1, got {shown(value)}",
                field=path,
            )
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise PhriError(f"{path}: expected true or false, got {shown(value)}", field=path)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise PhriError(f"{path}: expected a string, got {shown(value)}", field=path)
        if len(value) > MAX_STRING:
            raise PhriError(
                f"{path}: at most {MAX_STRING} characters, got {len(value)}", field=path
            )
        return value
    raise PhriError(f"{path}: unsupported field type {tp!r}", field=path)  # pragma: no cover


def _describe(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return "a list of numbers"
    return {float: "a number", int: "an integer", str: "a string", bool: "a boolean"}.get(
        tp, _type_name(tp)
    )


def build(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    """Builds dataclass `cls` from `data`, converting each field; unknown keys raise."""
    if not isinstance(data, Mapping):
        raise PhriError(
            f"{prefix or 'scenario'}: expected a table, got {shown(data)}",
            field=prefix or "scenario",
        )
    hints, names = _fields(cls)
    kwargs = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if key not in names:
            raise PhriError(f"{path}: unknown field (expected one of {names})", field=path)
        kwargs[key] = _convert(path, value, hints[key])
    return cls(**kwargs)


def drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [drop_none(v) for v in obj]
    return obj
