"""The recorded signals of one run (the simulated world's or the batch loop's), and their
`.npz` file format.

A `Log` holds one numpy array per signal (first axis = control tick) and a JSON-ready metadata
dict (the scenario as a dict, parameters, versions). `save` writes a single `.npz`: every signal
under its name plus a `__meta__` entry holding the metadata as a JSON string, so the file loads
without pickle. `load` checks the file thoroughly: a missing, corrupt or truncated file, a bad
metadata entry, a missing or unexpected signal, or an inconsistent length raises `phri.PhriError`
naming the file and the entry. It reads the zip directory and each member's npy header first and
refuses, before decompressing anything, a member that is not an npy array of numbers, a header
whose size does not match the directory's uncompressed size (a deflate bomb or a forged
header), a log larger than `MAX_LOG_BYTES`, metadata larger than `MAX_META_BYTES` or nested
deeper than `MAX_META_DEPTH`, metadata of the wrong type (dt, n, the experiment's settings) and
per-joint signals whose shape is not (ticks, n).
"""

from __future__ import annotations

import importlib
import json
import math
import os
import zipfile
import zlib
from collections.abc import ItemsView, Iterator, KeysView, Mapping, ValuesView
from pathlib import Path
from typing import Any

import numpy as np

from phri._core import MAX_LINKS
from phri._errors import DomainError, PhriError, PhriFileNotFoundError
from phri._files import atomic_file, nesting

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_LOG_BYTES",
    "MAX_META_BYTES",
    "MAX_META_DEPTH",
    "Log",
    "load",
    "save",
]

#: Format tag and version stored in the metadata of every file.
FORMAT = "phri.sim.log"
FORMAT_VERSION = 1
_META_KEY = "__meta__"
#: The zlib level of a compressed log: the fastest; level 6 (zlib's default) makes the files
#: under 1 % smaller and takes a third longer.
_ZLIB_LEVEL = 1
#: A signal whose first `_SAMPLE_BYTES` deflate to more than `_STORE_RATIO` of their size is
#: stored undeflated: the noisiest float signals (measured velocities, applied torques) shrink
#: by under 10 % and would take most of the compression time (the logs of `phri reproduce
#: --quick`: 2.5 % larger, written with a quarter less CPU).
_SAMPLE_BYTES = 16 << 10
_STORE_RATIO = 0.9

#: The largest log `load` reads (bytes of decompressed arrays): an hour at 1 kHz of a two-link
#: run's ~100 columns is ~3 GB; longer runs are saved in parts.
MAX_LOG_BYTES = 1 << 32
#: The largest metadata entry (bytes of JSON) and its deepest nesting.
MAX_META_BYTES = 16 << 20
MAX_META_DEPTH = 32
#: The most entries a log file may have.
MAX_ENTRIES = 4096
#: Signals with one column per joint: shape (ticks, n) when present.
PER_JOINT = (
    "q_true",
    "qd_true",
    "q_meas",
    "qd_meas",
    "q_d",
    "q_ref",
    "tau_cmd",
    "tau_applied",
    "tau_friction",
    "contact_tau",
    "r_momentum",
    "r_error",
)
#: dtype kinds a signal may have: bool, integers, floats.
_KINDS = "biuf"


