"""The experiment subcommands: `phri reproduce`, `phri experiment 1|2` and `phri plot LOG`.

Defaults not given on the command line are the library's (`phri.experiments`): the help texts
quote them from the functions' signatures.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from phri._parallel import JobPool, default_workers

from .args import UsageError, bar, blame, output_dir, probe_writable, real, seed, whole

__all__ = ["register"]


#: The module of the report's figures (matplotlib's import with it).
_FIGURES = "phri.report.experiment_figures"

#: The ranges of the experiment options (SI units; docs/errors.md lists them).
MAX_FORCE_N = 100.0
MAX_HOLD_S = 60.0
MAX_CALIBRATION_S = 600.0
MAX_KC = 100.0

#: Library fields → the experiment option that sets them (for errors found after parsing).
EXPERIMENT_OPTIONS = {
    "observer_gain": "--observer-gain",
    "observer_gains": "--observer-gain",
    "gain": "--observer-gain",
    "kc": "--kc",
    "force": "--force",
    "distance": "--contact-distance",
    "hold_time": "--hold",
    "calibration_duration": "--calibration",
    "seed": "--seed",
    "setup": "--setup",
    "residual": "--residual",
}


def _default(fn: Callable[..., Any], name: str) -> Any:
    """The default of parameter `name` of `fn` (help texts quote it; nothing restates it)."""
    return inspect.signature(fn).parameters[name].default


def register(sub: Any) -> None:
    """Adds the `reproduce`, `experiment` and `plot` subcommands to an argparse subparsers
    object."""
    import phri
    from phri import experiments as ex

    link_length = float(phri.PlanarArm.default().lengths[1])
    e1, e2 = ex.experiment_1, ex.experiment_2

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
        type=output_dir,
        metavar="DIR",
        help="output directory (default: %(default)s)",
    )
    rp.add_argument(
        "--quick",
        action="store_true",
        help="shorter calibration and validation runs (10 s instead of 60 s; ~20 s in all)",
    )
    rp.add_argument("--no-animation", action="store_true", help="skip the GIF of Experiment 1")
    rp.add_argument(
        "--workers",
        type=whole(1, 64),
        default=default_workers(),
        metavar="W",
        help="processes for the independent stages and figures (default: the cores, at most 2: "
        "%(default)s); the results do not depend on it",
    )
    rp.set_defaults(func=_cmd_reproduce)

    from phri.experiments.robustness import model_error

    mp = sub.add_parser(
        "robustness",
        help="model error with and without identification: false alarms, delays, estimates",
        description=(
            "The Experiment 1 press and a validation free motion in worlds whose arm differs "
            "from the nominal model (masses, inertias and centres of mass ×(1 + m), m from −20 % "
            "to +20 %): first with the nominal model in the controller and the nominal "
            "thresholds (the failure), then handled as a user would: the model and the joint "
            "friction identified from 10 s of free motion on that arm, put in the controller, "
            "the thresholds recalibrated there (phri.experiments.robustness.identified_"
            "controller). Prints one row per case and residual; --json writes the rows and the "
            "identified parameters."
        ),
    )
    mp.add_argument(
        "--setup",
        choices=("paper", "clean"),
        default=_default(model_error, "setup"),
        help="sensor setup (default: %(default)s)",
    )
    mp.add_argument(
        "--quick", action="store_true", help="10 s calibration and validation runs (not 60 s)"
    )
    mp.add_argument(
        "--validation",
        type=real(1.0, MAX_CALIBRATION_S),
        metavar="S",
        help="seconds of validation free motion per case (default 60, 10 with --quick)",
    )
    mp.add_argument("--seed", type=seed, default=0, help="noise seed (default 0)")
    mp.add_argument("--json", metavar="FILE", help="also write the results (JSON) to FILE")
    mp.set_defaults(func=_cmd_robustness)

    ep = sub.add_parser(
        "experiment",
        help="run Experiment 1 or 2 once and plot it",
        description=(
            "Experiment 1: the arm holds q_d = (0, 0.6) rad, the hand presses near the tip of "
            "link 1 (links numbered from 0); compares the residuals, the force and the contact "
            "point. Experiment 2: the "
            "same press with the reaction strategy driven by --residual. Thresholds are "
            "calibrated first (see the calibration page of the documentation). Writes the log "
            "(.npz), the figures and metrics.json."
        ),
    )
    ep.add_argument("number", metavar="1|2", help="which experiment (1: estimation, 2: reaction)")
    ep.add_argument(
        "--out",
        default=None,
        type=output_dir,
        metavar="DIR",
        help="output directory (default: phri-experiment<N>)",
    )
    ep.add_argument(
        "--setup",
        default=None,
        choices=list(ex.SETUPS),
        help=(
            f"sensors and friction (default: {_default(e1, 'setup')} for 1, "
            f"{_default(e2, 'setup')} for 2)"
        ),
    )
    ep.add_argument(
        "--residual",
        choices=("error", "momentum"),
        default=None,
        help="Experiment 1: only this residual (default: both, the momentum observer at every "
        "gain); Experiment 2: the residual that drives the reaction "
        f"(default: {_default(e2, 'residual')})",
    )
    gains = " and ".join(f"{g:g}" for g in _default(e1, "observer_gains"))
    # The discrete observer is stable for K_I·dt < 2 (docs/residuals.md).
    max_gain = 2.0 / float(phri.Controller(phri.PlanarArm.default()).settings["dt"])
    ep.add_argument(
        "--observer-gain",
        type=real(0.0, max_gain, lo_open=True, hi_open=True, unit="1/s"),
        default=None,
        metavar="K_I",
        help=f"momentum observer gain (1/s, below 2/dt = {max_gain:g}; default {gains} in "
        f"Experiment 1, {_default(e2, 'observer_gain'):g} in Experiment 2)",
    )
    ep.add_argument(
        "--contact-distance",
        type=real(0.0, link_length, lo_open=True, unit="m"),
        default=None,
        metavar="D",
        help=(
            f"where the hand presses on link 1, m from joint 1 (0 < D ≤ {link_length:g}; "
            f"default {_default(e1, 'distance'):g})"
        ),
    )
    ep.add_argument(
        "--force",
        type=real(0.0, MAX_FORCE_N, lo_open=True, unit="N"),
        default=None,
        metavar="F",
        help=f"the press, N (at most {MAX_FORCE_N:g}, what a hand press is modelled for; "
        f"default: {_default(e1, 'force'):g} for 1, {_default(e2, 'force'):g} for 2)",
    )
    ep.add_argument(
        "--hold",
        type=real(0.0, MAX_HOLD_S, lo_open=True, unit="s"),
        default=None,
        metavar="S",
        help=f"how long the hand holds, s (at most {MAX_HOLD_S:g}; default: "
        f"{_default(e1, 'hold_time'):g} for 1, {_default(e2, 'hold_time'):g} for 2)",
    )
    ep.add_argument(
        "--kc",
        type=real(0.0, MAX_KC, lo_open=True, unit="1/(kg·m²)"),
        default=None,
        help=f"Experiment 2: reaction gain K_C (at most {MAX_KC:g}; default: the "
        "controller's, 5 with the error residual, 80%% of the stability bound with the "
        "momentum residual)",
    )
    ep.add_argument(
        "--calibration",
        type=real(0.0, MAX_CALIBRATION_S, lo_open=True, unit="s"),
        default=None,
        metavar="S",
        help=f"free-motion calibration run, s (at most {MAX_CALIBRATION_S:g}; default "
        f"{_default(e1, 'calibration_duration'):g})",
    )
    ep.add_argument(
        "--seed",
        type=seed,
        default=None,
        help=f"seed of the sensor noise (default {_default(e1, 'seed')})",
    )
    ep.set_defaults(func=_cmd_experiment, link_length=link_length)

    pp = sub.add_parser(
        "plot",
        help="draw the figures of a saved log",
        description=(
            "Draws the figures of a log written by `phri reproduce` or `phri experiment` "
            "(analysed from the log: the paper figures of its experiment) or any other "
            "phri.sim log (residuals, contact estimate, joint errors)."
        ),
    )
    pp.add_argument("log", metavar="LOG.npz", help="a log file (.npz)")
    pp.add_argument(
        "--out",
        required=True,
        type=output_dir,
        metavar="DIR",
        help="output directory for the PNGs",
    )
    pp.set_defaults(func=_cmd_plot)


# ======================================================================================= commands
def _cmd_reproduce(args: argparse.Namespace) -> int:
    out = probe_writable(args.out)
    from phri import experiments, report

    t0 = time.perf_counter()
    if args.workers > 1:
        # matplotlib, which only the report needs, is imported on a thread while the worker
        # processes start (a core is idle until they are up) instead of after the simulation.
        threading.Thread(target=importlib.import_module, args=(_FIGURES,), daemon=True).start()
    progress = bar(experiments.stage_count(args.quick) + 3, "reproduce")

    def advance(stage: str) -> None:
        progress.set_postfix_str(stage)
        progress.update(1)

    try:
        # One pool for the simulation and the figures: its workers start (and import the
        # figures' modules) once.
        with JobPool(args.workers, preload=("phri.experiments", _FIGURES)) as pool:
            rep = experiments.reproduce(quick=args.quick, progress=advance, pool=pool)
            report.write_report(
                rep, out, animation=not args.no_animation, progress=advance, pool=pool
            )
    finally:
        progress.close()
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


def _cmd_robustness(args: argparse.Namespace) -> int:
    import json

    from phri.experiments.robustness import model_error
    from phri.io import jsonable
    from phri.report import fmt

    if args.json:
        probe_writable(Path(args.json).resolve().parent, "--json")
    t0 = time.perf_counter()
    res = model_error(args.setup, quick=args.quick, validation_s=args.validation, seed=args.seed)
    head = ("case", "residual", "delay ms", "false alarms/h", "force err %", "point cm", "")
    print(f"{head[0]:<26} {head[1]:<12} {head[2]:>9} {head[3]:>15} {head[4]:>12} {head[5]:>9}")
    for r in res.rows:
        verdict = "breaks: " + ", ".join(r["reasons"]) if r["breaks"] else "holds"
        print(
            f"{r['case']:<26} {r['residual']:<12} {fmt(r['detection_delay_ms']):>9} "
            f"{fmt(r['false_alarms_per_hour']):>15} {fmt(r['force_error_pct']):>12} "
            f"{fmt(r['point_max_cm']):>9}  {verdict}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(jsonable(res.metrics()), indent=1))
    print(
        f"phri robustness: {args.setup}, {res.validation_s:g} s of validation per case, "
        f"{time.perf_counter() - t0:.1f} s" + (f"; wrote {args.json}" if args.json else "")
    )
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    number = args.number.strip()
    if number not in ("1", "2"):
        raise UsageError(f"experiment: unknown experiment {args.number!r}; expected 1 or 2")
    if number == "1" and args.kc is not None:
        raise UsageError("--kc: only Experiment 2 reacts (no reaction gain in Experiment 1)")
    out = probe_writable(args.out or f"phri-experiment{number}")
    from phri import PhriError, experiments, report

    given = {
        "setup": args.setup,
        "force": args.force,
        "distance": args.contact_distance,
        "hold_time": args.hold,
        "calibration_duration": args.calibration,
        "seed": args.seed,
    }
    if number == "1":
        given["observer_gains"] = None if args.observer_gain is None else (args.observer_gain,)
        given["residuals"] = None if args.residual is None else [args.residual]
        run: Callable[..., Any] = experiments.experiment_1
    else:
        given.update(residual=args.residual, observer_gain=args.observer_gain, kc=args.kc)
        run = experiments.experiment_2
    progress = bar(2, f"experiment {number}")
    try:
        progress.set_postfix_str("calibration and world run")
        try:
            res = run(**{k: v for k, v in given.items() if v is not None})
        except PhriError as exc:
            # A value the library refuses (it depends on other settings): name the option.
            blamed = blame(exc, EXPERIMENT_OPTIONS)
            if blamed is None:
                raise
            raise UsageError(blamed) from None
        progress.update(1)
        progress.set_postfix_str("figures")
        written = report.write_experiment(res, out)
        progress.update(1)
    finally:
        progress.close()
    figures = [p for k, p in written.items() if k.startswith("fig")]
    print(
        f"phri experiment {number} ({res.setup.name}): wrote {written['log']}, "
        f"{len(figures)} figures and metrics.json to {out}"
    )
    print(report.experiment_summary(res))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    path = Path(args.log)
    if not path.is_file():
        raise UsageError(f"{path}: no such log file")
    out = probe_writable(args.out)
    from phri import PhriError, experiments, io, report

    try:
        log = io.load(path)
    except PhriError as exc:
        raise UsageError(str(exc)) from None
    try:
        result = experiments.analyse_log(log)
        robustness = log.meta.get("phri_robustness")
        if (
            result is None
            and isinstance(robustness, dict)
            and robustness.get("role") == "validation"
        ):
            figs = report.validation_figures(log, out, stem=path.stem)
        elif result is None:
            figs = report.log_figures(log, out, stem=path.stem)
        else:
            figs = report.result_figures(result, out, name=path.stem)
    except PhriError as exc:
        text = str(exc)
        raise UsageError(text if text.startswith(str(path)) else f"{path}: {text}") from None
    except (KeyError, IndexError, TypeError, AttributeError, ValueError) as exc:
        # what the metadata checks of io.load do not foresee: still one line naming the file
        raise UsageError(
            f"{path}: the log's contents are inconsistent ({type(exc).__name__}: {exc})"
        ) from None
    print(f"phri plot: wrote {len(figs)} figures to {out}")
    for p in figs.values():
        print(f"  {p}")
    return 0
