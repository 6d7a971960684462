"""The one validated log of a robot run that every reader produces and `phri.analysis` reads.

A `RobotLog` holds the joint signals of a recorded run — time t (s), positions q (rad),
velocities qd (rad/s, optional), joint torques tau (N·m) with what a torque sample means
(`torque`: "held" or "sampled", docs/residuals.md) — and, when the run knows it, the measured
contact force (N, base frame) and the true contact (link, distance along it). Construction
validates everything and names the file and the column (or topic) of the first problem:
mismatched lengths, time that does not strictly increase, NaN or infinite samples.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from phri import DomainError, PhriError

__all__ = ["FORCE_NOISE_SIGMA", "MAX_TIME", "TORQUE_SIGNALS", "RobotLog"]

#: The largest magnitude of a sample time (s): about 31,700 years, far beyond any recording,
#: small enough that every duration and period derived from the times stays finite.
MAX_TIME = 1e12

#: A measured force counts as contact this many robust deviations above its median (N).
FORCE_NOISE_SIGMA = 8.0

#: What a torque sample can mean (docs/residuals.md): applied over the period that follows it
#: (a command) or the value of a continuous signal at its instant (a measurement).
TORQUE_SIGNALS = ("held", "sampled")


def _rows(indices: np.ndarray, limit: int = 3) -> str:
    """`indices` (0-based rows) as "rows 4, 9, 17 (and 2 more)"."""
    shown = ", ".join(str(int(i)) for i in indices[:limit])
    more = f" (and {len(indices) - limit} more)" if len(indices) > limit else ""
    return f"row{'s' if len(indices) > 1 else ''} {shown}{more}"


@dataclass(frozen=True, eq=False)
class RobotLog:
    """A recorded run of an n-joint planar arm, validated at construction.

    Attributes:
        t: sample times (s), shape (T,), strictly increasing, T ≥ 2.
        q: joint positions (rad), (T, n).
        qd: joint velocities (rad/s), (T, n); None when the log has none.
        tau: joint torques (N·m), (T, n), in the sense of q (the torque a motor applies).
        torque: "held" (tau[k] applied from t[k] to t[k+1]: a commanded torque) or "sampled"
            (tau[k] measured at t[k]); None when the file does not say (then the analysis must
            be told).
        force: measured contact force (N, base frame), (T, 2); None when not measured.
        contact_link: the link in contact (−1: none), (T,) int; None when unknown.
        contact_distance: the contact point along that link (m), (T,); None when unknown.
        joint_names: the joints' names in the order of the columns (may be empty).
        source: the file the log was read from (named in every error).
        columns: for each signal ("t", "q", "qd", "tau", "force", ...), the names of the
            columns (or fields) it came from, per joint; named in the errors.
        meta: anything else the file said (JSON-ready).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    tau: np.ndarray
    torque: str | None = None
    force: np.ndarray | None = None
    contact_link: np.ndarray | None = None
    contact_distance: np.ndarray | None = None
    joint_names: tuple[str, ...] = ()
    source: str = "log"
    columns: Mapping[str, Sequence[str]] = field(default_factory=dict)
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        src = self.source
        arrays: dict[str, Any] = {}
        for name in ("t", "q", "qd", "tau", "force", "contact_distance"):
            v = getattr(self, name)
            if v is None:
                continue
            try:
                a = np.ascontiguousarray(v, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise PhriError(f"{src}: {self._label(name)} is not numeric ({exc})") from None
            arrays[name] = a
        if "t" not in arrays or "q" not in arrays or "tau" not in arrays:
            missing = [k for k in ("t", "q", "tau") if k not in arrays]
            raise PhriError(f"{src}: the log has no {', '.join(missing)}")
        t, q = arrays["t"], arrays["q"]
        if t.ndim != 1:
            raise PhriError(f"{src}: {self._label('t')} must be one value per sample")
        if q.ndim != 2 or q.shape[1] < 1:
            raise PhriError(f"{src}: {self._label('q')} must be a (T, n) array, got {q.shape}")
        steps, n = q.shape
        if steps < 2:
            raise PhriError(f"{src}: the log has {steps} sample(s); at least 2 are needed")
        expected = {
            "t": (steps,),
            "qd": (steps, n),
            "tau": (steps, n),
            "force": (steps, 2),
            "contact_distance": (steps,),
        }
        for name, a in arrays.items():
            if name == "q":
                continue
            want = expected[name]
            if a.shape != want:
                what = "samples" if a.ndim and a.shape[0] != steps else "columns"
                raise PhriError(
                    f"{src}: {self._label(name)} has shape {a.shape}, expected {want} "
                    f"({what} do not match q: {steps} samples of {n} joints)"
                )
        link = None
        if self.contact_link is not None:
            link = np.asarray(self.contact_link)
            if link.shape != (steps,) or not np.issubdtype(link.dtype, np.number):
                raise PhriError(f"{src}: {self._label('contact_link')} must be (T,) integers")
            if np.any(~np.isfinite(link.astype(np.float64))) or np.any(link != np.round(link)):
                raise PhriError(f"{src}: {self._label('contact_link')} must be whole numbers")
            link = link.astype(np.int64)
            if np.any(link < -1) or np.any(link >= n):
                raise PhriError(
                    f"{src}: {self._label('contact_link')} must be −1 (none) or a link 0..{n - 1}"
                )
        for name, a in arrays.items():
            bad = ~np.isfinite(a)
            if bad.any():
                per_col = bad if a.ndim == 2 else bad[:, None]
                j = int(np.argmax(per_col.any(axis=0)))
                rows = np.flatnonzero(per_col[:, j])
                kind = "NaN" if np.isnan(a).any() else "infinite"
                raise PhriError(
                    f"{src}: {self._label(name, j)} is {kind} at {_rows(rows)}: drop or fill "
                    "those rows before the analysis"
                )
        big = np.abs(t) > MAX_TIME
        if big.any():
            k = int(np.argmax(big))
            raise DomainError(
                f"{src}: time ({self._label('t')}) is {float(t[k]):.6g} s at row {k}; times "
                f"must be within ±{MAX_TIME:g} s (is the time unit right?)"
            )
        steps_t = np.diff(t)
        if np.any(steps_t <= 0.0):
            k = int(np.argmax(steps_t <= 0.0)) + 1
            direction = "goes backwards" if steps_t[k - 1] < 0 else "repeats"
            raise PhriError(
                f"{src}: time ({self._label('t')}) {direction} at row {k}: "
                f"{float(t[k])!r} s after {float(t[k - 1])!r} s (it must strictly increase)"
            )
        if self.torque is not None and self.torque not in TORQUE_SIGNALS:
            raise PhriError(f'{src}: torque: expected "held" or "sampled", got {self.torque!r}')
        if self.joint_names and len(self.joint_names) != n:
            raise PhriError(
                f"{src}: {len(self.joint_names)} joint names for {n} joints: {self.joint_names}"
            )
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if link is not None:
            link.setflags(write=False)
            object.__setattr__(self, "contact_link", link)
        object.__setattr__(self, "joint_names", tuple(str(s) for s in self.joint_names))
        object.__setattr__(self, "columns", {k: tuple(v) for k, v in self.columns.items()})
        object.__setattr__(self, "meta", dict(self.meta))

    def _label(self, name: str, joint: int | None = None) -> str:
        """The column a signal (or one joint of it) came from, for error messages."""
        cols = self.columns.get(name) if isinstance(self.columns, Mapping) else None
        if cols:
            if joint is not None and joint < len(cols):
                return f"column {cols[joint]!r}"
            return "column " + ", ".join(repr(c) for c in cols)
        return name if joint is None else f"{name}[:, {joint}]"

    # ------------------------------------------------------------------------------ access
    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """t[-1] − t[0] (s)."""
        return float(self.t[-1] - self.t[0])

    @property
    def period(self) -> float:
        """The median sampling period (s)."""
        return float(np.median(np.diff(self.t)))

    @property
    def contact(self) -> np.ndarray | None:
        """Whether the arm is in contact at each sample, (T,) bool: from `contact_link` when
        known, else from a measured force above its noise (`force_floor`); None when the log
        knows neither."""
        if self.contact_link is not None:
            return np.asarray(self.contact_link) >= 0
        if self.force is not None:
            return np.hypot(self.force[:, 0], self.force[:, 1]) > self.force_floor
        return None

    @property
    def force_floor(self) -> float:
        """The force magnitude (N) above which the measured force means contact: the level off
        contact (the median magnitude of the quietest tenth of the samples) plus
        `FORCE_NOISE_SIGMA` times the noise (per axis, 1.4826 × the median absolute deviation
        of the sample-to-sample steps over √2, a contact force being smooth at the sampling
        rate), at least 1e-9 N. A sensor reading exact zeros off contact gets 1e-9 N; a noisy
        one its noise band, however much of the log is in contact (a tenth of it free
        suffices). NaN without a force."""
        if self.force is None:
            return math.nan
        f = np.hypot(self.force[:, 0], self.force[:, 1])
        if len(f) < 2:
            return 1e-9
        quiet = f[f <= np.quantile(f, 0.1)]
        steps = np.diff(self.force, axis=0)
        mad = np.median(np.abs(steps - np.median(steps, axis=0)), axis=0)
        sigma = float(np.hypot(*(1.4826 * mad / math.sqrt(2.0))))
        return max(1e-9, float(np.median(quiet)) + FORCE_NOISE_SIGMA * sigma)

    def __repr__(self) -> str:
        return (
            f"RobotLog({len(self)} samples × {self.n} joints, {self.duration:.3f} s, "
            f"torque={self.torque!r}, source={self.source!r})"
        )

    # --------------------------------------------------------------------------- conversions
    @classmethod
    def from_sim(cls, log: Any, *, source: str = "simulation") -> RobotLog:
        """The robot's view of a `phri.sim` run: the time, the measured q and qd, the torque the
        motors applied (held over each 1 ms period, as the loop applies it), the force sensor's
        contact force and the true contact link and distance."""
        meta = {
            "scenario": log.meta.get("scenario", {}).get("name"),
            "dt": log.meta.get("dt"),
            "friction": log.meta.get("friction"),
            # the levels the online detector judged with (phri.sim.loop.controller_levels)
            "detector": log.meta.get("detector"),
        }
        return cls(
            t=log.time,
            q=log.q_meas,
            qd=log.qd_meas,
            tau=log.tau_applied,
            torque="held",
            force=log.contact_force,
            contact_link=log.contact_link,
            contact_distance=np.where(log.contact_link >= 0, log.contact_distance, 0.0),
            source=source,
            meta=meta,
        )

    def window(self, start: float, end: float) -> np.ndarray:
        """A (T,) bool mask of the samples with start ≤ t < end (s)."""
        return (self.t >= start) & (self.t < end)
