"""What the command-line modules share: the parser class with one-line errors, the bad-input
exception, the option types with their ranges, the translation of a library error to the option
that caused it, and the progress bar.

Every option has a type from here that checks its range while the command line is parsed, so
that bad input is one line naming the option (``phri experiment: error: argument --hold: must
be in (0, 600] s, got 1e+308``) with exit status 2 before anything runs or is written. A value
the library refuses later (it depends on other settings) is translated back to the option by
`blame` from the error's attributes. New subcommands follow the same pattern (docs/errors.md).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_SEED",
    "Parser",
    "UsageError",
    "bar",
    "blame",
    "count",
    "number",
    "output_dir",
    "probe_writable",
    "real",
    "seed",
    "whole",
]

#: The largest seed an option accepts (numpy's SeedSequence takes any, a sweep stores it in
#: a 64-bit column).
MAX_SEED = 2**63 - 1


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (usage is shown by --help, not on every error)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        from phri._files import bounded

        text = bounded(" ".join(message.split()))
        self.exit(2, f"{self.prog}: error: {text} (see {self.prog} --help)\n")


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{left}{a}, {b}{right}"


def real(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """An argparse type: a finite float in the interval from `lo` to `hi` (None: unbounded;
    `lo_open`/`hi_open` exclude the end). argparse prefixes the option's name to the message."""
    if lo is not None and hi is None:  # one end: say it as a bound ("must be > 0")
        where = f"{'>' if lo_open else '≥'} {lo:g}"
    elif hi is not None and lo is None:
        where = f"{'<' if hi_open else '≤'} {hi:g}"
    else:
        where = "in " + _interval(lo, hi, lo_open, hi_open)
    where += f" {unit}" if unit else ""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        below = lo is not None and (v <= lo if lo_open else v < lo)
        above = hi is not None and (v >= hi if hi_open else v > hi)
        if below or above:
            raise argparse.ArgumentTypeError(f"must be {where}, got {text}")
        return v

    parse.__name__ = "number"  # argparse names the type in "invalid <name> value" messages
    return parse


def number(
    *, positive: bool = False, nonneg: bool = False, **bounds: Any
) -> Callable[[str], float]:
    """`real` with the common lower ends: `positive` (> 0) or `nonneg` (≥ 0); `bounds` are
    `real`'s `hi`, `hi_open` and `unit`."""
    if positive:
        return real(0.0, lo_open=True, **bounds)
    if nonneg:
        return real(0.0, **bounds)
    return real(**bounds)


def whole(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: a whole number in [lo, hi] (a float like "1e3" is refused: counts and
    seeds are exact)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo}, {hi}], got {v}")
        return v

    parse.__name__ = "whole number"
    return parse


def count(text: str) -> int:
    """An argparse type: a whole number ≥ 1 (no upper end; prefer `whole` with one)."""
    return whole(1, sys.maxsize)(text)


def seed(text: str) -> int:
    """An argparse type: a seed, a whole number in [0, `MAX_SEED`]."""
    return whole(0, MAX_SEED)(text)


def output_dir(text: str) -> str:
    """An argparse type: an output directory. Refuses an empty path (it would mean the current
    directory without saying so) and one that names an existing file; its writability is
    checked by `probe_writable` before a command runs."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a directory path, got an empty string")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a directory")
    return text


def probe_writable(out: str | os.PathLike, option: str = "--out") -> Path:
    """Checks that `out` can be created and written, without creating it and without touching
    any file in it: an anonymous temporary file (O_TMPFILE where the system has it, else a
    fresh uniquely named one, removed at once) in `out` or, if `out` does not exist yet, in its
    nearest existing parent. Raises `UsageError` naming `option`; returns the path."""
    p = Path(out)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise UsageError(f"{option}: {probe} is not a directory, so {p} cannot be made")
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise UsageError(f"{option}: cannot write in {probe} ({exc.strerror or exc})") from None
    return p


def blame(exc: BaseException, options: Mapping[str, str]) -> str | None:
    """The one-line message of `exc` (a library error) naming the command-line option that set
    what it blames, from `options` {argument or field: "--option"}; None when it blames none of
    them. What is blamed comes from the error's attributes (`phri.PhriError.field`, the dotted
    path of a file or scenario entry, matched whole or by its last part, then `.arg`), never
    from its text."""
    message = " ".join(str(exc).split())
    field = getattr(exc, "field", None)
    arg = getattr(exc, "arg", None)
    candidates = [field, field.rsplit(".", 1)[-1] if field else None, arg]
    key = next((c for c in candidates if c and c in options), None)
    if key is None:
        return None
    blamed = field if key != arg else arg
    index = getattr(exc, "index", None)
    head = blamed if index is None else f"{blamed}[{index}]"
    option = options[key]
    if message.startswith(f"{head}:"):
        return option + message[len(head) :]
    return f"{option}: {message}"


def bar(total: int, desc: str, *, unit: str = "step", show: bool = True) -> Any:
    """A tqdm progress bar on stderr that clears itself when done; off when stderr is not a
    terminal (so that a log or a pipe sees only the result and, on failure, one error line)."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        leave=False,
        dynamic_ncols=True,
        disable=None if show else True,
    )
