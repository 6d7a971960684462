"""Robot logs from ROS bags, and simulated runs as ROS 2 bags, through the `rosbags` library
(the `io` extra): ROS 1 (``.bag``) and ROS 2 (a bag directory, sqlite3 or MCAP storage, or a
single ``.mcap`` file).

The joints come from a ``sensor_msgs/JointState`` topic, matched by joint name (each message
may list its joints in any order, and list others too): position (rad) is q, velocity (rad/s)
qd, effort (N·m) tau. A ``geometry_msgs/WrenchStamped`` topic gives the measured contact force
(the bag's only one unless one is named), placed by its ``header.frame_id`` with the robot
description (`phri.io.ros_frames`): in the base frame as it is, in a link or tip frame rotated
with the kinematics at the sample's joint angles, any other frame refused. The robot
description is the one given (``robot_description=``) or the bag's ``/robot_description``
(``std_msgs/String``, a URDF, as ROS 2 bags carry it); without one only ``base_link`` is
taken, in the axes of an arm in a vertical plane (phri's plane x, y = the frame's x, z; REP
103, docs/ros.md). A sample's time is its header stamp by default, or the time the bag
received it (``stamp="receive"``), counted from the first sample (the absolute start is kept
as ``meta["t0_ns"]``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import struct
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import phri
from phri import DomainError, PhriError
from phri._files import atomic_dir, atomic_file, bounded

from .robot_log import RobotLog
from .ros_frames import RobotFrames
from .tables import MAX_ROWS
from .urdf_writer import BASE_FRAME, urdf_text

__all__ = ["JOINT_STATE", "WRENCH", "read_bag", "read_robot_description", "write_bag"]

JOINT_STATE = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
WRENCH = ("geometry_msgs/msg/WrenchStamped", "geometry_msgs/WrenchStamped")
STRING = ("std_msgs/msg/String", "std_msgs/String")
#: Where `write_bag` puts the signals.
JOINT_TOPIC = "/joint_states"
WRENCH_TOPIC = "/contact_wrench"
DESCRIPTION_TOPIC = "/robot_description"
TF_STATIC_TOPIC = "/tf_static"
#: The fixed frame `write_bag`'s ``/tf_static`` places the arm's base in (at its origin).
WORLD_FRAME = "world"
_TORQUE_KEY = "phri.torque"
#: Custom metadata: the contact-free part before the first contact ("start end", s from the
#: first sample), and whether the JointState velocity is the one the online observer used.
_FREE_KEY = "phri.contact_free_s"
_VELOCITY_KEY = "phri.velocity"
#: The levels the recording controller's detector judged with (JSON, `detector_levels`).
_DETECTOR_KEY = "phri.detector"
#: phri's plane x and y in a base frame without a robot description (rows; an arm in a
#: vertical plane, REP 103: x forward, z up).
DEFAULT_PLANE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
#: The frame bags written by phri before it followed REP 103 label their wrench with: its x and
#: y are phri's plane x and y (read so, unless the robot description has a link of that name).
LEGACY_PLANE_FRAME = "base"


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise PhriError(
            "reading or writing ROS bags needs rosbags: pip install 'phri[io]'"
        ) from None
    from rosbags import highlevel, rosbag2, typesys

    return highlevel, rosbag2, typesys


def _stamp(msg: Any, received: int, stamp: str) -> int:
    """The time of a message (ns)."""
    if stamp == "receive":
        return int(received)
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def _custom(reader: Any, path: Path) -> dict[str, str]:
    """A ROS 2 bag's custom metadata (where `write_bag` states the torque convention): from
    its metadata.yaml, or for a single MCAP file from the ``rosbag2`` metadata record that
    rosbag2 (and `write_bag`) put in it."""
    for r in getattr(reader, "readers", ()):
        custom = getattr(getattr(getattr(r, "storage", None), "metadata", None), "custom", None)
        if isinstance(custom, dict):
            return {str(k): str(v) for k, v in custom.items()}
    if path.is_file() and path.suffix.lower() == ".mcap":
        return _mcap_custom(path)
    return {}


_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MCAP_METADATA = 0x0C
_MCAP_FOOTER = 0x02


def _mcap_custom(path: Path) -> dict[str, str]:
    """The ``custom_data`` of the ``rosbag2`` metadata record of an MCAP file ({} without
    one). Walks the file's top-level records (op, length, body), reading only the metadata."""
    from ruamel.yaml import YAML

    def text(buf: bytes, at: int) -> tuple[str, int]:
        (n,) = struct.unpack_from("<I", buf, at)
        return buf[at + 4 : at + 4 + n].decode("utf-8"), at + 4 + n

    with path.open("rb") as f:
        if f.read(8) != _MCAP_MAGIC:
            return {}
        while True:
            head = f.read(9)
            if len(head) < 9:
                return {}
            op, length = head[0], struct.unpack("<Q", head[1:])[0]
            if op == _MCAP_FOOTER:
                return {}
            if op != _MCAP_METADATA:
                f.seek(length, os.SEEK_CUR)
                continue
            body = f.read(length)
            name, at = text(body, 0)
            if name != "rosbag2":
                continue
            (size,) = struct.unpack_from("<I", body, at)
            at, end, entries = at + 4, at + 4 + size, {}
            while at < end:
                key, at = text(body, at)
                entries[key], at = text(body, at)
            info = YAML(typ="safe").load(entries.get("serialized_metadata", "")) or {}
            custom = info.get("custom_data") if isinstance(info, dict) else None
            return {str(k): str(v) for k, v in (custom or {}).items()}


