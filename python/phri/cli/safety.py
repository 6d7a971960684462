"""The safety subcommands of the `phri` command line: `phri collide` and `phri sweep`.

    phri collide [--case hand|clamping] [--part P] [--speed V] [--reaction R,...] [--out DIR]
    phri sweep --n N --out FILE.db [--workers W | --scheduler tcp://HOST:8786] [--resume]
    phri sweep --preset endurance --out FILE.db [--hours H] [--chunk S] [--sensors ...]
    phri sweep --summarize FILE.db [--report DIR]
    phri sweep --migrate FILE.db
    phri sweep export FILE.db --to runs.csv|runs.parquet

Every option's range is checked while parsing; bad input is one line on stderr naming the
option, exit status 2, nothing written. A sweep whose every run failed exits with 1; an
interrupted sweep exits with 130 after committing every finished row.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from .args import (
    UsageError,
    bar,
    blame,
    output_dir,
    probe_writable,
    real,
    seed,
    whole,
)

__all__ = ["register"]


COLLIDE_HELP = """\
A moving arm (the default robot: two links, 0.5 m and 0.4 m) runs into a body part; the same
run is repeated with every reaction, and each is measured and judged against the ISO/TS 15066
limits of the part's body region (quasi-static / transient force).

Cases:
  hand      (default) a free hand hit by the second link (link 1) at 0.5 m/s, 0.15 m from the
            elbow; the arm's task carries on 0.15 m past the hand.
  clamping  a hand backed by a wall, met by the first link at 0.1 m/s; the task goes 3 cm
            into it, rests 1 s and retreats.
Options below change the chosen case.

Columns: detection delay after the first contact (ms), whether the isolated link is the one
touched, peak force, peak force after the first 20 ms (what a reaction can change: the very
first peak is over before any controller acts), mean force in contact, force at the end of
the task's dwell (hold) and at the end of the run (final), impulse, time in contact, deepest
reach into the part, time until the part is free for good, ISO verdict. Forces in N.
"""

COLLIDE_EXAMPLES = """\
examples:
  phri collide                                   # the hand case, every reaction
  phri collide --case clamping --out clamp       # clamping; logs, force plot and JSON in clamp/
  phri collide --part chest --speed 0.25 --reaction none,strategy
  phri collide --limits my_limits.json           # your own limit table (see phri/data/)
"""

SWEEP_HELP = """\
Monte Carlo evaluation: N randomized runs, each drawn from its own seed (collisions with a
body part, hand presses, free motion; link, point, force level, approach speed, body region,
sensor noise, joint friction, model mismatch). Runs in parallel on the local cores, or on a
Dask cluster with --scheduler. Every finished run is committed at once to FILE.db, an SQLite
database (one row per run, in its own transaction; the settings and thresholds are stored in
it too), so an interrupted or killed sweep keeps its rows: rerun the same command with
--resume to run only the missing ones. One sweep writes to a file at a time (a second is
refused). `phri sweep export FILE.db --to runs.csv` (or .parquet) writes a flat file for
pandas or polars.

Detection thresholds are calibrated first for every sensor/friction setting (the larger of
1.25 × the peak residual of a free-motion run and of static holds and the level their noise
crosses 0.005 times an hour, over the extremes of the model mismatch; a few seconds each)
and stored with the settings.

At the end (or with --summarize FILE.db) a summary is printed: detection delay distribution,
false alarms per hour of free motion, force and contact-point estimation errors, isolation
accuracy, ISO/TS 15066 pass rate per reaction and the ROC of detection over threshold scale.
--report DIR also writes summary.json, summary.txt, roc.png and detection_delay.png.