def _jsonable(meta: Mapping[str, Any]) -> dict:
    """The metadata normalized through JSON (tuples → lists), so that save + load is identity."""
    try:
        text = json.dumps(meta, allow_nan=True, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise PhriError(f"log.meta: must be JSON-serializable ({exc})", field="log.meta") from exc
    return json.loads(text)


def _optional(package: str, method: str) -> Any:
    """The installed module `package`, or a `PhriError` naming it (an optional package)."""
    try:
        return importlib.import_module(package)
    except ImportError:
        raise PhriError(
            f"Log.{method}: needs {package}, which is not installed (pip install {package}; "
            "phri does not depend on it)",
            value=package,
        ) from None


class Log:
    """Signals of a run (arrays with the tick on axis 0) plus metadata.

    Signals are reachable as attributes (`log.q_true`) or items (`log["q_true"]`, `keys`,
    `items`, `get` as on a dict; `len` is the number of ticks). Units follow
    docs/conventions.md (s, rad, rad/s, N·m, N, m); `log.meta["signals"]` lists the names in order.
    `to_dict`, `to_pandas` and `to_polars` convert it. `phri.sim.run` and `phri.simulate` return
    one.
    """

    def __init__(
        self, signals: Mapping[str, np.ndarray], meta: Mapping[str, Any] | None = None
    ) -> None:
        sig = {str(k): np.asarray(v) for k, v in signals.items()}
        if _META_KEY in sig:
            raise PhriError(
                f"log.signals: {_META_KEY!r} is reserved for the metadata", field="log.signals"
            )
        lengths = {k: (v.shape[0] if v.ndim else None) for k, v in sig.items()}
        if any(n is None for n in lengths.values()):
            bad = [k for k, n in lengths.items() if n is None]
            raise PhriError(
                f"log.signals: every signal needs a tick axis; scalars: {bad}", field="log.signals"
            )
        if len(set(lengths.values())) > 1:
            raise PhriError(
                f"log.signals: every signal must have the same number of ticks, got {lengths}",
                field="log.signals",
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

    def keys(self) -> KeysView[str]:
        """Signal names, as a dict's keys (``log["q"]``, ``for name in log``, ``log.items()``
        work as on the dict of arrays `phri.simulate` returned before it returned a `Log`)."""
        return self.signals.keys()

    def values(self) -> ValuesView[np.ndarray]:
        """The signals' arrays, in recording order."""
        return self.signals.values()

    def items(self) -> ItemsView[str, np.ndarray]:
        """(name, array) of every signal, in recording order."""
        return self.signals.items()

    def get(self, name: str, default: Any = None) -> Any:
        """The signal `name`, or `default` when the log has none of that name."""
        return self.signals.get(name, default)

    def to_dict(self) -> dict[str, np.ndarray]:
        """The signals as a new dict of name → array (the arrays are not copied)."""
        return dict(self.signals)

    def columns(self) -> dict[str, np.ndarray]:
        """One 1-D array per column, tick on axis 0: a signal of one value per tick keeps its
        name, a (ticks, m) signal becomes columns ``name_0`` … ``name_{m−1}`` (joints, or the
        force's x and y), a signal of more axes is flattened after the tick axis the same way."""
        out: dict[str, np.ndarray] = {}
        for name, a in self.signals.items():
            if a.ndim == 1:
                out[name] = a
                continue
            flat = a.reshape(a.shape[0], -1)
            for j in range(flat.shape[1]):
                out[f"{name}_{j}"] = flat[:, j]
        return out

    def to_pandas(self) -> Any:
        """The signals as a `pandas.DataFrame`, one row per tick, the columns of `columns`.
        pandas is not a dependency of phri: without it this raises `phri.PhriError`."""
        pandas = _optional("pandas", "to_pandas")
        return pandas.DataFrame(self.columns())

    def to_polars(self) -> Any:
        """The signals as a `polars.DataFrame`, one row per tick, the columns of `columns`.
        polars is not a dependency of phri: without it this raises `phri.PhriError`."""
        polars = _optional("polars", "to_polars")
        return polars.DataFrame(self.columns())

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
    # The layout of np.savez (one .npy member per array, zip64), deflated at zlib level
    # `_ZLIB_LEVEL` (the logs' noisy floats barely compress further at higher levels) but for
    # the members that would barely shrink (`_deflates`).
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    try:
        with (
            atomic_file(p) as tmp,
            tmp.open("wb") as fh,
            zipfile.ZipFile(
                fh, "w", compression=method, compresslevel=_ZLIB_LEVEL, allowZip64=True
            ) as zf,
        ):
            for key, value in arrays.items():
                array = np.asanyarray(value)
                zf.compression = (
                    zipfile.ZIP_DEFLATED if compress and _deflates(array) else zipfile.ZIP_STORED
                )
                with zf.open(f"{key}.npy", "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, array)
    except OSError as exc:
        raise PhriError(f"{p}: cannot write the log ({exc.strerror or exc})") from exc
    return p


def _deflates(array: np.ndarray) -> bool:
    """Whether deflating `array` is worth it: its first `_SAMPLE_BYTES` shrink to at most
    `_STORE_RATIO` of their size (text, the metadata, always does)."""
    if array.dtype.kind in "SU":
        return True
    sample = np.ascontiguousarray(array.flat[: max(1, _SAMPLE_BYTES // array.itemsize)])
    raw = sample.tobytes()
    return len(zlib.compress(raw, _ZLIB_LEVEL)) <= _STORE_RATIO * len(raw)


def load(path: str | os.PathLike) -> Log:
    """Reads and checks a log file; every problem is a `phri.PhriError` naming the file and,
    where there is one, the entry (module docs)."""
    p = Path(path)
    if not p.is_file():
        missing = PhriError if p.exists() else PhriFileNotFoundError
        raise missing(f"{p}: no such log file", file=p)
    try:
        with zipfile.ZipFile(p) as zf:
            headers = _directory(p, zf)
            meta = _read_meta(p, zf, headers)
            names, ticks = _check_meta(p, meta)
            missing = [k for k in names if k not in headers]
            if missing:
                raise PhriError(f"{p}: missing signal(s) {missing}")
            extra = [k for k in headers if k != _META_KEY and k not in names]
            if extra:
                raise PhriError(f"{p}: unexpected entries {extra}")
            total = 0
            for k in names:
                shape, dtype, _ = headers[k]
                if dtype.kind not in _KINDS:
                    raise PhriError(
                        f"{p}: entry {k!r}: dtype {dtype} is not numbers (bool, int or float)"
                    )
                if not shape or shape[0] != ticks:
                    raise PhriError(
                        f"{p}: signal {k!r} has shape {shape}, expected {ticks} ticks on axis 0"
                    )
                total += math.prod(shape) * dtype.itemsize
            if total > MAX_LOG_BYTES:
                raise PhriError(
                    f"{p}: the signals hold {total} bytes, more than the {MAX_LOG_BYTES} a log "
                    f"may have"
                )
            n = meta.get("n")
            for k in PER_JOINT:
                if k in headers and isinstance(n, int) and headers[k][0] != (ticks, n):
                    raise PhriError(
                        f"{p}: entry {k!r}: shape {headers[k][0]}, expected ({ticks}, {n}) "
                        f"(ticks, n)"
                    )
            signals = {k: _read_array(p, zf, k) for k in names}
    except PhriError:
        raise
    except MemoryError:
        raise DomainError(
            f"{p}: out of memory reading the log (its signals need more than this process may "
            "allocate)"
        ) from None
    except (OSError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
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


def _directory(p: Path, zf: zipfile.ZipFile) -> dict[str, tuple[tuple[int, ...], np.dtype, int]]:
    """{entry: (shape, dtype, header length)} of every member, from the zip directory and the
    npy headers alone (nothing is decompressed beyond a header)."""
    infos = zf.infolist()
    if len(infos) > MAX_ENTRIES:
        raise PhriError(f"{p}: {len(infos)} entries, more than the {MAX_ENTRIES} a log may have")
    out: dict[str, tuple[tuple[int, ...], np.dtype, int]] = {}
    for info in infos:
        if not info.filename.endswith(".npy") or info.is_dir():
            raise PhriError(f"{p}: entry {info.filename!r} is not an npy array")
        name = info.filename[: -len(".npy")]
        try:
            with zf.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                read_header = {
                    (1, 0): np.lib.format.read_array_header_1_0,
                    (2, 0): np.lib.format.read_array_header_2_0,
                }.get(version)
                if read_header is None:
                    raise PhriError(f"{p}: entry {name!r}: npy format {version} is not read")
                shape, _, dtype = read_header(fh, max_header_size=10_000)
                header = fh.tell()
        except PhriError:
            raise
        except Exception as exc:  # numpy raises ValueError, SyntaxError, ... on a bad header
            raise PhriError(
                f"{p}: entry {name!r}: not a readable npy array ({type(exc).__name__}: {exc})"
            ) from None
        if dtype.hasobject:
            raise PhriError(f"{p}: entry {name!r}: holds Python objects (pickle), refused")
        if any(d < 0 for d in shape):
            raise PhriError(f"{p}: entry {name!r}: negative dimension in shape {shape}")
        size = math.prod(shape) * dtype.itemsize
        if header + size != info.file_size:
            raise PhriError(
                f"{p}: entry {name!r}: its header says {size} bytes of data "
                f"({shape}, {dtype}), the zip directory {info.file_size - header}"
            )
        out[name] = (tuple(int(d) for d in shape), dtype, header)
    return out


def _read_array(p: Path, zf: zipfile.ZipFile, name: str) -> np.ndarray:
    try:
        with zf.open(name + ".npy") as fh:
            return np.lib.format.read_array(fh, allow_pickle=False)
    except (ValueError, OSError, EOFError, zlib.error, zipfile.BadZipFile) as exc:
        raise PhriError(
            f"{p}: entry {name!r}: corrupt data ({type(exc).__name__}: {exc})"
        ) from None


def _read_meta(p: Path, zf: zipfile.ZipFile, headers: dict) -> dict:
    if _META_KEY not in headers:
        raise PhriError(f"{p}: missing the {_META_KEY!r} metadata entry")
    shape, dtype, _ = headers[_META_KEY]
    if dtype.kind != "U" or shape != ():
        raise PhriError(f"{p}: entry {_META_KEY!r}: not a JSON string")
    if dtype.itemsize > MAX_META_BYTES:
        raise PhriError(
            f"{p}: entry {_META_KEY!r}: {dtype.itemsize} bytes, more than {MAX_META_BYTES}"
        )
    text = str(_read_array(p, zf, _META_KEY))
    # Deep nesting is refused before the parser sees it (json recurses once per level).
    depth = nesting(text)
    if depth > MAX_META_DEPTH:
        raise PhriError(
            f"{p}: entry {_META_KEY!r}: nested {depth} deep, more than {MAX_META_DEPTH}"
        )
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise PhriError(f"{p}: the metadata is not valid JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise PhriError(f"{p}: not a {FORMAT} file (format tag missing or wrong)")
    if meta.get("format_version") != FORMAT_VERSION:
        raise PhriError(
            f"{p}: format version {meta.get('format_version')!r} is not "
            f"supported (expected {FORMAT_VERSION})"
        )
    return meta


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(v: Any) -> bool:
    return isinstance(v, list) and all(_is_number(x) for x in v)


#: The settings an experiment's log carries ("phri_experiment"), and what each must be.
_EXPERIMENT_FIELDS: dict[int, dict[str, Any]] = {
    1: {
        "setup": str,
        "force": _is_number,
        "distance": _is_number,
        "observer_gains": _numbers,
        "residuals": list,
        "thresholds": dict,
        "estimator_gain": _is_number,
        "min_force": _is_number,
    },
    2: {
        "setup": str,
        "residual": str,
        "observer_gain": _is_number,
        "kc": _is_number,
        "force": _is_number,
        "distance": _is_number,
        "thresholds": dict,
        "estimator_gain": _is_number,
        "min_force": _is_number,
    },
}


def _check_meta(p: Path, meta: dict) -> tuple[list[str], int]:
    """The signal names and the tick count, after checking the types of the metadata the
    readers use."""
    names = meta.get("signals")
    ticks = meta.get("ticks")
    if not isinstance(names, list) or not all(isinstance(k, str) for k in names):
        raise PhriError(f"{p}: metadata 'signals': expected a list of names")
    if not _is_int(ticks) or ticks < 0:
        raise PhriError(f"{p}: metadata 'ticks': expected a count ≥ 0, got {ticks!r}")
    if len(set(names)) != len(names):
        raise PhriError(f"{p}: metadata 'signals': names repeat")
    if "dt" in meta and not (_is_number(meta["dt"]) and meta["dt"] > 0):
        raise PhriError(f"{p}: metadata 'dt': expected a period > 0 (s), got {meta['dt']!r}")
    if "n" in meta and not (_is_int(meta["n"]) and 1 <= meta["n"] <= MAX_LINKS):
        raise PhriError(
            f"{p}: metadata 'n': expected a number of links in [1, {MAX_LINKS}], got {meta['n']!r}"
        )
    for key in ("scenario", "world", "hand", "friction", "sensors"):
        if meta.get(key) is not None and not isinstance(meta[key], dict):
            raise PhriError(f"{p}: metadata {key!r}: expected an object")
    for key in ("residual",):
        if key in meta and meta[key] is not None and not isinstance(meta[key], str):
            raise PhriError(f"{p}: metadata {key!r}: expected a string")
    for key in ("est_reasons", "hand_phases", "parts"):
        if key in meta and not isinstance(meta[key], list):
            raise PhriError(f"{p}: metadata {key!r}: expected a list")
    exp = meta.get("phri_experiment")
    if exp is not None:
        number = exp.get("experiment") if isinstance(exp, dict) else None
        if number not in _EXPERIMENT_FIELDS:
            raise PhriError(
                f"{p}: metadata 'phri_experiment': expected an object with experiment 1 or 2"
            )
        for key, kind in _EXPERIMENT_FIELDS[number].items():
            value = exp.get(key)
            ok = isinstance(value, kind) if isinstance(kind, type) else kind(value)
            if not ok:
                raise PhriError(
                    f"{p}: metadata 'phri_experiment.{key}': missing or of the wrong type "
                    f"({value!r})"
                )
        if "dt" not in meta or "n" not in meta:
            raise PhriError(f"{p}: an experiment log needs the metadata 'dt' and 'n'")
        _check_thresholds(p, exp, number, meta["n"])
    n = meta.get("n")
    for where, hand in (
        ("hand", meta.get("hand")),
        ("scenario.hand", _get(meta, "scenario", "hand")),
    ):
        link = hand.get("link") if isinstance(hand, dict) else None
        if link is not None and _is_int(n) and not (_is_int(link) and 0 <= link < n):
            raise PhriError(
                f"{p}: metadata '{where}.link': expected a link in 0…{n - 1}, got {link!r}"
            )
    return names, ticks


def _get(meta: dict, *keys: str) -> Any:
    for k in keys:
        meta = meta.get(k) if isinstance(meta, dict) else None
    return meta


def _check_thresholds(p: Path, exp: dict, number: int, n: int) -> None:
    """An experiment's thresholds: one entry per residual it analyses (experiment 1: each of
    `residuals`; experiment 2: exactly one), each n numbers > 0."""
    thresholds = exp["thresholds"]
    if number == 1:
        missing = [k for k in exp["residuals"] if k not in thresholds]
        if missing:
            raise PhriError(
                f"{p}: metadata 'phri_experiment.thresholds': no entry for the residual "
                f"{missing[0]!r} (it has {sorted(thresholds)[:8]})"
            )
    elif len(thresholds) != 1:
        raise PhriError(
            f"{p}: metadata 'phri_experiment.thresholds': expected one entry, got {len(thresholds)}"
        )
    for key, v in thresholds.items():
        if not (_numbers(v) and len(v) == n and all(x > 0 for x in v)):
            raise PhriError(
                f"{p}: metadata 'phri_experiment.thresholds.{key}': expected {n} numbers > 0, "
                f"got {str(v)[:80]}"
            )
