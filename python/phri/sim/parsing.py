"""Typed, frozen dataclasses from TOML/JSON-like data: each value converted to its field's
annotated type, unknown keys and wrong types refused with `phri.PhriError` naming the field
(``hand.distance: expected a number, got 'far'``)."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any

from phri import PhriError

__all__ = ["build", "drop_none"]


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _convert(path: str, value: Any, tp: Any) -> Any:
    """Converts a TOML/JSON value to the annotated type `tp`, or raises PhriError at `path`."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            if len(args) < len(typing.get_args(tp)):
                return None
            raise PhriError(f"{path}: must not be empty")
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
        raise PhriError(f"{path}: expected {expected}, got {value!r}")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise PhriError(f"{path}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(f"{path}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise PhriError(f"{path}: expected {len(args)} entries, got {len(value)}")
        return tuple(
            _convert(f"{path}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise PhriError(f"{path}: expected a table of {_type_name(tp)} fields, got {value!r}")
        return build(tp, value, path)
    if tp is float:
        if not _is_number(value):
            raise PhriError(f"{path}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            raise PhriError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise PhriError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise PhriError(f"{path}: expected a string, got {value!r}")
        return value
    raise PhriError(f"{path}: unsupported field type {tp!r}")  # pragma: no cover


def _describe(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return "a list of numbers"
    return {float: "a number", int: "an integer", str: "a string", bool: "a boolean"}.get(
        tp, _type_name(tp)
    )


def build(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    """Builds dataclass `cls` from `data`, converting each field; unknown keys raise."""
    if not isinstance(data, Mapping):
        raise PhriError(f"{prefix or 'scenario'}: expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if key not in names:
            raise PhriError(f"{path}: unknown field (expected one of {names})")
        kwargs[key] = _convert(path, value, hints[key])
    return cls(**kwargs)


def drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [drop_none(v) for v in obj]
    return obj
