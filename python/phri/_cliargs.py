"""Argument types shared by the command-line modules (`phri.cli`, `phri.cli_safety`)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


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
