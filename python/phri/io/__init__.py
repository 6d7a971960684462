"""File formats.

* The log of a run (`Log`, `save`, `load`: one `.npz` with the signals and their JSON
  metadata; `Log` is `phri.Log`, defined with its format in `phri._log` on the core's floor),
  results as JSON (`jsonable`) and JSON read from a user's file (`read_json`).
* Recorded robot runs: every reader returns one validated `RobotLog` (t, q, qd, tau, the torque
  convention, optionally the measured contact force and the true contact). `read_csv` and
  `read_parquet` map columns with a `ColumnMap` (names or indices, units, motor currents,
  joint order); `read_bag` reads ROS 1 and ROS 2 bags (sqlite3 or MCAP) by joint name;
  `read_log` picks the reader from the path. `write_csv`, `write_parquet`, `write_bag` write a
  `RobotLog` (`RobotLog.from_sim` turns a simulated run into one).
* Robots: `load_robot` reads a URDF (a chain of parallel revolute joints) or phri's TOML robot
  description into a `PlanarRobot` (the arm and how the log's joints map to it);
  `robot_from_description` reads URDF text (a bag's ``/robot_description``, see
  `read_robot_description`), `urdf_text` writes an arm's URDF, `RobotFrames` places a wrench
  given in a URDF frame (docs/ros.md).
  `save_profile` and `load_profile` write and read a `RobotProfile` (the model, friction,
  limits and calibrated thresholds with their provenance).

Parquet and bags need the `io` extra (``pip install 'phri[io]'``: pyarrow, rosbags).
"""

from phri._log import FORMAT, FORMAT_VERSION, MAX_LOG_BYTES, Log, load, save

from .columns import ColumnMap
from .jsonable import jsonable, read_json
from .profile import RobotProfile, load_profile, save_profile
from .readers import log_format, read_log, write_log
from .robot import PlanarRobot, load_robot, robot_from_toml
from .robot_log import TORQUE_SIGNALS, RobotLog
from .ros_frames import RobotFrames, robot_from_description
from .rosbag import detector_levels, read_bag, read_robot_description, write_bag
from .tables import read_csv, read_parquet, write_csv, write_parquet
from .urdf import robot_from_urdf
from .urdf_writer import urdf_text

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_LOG_BYTES",
    "TORQUE_SIGNALS",
    "ColumnMap",
    "Log",
    "PlanarRobot",
    "RobotFrames",
    "RobotLog",
    "RobotProfile",
    "detector_levels",
    "jsonable",
    "load",
    "load_profile",
    "load_robot",
    "log_format",
    "read_bag",
    "read_csv",
    "read_json",
    "read_log",
    "read_parquet",
    "read_robot_description",
    "robot_from_description",
    "robot_from_toml",
    "robot_from_urdf",
    "save",
    "save_profile",
    "urdf_text",
    "write_bag",
    "write_csv",
    "write_log",
    "write_parquet",
]
