"""The sample log shipped with the package (`phri analyze sample`), and how it was made.

The sample is a simulated lab run of the default robot with paper-like sensors (×4 encoder of
19,200 lines with jitter, a 50 Hz tracking-loop velocity) and no joint friction (with friction,
thresholds calibrated on the arm at rest do not cover the friction of the arm creeping back
after the release: docs/real-data.md shows what to do about it): the arm holds
q = (0, 0.6) rad; from 3 s a hand approaches, presses link 1 at 0.35 m with
10 N for 1.5 s, and withdraws; 2 s of holding follow. Written as CSV with phri's columns and 9
significant digits, gzipped. `sample_scenario` is the run; `write_sample` rewrites the file.
"""

from __future__ import annotations

import dataclasses
import os
from importlib import resources
from pathlib import Path

__all__ = ["SAMPLE_LOG", "SAMPLE_ROBOT", "sample_paths", "sample_scenario", "write_sample"]

#: The file names of the sample log and its robot in `phri/data`.
SAMPLE_LOG = "sample_log.csv.gz"
SAMPLE_ROBOT = "sample_robot.toml"


def sample_paths() -> tuple[Path, Path]:
    """(log, robot): the shipped sample log and the TOML description of its robot."""
    data = resources.files("phri") / "data"
    return Path(str(data / SAMPLE_LOG)), Path(str(data / SAMPLE_ROBOT))


def sample_scenario():  # -> phri.sim.Scenario
    """The simulated run behind the sample log."""
    import phri
    from phri import sim

    scenario = sim.held_contact(force=10.0, sensors="paper", friction="none", hold_time=1.5, seed=1)
    hand = dataclasses.replace(scenario.hand, t_start=3.0)
    done = hand.script_times(phri.PlanarArm.default(), sim.EXPERIMENT_POSE)["done"]
    return scenario.replace(hand=hand, duration=round(done + 2.0, 3), name="sample")


def write_sample(path: str | os.PathLike) -> Path:
    """Runs `sample_scenario` and writes its log as the sample CSV to `path`."""
    from phri import sim
    from phri.io import RobotLog, write_csv

    log = RobotLog.from_sim(sim.run(sample_scenario()), source="sample")
    return write_csv(log, path, digits=9)
