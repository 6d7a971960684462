"""`phri sim export SCENARIO --to PATH`: a simulated run written as a robot log (CSV, Parquet
or a ROS 2 bag), so that every analysis example runs without a robot. Uses only `phri.sim`'s
public API (`sim.run`) and `phri.io`'s writers."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from .args import UsageError

__all__ = ["PRESETS", "register"]

#: Scenario names accepted instead of a TOML file, with what they are.
PRESETS = {
    "free-motion": "free motion along the calibration trajectory, 5 s (phri.sim.free_motion)",
    "held-contact": "the arm holds, a hand presses link 1 (phri.sim.held_contact)",
    "obstacle": "the arm moves into a spring-mounted obstacle (phri.sim.obstacle_collision)",
    "sample": "the run of phri's sample log (phri.analysis.sample)",
}


def _digits(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if not 1 <= v <= 17:
        raise argparse.ArgumentTypeError(f"must be from 1 to 17, got {v}")
    return v


def _stamp(text: str) -> int:
    """An argparse type: a time as ns since the Unix epoch, from ISO 8601 or seconds."""
    import datetime as dt
    import math

    try:
        seconds = float(text)
    except ValueError:
        try:
            when = dt.datetime.fromisoformat(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an ISO 8601 time (2026-01-31T12:00:00Z) or seconds since the epoch, "
                f"got {text!r}"
            ) from None
        if when.tzinfo is None:
            when = when.replace(tzinfo=dt.UTC)
        seconds = when.timestamp()
    if not (math.isfinite(seconds) and 0.0 < seconds < 9.2e9):
        raise argparse.ArgumentTypeError(
            f"must be after the Unix epoch (and before 2260), got {text!r}"
        )
    return round(seconds * 1e9)


def register(sub: Any) -> None:
    """Adds `sim export`."""
    sp = sub.add_parser("sim", help="the simulated world: export a run as a robot log")
    ssub = sp.add_subparsers(dest="sim_command", metavar="COMMAND", parser_class=type(sp))
    ep = ssub.add_parser(
        "export",
        help="run a scenario and write its log as CSV, Parquet or a ROS 2 bag",
        description=(
            "Runs SCENARIO (a scenario TOML file, or one of: "
            + "; ".join(f"{k}: {v}" for k, v in PRESETS.items())
            + ") and writes what a robot would log — time, measured q and qd, the applied "
            "(held) torque, the force sensor's contact force, the true contact — to PATH: "
            ".csv (or .csv.gz), .parquet, a ROS 2 bag directory (a path without a suffix) or a "
            "single MCAP file (.mcap). A bag also carries the robot's URDF on "
            "/robot_description, a /tf_static for its base and the wrench in base_link (REP 103 "
            "axes: docs/ros.md)."
        ),
    )
    ep.add_argument("scenario", metavar="SCENARIO", help="a scenario .toml or a preset name")
    ep.add_argument("--to", required=True, metavar="PATH", help="the log to write")
    ep.add_argument(
        "--storage",
        choices=("sqlite3", "mcap"),
        default=None,
        help="ROS 2 bag directory storage (default: sqlite3; a .mcap path is MCAP)",
    )
    ep.add_argument(
        "--stamp",
        type=_stamp,
        default=None,
        metavar="TIME",
        help="bag: the time of the first sample, ISO 8601 (2026-01-31T12:00:00Z; without a zone "
        "UTC) or seconds since the Unix epoch (default: the time of the export)",
    )
    ep.add_argument(
        "--digits",
        type=_digits,
        default=None,
        help="CSV: significant digits of the signals (1–17; the time stays in full; default: "
        "every float in full, exact)",
    )
    ep.set_defaults(func=_cmd_export)
    sp.set_defaults(func=lambda args: _missing(sp))


def _missing(parser: Any) -> int:
    raise UsageError("sim: expected a command (export); see phri sim --help")


def _scenario(name: str) -> Any:
    from phri import PhriError, sim

    if name in PRESETS:
        if name == "sample":
            from phri.analysis.sample import sample_scenario

            return sample_scenario()
        return {
            "free-motion": sim.free_motion,
            "held-contact": sim.held_contact,
            "obstacle": sim.obstacle_collision,
        }[name]()
    path = Path(name)
    if path.suffix != ".toml":
        raise UsageError(f"{name}: expected a scenario .toml file or one of {', '.join(PRESETS)}")
    if not path.is_file():
        raise UsageError(f"{path}: no such scenario file")
    try:
        return sim.Scenario.from_toml(path)
    except PhriError as exc:
        raise UsageError(str(exc)) from None


#: The module each output format needs beyond the core, and its name in messages.
_EXTRA_MODULES = {"parquet": ("pyarrow", "Parquet"), "bag": ("rosbags", "a ROS 2 bag")}


def _require_extra(kind: str, target: Path) -> None:
    """Refuses, before anything runs, an output whose library (the `io` extra) is missing."""
    import importlib.util

    if kind not in _EXTRA_MODULES:
        return
    module, what = _EXTRA_MODULES[kind]
    if importlib.util.find_spec(module) is None:
        raise UsageError(
            f"--to {target}: writing {what} needs {module}, in phri's io extra: "
            f"pip install '.[io]' from a clone, './phri-….whl[io]' from a wheel "
            f"(or write .csv, which needs nothing more)"
        )


def _cmd_export(args: argparse.Namespace) -> int:
    from phri import PhriError, io, sim

    scenario = _scenario(args.scenario)
    target = Path(args.to)
    try:
        # the rule of io.write_log: a name without a dot is a bag directory
        kind = io.log_format(target) if "." in target.name else "bag"
    except PhriError as exc:
        raise UsageError(str(exc)) from None
    single = target.suffix.lower() == ".mcap"
    if single and args.storage == "sqlite3":
        raise UsageError(
            f"--storage sqlite3: {target} is an MCAP file; drop the suffix for sqlite3"
        )
    if kind == "bag" and "." in target.name and not single:
        example = target.with_name(target.name.split(".")[0] or "bag")
        raise UsageError(
            f"--to: {target}: a ROS 2 bag is written to a directory name without a suffix "
            f"(e.g. {example}) or to a single .mcap file, which phri reads back as a bag"
        )
    if args.digits is not None and kind != "csv":
        raise UsageError("--digits: only for CSV")
    if args.stamp is not None and kind != "bag":
        raise UsageError("--stamp: only for a ROS 2 bag")
    _require_extra(kind, target)
    if target.exists():
        raise UsageError(f"{target}: already exists")
    if not target.parent.is_dir():
        raise UsageError(f"{target.parent}: no such directory")
    t0 = time.perf_counter()
    log = io.RobotLog.from_sim(sim.run(scenario), source=scenario.name)
    if kind == "csv":
        io.write_csv(log, target, digits=args.digits, overwrite=False)
    elif kind == "parquet":
        io.write_parquet(log, target, overwrite=False)
    else:
        io.write_bag(
            log,
            target,
            storage="mcap" if single else (args.storage or "sqlite3"),
            arm=scenario.robot.build(),
            start_ns=args.stamp,
            observer_velocity=True,
        )
    print(
        f"phri sim export: {scenario.name}, {len(log)} samples of {log.n} joints "
        f"({log.duration:.3f} s), torque {log.torque}; wrote {target} in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    return 0
