"""Robot logs from ROS bags, and simulated runs as ROS 2 bags, through the `rosbags` library
(the `io` extra): ROS 1 (``.bag``) and ROS 2 (a bag directory, sqlite3 or MCAP storage).

The joints come from a ``sensor_msgs/JointState`` topic, matched by joint name (each message
may list its joints in any order, and list others too): position (rad) is q, velocity (rad/s)
qd, effort (N·m) tau. An optional ``geometry_msgs/WrenchStamped`` topic gives the measured
contact force (its x and y, N). A sample's time is its header stamp by default, or the time
the bag received it (``stamp="receive"``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from phri import DomainError, PhriError
from phri._files import atomic_dir, bounded

from .robot_log import RobotLog
from .tables import MAX_ROWS

__all__ = ["JOINT_STATE", "WRENCH", "read_bag", "write_bag"]

JOINT_STATE = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
WRENCH = ("geometry_msgs/msg/WrenchStamped", "geometry_msgs/WrenchStamped")
#: Where `write_bag` puts the signals.
JOINT_TOPIC = "/joint_states"
WRENCH_TOPIC = "/contact_wrench"
_TORQUE_KEY = "phri.torque"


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


def _custom(reader: Any) -> dict[str, str]:
    """A ROS 2 bag's custom metadata (where `write_bag` states the torque convention)."""
    for r in getattr(reader, "readers", ()):
        custom = getattr(getattr(getattr(r, "storage", None), "metadata", None), "custom", None)
        if isinstance(custom, dict):
            return {str(k): str(v) for k, v in custom.items()}
    return {}


def read_bag(
    path: str | os.PathLike,
    *,
    joints: Sequence[str] | None = None,
    topic: str | None = None,
    force_topic: str | None = None,
    torque: str | None = None,
    stamp: str = "header",
) -> RobotLog:
    """A robot log from a ROS 1 or ROS 2 bag (needs rosbags: ``pip install 'phri[io]'``).

    Args:
        path: a ROS 1 ``.bag`` file or a ROS 2 bag directory (sqlite3 or MCAP).
        joints: the joint names, in the arm's order (a URDF robot knows them); default: the
            names of the first message, in its order.
        topic: the JointState topic; default: the bag's only one.
        force_topic: a WrenchStamped topic with the measured contact force (optional; each
            joint sample takes the latest wrench at or before it).
        torque: "held" or "sampled" (what an effort sample means), when the bag does not say.
        stamp: "header" (the message's header stamp) or "receive" (the bag's time).
    """
    highlevel, _, typesys = _rosbags()
    p = Path(path)
    source = str(p)
    if stamp not in ("header", "receive"):
        raise PhriError(f'stamp: expected "header" or "receive", got {stamp!r}')
    if not p.exists():
        raise PhriError(f"{source}: no such bag")
    # a FIFO or a device (the bag, or a file in its directory) would block the reader
    members = list(p.iterdir()) if p.is_dir() else [p]
    odd = [m for m in members if not (m.is_file() or m.is_dir())]
    if odd:
        raise PhriError(f"{odd[0]}: not a regular file; refusing to read it as a bag")
    if p.is_dir() and any(p.glob("*.db3")):
        _check_uri_safe(p.absolute(), "read")
    if joints is not None:
        joints = [str(j) for j in joints]
        twice = sorted({j for j in joints if joints.count(j) > 1})
        if twice:
            raise PhriError(f"joints: {bounded(repr(twice), 200)} given twice")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    try:
        reader = highlevel.AnyReader([p], default_typestore=store)
        reader.open()
    except MemoryError:
        raise DomainError(f"{source}: out of memory opening the bag") from None
    except Exception as exc:  # rosbags raises its own AnyReaderError, ReaderError, ...
        raise PhriError(f"{source}: cannot read the bag ({_why(exc)})") from None
    try:
        return _read_open(reader, source, joints, topic, force_topic, torque, stamp)
    except PhriError:
        raise
    except MemoryError:
        raise DomainError(f"{source}: out of memory reading the bag") from None
    except Exception as exc:  # a damaged chunk, a bad CRC, a message of another definition
        raise PhriError(f"{source}: cannot read the bag ({_why(exc)})") from None
    finally:
        with contextlib.suppress(Exception):
            reader.close()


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
    source: str,
    joints: Sequence[str] | None,
    topic: str | None,
    force_topic: str | None,
    torque: str | None,
    stamp: str,
) -> RobotLog:
    """`read_bag` once the bag is open (every failure of rosbags is wrapped by the caller)."""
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
    force = None
    if force_topic is not None:
        wrenches = [c for c in conns if c.topic == force_topic]
        if not wrenches or wrenches[0].msgtype not in WRENCH:
            raise PhriError(
                f"{source}: no geometry_msgs/WrenchStamped topic {force_topic!r} "
                f"(topics: {listing})"
            )
        w_t, w_f = [], []
        for con, received, raw in reader.messages(connections=wrenches):
            msg = reader.deserialize(raw, con.msgtype)
            w_t.append(_stamp(msg, received, stamp))
            w_f.append((float(msg.wrench.force.x), float(msg.wrench.force.y)))
        force = _latest(np.asarray(t_ns), np.asarray(w_t), np.asarray(w_f))
    custom = _custom(reader)
    t = (np.asarray(t_ns, dtype=np.int64) - t_ns[0]) * 1e-9
    stated = torque or custom.get(_TORQUE_KEY)
    cols = {
        "t": [
            f"{state_topic} header.stamp" if stamp == "header" else f"{state_topic} receive time"
        ],
        "q": [f"{state_topic} position[{j}]" for j in order or ()],
        "qd": [f"{state_topic} velocity[{j}]" for j in order or ()],
        "tau": [f"{state_topic} effort[{j}]" for j in order or ()],
    }
    if force_topic is not None:
        cols["force"] = [f"{force_topic} wrench.force.x", f"{force_topic} wrench.force.y"]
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
        meta={"topic": state_topic, "t0_ns": int(t_ns[0])},
    )


