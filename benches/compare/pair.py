"""``python -m benches.compare.pair [--repeats N] [--steps N]``: the batch loops alone.

phri's ``simulate(record=False)`` (RK4 and Euler plants), numba's closed loop and the C closed
loops, timed round-robin in one process (every implementation once per repeat, GC off, the
same scenario and sizes as ``python -m benches.compare``), then the medians and the ratios the
core is held to. The section of the full comparison that the batch targets are read from,
without its per-call rows, scaling and world sections (a few seconds instead of minutes, so
that it can be repeated on a loaded machine).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import native
from .harness import (
    Batch,
    Settings,
    _fmt_ns,
    make_scenario,
    measure,
    median,
    native_batches,
    numba_batches,
    optional,
    phri_batches,
    target_ratios,
)


def run(repeats: int, steps: int) -> dict[str, float]:
    """Medians (ns per tick, batches of `steps` ticks) by row name, timed round-robin."""
    sc = make_scenario(2, steps=Settings().replay_steps)
    batches: list[Batch] = phri_batches(sc, steps, euler=True)
    if optional("numba"):
        from . import jit

        jit.compile_all()
        batches += numba_batches(sc, steps)
    try:
        nat = native.Native(sc.params)
    except native.NativeUnavailable as exc:
        print(f"native limit skipped: {exc}", file=sys.stderr)
    else:
        batches += native_batches(sc, nat, steps)
    measure(batches, repeats)
    return {b.name: median(b.samples) for b in batches}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benches.compare.pair", description=__doc__)
    parser.add_argument("--repeats", type=int, default=31, help="batches per implementation")
    parser.add_argument("--steps", type=int, default=Settings().batch_steps, help="ticks per batch")
    args = parser.parse_args(argv)
    ns = run(args.repeats, args.steps)
    for name, t in ns.items():
        print(f"{_fmt_ns(t):>9} per tick  {name}")
    rows = [{"name": name, "ns": t} for name, t in ns.items()]
    for name, r in target_ratios(rows).items():
        if "simulate" in name:
            print(f"{r:9.3f}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
