"""Offline analysis of logged runs: residuals replayed from the sensors, detection and contact
estimation re-run on them, the time windows of a press, and the calibration of thresholds.

Everything here reads only what the controller could see (measured q and qd, the torque the
motors applied) and runs phri's Rust code on it (`phri.replay_observer`,
`phri.CollisionDetector`, `phri.ContactEstimator`). Replaying is faithful when the residual
being replayed does not act on the run: with no reaction (Experiment 1, free motion) the
control law does not depend on any residual, so one world run serves every residual.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import phri
from phri import PhriError, sim

from .setups import PAPER_GAIN, Setup, residual_specs

__all__ = [
    "Calibration",
    "ContactTrack",
    "Detection",
    "PressWindows",
    "Validation",
    "calibrate",
    "detect",
    "estimate_contact",
    "press_windows",
    "validate",
]

#: A threshold is this factor times the largest |residual| without contact (docs/calibration.md).
THRESHOLD_FACTOR = 1.25
#: The release level (hysteresis) as a fraction of the threshold.
RELEASE_FRACTION = 0.5
#: Start-up of a run that begins in motion, left out of the false-detection count (s).
STARTUP = 0.5
#: The calibration's runs draw their noise from `seed + CALIBRATION_SEED_OFFSET`, the validation
#: run from `seed + 1` and the experiments from `seed`: three independent draws.
CALIBRATION_SEED_OFFSET = 1000
#: The static holds of the calibration (rad): spread over the workspace, none at the experiment
#: pose (0, 0.6), so that the pre-contact hold of the experiments is data the calibration never
#: saw (at rest a quantized joint toggles between two counts, in a pattern set by where the pose
#: falls between counts).
CALIBRATION_POSES: tuple[tuple[float, float], ...] = (
    (0.3, 0.9),
    (-0.4, 1.4),
    (0.7, 0.35),
    (-0.8, 2.0),
)


# ===================================================================================== detection
@dataclass
class Detection:
    """Offline detection on one residual (docs/detection.md) with `phri.CollisionDetector`.

    Attributes:
        threshold, release: per-joint levels (N·m).
        active: (T,) bool, collision in progress after each tick.
        link: (T,) int, the isolated link (−1: none).
        onsets: tick indices at which a detection started (rising edges).
    """

    threshold: np.ndarray
    release: np.ndarray
    active: np.ndarray
    link: np.ndarray
    onsets: np.ndarray

    def count(self, start: int = 0, stop: int | None = None) -> int:
        """Detections that started in ticks [start, stop)."""
        o = self.onsets
        return int(
            np.count_nonzero((o >= start) & (o < (len(self.active) if stop is None else stop)))
        )

    def first_after(self, tick: int) -> int | None:
        """The first detection onset at or after `tick` (a tick index), or None."""
        later = self.onsets[self.onsets >= tick]
        return int(later[0]) if later.size else None


def detect(r: np.ndarray, threshold: np.ndarray, release: np.ndarray | None = None) -> Detection:
    """Runs `phri.CollisionDetector(threshold, release)` over a (T, n) residual log (N·m).

    `release` defaults to `RELEASE_FRACTION` × `threshold`."""
    thr = np.asarray(threshold, dtype=np.float64)
    rel = RELEASE_FRACTION * thr if release is None else np.asarray(release, dtype=np.float64)
    det = phri.CollisionDetector(thr, release=rel)
    t = r.shape[0]
    active = np.zeros(t, dtype=bool)
    link = np.full(t, -1, dtype=np.int64)
    update = det.update
    for k, row in enumerate(np.asarray(r, dtype=np.float64)):
        if update(row):
            active[k] = True
            lk = det.link
            link[k] = -1 if lk is None else lk
    rising = np.flatnonzero(active & ~np.concatenate(([False], active[:-1])))
    return Detection(thr, rel, active, link, rising)


# ============================================================================ contact estimation
@dataclass
class ContactTrack:
    """The contact estimate of every tick (docs/contact-estimation.md), from
    `phri.ContactEstimator`.

    Attributes:
        method: "adaptive" or "direct".
        force: (T, 2) base-frame force (N); zero while no contact is being estimated.
        normal_force: (T,) force along the link normal y_k (N).
        distance: (T,) contact point distance along the link (m); NaN while not estimated.
        point: (T, 2) the estimated contact point in the base frame (m); NaN while not
            estimated.
        moment: (T,) moment about the point the estimate is computed at (N·m): the estimated
            point (adaptive) or the joint of the link (direct).
        valid: (T,) bool.
    """

    method: str
    force: np.ndarray
    normal_force: np.ndarray
    distance: np.ndarray
    point: np.ndarray
    moment: np.ndarray
    valid: np.ndarray

    @property
    def force_magnitude(self) -> np.ndarray:
        """|F| (N), (T,)."""
        return np.hypot(self.force[:, 0], self.force[:, 1])


def estimate_contact(
    arm: phri.PlanarArm,
    q: np.ndarray,
    r: np.ndarray,
    link: np.ndarray,
    *,
    method: str = "adaptive",
    gain: float = 10.0,
    dt: float = 0.001,
    min_force: float = 0.5,
    law: str = "ratio",
) -> ContactTrack:
    """Runs `phri.ContactEstimator` over a log: measured `q` (T, n) in rad, residual `r` (T, n)
    in N·m, and the colliding `link` (T,) per tick (−1: no contact; the adaptive point restarts
    at each new contact, as in the controller). `gain` k_a (1/s), `dt` (s), `min_force` (N);
    `law` the adaptive point's update, "ratio" (the paper's eq. 23) or "normalised"
    (docs/contact-estimation.md)."""
    est = phri.ContactEstimator(arm, method=method, gain=gain, dt=dt, min_force=min_force, law=law)
    t = q.shape[0]
    force = np.zeros((t, 2))
    normal = np.zeros(t)
    dist = np.full(t, np.nan)
    point = np.full((t, 2), np.nan)
    moment = np.zeros(t)
    valid = np.zeros(t, dtype=bool)
    update = est.update
    q = np.asarray(q, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    for k in range(t):
        lk = int(link[k])
        e = update(q[k], r[k], None if lk < 0 else lk)
        if lk < 0:
            continue
        force[k] = e.force
        normal[k] = e.normal_force
        dist[k] = e.distance
        point[k] = e.point
        moment[k] = e.moment
        valid[k] = e.valid
    return ContactTrack(method, force, normal, dist, point, moment, valid)


# ======================================================================================= windows
@dataclass(frozen=True)
class PressWindows:
    """Tick indices of one hand press (from the force sensor and the hand script).

    Attributes:
        onset: first tick with the hand touching the arm.
        contact_end: one past the last tick the hand touched the arm.
        hold_start, hold_end: the hand's hold phase [hold_start, hold_end).
        settled: `hold_start` + the settle time (the steady part of the hold starts here).
        end: start of the last 100 ms of the hold.
        release: first tick of the hand's release phase.
    """

    onset: int
    contact_end: int
    hold_start: int
    hold_end: int
    settled: int
    end: int
    release: int

    @property
    def hold(self) -> slice:
        """The steady hold [settled, hold_end)."""
        return slice(self.settled, self.hold_end)

    @property
    def contact(self) -> slice:
        """The whole contact [onset, contact_end)."""
        return slice(self.onset, self.contact_end)

    @property
    def final(self) -> slice:
        """The last 100 ms of the hold."""
        return slice(self.end, self.hold_end)


def press_windows(log: sim.Log, *, settle: float = 0.5, final: float = 0.1) -> PressWindows:
    """The windows of the first hand press in `log` (see `PressWindows`); `settle` and `final`
    in s. Raises PhriError if the hand never touched the arm or never held."""
    dt = float(log.meta["dt"])
    touching = np.asarray(log.contact_link) >= 0
    if not touching.any():
        raise PhriError(
            "log: the hand never touched the arm (no contact in the force sensor)", arg="log"
        )
    onset = int(np.argmax(touching))
    phase = np.asarray(log.hand_phase)
    hold = np.flatnonzero(phase == sim.PHASES.index("hold"))
    if hold.size == 0:
        raise PhriError("log: the hand never reached its hold phase", arg="log")
    hold_start, hold_end = int(hold[0]), int(hold[-1]) + 1
    contact_end = int(np.flatnonzero(touching)[-1]) + 1
    settled = min(hold_start + round(settle / dt), hold_end - 1)
    end = max(hold_end - round(final / dt), settled)
    rel = np.flatnonzero(phase >= sim.PHASES.index("release"))
    release = int(rel[0]) if rel.size else len(phase)
    return PressWindows(onset, contact_end, hold_start, hold_end, settled, end, release)


# =================================================================================== calibration
@dataclass
class Calibration:
    """Detection thresholds of one setup (docs/calibration.md, see `calibrate`): per residual key
    (N·m, per joint); `log` is the free-motion run of `duration_s` (s); `set_by_hold[key]` says per
    joint whether a static hold, not the free motion, set the threshold; `seed` is the noise seed
    of the calibration's runs, `hold_poses` (rad) and `hold_duration_s` (s) its static holds."""

    setup: Setup
    duration_s: float
    observer_gains: tuple[float, ...]
    thresholds: dict[str, np.ndarray]
    log: sim.Log
    set_by_hold: dict[str, np.ndarray]
    seed: int = 0
    hold_poses: tuple[tuple[float, ...], ...] = ()
    hold_duration_s: float = 0.0

    def release(self, key: str) -> np.ndarray:
        """The release levels for residual `key` (N·m)."""
        return RELEASE_FRACTION * self.thresholds[key]


