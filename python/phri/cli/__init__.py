"""The `phri` command line.

    phri --version                                the version (phri.__version__)
    phri reproduce [--out DIR] [--quick]          the paper's two experiments and the report
    phri experiment 1|2 [--setup …] [--residual …] one experiment, plotted
    phri plot LOG.npz --out DIR                   the figures of a saved run
    phri collide [--case hand|clamping] …         one collision with every reaction, ISO/TS 15066
    phri sweep --n N --out FILE.db …              a Monte Carlo sweep (local cores or Dask)
    phri analyze LOG --robot ROBOT [--identify]   a recorded log: detections, estimates, report
    phri sim export SCENARIO --to PATH            a simulated run as CSV, Parquet or a ROS 2 bag
    phri residuals compare FILE.db --logs DIR     every residual replayed on a sweep's runs

The command line only parses, calls the library (`phri.experiments`, `phri.safety`,
`phri.report`, `phri.analysis`, `phri.io`) and prints. Errors are one line on stderr
(``phri: error: …``) with exit status 2 for bad input and 1 for a failure while running;
progress bars go to stderr.
`python -m phri` runs the same `main`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from .args import Parser, UsageError

__all__ = ["build_parser", "main"]


def build_parser() -> Parser:
    """The `phri` argument parser with every subcommand."""
    import argparse

    from . import analyze, experiments, residuals, safety, sim_export

    parser = Parser(
        prog="phri",
        description=(
            "Sensorless contact estimation for a planar robot arm, after D'Ippolito, Alonge and "
            "Cucco (2014). The main job: `phri reproduce` reruns the paper's two experiments in "
            "the simulated world and writes figures, a claims report and the raw logs."
        ),
        epilog=(
            "Start with: phri reproduce --out results   (~30 s), then open results/report.html"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from phri import __version__

    parser.add_argument(
        "--version", action="version", version=f"phri {__version__}", help="print the version"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    experiments.register(sub)
    safety.register(sub)
    analyze.register(sub)
    sim_export.register(sub)
    residuals.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status (0 ok, 1 failure, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    from phri import PhriError
    from phri._files import bounded

    def say(exc: BaseException) -> None:
        # An exception without a message still says what it was (never a bare "error:").
        text = " ".join(str(exc).split()) or type(exc).__name__
        print(f"phri: error: {bounded(text)}", file=sys.stderr)

    try:
        return int(args.func(args))
    except UsageError as exc:
        say(exc)
        return 2
    except (PhriError, OSError) as exc:
        say(exc)
        return 1
    except MemoryError:
        print("phri: error: out of memory (the input is too large)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("phri: interrupted", file=sys.stderr)
        return 130
