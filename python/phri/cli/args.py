"""What the command-line modules share: the parser class with one-line errors, the bad-input
exception, argument types, and the progress bar."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["Parser", "UsageError", "bar", "count", "number", "seed"]


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (usage is shown by --help, not on every error)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def number(*, positive: bool = False, nonneg: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite float, optionally > 0 or ≥ 0 (argparse prefixes the option's
    name to the message)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if positive and v <= 0.0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        if nonneg and v < 0.0:
            raise argparse.ArgumentTypeError(f"must be ≥ 0, got {text}")
        return v

    return parse


def _whole(text: str, low: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if v < low:
        raise argparse.ArgumentTypeError(f"must be ≥ {low}, got {v}")
    return v


def count(text: str) -> int:
    """An argparse type: a whole number ≥ 1."""
    return _whole(text, 1)


def seed(text: str) -> int:
    """An argparse type: a whole number ≥ 0."""
    return _whole(text, 0)


def bar(total: int, desc: str, *, unit: str = "step", show: bool = True) -> Any:
    """A tqdm progress bar on stderr that clears itself when done."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        leave=False,
        dynamic_ncols=True,
        disable=not show,
    )
