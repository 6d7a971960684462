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


def _numbers(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated numbers > 0."""
    try:
        values = tuple(float(s) for s in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    if not all(v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"expected numbers > 0, got {text!r}")
    return values


def register(sub: Any) -> None:
    """Adds the `analyze` subcommand."""
    from phri.analysis import DEFAULT_GAIN, GUIDE_DURATION, VELOCITIES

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
        help="the robot: a URDF (.urdf) or phri's TOML robot ([robot] table of a scenario); "
        "default for a bag: its /robot_description",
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
        "--contact-duration",
        type=number(positive=True),
        default=GUIDE_DURATION,
        metavar="T",
        help="the duration of the smallest contact to detect, s: the observer gain reported is "
        "the one that detects the smallest such contact (default: %(default)g)",
    )
    ap.add_argument(
        "--velocity",
        choices=VELOCITIES,
        default=None,
        help="joint velocity of the observer: the zero-phase derivative of q (no lag, offline; "
        "the default, or the profile's), causal (the simulated controller's tracking loop on "
        "q: what an online observer sees) or the log's own (the default for a bag that says "
        "its velocity is the one its observer used)",
    )
    ap.add_argument(
        "--calibrate-on",
        metavar="LOG",
        default=None,
        help="identify and calibrate on this other log of the same robot (read like LOG, "
        "--window applies to it), and judge LOG as a whole",
    )
    ap.add_argument(
        "--force-calibration",
        action="store_true",
        help="calibrate even where the calibration window looks like contact (a warning) "
        "instead of refusing",
    )
    ap.add_argument(
        "--profile",
        metavar="PATH",
        default=None,
        help="a robot profile (TOML, from --save-profile): its model, friction, joint map and "
        "thresholds judge LOG (no --robot, --identify, --window, --calibrate-on)",
    )
    ap.add_argument(
        "--save-profile",
        metavar="PATH",
        default=None,
        help="write what was identified and calibrated as a robot profile (TOML) to PATH",
    )
    ap.add_argument(
        "--torque-limits",
        type=_numbers,
        default=None,
        metavar="L,…",
        help="the motors' torque limits for --save-profile, N·m (one or one per joint)",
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


def _profile(args: argparse.Namespace) -> Any:
    """The --profile, loaded (None without it); the options it excludes refused."""
    from phri import PhriError, io

    if args.profile is None:
        return None
    clash = [
        name
        for name, given in (
            ("--robot", args.robot is not None),
            ("--identify", args.identify),
            ("--window", args.window is not None),
            ("--calibrate-on", args.calibrate_on is not None),
        )
        if given
    ]
    if clash:
        raise UsageError(f"--profile: holds the model and the thresholds; drop {', '.join(clash)}")
    try:
        return io.load_profile(args.profile)
    except PhriError as exc:
        raise UsageError(str(exc)) from None


def _read(args: argparse.Namespace, path: Path, robot: Any, robot_path: Path | None = None) -> Any:
    """A log read with the options of the command line, for `robot` (a bag's wrench frames
    placed by the `robot_path` URDF, if one is given)."""
    from phri import PhriError, io

    columns = io.ColumnMap.parse(args.columns) if args.columns else None
    joints = args.joints or (robot.joint_names or None)
    kind = io.log_format(path)
    if not path.exists():
        raise PhriError(f"{path}: no such log file")
    return io.read_log(
        path,
        columns=columns,
        n=robot.n,
        joints=joints if kind == "bag" else None,
        torque=args.torque,
        topic=args.topic,
        force_topic=args.force_topic,
        robot_description=_urdf(robot_path) if kind == "bag" else None,
    )


def _inputs(args: argparse.Namespace, profile: Any = None) -> tuple[Any, Any]:
    """The log and the robot (the profile's with --profile, loaded here unless given); every
    problem is bad input."""
    from phri import PhriError, io

    if profile is None:
        profile = _profile(args)
    try:
        if args.log == SAMPLE:
            from phri.analysis.sample import sample_paths

            log_path, robot_path = sample_paths()
            robot_path = Path(args.robot) if args.robot else robot_path
        else:
            log_path = Path(args.log)
            robot_path = None if args.robot is None else Path(args.robot)
        if profile is not None:
            robot = profile.robot
        elif robot_path is not None:
            robot = io.load_robot(robot_path, gravity=args.gravity)
        else:
            robot = _bag_robot(log_path, args.gravity)
        log = _read(args, log_path, robot, robot_path)
    except PhriError as exc:
        raise UsageError(str(exc)) from None
    return log, robot


def _urdf(path: Path | None) -> str | None:
    """The text of a --robot URDF: it places a bag's wrench frames (None for a TOML robot)."""
    from phri._files import read_bytes
    from phri.io.urdf import MAX_URDF_BYTES

    if path is None or path.suffix.lower() != ".urdf":
        return None
    return read_bytes(path, "URDF", MAX_URDF_BYTES).decode("utf-8", errors="replace")


def _bag_robot(log_path: Path, gravity: float | None) -> Any:
    """The robot of a bag's /robot_description, for LOG without --robot."""
    from phri import io

    text = None
    if log_path.exists() and io.log_format(log_path) == "bag":
        text = io.read_robot_description(log_path)
    if text is None:
        raise UsageError(
            "--robot: required (a .urdf or .toml robot) unless LOG is 'sample' or a bag with "
            "a /robot_description"
        )
    return io.robot_from_description(text, source=f"{log_path} /robot_description", gravity=gravity)


def _pair(value: Any) -> tuple[float, float] | None:
    return None if value is None else (float(value[0]), float(value[1]))


def _recorded_levels(args: argparse.Namespace, log: Any) -> Any:
    """The levels the recording controller judged with (a bag phri wrote carries them), used
    when nothing asks for a calibration or a profile and they are of a momentum residual."""
    levels = log.meta.get("detector")
    asked = (args.window, args.calibrate_on, args.profile)
    if levels is None or args.identify or any(a is not None for a in asked):
        return None
    return levels if levels.get("residual") == "momentum" else None


def _calibration_log(args: argparse.Namespace, robot: Any) -> Any:
    """The --calibrate-on log (None without it)."""
    from phri import PhriError

    if args.calibrate_on is None:
        return None
    try:
        return _read(args, Path(args.calibrate_on), robot)
    except PhriError as exc:
        raise UsageError(f"--calibrate-on: {exc}") from None


def _cmd_analyze(args: argparse.Namespace) -> int:
    from phri import PhriError
    from phri.report import ensure_writable

    t0 = time.perf_counter()
    # Checked without creating anything: bad input leaves no directory behind.
    probe_writable(args.out)
    profile = _profile(args)
    log, robot = _inputs(args, profile)
    calibration = _calibration_log(args, robot)
    from phri.analysis import analyze

    try:
        res = analyze(
            log,
            None if profile is not None else robot,
            identify=args.identify,
            # a bag phri wrote says where its free part ends and which velocity its observer
            # used (phri.io.write_bag)
            window=args.window or _pair(log.meta.get("contact_free")),
            gain=args.gain,
            velocity=args.velocity or log.meta.get("velocity"),
            torque=args.torque,
            calibrate_on=calibration,
            force_calibration=args.force_calibration,
            profile=profile,
            contact_duration=args.contact_duration,
            levels=_recorded_levels(args, log),
        )
    except PhriError as exc:
        # A gain the log's sampling cannot take (K_I·dt ≥ 2), a window outside the log: name
        # the option.
        options = {"gain": "--gain"} | ({"window": "--window"} if args.window is not None else {})
        message = blame(exc, options) or " ".join(str(exc).split())
        message = message.replace(
            "(window=…, or calibrate_on= another log)", "(--window, or --calibrate-on LOG)"
        ).replace("(force_calibration=True)", "(--force-calibration)")
        raise UsageError(message) from None
    if args.save_profile is not None:
        import datetime

        from phri.io import save_profile

        try:
            saved = save_profile(
                res.profile(
                    torque_limits=args.torque_limits,
                    date=datetime.datetime.now(datetime.UTC).date().isoformat(),
                ),
                args.save_profile,
            )
        except (PhriError, ValueError) as exc:
            raise UsageError(f"--save-profile: {exc}") from None
    from phri.report import write_analysis_report

    recorded = res.settings.get("levels") == "recorded"
    if args.window is None and log.meta.get("contact_free") is not None and not recorded:
        import dataclasses

        res = dataclasses.replace(
            res,
            window_how=f"the bag's contact-free part before its first contact "
            f"({res.window[0]:g}–{res.window[1]:g} s)",
        )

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
    for w in res.warnings:
        print(f"  warning: {w}")
    levels = " / ".join(f"{v:.3g}" for v in run.calibration.thresholds) + " N·m"
    if recorded:
        print(f"  thresholds {levels}: the recording controller's own (the bag's phri.detector)")
    else:
        print(f"  calibration window {res.window[0]:g}–{res.window[1]:g} s: {res.window_how}")
        print(f"  thresholds {levels}")
    guide = res.gain_guidance
    if guide is not None:
        used = guide.at(res.settings["observer_gain"])
        print(
            f"  observer gain for a {guide.duration:g} s contact: K_I = {guide.chosen:g} 1/s "
            "detects one of "
            + " / ".join(f"{v:.3g}" for v in guide.at(guide.chosen))
            + " N·m"
            + (
                ""
                if used is None
                else f" (at the K_I used, {res.settings['observer_gain']:g}: "
                + " / ".join(f"{v:.3g}" for v in used)
                + " N·m)"
            )
        )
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
    if args.save_profile is not None:
        print(f"  profile written to {saved}")
    return 0