def read_bag(
    path: str | os.PathLike,
    *,
    joints: Sequence[str] | None = None,
    topic: str | None = None,
    force_topic: str | None = None,
    torque: str | None = None,
    stamp: str = "header",
    robot_description: str | None = None,
) -> RobotLog:
    """A robot log from a ROS 1 or ROS 2 bag (needs rosbags: ``pip install 'phri[io]'``).

    Args:
        path: a ROS 1 ``.bag`` file or a ROS 2 bag directory (sqlite3 or MCAP).
        joints: the joint names, in the arm's order (a URDF robot knows them); default: the
            names of the first message, in its order.
        topic: the JointState topic; default: the bag's only one.
        force_topic: the WrenchStamped topic with the measured contact force; default: the
            bag's only one (none when it has none). Each joint sample takes the latest wrench
            at or before it, placed by its frame (see the module).
        torque: "held" or "sampled" (what an effort sample means), when the bag does not say.
        stamp: "header" (the message's header stamp) or "receive" (the bag's time).
        robot_description: the URDF (text) that places the wrench's frame; default the
            bag's ``/robot_description``.
    """
    p = Path(path)
    if stamp not in ("header", "receive"):
        raise PhriError(f'stamp: expected "header" or "receive", got {stamp!r}')
    if joints is not None:
        joints = [str(j) for j in joints]
        twice = sorted({j for j in joints if joints.count(j) > 1})
        if twice:
            raise PhriError(f"joints: {bounded(repr(twice), 200)} given twice")
    with _opened(p) as reader:
        return _read_open(reader, p, joints, topic, force_topic, torque, stamp, robot_description)


def read_robot_description(path: str | os.PathLike) -> str | None:
    """The robot description (URDF text) on a bag's ``/robot_description`` (its last
    message), or None when the bag has none."""
    p = Path(path)
    with _opened(p) as reader:
        return _description(reader, str(p))


@contextlib.contextmanager
def _opened(p: Path) -> Iterator[Any]:
    """An open `rosbags` reader of the bag at `p`; every failure of rosbags inside the block
    becomes a `PhriError` naming the bag."""
    highlevel, _, typesys = _rosbags()
    source = str(p)
    if not p.exists():
        raise PhriError(f"{source}: no such bag")
    # a FIFO or a device (the bag, or a file in its directory) would block the reader
    members = list(p.iterdir()) if p.is_dir() else [p]
    odd = [m for m in members if not (m.is_file() or m.is_dir())]
    if odd:
        raise PhriError(f"{odd[0]}: not a regular file; refusing to read it as a bag")
    if (p.is_dir() and any(p.glob("*.db3"))) or p.suffix.lower() == ".db3":
        _check_uri_safe(p.absolute(), "read")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    try:
        reader = highlevel.AnyReader([p], default_typestore=store)
        reader.open()
    except MemoryError:
        raise DomainError(f"{source}: out of memory opening the bag") from None
    except Exception as exc:  # rosbags raises its own AnyReaderError, ReaderError, ...
        raise PhriError(f"{source}: cannot read the bag ({_why(exc)})") from None
    try:
        yield reader
    except PhriError:
        raise
    except MemoryError:
        raise DomainError(f"{source}: out of memory reading the bag") from None
    except Exception as exc:  # a damaged chunk, a bad CRC, a message of another definition
        raise PhriError(f"{source}: cannot read the bag ({_why(exc)})") from None
    finally:
        with contextlib.suppress(Exception):
            reader.close()


