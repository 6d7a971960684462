"""`phri residuals compare`: every residual generator replayed on the runs of a sweep
(`phri.experiments.residual_comparison`), printed as a table; `--report DIR` also writes the
ROC-style figure and the rows as JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .args import UsageError, output_dir, probe_writable

__all__ = ["register"]


def register(sub: Any) -> None:
    """Adds `residuals compare`."""
    sp = sub.add_parser("residuals", help="residual generators compared on a sweep's runs")
    rsub = sp.add_subparsers(dest="residuals_command", metavar="COMMAND", parser_class=type(sp))
    cp = rsub.add_parser(
        "compare",
        help="replay every residual on a sweep's logged runs",
        description=(
            "Replays the error residual, the momentum observer, the disturbance observer and the "
            "super-twisting observer on the runs of a sweep run with --keep-logs, at thresholds "
            "calibrated the same way for each, and prints false alarms per hour, misses, delays, "
            "isolation and force error (docs/residuals.md)."
        ),
    )
    cp.add_argument("db", metavar="FILE.db", help="the sweep database")
    cp.add_argument("--logs", required=True, metavar="DIR", help="the sweep's --keep-logs DIR")
    cp.add_argument(
        "--report", metavar="DIR", type=output_dir, default=None, help="write the figure and JSON"
    )
    cp.set_defaults(func=_compare)
    sp.set_defaults(func=None)


def _compare(args: Any) -> int:
    from phri.experiments.residual_comparison import compare_residuals
    from phri.report.residual_comparison import comparison_table, roc_figure

    if not Path(args.db).is_file():
        raise UsageError(f"FILE.db: {args.db} is not a file")
    if not Path(args.logs).is_dir():
        raise UsageError(f"--logs: {args.logs} is not a directory")
    out = probe_writable(args.report, "--report") if args.report else None
    cmp = compare_residuals(args.db, args.logs)
    print(comparison_table(cmp))
    if out is not None:
        path = roc_figure(cmp, out)
        (Path(out) / "residual_comparison.json").write_text(
            json.dumps({"rows": cmp.rows, "thresholds": cmp.thresholds, "roc": cmp.roc}, indent=1)
        )
        print(f"wrote {path} and {Path(out) / 'residual_comparison.json'}")
    return 0
