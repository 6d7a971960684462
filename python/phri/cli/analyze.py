"""`phri analyze LOG --robot ROBOT`: a recorded log from residual to detections, estimates and
a report (`phri.analysis.analyze`, `phri.report.write_analysis_report`).

A log that cannot be read, a robot that cannot be modelled and settings the log cannot satisfy
are bad input (one line, exit status 2); a report that cannot be written is a failure (1).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from .args import UsageError, blame, number, output_dir, probe_writable

__all__ = ["register"]

SAMPLE = "sample"


def _window(text: str) -> tuple[float, float]:
    """An argparse type: START:END in s, 0 ≤ START < END, finite."""
    start, sep, end = text.partition(":")
    try:
        a, b = float(start), float(end)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:END in s, got {text!r}") from None
    if not sep or not (math.isfinite(a) and math.isfinite(b)) or a < 0.0 or not a < b:
        raise argparse.ArgumentTypeError(
            f"expected START:END with 0 ≤ START < END (s), got {text!r}"
        )
    return a, b


def _names(text: str) -> tuple[str, ...]:
    """An argparse type: comma-separated names, none empty."""
    names = tuple(s.strip() for s in text.split(","))
    if not all(names):
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def register(sub: Any) -> None:
    """Adds the `analyze` subcommand."""
    from phri.analysis import DEFAULT_GAIN

    ap = sub.add_parser(
        "analyze",
        help="analyse a recorded log: detections, estimates, calibration, a report",
        description=(
            "Replays the momentum observer over a recorded log (CSV, Parquet, a ROS 1 .bag or a "
            "ROS 2 bag directory), optionally identifies the model and the joint friction on a "
            "contact-free window first, calibrates the thresholds there (the package's rule), "
            "detects and isolates collisions and estimates the contact force and point. Writes "
            "report.md, report.html, metrics.json and figures/ to DIR. LOG 'sample' is the log "
            "shipped with phri (with its robot)."
        ),
    )
    ap.add_argument("log", metavar="LOG", help="the log file or bag, or 'sample'")
    ap.add_argument(
        "--robot",
        metavar="ROBOT",
        default=None,
        help="the robot: a URDF (.urdf) or phri's TOML robot ([robot] table of a scenario)",
    )
    ap.add_argument(
        "--columns",
        metavar="MAP",
        default=None,
        help="CSV/Parquet column map: 'key=value …' (t, q, qd, tau, current, torque_constant, "
        "gear_ratio, force, angles=rad|deg, time_unit=s|ms|us|ns, torque) or a .toml file; "
        "default: phri's names t, q0…, qd0…, tau0…",
    )
    ap.add_argument(
        "--torque",
        choices=("held", "sampled"),
        default=None,
        help="what a torque sample means, when the log does not say: held (a command over each "
        "period) or sampled (a measured torque)",
    )
    ap.add_argument("--identify", action="store_true", help="identify the model and friction first")
    ap.add_argument(
        "--window",
        type=_window,
        default=None,
        metavar="START:END",
        help="the contact-free calibration window, s (default: chosen from the log)",
    )
    ap.add_argument(
        "--gain",
        type=number(positive=True),
        default=None,
        metavar="K_I",
        help=f"observer gain, 1/s (> 0; default {DEFAULT_GAIN:g})",
    )
    ap.add_argument(
        "--velocity",
        choices=("zero-phase", "logged"),
        default="zero-phase",
        help="joint velocity of the observer: the zero-phase derivative of q (no lag, offline) "
        "or the log's own (default: %(default)s)",
    )
    ap.add_argument(
        "--joints",
        type=_names,
        default=None,
        metavar="A,B",
        help="bag: joint names in the arm's order",
    )
    ap.add_argument("--topic", default=None, help="bag: the sensor_msgs/JointState topic")
    ap.add_argument("--force-topic", default=None, help="bag: a geometry_msgs/WrenchStamped topic")
    ap.add_argument(
        "--gravity",
        type=number(nonneg=True),
        default=None,
        metavar="G",
        help="URDF: gravity along the base frame's −z, m/s² (≥ 0; default 9.81)",
    )
    ap.add_argument(
        "--out",
        default="phri-analysis",
        type=output_dir,
        metavar="DIR",
        help="output directory (default: %(default)s)",
    )
    ap.set_defaults(func=_cmd_analyze)


def _inputs(args: argparse.Namespace) -> tuple[Any, Any]:
    """The log and the robot; every problem is bad input."""
    from phri import PhriError, io

    try:
        if args.log == SAMPLE:
            from phri.analysis.sample import sample_paths

            log_path, robot_path = sample_paths()
            robot_path = Path(args.robot) if args.robot else robot_path
        else:
            if args.robot is None:
                raise UsageError(
                    "--robot: required (a .urdf or .toml robot) unless LOG is 'sample'"
                )
            log_path, robot_path = Path(args.log), Path(args.robot)
        robot = io.load_robot(robot_path, gravity=args.gravity)
        columns = io.ColumnMap.parse(args.columns) if args.columns else None
        joints = args.joints or (robot.joint_names or None)
        kind = io.log_format(log_path)
        if not log_path.exists():
            raise PhriError(f"{log_path}: no such log file")
        log = io.read_log(
            log_path,
            columns=columns,
            n=robot.n,
            joints=joints if kind == "bag" else None,
            torque=args.torque,
            topic=args.topic,
            force_topic=args.force_topic,
        )
    except PhriError as exc:
        raise UsageError(str(exc)) from None
    return log, robot


def _cmd_analyze(args: argparse.Namespace) -> int:
    from phri import PhriError
    from phri.report import ensure_writable

    t0 = time.perf_counter()
    # Checked without creating anything: bad input leaves no directory behind.
    probe_writable(args.out)
    log, robot = _inputs(args)
    from phri.analysis import analyze

    try:
        res = analyze(
            log,
            robot,
            identify=args.identify,
            window=args.window,
            gain=args.gain,
            velocity=args.velocity,
            torque=args.torque,
        )
    except PhriError as exc:
        # A gain the log's sampling cannot take (K_I·dt ≥ 2), a window outside the log: name
        # the option.
        options = {"gain": "--gain"} | ({"window": "--window"} if args.window is not None else {})
        raise UsageError(blame(exc, options) or str(exc)) from None
    from phri.report import write_analysis_report

    try:
        out = ensure_writable(args.out)
    except PhriError as exc:
        raise UsageError(str(exc)) from None
    write_analysis_report(res, out)
    wall = time.perf_counter() - t0
    run = res.run
    print(
        f"phri analyze: {len(log)} samples, {res.used} model; wrote {out}/report.html, "
        f"report.md, metrics.json, figures/ in {wall:.1f} s"
    )
    print(f"  calibration window {res.window[0]:g}–{res.window[1]:g} s: {res.window_how}")
    print("  thresholds " + " / ".join(f"{v:.3g}" for v in run.calibration.thresholds) + " N·m")
    print(f"  {len(res.detections)} detection(s)")
    for d in res.detections[:10]:
        truth = {True: "", False: " (no contact there)", None: ""}[d.true_contact]
        print(f"    {d.start:.3f}–{d.end:.3f} s, link {d.link}, force {d.force:.3g} N{truth}")
    for key, r in res.runs.items():
        c = r.calibration
        if c.evaluated > 0:
            print(
                f"  {key}: {c.false_detections} false detection(s) and {100 * c.above_rate:.2f} % "
                f"of samples above threshold in {c.evaluated:.3g} s of contact-free data"
            )
    return 0
