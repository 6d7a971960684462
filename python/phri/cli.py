"""The `phri` command line: reproduce the paper, run one experiment, plot a saved log.

    phri reproduce [--out DIR] [--quick]
    phri experiment 1|2 [--out DIR] [--setup paper|clean|...] [--residual momentum|error] ...
    phri plot LOG.npz --out DIR

The CLI only parses, calls the library (`phri.experiments`, `phri.report`, `phri.plots`) and
prints. Errors are one line on stderr (``phri: error: …``) with exit status 2 for bad input and
1 for a failure while running; progress bars go to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from phri._cliargs import number

__all__ = ["build_parser", "main"]

SETUP_NAMES = ("paper", "clean", "ideal", "x1", "lpf50")
#: Length of the second link of the default robot (m): where the hand can press.
LINK_LENGTH = 0.4


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


# ========================================================================================= parser
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (usage is shown by --help, not on every error)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The `phri` argument parser (subcommands reproduce, experiment, plot, and those of
    `phri.cli_safety` when that module exists)."""
    parser = _Parser(
        prog="phri",
        description=(
            "Sensorless contact estimation for a planar robot arm, after D'Ippolito, Alonge and "
            "Cucco (2014). The main job: `phri reproduce` reruns the paper's two experiments in "
            "the simulated world and writes figures, a claims report and the raw logs."
        ),
        epilog=(
            "Start with: phri reproduce --out results   (under 2 minutes), "
            "then open results/report.html"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    rp = sub.add_parser(
        "reproduce",
        help="rerun both experiments of the paper and write the report (the main job)",
        description=(
            "Reruns Experiment 1 (15 N press, arm holding, every residual) and Experiment 2 "
            "(10 N press with the reaction strategy) in the clean and paper-like setups, plus "
            "the sensitivity runs, and writes into DIR: report.md, report.html (self-contained), "
            "metrics.json, figures/ (one PNG per paper figure 5–15, a sensitivity and a detection "
            "figure, an animation) and logs/ (.npz, readable by `phri plot`)."
        ),
    )
    rp.add_argument(
        "--out",
        default="phri-results",
        metavar="DIR",
        help="output directory (default: %(default)s)",
    )
    rp.add_argument(
        "--quick",
        action="store_true",
        help="shorter calibration and validation runs (10 s instead of 60 s; ~20 s in all)",
    )
    rp.add_argument("--no-animation", action="store_true", help="skip the GIF of Experiment 1")
    rp.set_defaults(func=_cmd_reproduce)

    ep = sub.add_parser(
        "experiment",
        help="run Experiment 1 or 2 once and plot it",
        description=(
            "Experiment 1: the arm holds q_d = (0, 0.6) rad, the hand presses near the tip of "
            "link 2; compares the residuals, the force and the contact point. Experiment 2: the "
            "same press with the reaction strategy driven by --residual. Thresholds are "
            "calibrated first (SPEC §7). Writes the log (.npz), the figures and metrics.json."
        ),
    )
    ep.add_argument("number", metavar="1|2", help="which experiment (1: estimation, 2: reaction)")
    ep.add_argument(
        "--out", default=None, metavar="DIR", help="output directory (default: phri-experiment<N>)"
    )
    ep.add_argument(
        "--setup",
        default=None,
        choices=SETUP_NAMES,
        help="sensors and friction (default: paper for 1, clean for 2)",
    )
    ep.add_argument(
        "--residual",
        choices=("error", "momentum"),
        default=None,
        help="Experiment 1: only this residual (default: both, momentum at K_I=200 and 50); "
        "Experiment 2: the residual that drives the reaction (default: error)",
    )
    ep.add_argument(
        "--observer-gain",
        type=number(positive=True),
        default=None,
        metavar="K_I",
        help="momentum observer gain (1/s; default 200, and 50 in Experiment 1)",
    )
    ep.add_argument(
        "--contact-distance",
        type=number(positive=True),
        default=0.30,
        metavar="D",
        help=(
            f"where the hand presses on link 2, m from joint 2 (0 < D ≤ {LINK_LENGTH}; "
            "default %(default)s)"
        ),
    )
    ep.add_argument(
        "--force",
        type=number(positive=True),
        default=None,
        metavar="F",
        help="the press, N (default: 15 for 1, 10 for 2)",
    )
    ep.add_argument(
        "--hold",
        type=number(positive=True),
        default=None,
        metavar="S",
        help="how long the hand holds, s (default: 2.5 for 1, 8 for 2)",
    )
    ep.add_argument(
        "--kc",
        type=number(nonneg=True),
        default=None,
        help="Experiment 2: reaction gain K_C (default: 5 error, 80%% of the bound momentum)",
    )
    ep.add_argument(
        "--calibration",
        type=number(positive=True),
        default=60.0,
        metavar="S",
        help="free-motion calibration run, s (default %(default)s)",
    )
    ep.add_argument(
        "--seed", type=int, default=0, help="seed of the sensor noise (default %(default)s)"
    )
    ep.set_defaults(func=_cmd_experiment)

    pp = sub.add_parser(
        "plot",
        help="draw the figures of a saved log",
        description=(
            "Draws the figures of a log written by `phri reproduce` or `phri experiment` "
            "(re-analysed from the log: the paper figures of its experiment) or any other "
            "phri.sim log (residuals, contact estimate, joint errors)."
        ),
    )
    pp.add_argument("log", metavar="LOG.npz", help="a log file (.npz)")
    pp.add_argument("--out", required=True, metavar="DIR", help="output directory for the PNGs")
    pp.set_defaults(func=_cmd_plot)

    if importlib.util.find_spec("phri.cli_safety") is not None:
        importlib.import_module("phri.cli_safety").register(sub)
    return parser


# ======================================================================================= commands
def _bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(
        total=total, desc=desc, unit="step", file=sys.stderr, leave=False, dynamic_ncols=True
    )


def _writable(out: str) -> Path:
    from phri import PhriError
    from phri.report import ensure_writable

    try:
        return ensure_writable(out)
    except PhriError as exc:
        raise UsageError(str(exc)) from None


def _cmd_reproduce(args: argparse.Namespace) -> int:
    out = _writable(args.out)
    from phri import experiments, report

    t0 = time.perf_counter()
    bar = _bar(experiments.stage_count(args.quick) + 3, "reproduce")

    def advance(stage: str) -> None:
        bar.set_postfix_str(stage)
        bar.update(1)

    try:
        rep = experiments.reproduce(quick=args.quick, progress=advance)
        report.write_report(rep, out, animation=not args.no_animation, progress=advance)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    print(
        f"phri reproduce{' --quick' if args.quick else ''}: {wall:.1f} s; wrote "
        f"{out}/report.html, report.md, metrics.json, figures/, logs/"
    )
    for c in rep.claims:
        state = "holds" if c.holds else "DOES NOT HOLD"
        failed = "; ".join(
            f"{x.name} = {report.fmt(x.value)}{' ' + x.unit if x.unit else ''} "
            f"(limit {x.op} {report.fmt(x.limit)})"
            for x in c.failed
        )
        print(f"  claim {c.key}: {state}" + (f": {failed}" if failed else ""))
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    number = args.number.strip()
    if number not in ("1", "2"):
        raise UsageError(f"experiment: unknown experiment {args.number!r}; expected 1 or 2")
    if not 0.0 < args.contact_distance <= LINK_LENGTH:
        raise UsageError(
            f"--contact-distance: {args.contact_distance} m is beyond link 2 "
            f"(0 < D ≤ {LINK_LENGTH} m)"
        )
    if args.force is not None and args.force > 100.0:
        raise UsageError(
            f"--force: {args.force} N is more than the 100 N a hand press is modelled for"
        )
    if number == "1" and args.kc is not None:
        raise UsageError("--kc: only Experiment 2 reacts (no reaction gain in Experiment 1)")
    out = _writable(args.out or f"phri-experiment{number}")
    from phri import experiments, plots
    from phri.experiments.reproduce import _jsonable

    setup = args.setup or ("paper" if number == "1" else "clean")
    bar = _bar(3, f"experiment {number}")
    try:
        bar.set_postfix_str("calibration")
        if number == "1":
            gains = (args.observer_gain,) if args.observer_gain else (200.0, 50.0)
            cal = experiments.calibrate(
                experiments.setup(setup),
                duration=args.calibration,
                observer_gains=gains,
                seed=args.seed,
            )
            bar.update(1)
            bar.set_postfix_str("world run")
            keys = None
            if args.residual == "error":
                keys = ["error"]
            elif args.residual == "momentum":
                keys = [s.key for s in experiments.residual_specs(gains) if s.kind == "momentum"]
            res: Any = experiments.experiment_1(
                setup,
                force=args.force or 15.0,
                distance=args.contact_distance,
                hold_time=args.hold or 2.5,
                observer_gains=gains,
                residuals=keys,
                calibration=cal,
                seed=args.seed,
            )
            bar.update(1)
            bar.set_postfix_str("figures")
            log_path = res.log.save(out / f"experiment1_{setup}.npz")
            figs = plots.experiment1_figures({setup: res}, out)
        else:
            gain = args.observer_gain or 200.0
            residual = args.residual or "error"
            cal = experiments.calibrate(
                experiments.setup(setup),
                duration=args.calibration,
                observer_gains=(gain,),
                seed=args.seed,
            )
            bar.update(1)
            bar.set_postfix_str("world run")
            res = experiments.experiment_2(
                setup,
                residual=residual,
                observer_gain=gain,
                kc=args.kc,
                force=args.force or 10.0,
                distance=args.contact_distance,
                hold_time=args.hold or 8.0,
                calibration=cal,
                seed=args.seed,
            )
            bar.update(1)
            bar.set_postfix_str("figures")
            log_path = res.log.save(out / f"experiment2_{setup}_{residual}.npz")
            figs = plots.experiment2_figures({f"{setup}/{residual}": res}, out)
        bar.update(1)
    finally:
        bar.close()
    (out / "metrics.json").write_text(
        json.dumps(_jsonable(res.metrics), indent=1) + "\n", encoding="utf-8"
    )
    print(
        f"phri experiment {number} ({setup}): wrote {log_path}, {len(figs)} figures and "
        f"metrics.json to {out}"
    )
    _print_summary(number, res)
    return 0


def _print_summary(number: str, res: Any) -> None:
    from phri.report import fmt

    m = res.metrics
    if number == "1":
        print(
            f"  measured |F| in the hold {fmt(m['hold_force_n'])} N at "
            f"{fmt(m['true_distance_m'])} m on link 2"
        )
        for r in m["residuals"].values():
            print(
                f"  {r['label']:<22} hold std {fmt(r['hold_std_nm'])} N·m, force RMSE "
                f"{fmt(r['force_rmse_pct'])} %, point at end "
                f"{fmt(r['point_adaptive_end_offset_cm'])} cm off, moment "
                f"{fmt(r['moment_adaptive_end_pct'])} % of |F|·l, detected after "
                f"{fmt(r['detection_delay_ms'])} ms"
            )
    else:
        print(
            f"  {m['label']}: deflection / assigned compliance {fmt(m['ratio_pct'])} %, yield cos "
            f"{fmt(m['yield_cos'], 4)}, back within 1 mrad {fmt(m['return_time_s'])} s after the "
            f"contact, final offset {fmt(m['final_offset_mrad'])} mrad, "
            f"{m['detections']} detection(s)"
        )


def _cmd_plot(args: argparse.Namespace) -> int:
    path = Path(args.log)
    if not path.is_file():
        raise UsageError(f"{path}: no such log file")
    out = _writable(args.out)
    from phri import plots

    figs = plots.plot_log_file(path, out)
    print(f"phri plot: wrote {len(figs)} figures to {out}")
    for p in figs.values():
        print(f"  {p}")
    return 0


# =========================================================================================== main
def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status (0 ok, 1 failure, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    from phri import PhriError

    try:
        return int(args.func(args))
    except UsageError as exc:
        print(f"phri: error: {exc}", file=sys.stderr)
        return 2
    except PhriError as exc:
        print(f"phri: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"phri: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("phri: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
