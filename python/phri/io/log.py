"""The recorded signals of one simulated run, and their `.npz` file format.

A `Log` holds one numpy array per signal (first axis = control tick) and a JSON-ready metadata
dict (the scenario as a dict, parameters, versions). `save` writes a single `.npz`: every signal
under its name plus a `__meta__` entry holding the metadata as a JSON string, so the file loads
without pickle. `load` checks the file thoroughly: a missing, corrupt or truncated file, a bad
metadata entry, a missing or unexpected signal, or an inconsistent length raises `phri.PhriError`
naming the file and the problem.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from phri import PhriError

__all__ = ["FORMAT", "FORMAT_VERSION", "Log", "load", "save"]

#: Format tag and version stored in the metadata of every file.
FORMAT = "phri.sim.log"
FORMAT_VERSION = 1
_META_KEY = "__meta__"


def _jsonable(meta: Mapping[str, Any]) -> dict:
    """The metadata normalized through JSON (tuples → lists), so that save + load is identity."""
    try:
        text = json.dumps(meta, allow_nan=True, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise PhriError(f"log.meta: must be JSON-serializable ({exc})") from exc
    return json.loads(text)


class Log:
    """Signals of a run (arrays with the tick on axis 0) plus metadata.

    Signals are reachable as attributes (`log.q_true`) or items (`log["q_true"]`). Units follow
    docs/conventions.md (s, rad, rad/s, N·m, N, m); `log.meta["signals"]` lists the names in order.
    """

    def __init__(
        self, signals: Mapping[str, np.ndarray], meta: Mapping[str, Any] | None = None
    ) -> None:
        sig = {str(k): np.asarray(v) for k, v in signals.items()}
        if _META_KEY in sig:
            raise PhriError(f"log.signals: {_META_KEY!r} is reserved for the metadata")
        lengths = {k: (v.shape[0] if v.ndim else None) for k, v in sig.items()}
        if any(n is None for n in lengths.values()):
            bad = [k for k, n in lengths.items() if n is None]
            raise PhriError(f"log.signals: every signal needs a tick axis; scalars: {bad}")
        if len(set(lengths.values())) > 1:
            raise PhriError(
                f"log.signals: every signal must have the same number of ticks, got {lengths}"
            )
        self.signals: dict[str, np.ndarray] = sig
        ticks = next(iter(lengths.values())) if lengths else 0
        base = dict(meta or {})
        base["format"] = FORMAT
        base["format_version"] = FORMAT_VERSION
        base["signals"] = list(sig)
        base["ticks"] = int(ticks)
        self.meta: dict = _jsonable(base)

    # ----------------------------------------------------------------- access
    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals")
        if signals is not None and name in signals:
            return signals[name]
        raise AttributeError(f"Log has no signal {name!r}")

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"Log has no signal {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.signals

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def __len__(self) -> int:
        return int(self.meta["ticks"])

    @property
    def names(self) -> list[str]:
        """Signal names, in recording order."""
        return list(self.signals)

    def __eq__(self, other: object) -> bool:
        """Bit-for-bit equality: same metadata, names, dtypes, shapes and bytes."""
        if not isinstance(other, Log):
            return NotImplemented
        if self.meta != other.meta or list(self.signals) != list(other.signals):
            return False
        for k, a in self.signals.items():
            b = other.signals[k]
            if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes():
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"Log({len(self)} ticks, {len(self.signals)} signals, "
            f"scenario={self.meta.get('scenario', {}).get('name')!r})"
        )

    # ---------------------------------------------------------------- file I/O
    def save(self, path: str | os.PathLike, *, compress: bool = True) -> Path:
        """Writes the log to `path` (a single `.npz`; the suffix is added if missing)."""
        return save(self, path, compress=compress)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Log:
        """Reads a log written by `save`; raises `phri.PhriError` naming the file and problem."""
        return load(path)


def save(log: Log, path: str | os.PathLike, *, compress: bool = True) -> Path:
    """Writes `log` to `path` as one `.npz` (signals + JSON `__meta__`); returns the path."""
    p = Path(path)
    if p.suffix != ".npz":
        p = p.with_name(p.name + ".npz")
    meta_text = json.dumps(log.meta, allow_nan=True, sort_keys=True)
    arrays = dict(log.signals)
    arrays[_META_KEY] = np.array(meta_text)
    writer = np.savez_compressed if compress else np.savez
    try:
        writer(p, **arrays)
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the log ({exc})") from exc
    return p


def load(path: str | os.PathLike) -> Log:
    """Reads and checks a log file; every problem is a `phri.PhriError` naming the file."""
    p = Path(path)
    if not p.is_file():
        raise PhriError(f"{p}: no such log file")
    try:
        with np.load(p, allow_pickle=False) as npz:
            keys = list(npz.files)
            if _META_KEY not in keys:
                raise PhriError(f"{p}: missing the {_META_KEY!r} metadata entry")
            meta_arr = npz[_META_KEY]
            if meta_arr.dtype.kind != "U" or meta_arr.ndim != 0:
                raise PhriError(f"{p}: the {_META_KEY!r} entry is not a JSON string")
            try:
                meta = json.loads(str(meta_arr))
            except json.JSONDecodeError as exc:
                raise PhriError(f"{p}: the metadata is not valid JSON ({exc})") from exc
            if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                raise PhriError(f"{p}: not a {FORMAT} file (format tag missing or wrong)")
            if meta.get("format_version") != FORMAT_VERSION:
                raise PhriError(
                    f"{p}: format version {meta.get('format_version')!r} is not "
                    f"supported (expected {FORMAT_VERSION})"
                )
            names = meta.get("signals")
            ticks = meta.get("ticks")
            if not isinstance(names, list) or not isinstance(ticks, int):
                raise PhriError(f"{p}: the metadata lacks the 'signals' list or 'ticks' count")
            missing = [k for k in names if k not in keys]
            if missing:
                raise PhriError(f"{p}: missing signal(s) {missing}")
            extra = [k for k in keys if k != _META_KEY and k not in names]
            if extra:
                raise PhriError(f"{p}: unexpected entries {extra}")
            signals = {}
            for k in names:
                arr = npz[k]
                if arr.ndim == 0 or arr.shape[0] != ticks:
                    raise PhriError(
                        f"{p}: signal {k!r} has shape {arr.shape}, expected {ticks} ticks on axis 0"
                    )
                signals[k] = arr
    except PhriError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise PhriError(
            f"{p}: corrupt or truncated log file ({type(exc).__name__}: {exc})"
        ) from exc
    log = Log(
        signals,
        {
            k: v
            for k, v in meta.items()
            if k not in ("signals", "ticks", "format", "format_version")
        },
    )
    if log.meta != meta:
        raise PhriError(f"{p}: the metadata does not round-trip (edited by hand?)")
    return log