def _description(reader: Any, source: str) -> str | None:
    cons = [c for c in reader.connections if c.topic == DESCRIPTION_TOPIC and c.msgtype in STRING]
    text = None
    if not cons:  # (rosbags reads every topic for an empty list)
        return None
    for con, _, raw in reader.messages(connections=cons):
        text = str(reader.deserialize(raw, con.msgtype).data)
    return text


#: Characters SQLite's URI syntax gives a meaning to: rosbags opens a bag's .db3 as
#: ``file:<path>`` without escaping them, so such a path would open another file.
_URI_CHARACTERS = "?#%"


def _check_uri_safe(path: Path, doing: str) -> None:
    bad = sorted({c for c in str(path) if c in _URI_CHARACTERS})
    if bad:
        raise PhriError(
            f"{path}: cannot {doing} an sqlite3 bag whose path contains {' '.join(bad)} (the "
            "bag library would open another file); rename it, or use --storage mcap"
        )


def _why(exc: BaseException) -> str:
    return bounded(f"{type(exc).__name__}: {exc}", 300)


def _read_open(
    reader: Any,
    path: Path,
    joints: Sequence[str] | None,
    topic: str | None,
    force_topic: str | None,
    torque: str | None,
    stamp: str,
    description: str | None = None,
) -> RobotLog:
    """`read_bag` once the bag is open (every failure of rosbags is wrapped by the caller)."""
    source = str(path)
    conns = reader.connections
    states = [c for c in conns if c.msgtype in JOINT_STATE]
    listing = bounded(", ".join(f"{c.topic} [{c.msgtype}]" for c in conns), 300) or "none"
    if topic is not None:
        states = [c for c in states if c.topic == topic]
        if not states:
            raise PhriError(
                f"{source}: no sensor_msgs/JointState topic {topic!r} (topics: {listing})"
            )
    if not states:
        raise PhriError(f"{source}: no sensor_msgs/JointState topic (topics: {listing})")
    names = {c.topic for c in states}
    if len(names) > 1:
        raise PhriError(
            f"{source}: several JointState topics ({', '.join(sorted(names))}): choose one "
            "with topic="
        )
    state_topic = states[0].topic
    t_ns: list[int] = []
    rows: dict[str, list[np.ndarray]] = {"q": [], "qd": [], "tau": []}
    order: list[str] | None = list(joints) if joints is not None else None
    has_velocity = True
    for k, (con, received, raw) in enumerate(reader.messages(connections=states)):
        msg = reader.deserialize(raw, con.msgtype)
        msg_names = [str(s) for s in msg.name]
        if order is None:
            order = msg_names
        where = {name: i for i, name in enumerate(msg_names)}
        if len(where) != len(msg_names):
            twice = sorted({j for j in msg_names if msg_names.count(j) > 1})
            raise PhriError(
                f"{source}: topic {state_topic}, message {k}: joint "
                f"{bounded(repr(twice), 200)} listed twice"
            )
        if k >= MAX_ROWS:
            raise DomainError(
                f"{source}: topic {state_topic} has more than {MAX_ROWS} messages (the cap)"
            )
        missing = [j for j in order if j not in where]
        if missing:
            raise PhriError(
                f"{source}: topic {state_topic}, message {k}: no joint {missing[0]!r} "
                f"(it lists {msg_names})"
            )
        idx = [where[j] for j in order]
        pos, vel, eff = (
            np.asarray(a, dtype=np.float64) for a in (msg.position, msg.velocity, msg.effort)
        )
        for field, a in (("position", pos), ("effort", eff)):
            if len(a) != len(msg_names):
                raise PhriError(
                    f"{source}: topic {state_topic}, message {k}: {len(a)} {field} values "
                    f"for {len(msg_names)} joints"
                )
        if len(vel) != len(msg_names):
            has_velocity = False
        t_ns.append(_stamp(msg, received, stamp))
        rows["q"].append(pos[idx])
        rows["tau"].append(eff[idx])
        rows["qd"].append(vel[idx] if len(vel) == len(msg_names) else np.zeros(len(idx)))
    if not t_ns:
        raise PhriError(f"{source}: topic {state_topic} has no messages")
    if stamp == "header" and not any(t_ns):
        raise PhriError(
            f"{source}: topic {state_topic}: every header stamp is zero; read it with "
            'stamp="receive" (the bag\'s time)'
        )
    wrenches = [c for c in conns if c.msgtype in WRENCH]
    if force_topic is not None:
        wrenches = [c for c in conns if c.topic == force_topic]
        if not wrenches or wrenches[0].msgtype not in WRENCH:
            raise PhriError(
                f"{source}: no geometry_msgs/WrenchStamped topic {force_topic!r} "
                f"(topics: {listing})"
            )
    elif len({c.topic for c in wrenches}) > 1:
        raise PhriError(
            f"{source}: several WrenchStamped topics "
            f"({', '.join(sorted({c.topic for c in wrenches}))}): choose one with force_topic="
        )
    force = None
    if wrenches:
        force_topic = wrenches[0].topic
        force = _wrench(
            reader, wrenches, source, force_topic, t_ns, rows["q"], order, stamp, description
        )
    custom = _custom(reader, path)
    t = (np.asarray(t_ns, dtype=np.int64) - t_ns[0]) * 1e-9
    meta: dict[str, Any] = {"topic": state_topic, "force_topic": force_topic, "t0_ns": t_ns[0]}
    free = custom.get(_FREE_KEY, "").split()
    with contextlib.suppress(ValueError):
        a, b = (float(v) for v in free)
        if 0.0 <= a < b and math.isfinite(b):
            meta["contact_free"] = [a, b]
    if custom.get(_VELOCITY_KEY) == "observer" and has_velocity:
        meta["velocity"] = "logged"
    if _DETECTOR_KEY in custom:
        meta["detector"] = detector_levels(custom[_DETECTOR_KEY], len(order or ()) or None, source)
    stated = torque or custom.get(_TORQUE_KEY)
    cols = {
        "t": [
            f"{state_topic} header.stamp" if stamp == "header" else f"{state_topic} receive time"
        ],
        "q": [f"{state_topic} position[{j}]" for j in order or ()],
        "qd": [f"{state_topic} velocity[{j}]" for j in order or ()],
        "tau": [f"{state_topic} effort[{j}]" for j in order or ()],
    }
    if force is not None:
        cols["force"] = [f"{force_topic} wrench.force (plane x)", f"{force_topic} (plane y)"]
    return RobotLog(
        t=t,
        q=np.asarray(rows["q"]),
        qd=np.asarray(rows["qd"]) if has_velocity else None,
        tau=np.asarray(rows["tau"]),
        torque=stated,
        force=force,
        joint_names=tuple(order or ()),
        source=source,
        columns=cols,
        meta=meta,
    )