--preset endurance: free motion only, for the false-alarm rate: every sensor preset and
friction model in turn (or those of --sensors/--friction), --hours of simulated motion each
(default 50), in chunks of --chunk seconds (default 60; one row each, so --resume continues
at the next chunk) of a varied trajectory (a sum of sinusoids per joint inside the validation
trajectory's speed and acceleration envelope), no reaction. The summary gives, per setting,
the false alarms per hour and the exact 95 % Poisson upper bound (0 alarms in T hours:
2.996 / T).
"""

SWEEP_EXAMPLES = """\
examples:
  phri sweep --n 1000 --out sweep.db --report sweep-report         # all local cores
  phri sweep --n 1000 --out sweep.db --resume                      # after Ctrl-C
  phri sweep --n 200 --out s.db --scheduler tcp://10.0.0.5:8786    # on a Dask cluster
  phri sweep --summarize sweep.db --report sweep-report            # report of a finished file
  phri sweep --migrate old.db                                      # an older file, upgraded
  phri sweep --preset endurance --out fa.db --sensors paper --friction lugre   # 50 h, one setting
  phri sweep export sweep.db --to runs.parquet                     # for pandas / polars
"""

#: The ranges of the options (SI units; docs/errors.md lists them).
SPEED_M_S = (0.01, 2.0)
DEPTH_M = 0.3
THRESHOLD_NM = 1000.0
VELOCITY_GAIN = 1000.0
BIAS_WINDOW_S = 2.0
MAX_WORKERS = 1024

#: Library fields → the collide option that sets them (for errors found after parsing).
COLLIDE_OPTIONS = {
    "part": "--part",
    "link": "--link",
    "distance_m": "--distance",
    "speed_m_s": "--speed",
    "depth_m": "--depth",
    "elbow_rad": "--elbow",
    "runup_rad": "--elbow",
    "residual": "--residual",
    "threshold": "--threshold",
    "threshold_nm": "--threshold",
    "release": "--threshold",
    "contact_threshold": "--contact-threshold",
    "threshold_velocity_gain": "--velocity-gain",
    "bias_window": "--bias-window",
    "seed": "--seed",
    "reaction": "--reaction",
}

#: Library fields → the sweep option that sets them.
SWEEP_OPTIONS = {
    "n": "--n",
    "seed": "--seed",
    "residual": "--residual",
    "scheduler": "--scheduler",
    "contact_threshold": "--contact-threshold",
    "threshold_velocity_gain": "--velocity-gain",
    "bias_window": "--bias-window",
    "hours": "--hours",
    "free_s": "--chunk",
    "sensors": "--sensors",
    "friction": "--friction",
}


def _detector_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group(
        "detector options (phri.Controller)",
        "A lower contact level that only flags, thresholds that grow with joint\n"
        "speed, and a bias captured at rest after the start.",
    )
    g.add_argument(
        "--contact-threshold",
        type=real(0.0, THRESHOLD_NM, lo_open=True, unit="N·m"),
        nargs=2,
        metavar=("C0", "C1"),
        help="flag-only contact level per joint (N·m, below the detection threshold)",
    )
    g.add_argument(
        "--velocity-gain",
        type=real(0.0, VELOCITY_GAIN, unit="N·m·s/rad"),
        nargs=2,
        metavar=("G0", "G1"),
        help="thresholds grow by G_i·|qd_i| (N·m·s/rad)",
    )
    g.add_argument(
        "--bias-window",
        type=real(0.0, BIAS_WINDOW_S, unit="s"),
        metavar="S",
        help=f"average the residual over the first S seconds and subtract it (0: off; ≤ "
        f"{BIAS_WINDOW_S:g})",
    )


def _detector(args: argparse.Namespace) -> tuple[tuple[str, Any], ...]:
    """The detector options given, as (`phri.sim.ControllerConfig` field, value) pairs."""
    out: list[tuple[str, Any]] = []
    if args.contact_threshold is not None:
        out.append(("contact_threshold", tuple(args.contact_threshold)))
    if args.velocity_gain is not None:
        out.append(("threshold_velocity_gain", tuple(args.velocity_gain)))
    if args.bias_window is not None:
        out.append(("bias_window", float(args.bias_window)))
    return tuple(out)


def register(subparsers: Any) -> None:
    """Adds the `collide` and `sweep` subcommands to an argparse subparsers object."""
    import phri
    from phri.safety.collisions import BODY_PARTS, REACTIONS, CollisionCase
    from phri.safety.sweep import MAX_RUNS, SweepSpec
    from phri.safety.sweep.endurance import CHUNK_S, ENDURANCE_HOURS
    from phri.safety.sweep.spec import MAX_FREE_S
    from phri.sim import FRICTION_PRESETS, SENSOR_PRESETS

    fmt = argparse.RawDescriptionHelpFormatter
    cp = subparsers.add_parser(
        "collide",
        help="run one collision with every reaction and judge it against ISO/TS 15066",
        description=COLLIDE_HELP,
        epilog=COLLIDE_EXAMPLES,
        formatter_class=fmt,
    )
    cp.add_argument(
        "--case", choices=("hand", "clamping"), default="hand", help="the case (default: hand)"
    )
    cp.add_argument("--part", choices=sorted(BODY_PARTS), help="body part hit")
    cp.add_argument("--link", type=int, choices=(0, 1), help="link that hits it (0 or 1)")
    longest = float(max(phri.PlanarArm.default().lengths))
    cp.add_argument(
        "--distance",
        type=real(0.0, longest, lo_open=True, unit="m"),
        metavar="M",
        help="point on the link (m, at most the link's length)",
    )
    cp.add_argument(
        "--speed",
        type=real(*SPEED_M_S, unit="m/s"),
        metavar="M/S",
        help=f"approach speed (m/s, {SPEED_M_S[0]:g} to {SPEED_M_S[1]:g})",
    )
    cp.add_argument(
        "--depth",
        type=real(0.0, DEPTH_M, lo_open=True, unit="m"),
        metavar="M",
        help=f"how far the task goes past the part's surface (m, at most {DEPTH_M:g})",
    )
    cp.add_argument(
        "--elbow",
        type=real(-math.pi, math.pi, unit="rad"),
        metavar="RAD",
        help="q_1 during the motion (rad, in [-π, π], away from ±π/2)",
    )
    cp.add_argument(
        "--clamped",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="a wall behind the part (--no-clamped: free)",
    )
    cp.add_argument(
        "--reaction",
        default="all",
        metavar="R[,R…]",
        help=f"reactions to compare: all, or some of {', '.join(REACTIONS)} (default: all)",
    )
    cp.add_argument(
        "--residual",
        choices=("momentum", "error"),
        help=f"residual (default: {CollisionCase.residual})",
    )
    cp.add_argument(
        "--threshold",
        type=real(0.0, THRESHOLD_NM, lo_open=True, unit="N·m"),
        nargs=2,
        metavar=("T0", "T1"),
        help="detection thresholds per joint (N·m; default "
        + " ".join(f"{t:g}" for t in CollisionCase.threshold_nm)
        + ")",
    )
    cp.add_argument(
        "--sensors",
        choices=list(SENSOR_PRESETS),
        help=f"sensor preset (default {CollisionCase.sensors})",
    )
    cp.add_argument(
        "--friction",
        choices=list(FRICTION_PRESETS),
        help=f"joint friction (default {CollisionCase.friction})",
    )
    cp.add_argument("--seed", type=seed, help="seed of the sensor noise")
    cp.add_argument("--limits", metavar="FILE", help="limit table (JSON) instead of ISO/TS 15066")
    cp.add_argument(
        "--out",
        type=output_dir,
        metavar="DIR",
        help="write the logs (.npz), metrics.json and forces.png to DIR",
    )
    cp.add_argument(
        "--benchmark",
        action="store_true",
        help="run the collision benchmark instead of one case: every body part × speeds "
        "0.1, 0.25, 0.5, 1 m/s × free and clamped × the reactions; pass rates, re-impacts, "
        "forces against no reaction, and the first impact's speed limit per part",
    )
    _detector_options(cp)
    cp.set_defaults(func=cmd_collide)

    sp = subparsers.add_parser(
        "sweep",
        help="Monte Carlo sweep of randomized runs (local cores or a Dask cluster)",
        description=SWEEP_HELP,
        epilog=SWEEP_EXAMPLES,
        formatter_class=fmt,
    )
    sp.add_argument(
        "--n",
        type=whole(1, MAX_RUNS),
        default=None,
        metavar="N",
        help=f"runs (default {SweepSpec.n}, at most {MAX_RUNS})",
    )
    sp.add_argument(
        "--out",
        type=_sweep_out,
        metavar="FILE.db",
        help="the sweep database (SQLite, one row per run)",
    )
    sp.add_argument(
        "--workers",
        type=whole(1, MAX_WORKERS),
        metavar="W",
        help=f"local worker processes (default: every core, {os.cpu_count()})",
    )
    sp.add_argument(
        "--scheduler",
        type=_scheduler,
        metavar="ADDRESS",
        help="run on this Dask scheduler (tcp://host:8786) instead of local processes",
    )
    sp.add_argument(
        "--resume", action="store_true", help="keep the rows in FILE and run the missing ones"
    )
    sp.add_argument("--overwrite", action="store_true", help="start over if FILE exists")
    sp.add_argument("--seed", type=seed, default=None, help=f"base seed (default {SweepSpec.seed})")
    sp.add_argument(
        "--quick", action="store_true", help="shorter runs (smoke tests, memory checks)"
    )
    sp.add_argument(
        "--residual",
        choices=phri.RESIDUALS,
        default=None,
        help=f"residual (default: {SweepSpec.residual})",
    )
    sp.add_argument(
        "--keep-logs",
        type=output_dir,
        metavar="DIR",
        help="also save every run's log (.npz) in DIR",
    )
    sp.add_argument(
        "--report",
        type=output_dir,
        metavar="DIR",
        help="write summary.json/.txt and the plots to DIR",
    )
    sp.add_argument(
        "--summarize",
        type=_db_path,
        metavar="FILE.db",
        help="only summarize an existing sweep database (no runs)",
    )
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.add_argument(
        "--migrate",
        type=_db_path,
        metavar="FILE.db",
        help="upgrade a sweep database of an older schema in place (no runs)",
    )
    sp.add_argument(
        "--preset",
        choices=("endurance",),
        help="endurance: free motion only, hours per sensors/friction setting (see above)",
    )
    sp.add_argument(
        "--hours",
        type=real(1e-4, 1e5),
        metavar="H",
        help=f"--preset endurance: hours of free motion per setting (default {ENDURANCE_HOURS:g})",
    )
    sp.add_argument(
        "--chunk",
        type=real(0.5, MAX_FREE_S),
        metavar="S",
        help=f"--preset endurance: seconds per run (default {CHUNK_S:g})",
    )
    sp.add_argument(
        "--sensors",
        type=_choices("--sensors", SENSOR_PRESETS),
        metavar="S[,S...]",
        help=f"--preset endurance: sensor presets (default all: {','.join(SENSOR_PRESETS)})",
    )
    sp.add_argument(
        "--friction",
        type=_choices("--friction", FRICTION_PRESETS),
        metavar="F[,F...]",
        help=f"--preset endurance: friction models (default all: {','.join(FRICTION_PRESETS)})",
    )
    _detector_options(sp)
    sp.set_defaults(func=cmd_sweep)
    sub = sp.add_subparsers(dest="sweep_command", metavar="{export}", parser_class=type(sp))
    ep = sub.add_parser(
        "export",
        help="write a sweep database's rows to a CSV or Parquet file",
        description=(
            "Writes every row of a sweep database, in index order, to a flat file for pandas, "
            "polars or a spreadsheet: .csv (floats in their shortest exact form, bools 0/1) or "
            ".parquet (typed columns; needs pyarrow: pip install 'phri[sweep]')."
        ),
    )
    ep.add_argument("db", type=_db_path, metavar="FILE.db", help="the sweep database")
    ep.add_argument(
        "--to",
        required=True,
        type=_export_path,
        metavar="FILE",
        help="the file to write: runs.csv or runs.parquet",
    )
    ep.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")
    ep.set_defaults(func=cmd_sweep_export)


def _db_path(text: str) -> str:
    """An argparse type: a sweep database path (not empty, not a directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a file path, got an empty string")
    if Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a directory, not a database file")
    return text


def _sweep_out(text: str) -> str:
    """An argparse type: the database a sweep writes, refused under a flat file's name (the
    store is SQLite; `phri sweep export` writes CSV or Parquet)."""
    p = Path(_db_path(text))
    if p.suffix.lower() in (".csv", ".parquet"):
        raise argparse.ArgumentTypeError(
            f"the sweep writes an SQLite database, not {p.suffix.lower()[1:].upper()}: "
            f"name it e.g. {p.with_suffix('.db')} and write {text} with "
            f"`phri sweep export {p.with_suffix('.db')} --to {text}`"
        )
    return text


def _export_path(text: str) -> str:
    p = Path(_db_path(text))
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise argparse.ArgumentTypeError(f"must end in .csv or .parquet, got {text!r}")
    return text


def _scheduler(text: str) -> str:
    """An argparse type: a Dask scheduler address, scheme://host:port."""
    scheme, sep, rest = text.partition("://")
    host, colon, port = rest.rpartition(":")
    if not (sep and scheme and host and colon and port.isdigit() and 0 < int(port) < 65536):
        raise argparse.ArgumentTypeError(f"expected an address like tcp://host:8786, got {text!r}")
    return text


# ===================================================================================== collide
def _choices(option: str, known: Any) -> Any:
    """A parser of a comma-separated list of names from `known`."""

    def parse(text: str) -> tuple[str, ...]:
        names = tuple(v.strip() for v in text.split(",") if v.strip())
        bad = [v for v in names if v not in known]
        if not names or bad:
            raise argparse.ArgumentTypeError(
                f"unknown {bad[0]!r}; expected names from {list(known)}"
                if bad
                else "expected at least one name"
            )
        return tuple(dict.fromkeys(names))

    parse.__name__ = option
    return parse


def _reactions(text: str) -> list[str]:
    from phri import PhriError
    from phri.safety.collisions import REACTIONS

    if text.strip() == "all":
        return list(REACTIONS)
    out = [r.strip() for r in text.split(",") if r.strip()]
    bad = [r for r in out if r not in REACTIONS]
    if bad or not out:
        raise PhriError(f"--reaction: unknown {bad or text!r}; expected all or {list(REACTIONS)}")
    return out


def _check_case(case: Any, limits: Any) -> None:
    """Builds `case` and its controller (what a run does first), so that a bad setting fails
    before any run, any progress bar and any file."""
    import phri
    from phri.safety import collisions as col

    built = col.build_case(case, limits=limits)
    scenario = built.scenario
    phri.Controller(scenario.robot.build(), **scenario.controller.kwargs())


def cmd_collide(args: argparse.Namespace) -> int:
    """`phri collide`: see COLLIDE_HELP."""
    return _guard("collide", _collide, args, COLLIDE_OPTIONS)


def _collide(args: argparse.Namespace) -> int:
    from phri import report
    from phri.safety import collisions as col
    from phri.safety import load_limits

    limits = load_limits(args.limits)
    if args.benchmark:
        return _benchmark(args, limits)
    base = col.hand_collision() if args.case == "hand" else col.clamping()
    changes: dict[str, Any] = {}
    for opt, name in (
        ("part", "part"),
        ("link", "link"),
        ("distance", "distance_m"),
        ("speed", "speed_m_s"),
        ("depth", "depth_m"),
        ("elbow", "elbow_rad"),
        ("clamped", "clamped"),
        ("residual", "residual"),
        ("sensors", "sensors"),
        ("friction", "friction"),
        ("seed", "seed"),
    ):
        v = getattr(args, opt)
        if v is not None:
            changes[name] = v
    if args.threshold is not None:
        changes["threshold_nm"] = tuple(args.threshold)
    if _detector(args):
        changes["controller"] = base.controller + _detector(args)
    case = dataclasses.replace(base, **changes)
    reactions = _reactions(args.reaction)
    # A bad case fails here, before any run and before anything is written.
    for r in reactions:
        _check_case(case.with_reaction(r), limits)
    out = probe_writable(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    progress = bar(len(reactions), "collide", unit="run")
    results = []
    try:
        for r in reactions:
            progress.set_postfix_str(r)
            results.append(col.run_case(case.with_reaction(r), limits=limits, keep_log=bool(out)))
            progress.update(1)
    finally:
        progress.close()
    b = results[0].built
    print(
        f"phri collide: {case.part} ({'clamped' if case.clamped else 'free'}, "
        f"{b.stiffness_n_per_m / 1000:.1f} N/mm) hit by link {case.link} at "
        f"{case.distance_m:.3f} m, {case.speed_m_s:.2f} m/s; residual {case.residual}, "
        f"thresholds {', '.join(f'{t:g}' for t in case.threshold_nm)} N·m"
    )
    print(report.format_comparison(results))
    if out is not None:
        metrics = {
            "case": case.as_dict(),
            "limits": str(limits.path),
            "runs": {res.case.reaction: res.metrics for res in results},
        }
        from phri._files import write_text

        write_text(out / "metrics.json", json.dumps(metrics, indent=1, default=float) + "\n")
        for res in results:
            if res.log is not None:
                res.log.save(out / f"collide_{res.case.reaction}.npz")
        plot = report.collision_force_figure(results, out / "forces.png", limits=limits)
        print(f"wrote {out}/metrics.json, {plot.name} and {len(results)} logs")
    return 0


def _benchmark(args: argparse.Namespace, limits: Any) -> int:
    """`phri collide --benchmark`: the grid of `phri.safety.collisions.collision_benchmark`."""
    from phri import PhriError, report
    from phri.safety import collisions as col

    for opt in ("part", "link", "distance", "speed", "depth", "elbow", "clamped", "seed"):
        if getattr(args, opt) is not None:
            raise PhriError(f"--{opt}: not with --benchmark (the benchmark runs its own grid)")
    if args.case != "hand" or _detector(args) or args.friction is not None:
        raise PhriError("--case: not with --benchmark (it runs the free and the clamped cases)")
    reactions = _reactions(args.reaction)
    residual = args.residual or col.CollisionCase.residual
    sensors = args.sensors or col.CollisionCase.sensors
    out = probe_writable(args.out) if args.out else None
    n_cases = len(col.BODY_PARTS) * len(col.BENCHMARK_SPEEDS_M_S) * 2
    runs = n_cases * len({"none", *reactions})
    progress = bar(runs, "benchmark", unit="run")
    try:
        rows = col.collision_benchmark(
            reactions=reactions,
            residual=residual,
            sensors=sensors,
            threshold_nm=args.threshold,
            limits=limits,
            progress=progress.update,
        )
    finally:
        progress.close()
    summary = col.benchmark_summary(rows)
    print(
        f"phri collide --benchmark: {n_cases} cases ({len(col.BODY_PARTS)} parts × "
        f"{len(col.BENCHMARK_SPEEDS_M_S)} speeds × free/clamped), residual {residual}, "
        f"sensors {sensors}; recommended reaction: {col.RECOMMENDED_REACTION}"
    )
    print(report.format_benchmark(summary))
    impacts = col.first_impact_limits(rows)
    print("The passive first impact (no reaction changes it):")
    print(report.format_first_impacts(impacts))
    if out is not None:
        import phri
        from phri._files import write_text
        from phri.safety.stability import stable_gain_region

        out.mkdir(parents=True, exist_ok=True)
        plot = report.benchmark_figure(rows, summary, out / "benchmark.png")
        # The paper's strategy on the momentum residual: its stable K_C against tissue.
        arm = phri.PlanarArm.default()
        strategy = phri.Controller(arm, residual="momentum", reaction="strategy")
        region = stable_gain_region(strategy, arm, gain=float(strategy.kc[0]))
        kc_plot = report.stable_gain_figure(region, out / "stable_kc.png")
        doc = {
            "summary": summary,
            "first_impacts": impacts,
            "rows": rows,
            "limits": str(limits.path),
            "stable_kc": region,
        }
        write_text(out / "benchmark.json", json.dumps(doc, indent=1, default=float) + "\n")
        print(f"wrote {out}/benchmark.json, {plot.name} and {kc_plot.name}")
    return 0


# ======================================================================================= sweep
def cmd_sweep(args: argparse.Namespace) -> int:
    """`phri sweep`: see SWEEP_HELP."""
    return _guard("sweep", _sweep, args, SWEEP_OPTIONS)


def cmd_sweep_export(args: argparse.Namespace) -> int:
    """`phri sweep export DB --to FILE`."""
    from phri.safety import sweep as sw

    def run(args: argparse.Namespace) -> int:
        n = sw.count_rows(args.db)
        out = sw.export(args.db, args.to, overwrite=args.overwrite)
        print(f"phri sweep export: {n} rows of {args.db} → {out}")
        return 0

    return _guard("sweep export", run, args, {})


def _sweep(args: argparse.Namespace) -> int:
    from phri import report
    from phri.safety import sweep as sw

    if args.report:
        probe_writable(args.report, "--report")
    if args.migrate:
        rows = sw.migrate(args.migrate)
        print(f"phri sweep: {args.migrate} is of the current schema ({rows} rows)")
        return 0
    if args.summarize:
        summary = sw.summarize(args.summarize)
        print(report.format_summary(summary))
        if args.report:
            paths = report.write_sweep_report(summary, args.report)
            print(f"wrote {', '.join(str(p) for p in paths)}")
        return 0
    if not args.out:
        raise UsageError("--out: the sweep database is required (e.g. --out sweep.db)")
    if args.resume and args.overwrite:
        raise UsageError("--resume and --overwrite: choose one")
    if os.path.lexists(args.out) and not Path(args.out).is_file():
        raise UsageError(f"--out: {args.out} is not a regular file, so not a sweep database")
    if Path(args.out).exists() and not (args.resume or args.overwrite):
        raise UsageError(
            f"--out: {args.out} exists; use --resume to continue it or --overwrite to start over"
        )
    probe_writable(Path(args.out).parent, "--out")
    if args.keep_logs:
        probe_writable(args.keep_logs, "--keep-logs")
    endurance_only = ("hours", "chunk", "sensors", "friction")
    if args.preset is None:
        for opt in endurance_only:
            if getattr(args, opt) is not None:
                raise UsageError(f"--{opt}: only with --preset endurance")
    elif args.n is not None:
        raise UsageError("--n: the endurance preset sets the runs from --hours and --chunk")
    elif args.resume and any(getattr(args, o) is not None for o in endurance_only):
        raise UsageError(
            "--preset endurance --resume: the sweep keeps the settings it started with"
        )
    if args.resume:
        stored = sw.stored_spec(args.out)
        if _detector(args):
            raise UsageError("detector options: a resumed sweep keeps the settings it started with")
        for opt in ("seed", "quick", "residual"):
            v = getattr(args, opt)
            if v not in (None, False) and v != getattr(stored, opt):
                raise UsageError(
                    f"--{opt}: {args.out} was started with {opt} = {getattr(stored, opt)!r}; "
                    f"resume with the same settings (or leave the option out)"
                )
        if args.n is not None and args.n < stored.n:
            raise UsageError(
                f"--n: {args.out} was started with n = {stored.n}; a resume can only raise it"
            )
        spec = sw.SweepSpec.from_dict({**stored.to_dict(), "n": args.n or stored.n})
    elif args.preset == "endurance":
        from phri.safety.sweep.endurance import endurance_spec

        given = {
            "hours": args.hours,
            "chunk_s": args.chunk,
            "sensors": args.sensors,
            "friction": args.friction,
            "seed": args.seed,
            "residual": args.residual,
        }
        spec = endurance_spec(
            **{k: v for k, v in given.items() if v is not None}, controller=_detector(args)
        )
    else:
        given = {"n": args.n, "seed": args.seed, "residual": args.residual}
        if args.residual is not None:  # the reactions that can act on it
            given["reactions"] = sw.reactions_for(args.residual)
        spec = sw.SweepSpec(
            **{k: v for k, v in given.items() if v is not None},
            quick=args.quick,
            controller=sw.DEFAULT_CONTROLLER + _detector(args),
        ).validate()
    where = (
        f"Dask at {args.scheduler}"
        if args.scheduler
        else f"{args.workers or os.cpu_count()} local processes"
    )

    def announce(spec: Any) -> None:
        print(f"phri sweep: {spec.n} runs → {args.out} on {where}", file=sys.stderr)

    res = sw.run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        overwrite=args.overwrite,
        log_dir=args.keep_logs,
        progress=not args.no_progress,
        announce=announce,
    )
    rate = res.ran / res.wall_s if res.wall_s > 0 else math.nan
    print(
        f"phri sweep: {res.ran} runs in {res.wall_s:.1f} s ({rate:.1f} runs/s)"
        + (f", {res.skipped} kept from before" if res.skipped else "")
        + (f", {res.errors} failed (status=error rows)" if res.errors else "")
        + f"; {res.done} of {res.total} rows in {res.path}"
    )
    if res.interrupted:
        print(
            f"phri sweep: interrupted; {res.done} finished rows kept in {res.path}; run the "
            f"same command with --resume to finish",
            file=sys.stderr,
        )
        return 130
    if res.ran > 0 and res.errors == res.ran:
        first = next(r for r in sw.read_rows(res.path) if r["status"] != "ok")
        print(
            f"phri sweep: error: every run of this call failed; the first: {first['error']}",
            file=sys.stderr,
        )
        return 1
    summary = sw.summarize(res.path)
    print(report.format_summary(summary))
    if args.report:
        paths = report.write_sweep_report(summary, args.report)
        print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


# ==================================================================================== helpers
def _guard(name: str, fn: Any, args: argparse.Namespace, options: dict[str, str]) -> int:
    """Runs a subcommand; every expected failure is one line on stderr: exit status 2 for bad
    input (a library error is blamed on the option that set the field it names), 1 for a
    failure while running, 130 for Ctrl-C."""
    from phri import PhriError
    from phri._files import bounded

    try:
        return int(fn(args))
    except UsageError as exc:
        print(f"phri {name}: error: {exc}", file=sys.stderr)
        return 2
    except (PhriError, OSError, ValueError) as exc:
        text = blame(exc, options) or " ".join(str(exc).split())
        print(f"phri {name}: error: {bounded(text)}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"phri {name}: error: out of memory (the input is too large)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"phri {name}: interrupted", file=sys.stderr)
        return 130