def _free_run(
    setup: Setup, duration: float, trajectory: str | sim.TrajectoryConfig, seed: int, name: str
) -> sim.Log:
    sc = sim.free_motion(
        duration,
        sensors=setup.sensors,
        friction=setup.friction,
        residual="error",
        trajectory=trajectory,
        seed=seed,
        threshold=1e9,
    )
    return sim.run(sc.replace(name=f"{name} {setup.name}"), progress=False)


def calibrate(
    setup: Setup,
    *,
    duration: float = 60.0,
    hold_duration: float = 5.0,
    observer_gains: Sequence[float] = (PAPER_GAIN, 50.0),
    seed: int = 0,
    hold_poses: Sequence[Sequence[float]] = CALIBRATION_POSES,
) -> Calibration:
    """Calibrates the thresholds of every residual of `setup` with `phri.sim.calibrate_thresholds`
    (docs/calibration.md): `THRESHOLD_FACTOR` × the largest |residual| per joint over a
    free-motion run of `duration` (s) on the calibration trajectory (`phri.sim.free_motion`) and
    over static holds of `hold_duration` (s) at `hold_poses` (rad; by default
    `CALIBRATION_POSES`, none at the experiment pose) without contact (at rest a quantized joint
    toggles between two counts, and the velocity pulses of those toggles are larger than
    anything the moving arm shows). Every run draws its noise from
    `seed + CALIBRATION_SEED_OFFSET`, independent of the experiments' (`seed`) and the
    validation's (`seed + 1`). The momentum residuals are replayed on the same runs. The first
    `STARTUP` s of each run are left out: the free motion starts moving, and the velocity
    estimate needs a few ticks to settle (with the low-pass velocity the K_I = 200 residual
    reaches ~135 N·m there)."""
    free = sim.free_motion(
        duration,
        sensors=setup.sensors,
        friction=setup.friction,
        residual="error",
        trajectory="calibration",
        seed=seed + CALIBRATION_SEED_OFFSET,
        threshold=1e9,
    ).replace(name=f"calibration {setup.name}")
    cal = sim.calibrate_thresholds(
        free,
        factor=THRESHOLD_FACTOR,
        residuals=residual_specs(tuple(observer_gains)),
        hold_poses=[tuple(float(v) for v in p) for p in hold_poses],
        hold_duration=hold_duration,
        skip=STARTUP,
        mismatch=(),
    )
    moving, *holds = cal.peaks
    return Calibration(
        setup,
        float(duration),
        tuple(float(g) for g in observer_gains),
        cal.thresholds,
        cal.log,
        {k: np.max([h[k] for h in holds], axis=0) >= moving[k] for k in moving}
        if holds
        else {k: np.zeros_like(v, dtype=bool) for k, v in moving.items()},
        seed + CALIBRATION_SEED_OFFSET,
        tuple(tuple(float(v) for v in p) for p in hold_poses),
        float(hold_duration),
    )