def _latest(t: np.ndarray, t_w: np.ndarray, f_w: np.ndarray) -> np.ndarray:
    """For each time of `t`, the wrench of the latest `t_w` at or before it (zeros before the
    first)."""
    order = np.argsort(t_w, kind="stable")
    t_w, f_w = t_w[order], f_w[order]
    k = np.searchsorted(t_w, t, side="right") - 1
    out = np.zeros((len(t), 2))
    ok = k >= 0
    out[ok] = f_w[k[ok]]
    return out


def write_bag(
    log: RobotLog,
    path: str | os.PathLike,
    *,
    storage: str = "sqlite3",
    joints: Sequence[str] | None = None,
) -> Path:
    """Writes `log` as a ROS 2 bag directory (storage "sqlite3" or "mcap"): a JointState per
    sample on ``/joint_states`` (stamped with the sample time; joints named `joints`, default
    ``joint0`` …) and, with a measured force, a WrenchStamped on ``/contact_wrench``. The torque
    convention goes into the bag's custom metadata (``phri.torque``)."""
    _, rosbag2, typesys = _rosbags()
    p = Path(path)
    plugins = {"sqlite3": rosbag2.StoragePlugin.SQLITE3, "mcap": rosbag2.StoragePlugin.MCAP}
    if storage not in plugins:
        raise PhriError(f'storage: expected "sqlite3" or "mcap", got {storage!r}')
    if p.exists():
        raise PhriError(f"{p}: already exists (a ROS 2 bag is a new directory)")
    if storage == "sqlite3":
        _check_uri_safe(p.absolute(), "write")
    names = list(joints or log.joint_names or [f"joint{i}" for i in range(log.n)])
    if len(names) != log.n:
        raise PhriError(f"joints: {len(names)} names for {log.n} joints")
    twice = sorted({j for j in names if names.count(j) > 1})
    if twice:
        raise PhriError(f"joints: {bounded(repr(twice), 200)} given twice")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    joint_state = store.types["sensor_msgs/msg/JointState"]
    header = store.types["std_msgs/msg/Header"]
    stamp_t = store.types["builtin_interfaces/msg/Time"]
    wrench_stamped = store.types["geometry_msgs/msg/WrenchStamped"]
    wrench = store.types["geometry_msgs/msg/Wrench"]
    vector = store.types["geometry_msgs/msg/Vector3"]
    t_ns = np.round((log.t - log.t[0]) * 1e9).astype(np.int64)
    qd = log.qd if log.qd is not None else None
    try:
        with (
            atomic_dir(p) as tmp,
            rosbag2.Writer(tmp, version=9, storage_plugin=plugins[storage]) as writer,
        ):
            if log.torque is not None:
                writer.set_custom_data(_TORQUE_KEY, log.torque)
            js = writer.add_connection(JOINT_TOPIC, joint_state.__msgtype__, typestore=store)
            ws = None
            if log.force is not None:
                ws = writer.add_connection(
                    WRENCH_TOPIC, wrench_stamped.__msgtype__, typestore=store
                )
            for k, ns in enumerate(t_ns.tolist()):
                h = header(
                    stamp=stamp_t(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                    frame_id="base",
                )
                msg = joint_state(
                    header=h,
                    name=names,
                    position=np.ascontiguousarray(log.q[k]),
                    velocity=np.ascontiguousarray(qd[k]) if qd is not None else np.zeros(0),
                    effort=np.ascontiguousarray(log.tau[k]),
                )
                writer.write(js, ns, store.serialize_cdr(msg, joint_state.__msgtype__))
                if ws is not None:
                    fx, fy = (float(v) for v in log.force[k])
                    w = wrench_stamped(
                        header=h,
                        wrench=wrench(
                            force=vector(x=fx, y=fy, z=0.0), torque=vector(x=0.0, y=0.0, z=0.0)
                        ),
                    )
                    writer.write(ws, ns, store.serialize_cdr(w, wrench_stamped.__msgtype__))
    except PhriError:
        raise
    except Exception as exc:  # rosbags' WriterError, OSError
        raise PhriError(f"{p}: cannot write the bag ({exc})") from None
    return p
