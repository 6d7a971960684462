"""A robot profile: one TOML file with everything an analysis learnt about a robot, to judge
other logs with (docs/real-data.md#robot-profiles).

It holds the model (the ``[robot]`` table of phri's TOML robot description: lengths, masses,
com, inertias, gravity, rotor_inertia, gear_ratio), how a log's joints map to it (names,
signs, offsets), the joint friction, the motors' torque limits, and the detection settings
calibrated on a log: observer gain, velocity estimate, torque convention, bias, thresholds
and release levels, with their provenance (the log, the window, the date, phri's version, the
model used)::

    [profile]
    format = "phri-profile"
    version = 1

    [robot]
    lengths = [0.3, 0.25]
    masses = [0.9, 0.6]
    ...

    [joints]
    names = ["shoulder", "elbow"]
    signs = [1.0, -1.0]
    offsets = [-1.5708, 0.0]
    torque_limits = [5.0, 5.0]

    [friction]
    viscous = [0.03, 0.02]
    coulomb = [0.06, 0.04]

    [detection]
    observer_gain = 25.0
    velocity = "zero-phase"
    torque = "held"
    bias = [0.001, -0.002]
    thresholds = [0.21, 0.17]
    release = [0.105, 0.085]

    [detection.provenance]
    log = "free_run.csv"
    window = [0.5, 60.0]
    date = "2026-12-25"
    phri_version = "0.1.0"
    model = "identified"

`save_profile` writes one (atomically), `load_profile` reads and validates one; errors name
the file and the key.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import phri
from phri import PhriError
from phri._files import atomic_file, read_toml
from phri._parsing import build

from .robot import PlanarRobot, RobotConfig
from .robot_log import TORQUE_SIGNALS

__all__ = ["PROFILE_FORMAT", "PROFILE_VERSION", "RobotProfile", "load_profile", "save_profile"]

#: The `[profile]` table's format name and version.
PROFILE_FORMAT = "phri-profile"
PROFILE_VERSION = 1

_FRICTION_KEYS = ("viscous", "coulomb", "static", "stribeck_velocity", "smoothing_velocity")
_DETECTION_VECTORS = ("bias", "thresholds", "release")


@dataclass(frozen=True)
class RobotProfile:
    """A robot and its calibrated detection settings (see the module).

    Attributes:
        robot: the model and the map from a log's joints (`PlanarRobot`).
        friction: the joint friction (None: none).
        torque_limits: the motors' limits (N·m, per joint; None: unknown).
        observer_gain: K_I (1/s) the thresholds were calibrated at (None: the analysis'
            default).
        velocity: the velocity estimate they were calibrated with ("zero-phase", "causal",
            "logged").
        torque: the torque convention of the logs ("held", "sampled"; None: each log's own).
        bias, thresholds, release: per joint (N·m); None: not calibrated.
        provenance: where the thresholds come from (log, window, date, phri_version, model).
        source: the file it was read from.
    """

    robot: PlanarRobot
    friction: phri.JointFriction | None = None
    torque_limits: tuple[float, ...] | None = None
    observer_gain: float | None = None
    velocity: str = "zero-phase"
    torque: str | None = None
    bias: tuple[float, ...] | None = None
    thresholds: tuple[float, ...] | None = None
    release: tuple[float, ...] | None = None
    provenance: Mapping[str, Any] = field(default_factory=dict)
    source: str = "profile"

    def __post_init__(self) -> None:
        n, src = self.robot.n, self.source
        if self.friction is not None and int(self.friction.n) != n:
            raise PhriError(f"{src}: friction has {self.friction.n} joints, the robot {n}")
        for name in ("torque_limits", *_DETECTION_VECTORS):
            v = getattr(self, name)
            if v is None:
                continue
            v = tuple(float(x) for x in v)
            if len(v) != n:
                raise PhriError(f"{src}: {name} has {len(v)} entries for {n} joints")
            if not all(math.isfinite(x) or (name == "torque_limits" and x > 0) for x in v):
                raise PhriError(f"{src}: {name} must be finite, got {list(v)}")
            if name != "bias" and not all(x > 0.0 for x in v):
                raise PhriError(f"{src}: {name} must be > 0 (N·m), got {list(v)}")
            object.__setattr__(self, name, v)
        given = [getattr(self, k) is not None for k in ("thresholds", "release")]
        if any(given) and not all(given):
            raise PhriError(f"{src}: detection.thresholds and detection.release go together")
        if self.release is not None and self.thresholds is not None:
            if any(r > t for r, t in zip(self.release, self.thresholds, strict=True)):
                raise PhriError(f"{src}: detection.release must not exceed the thresholds")
        g = self.observer_gain
        if g is not None and not (math.isfinite(g) and g > 0.0):
            raise PhriError(f"{src}: detection.observer_gain must be > 0 (1/s)")
        if self.velocity not in ("zero-phase", "causal", "logged"):
            raise PhriError(f"{src}: detection.velocity: unknown estimate {self.velocity!r}")
        if self.torque is not None and self.torque not in TORQUE_SIGNALS:
            raise PhriError(f'{src}: detection.torque: expected "held" or "sampled"')
        object.__setattr__(self, "provenance", dict(self.provenance))

    @property
    def calibrated(self) -> bool:
        """Whether the profile holds thresholds."""
        return self.thresholds is not None

    @property
    def window(self) -> tuple[float, float]:
        """The calibration window (s) of the provenance ((nan, nan) when unknown)."""
        w = self.provenance.get("window")
        if isinstance(w, Sequence) and len(w) == 2:
            return float(w[0]), float(w[1])
        return math.nan, math.nan

    def provenance_line(self) -> str:
        """The provenance as one sentence."""
        p = self.provenance
        w = self.window
        return (
            f"calibrated on {p.get('log', 'an unnamed log')}, {w[0]:g}–{w[1]:g} s, "
            f"{p.get('date', 'undated')}, phri {p.get('phri_version', '?')}, "
            f"{p.get('model', '?')} model"
        )


# ------------------------------------------------------------------------------------ write
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(v, Sequence):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise PhriError(f"profile: cannot write {type(v).__name__} values")


def _table(name: str, items: Mapping[str, Any]) -> str:
    lines = [f"[{name}]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in items.items() if v is not None]
    return "\n".join(lines) + "\n"


def _floats(v: Any) -> list[float] | None:
    return None if v is None else [float(x) for x in v]


def save_profile(profile: RobotProfile, path: str | os.PathLike) -> Path:
    """Writes `profile` to `path` (TOML, atomically) and returns the path."""
    arm = profile.robot.arm
    robot = {
        "lengths": _floats(arm.lengths),
        "masses": _floats(arm.masses),
        "com": _floats(arm.com),
        "inertias": _floats(arm.inertias),
        "gravity": float(arm.gravity),
        "rotor_inertia": _floats(arm.rotor_inertia),
        "gear_ratio": _floats(arm.gear_ratio),
    }
    joints = {
        "names": list(profile.robot.joint_names) or None,
        "signs": list(profile.robot.signs),
        "offsets": list(profile.robot.offsets),
        "torque_limits": _floats(profile.torque_limits),
    }
    parts = [
        _table("profile", {"format": PROFILE_FORMAT, "version": PROFILE_VERSION}),
        _table("robot", robot),
        _table("joints", joints),
    ]
    f = profile.friction
    if f is not None:
        parts.append(_table("friction", {k: _floats(getattr(f, k)) for k in _FRICTION_KEYS}))
    detection = {
        "observer_gain": profile.observer_gain,
        "velocity": profile.velocity,
        "torque": profile.torque,
        **{k: _floats(getattr(profile, k)) for k in _DETECTION_VECTORS},
    }
    parts.append(_table("detection", detection))
    if profile.provenance:
        parts.append(_table("detection.provenance", profile.provenance))
    text = "\n".join(parts)
    target = Path(path)
    with atomic_file(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return target


# ------------------------------------------------------------------------------------- read
def _section(data: Mapping[str, Any], key: str, src: str, *, required: bool = False) -> dict:
    v = data.get(key)
    if v is None:
        if required:
            raise PhriError(f"{src}: no [{key}] table")
        return {}
    if not isinstance(v, Mapping):
        raise PhriError(f"{src}: {key}: expected a table")
    return dict(v)


def _known(table: Mapping[str, Any], keys: Sequence[str], where: str) -> None:
    for k in table:
        if k not in keys:
            raise PhriError(f"{where}: unknown key {k!r} (expected one of {sorted(keys)})")


def _vector(table: Mapping[str, Any], key: str, where: str) -> tuple[float, ...] | None:
    v = table.get(key)
    if v is None:
        return None
    if not isinstance(v, list) or not all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in v
    ):
        raise PhriError(f"{where}.{key}: expected a list of numbers, got {str(v)[:60]}")
    return tuple(float(x) for x in v)


def load_profile(path: str | os.PathLike) -> RobotProfile:
    """The profile in `path` (see the module), validated; errors name the file and key."""
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise PhriError(f"{p}: no such profile file")
    data = read_toml(p, "robot profile")
    _known(data, ("profile", "robot", "joints", "friction", "detection"), src)
    head = _section(data, "profile", src, required=True)
    if head.get("format") != PROFILE_FORMAT:
        raise PhriError(
            f"{src}: profile.format: expected {PROFILE_FORMAT!r}, got {head.get('format')!r}"
        )
    if head.get("version") != PROFILE_VERSION:
        raise PhriError(
            f"{src}: profile.version: this phri reads version {PROFILE_VERSION}, got "
            f"{head.get('version')!r}"
        )
    try:
        arm = build(RobotConfig, _section(data, "robot", src, required=True), "robot").build()
    except PhriError as exc:
        text = str(exc)
        raise PhriError(
            f"{src}: {text if text.startswith('robot') else 'robot: ' + text}"
        ) from None
    joints = _section(data, "joints", src)
    _known(joints, ("names", "signs", "offsets", "torque_limits"), f"{src}: joints")
    names = joints.get("names") or ()
    if not isinstance(names, list | tuple) or not all(isinstance(x, str) for x in names):
        raise PhriError(f"{src}: joints.names: expected a list of names")
    robot = PlanarRobot(
        arm=arm,
        joint_names=tuple(names),
        signs=_vector(joints, "signs", f"{src}: joints") or (),
        offsets=_vector(joints, "offsets", f"{src}: joints") or (),
        source=src,
    )
    if not all(s in (1.0, -1.0) for s in robot.signs):
        raise PhriError(f"{src}: joints.signs: expected +1 or −1 per joint")
    if not all(math.isfinite(o) for o in robot.offsets):
        raise PhriError(f"{src}: joints.offsets: must be finite (rad)")
    friction = None
    table = _section(data, "friction", src)
    if table:
        _known(table, _FRICTION_KEYS, f"{src}: friction")
        values = {k: _vector(table, k, f"{src}: friction") for k in _FRICTION_KEYS}
        try:
            friction = phri.JointFriction(
                **{k: (list(v) if v is not None else None) for k, v in values.items()},  # type: ignore[arg-type]
            )
        except (PhriError, ValueError, TypeError) as exc:
            raise PhriError(f"{src}: friction: {exc}", field="friction", file=src) from None
    det = _section(data, "detection", src)
    keys = ("observer_gain", "velocity", "torque", *_DETECTION_VECTORS, "provenance")
    _known(det, keys, f"{src}: detection")
    gain = det.get("observer_gain")
    if gain is not None and (isinstance(gain, bool) or not isinstance(gain, (int, float))):
        raise PhriError(f"{src}: detection.observer_gain: expected a number")
    provenance = det.get("provenance", {})
    if not isinstance(provenance, Mapping):
        raise PhriError(f"{src}: detection.provenance: expected a table")
    return RobotProfile(
        robot=robot,
        friction=friction,
        torque_limits=_vector(joints, "torque_limits", f"{src}: joints"),
        observer_gain=None if gain is None else float(gain),
        velocity=str(det.get("velocity", "zero-phase")),
        torque=det.get("torque"),
        bias=_vector(det, "bias", f"{src}: detection"),
        thresholds=_vector(det, "thresholds", f"{src}: detection"),
        release=_vector(det, "release", f"{src}: detection"),
        provenance=provenance,
        source=src,
    )