def _wrench(
    reader: Any,
    cons: list[Any],
    source: str,
    topic: str,
    t_ns: list[int],
    q_rows: list[np.ndarray],
    joints: Sequence[str] | None,
    stamp: str,
    description: str | None,
) -> np.ndarray:
    """The force in phri's plane (T, 2) at the joint samples: the latest wrench at or before
    each, placed by its frame (see the module)."""
    w_t, w_f, w_frame = [], [], []
    for con, received, raw in reader.messages(connections=cons):
        msg = reader.deserialize(raw, con.msgtype)
        w_t.append(_stamp(msg, received, stamp))
        f = msg.wrench.force
        w_f.append((float(f.x), float(f.y), float(f.z)))
        w_frame.append(str(msg.header.frame_id))
    t = np.asarray(t_ns)
    out = np.zeros((len(t), 2))
    if not w_t:
        return out
    order = np.argsort(np.asarray(w_t), kind="stable")
    w_tt = np.asarray(w_t)[order]
    forces = np.asarray(w_f)[order]
    frames = np.asarray(w_frame, dtype=object)[order]
    k = np.searchsorted(w_tt, t, side="right") - 1
    ok = k >= 0
    where = f"{source}: topic {topic}"
    robot = None
    if description is not None:
        robot = RobotFrames(description, source="robot_description")
    elif (text := _description(reader, source)) is not None:
        robot = RobotFrames(text, source=f"{source} {DESCRIPTION_TOPIC}")
    q = np.asarray(q_rows)
    for frame in sorted(set(frames[k[ok]].tolist())):
        sel = ok.copy()
        sel[ok] = frames[k[ok]] == frame
        f3 = forces[k[sel]]
        if frame == LEGACY_PLANE_FRAME and (robot is None or frame not in robot.links):
            out[sel] = f3[:, :2]
        elif robot is not None:
            out[sel] = robot.to_plane(frame, f3, q[sel], joints or (), topic=where)
        elif frame == BASE_FRAME:
            out[sel] = f3 @ DEFAULT_PLANE.T
        else:
            raise PhriError(
                f"{where}: the wrench is in frame {frame!r}, and the bag has no "
                f"{DESCRIPTION_TOPIC} to place it; without one phri takes {BASE_FRAME!r} only"
            )
    return out