@dataclass
class Validation:
    """False detections of every residual at `calibration`'s thresholds over a free-motion run
    on a different trajectory and jitter seed (`duration_s` s); `residuals` holds each residual
    of that run, (T, n) in N·m, keyed like the thresholds."""

    setup: Setup
    duration_s: float
    false_detections: dict[str, int]
    peak_ratio: dict[str, np.ndarray]
    log: sim.Log
    residuals: dict[str, np.ndarray]


def validate(calibration: Calibration, *, duration: float = 60.0, seed: int = 1) -> Validation:
    """Counts detections (all false: there is no contact) of each residual over a free-motion
    run on the validation trajectory, after its first `STARTUP` s (the run starts in motion and
    the velocity estimate and observer need a few ticks to settle); `peak_ratio` is max|r| /
    threshold per joint over the same part."""
    setup = calibration.setup
    log = _free_run(setup, duration, "validation", seed, "validation")
    arm = sim.RobotConfig().build()
    res = sim.replay_residuals(arm, log, residual_specs(calibration.observer_gains))
    skip = round(STARTUP / float(log.meta["dt"]))
    false: dict[str, int] = {}
    ratio: dict[str, np.ndarray] = {}
    for k, r in res.items():
        thr = calibration.thresholds[k]
        false[k] = detect(r, thr, calibration.release(k)).count(skip)
        ratio[k] = np.max(np.abs(r[skip:]), axis=0) / thr
    return Validation(setup, float(duration), false, ratio, log, res)