def write_bag(
    log: RobotLog,
    path: str | os.PathLike,
    *,
    storage: str | None = None,
    joints: Sequence[str] | None = None,
    arm: phri.PlanarArm | None = None,
    start_ns: int | None = None,
    observer_velocity: bool = False,
) -> Path:
    """Writes `log` as a ROS 2 bag: a directory (storage "sqlite3", the default, or "mcap"),
    or for a path ending in ``.mcap`` a single MCAP file.

    The bag holds a JointState per sample on ``/joint_states`` (joints named `joints`, default
    the log's or ``joint0`` …) and, with a measured force, a WrenchStamped on
    ``/contact_wrench`` in the base frame ``base_link`` (phri's plane in REP 103 axes, docs/
    ros.md); with `arm`, the robot's URDF (`phri.io.urdf_writer`) on ``/robot_description``;
    always a ``/tf_static`` placing ``base_link`` at the origin of ``world``. Messages are
    stamped from `start_ns` (ns since the Unix epoch; default the log's own start,
    ``meta["t0_ns"]``, else the time of writing) plus the sample time. The torque convention
    goes into the bag's custom metadata (``phri.torque``), and so does, when the log knows its
    contacts, the contact-free part before the first one (``phri.contact_free_s``: `read_bag`
    gives it as ``meta["contact_free"]``, the default calibration window of `phri analyze`);
    `observer_velocity` states that the log's qd is the velocity the online observer used
    (``phri.velocity``, read as ``meta["velocity"] = "logged"``)."""
    _, rosbag2, typesys = _rosbags()
    p = Path(path)
    single = p.suffix.lower() == ".mcap"
    if storage is None:
        storage = "mcap" if single else "sqlite3"
    plugins = {"sqlite3": rosbag2.StoragePlugin.SQLITE3, "mcap": rosbag2.StoragePlugin.MCAP}
    if storage not in plugins:
        raise PhriError(f'storage: expected "sqlite3" or "mcap", got {storage!r}')
    if single and storage != "mcap":
        raise PhriError(f"{p}: a .mcap file is MCAP storage, not {storage}")
    if p.exists():
        raise PhriError(f"{p}: already exists (a ROS 2 bag is a new file or directory)")
    if storage == "sqlite3":
        _check_uri_safe(p.absolute(), "write")
    names = list(joints or log.joint_names or [f"joint{i}" for i in range(log.n)])
    if len(names) != log.n:
        raise PhriError(f"joints: {len(names)} names for {log.n} joints")
    twice = sorted({j for j in names if names.count(j) > 1})
    if twice:
        raise PhriError(f"joints: {bounded(repr(twice), 200)} given twice")
    if arm is not None and int(arm.n) != log.n:
        raise PhriError(f"arm: {int(arm.n)} joints for a log of {log.n}")
    if start_ns is None:
        known = log.meta.get("t0_ns")
        start_ns = int(known) if isinstance(known, int) and known > 0 else time.time_ns()
    t_ns = int(start_ns) + np.round((log.t - log.t[0]) * 1e9).astype(np.int64)
    if not (0 < int(start_ns) and int(t_ns[-1]) < 2**63):
        raise PhriError(f"start_ns: must be > 0 ns since the epoch, got {start_ns}")
    description = urdf_text(arm, joint_names=names) if arm is not None else None
    plane = (
        RobotFrames(description, source="urdf_text").plane
        if description is not None
        else DEFAULT_PLANE
    )
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    types = store.types
    joint_state = types["sensor_msgs/msg/JointState"]
    header = types["std_msgs/msg/Header"]
    stamp_t = types["builtin_interfaces/msg/Time"]
    wrench_stamped = types["geometry_msgs/msg/WrenchStamped"]
    wrench = types["geometry_msgs/msg/Wrench"]
    vector = types["geometry_msgs/msg/Vector3"]

    def head(ns: int, frame: str = "") -> Any:
        return header(
            stamp=stamp_t(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame
        )

    force3 = None if log.force is None else np.asarray(log.force) @ plane
    qd = log.qd if log.qd is not None else None

    def write(bag: Path) -> None:
        with rosbag2.Writer(bag, version=9, storage_plugin=plugins[storage]) as writer:
            if log.torque is not None:
                writer.set_custom_data(_TORQUE_KEY, log.torque)
            free = _free_part(log)
            if free is not None:
                writer.set_custom_data(_FREE_KEY, f"{free[0]!r} {free[1]!r}")
            if observer_velocity and log.qd is not None:
                writer.set_custom_data(_VELOCITY_KEY, "observer")
            if log.meta.get("detector") is not None:
                levels = detector_levels(log.meta["detector"], log.n, "log.meta")
                writer.set_custom_data(_DETECTOR_KEY, json.dumps(levels, allow_nan=False))
            t0 = int(t_ns[0])
            _write_static(writer, store, head(t0, WORLD_FRAME), t0, description)
            js = writer.add_connection(JOINT_TOPIC, joint_state.__msgtype__, typestore=store)
            ws = None
            if force3 is not None:
                ws = writer.add_connection(
                    WRENCH_TOPIC, wrench_stamped.__msgtype__, typestore=store
                )
            for k, ns in enumerate(t_ns.tolist()):
                msg = joint_state(
                    header=head(ns),
                    name=names,
                    position=np.ascontiguousarray(log.q[k]),
                    velocity=np.ascontiguousarray(qd[k]) if qd is not None else np.zeros(0),
                    effort=np.ascontiguousarray(log.tau[k]),
                )
                writer.write(js, ns, store.serialize_cdr(msg, joint_state.__msgtype__))
                if ws is not None and force3 is not None:
                    fx, fy, fz = (float(v) for v in force3[k])
                    w = wrench_stamped(
                        header=head(ns, BASE_FRAME),
                        wrench=wrench(
                            force=vector(x=fx, y=fy, z=fz),
                            torque=vector(x=0.0, y=0.0, z=0.0),
                        ),
                    )
                    writer.write(ws, ns, store.serialize_cdr(w, wrench_stamped.__msgtype__))

    try:
        if single:
            # rosbags writes a directory; its one storage file becomes the bag, renamed into
            # place by atomic_file (which never replaces a file that appeared meanwhile)
            with atomic_file(p, overwrite=False) as out:
                holder = Path(
                    tempfile.mkdtemp(dir=p.parent, prefix=f".{p.name}.", suffix=".partial")
                )
                try:
                    write(holder / p.stem)
                    (file,) = (holder / p.stem).glob("*.mcap")
                    os.replace(file, out)
                finally:
                    shutil.rmtree(holder, ignore_errors=True)
        else:
            with atomic_dir(p) as tmp:
                write(tmp)
    except PhriError:
        raise
    except Exception as exc:  # rosbags' WriterError, OSError
        raise PhriError(f"{p}: cannot write the bag ({exc})") from None
    return p


def detector_levels(value: Any, n: int | None, source: str) -> dict[str, Any]:
    """The recording controller's detection levels (``phri.detector``: JSON text or a mapping
    with ``residual``, ``observer_gain`` (1/s), ``threshold`` and ``release`` (N·m, one per
    joint, 0 < release ≤ threshold) and ``release_delay`` (s, ≥ 0)), checked; a PhriError
    naming `source` and the field otherwise."""
    where = f"{source}: {_DETECTOR_KEY}"
    if isinstance(value, str):
        try:
            value = json.loads(bounded(value, 4096))
        except ValueError:
            raise PhriError(f"{where}: not JSON") from None
    if not isinstance(value, dict):
        raise PhriError(f"{where}: expected a JSON object")
    residual = value.get("residual")
    if not isinstance(residual, str) or len(residual) > 40:
        raise PhriError(f"{where}.residual: expected a residual name")
    out: dict[str, Any] = {"residual": residual}
    for key in ("observer_gain", "threshold", "release"):
        v = value.get(key)
        ok = isinstance(v, list) and v and all(isinstance(x, (int, float)) for x in v)
        arr = np.asarray(v, dtype=np.float64) if ok else None
        if arr is None or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
            raise PhriError(f"{where}.{key}: expected a list of finite numbers > 0")
        if n is not None and len(arr) != n:
            raise PhriError(f"{where}.{key}: {len(arr)} values for {n} joints")
        out[key] = arr.tolist()
    if len({len(out[k]) for k in ("observer_gain", "threshold", "release")}) != 1:
        raise PhriError(f"{where}: observer_gain, threshold and release differ in length")
    if any(r > t for r, t in zip(out["release"], out["threshold"], strict=True)):
        raise PhriError(f"{where}.release: above the threshold")
    delay = value.get("release_delay", 0.0)
    if not isinstance(delay, (int, float)) or not math.isfinite(delay) or delay < 0.0:
        raise PhriError(f"{where}.release_delay: expected a finite number >= 0")
    out["release_delay"] = float(delay)
    return out


def _free_part(log: RobotLog) -> tuple[float, float] | None:
    """The contact-free part before the log's first contact (s from its first sample), when
    the log knows its contacts and starts free of them."""
    contact = log.contact
    if contact is None or not contact.any() or contact[0]:
        return None
    k = int(np.argmax(contact))
    return 0.0, float(log.t[k] - log.t[0])


def _latched_qos() -> list[Any]:
    """The QoS of a latched topic (reliable, transient local, the last message kept), as
    ``/tf_static`` and ``/robot_description`` are published: a player offers them so."""
    from rosbags import interfaces as i

    zero = i.QosTime(0, 0)
    return [
        i.Qos(
            history=i.QosHistory.KEEP_LAST,
            depth=1,
            reliability=i.QosReliability.RELIABLE,
            durability=i.QosDurability.TRANSIENT_LOCAL,
            deadline=zero,
            lifespan=zero,
            liveliness=i.QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False,
        )
    ]


def _write_static(writer: Any, store: Any, head: Any, ns: int, description: str | None) -> None:
    """The latched topics at the start of a bag: ``/tf_static`` (the base at the origin of
    the world frame) and, with one, the robot description."""
    types = store.types
    latched = _latched_qos()
    tf_message = types["tf2_msgs/msg/TFMessage"]
    transform_stamped = types["geometry_msgs/msg/TransformStamped"]
    transform = types["geometry_msgs/msg/Transform"]
    vector = types["geometry_msgs/msg/Vector3"]
    quaternion = types["geometry_msgs/msg/Quaternion"]
    tf = tf_message(
        transforms=[
            transform_stamped(
                header=head,
                child_frame_id=BASE_FRAME,
                transform=transform(
                    translation=vector(x=0.0, y=0.0, z=0.0),
                    rotation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                ),
            )
        ]
    )
    con = writer.add_connection(
        TF_STATIC_TOPIC, tf_message.__msgtype__, typestore=store, offered_qos_profiles=latched
    )
    writer.write(con, ns, store.serialize_cdr(tf, tf_message.__msgtype__))
    if description is not None:
        string = types["std_msgs/msg/String"]
        con = writer.add_connection(
            DESCRIPTION_TOPIC, string.__msgtype__, typestore=store, offered_qos_profiles=latched
        )
        writer.write(con, ns, store.serialize_cdr(string(data=description), string.__msgtype__))
