"""Monte Carlo evaluation: N randomized, seeded scenarios in parallel, one table row per run.

Each run index i draws its scenario from its own generator (`numpy.random.SeedSequence`
(spec.seed, i)), so a row depends only on (spec, i): rows are identical whichever process,
machine or order runs them. Three kinds of runs (`SweepSpec.kinds`):

- ``collision``: a `phri.collisions.CollisionCase` — body part (hand, lower arm, chest, head),
  link, point, approach speed, how far the task goes into the part (the force level of a
  collision), free or clamped, reaction;
- ``press``: a hand pressing the second link with a force, no reaction (the paper's
  experiment 1), for the force and contact-point estimation errors;
- ``free``: free motion without a person, for false alarms.

Every run also draws the sensors ("ideal", "x4", "paper": encoder quantization, jitter),
joint friction ("none", "lugre") and the model mismatch (mass, inertia and centre of mass of each
simulated link within ±`mismatch` of the model). The detection thresholds of a run are the
SPEC §7 calibration for its sensors and friction: `threshold_factor` × the peak residual of a
5 s free-motion run on the calibration trajectory and of static holds, taken over the two
mismatch extremes (computed once per sweep, `calibrate`, and stored beside the results).

Execution (`run_sweep`): local processes by default (`concurrent.futures.ProcessPoolExecutor`),
or a Dask distributed cluster (`scheduler="tcp://host:8786"`). At most a few runs per worker
are in flight, and each finished row is appended to the CSV file at once (flushed), so memory
stays flat however large N is and no per-run log is kept unless `log_dir` is given. An
interrupted sweep (Ctrl-C, a killed worker or a killed sweep) keeps every finished row;
`resume=True` runs only the missing indices. A worker that dies is replaced and its run
retried. The settings of a sweep live in ``<file>.meta.json`` next to the table. Local
workers are started with the "spawn" method (no fork of a process with threads): a script that
calls `run_sweep` must guard its top level with ``if __name__ == "__main__":``.

`summarize` reads a results file into the report (detection delay distribution, false alarms
per hour of free motion, force error %, point error (cm), isolation accuracy, ISO/TS 15066 pass
rate per reaction, the ROC of detection over threshold scale); `format_summary` prints it;
`plot_summary` draws it (matplotlib, imported there only).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import json
import math
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from phri import PhriError

__all__ = [
    "ROW_FIELDS",
    "SweepResult",
    "SweepSpec",
    "calibrate",
    "format_summary",
    "plot_summary",
    "read_rows",
    "run_index",
    "run_sweep",
    "sample",
    "stored_spec",
    "summarize",
    "write_report",
]

_META_FORMAT = "phri.sweep"
_META_VERSION = 1


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep draws from. Ranges are (low, high), drawn uniformly.

    Attributes:
        n: number of runs (indices 0 … n−1).
        seed: base seed; run i uses SeedSequence((seed, i)).
        kinds: (kind, probability) of "collision", "press", "free".
        reactions: reactions drawn for every run (`phri.collisions.REACTIONS`).
        parts: body parts of the collisions (`phri.collisions.BODY_PARTS`).
        speed_m_s: approach speed of a collision (m/s).
        depth_m: how far a collision's task goes into the part (m): its force level.
        clamp_probability: chance a collision's part is backed by a wall.
        press_force_n: force of a press (N).
        sensors, friction: presets drawn per run (phri.sim names).
        mismatch: relative model mismatch of each simulated link's mass, inertia and centre of
            mass, drawn in [1 − mismatch, 1 + mismatch].
        residual: "momentum" or "error".
        threshold_factor: the SPEC §7 calibration factor.
        detector: extra `phri.Controller` detector settings for every run, as (name, value)
            pairs: ``contact_threshold`` (N·m, the flag-only level), ``threshold_velocity_gain``
            (N·m·s/rad), ``bias_window`` (s).
        quick: shorter runs (for smoke tests and memory checks).
    """

    n: int = 1000
    seed: int = 0
    kinds: tuple[tuple[str, float], ...] = (("collision", 0.6), ("press", 0.25), ("free", 0.15))
    reactions: tuple[str, ...] = ("none", "stop", "impedance", "strategy", "reflex")
    parts: tuple[str, ...] = ("hand", "lower_arm", "chest", "head")
    speed_m_s: tuple[float, float] = (0.1, 0.5)
    depth_m: tuple[float, float] = (0.02, 0.1)
    clamp_probability: float = 0.25
    press_force_n: tuple[float, float] = (5.0, 20.0)
    sensors: tuple[str, ...] = ("ideal", "x4", "paper")
    friction: tuple[str, ...] = ("none", "lugre")
    mismatch: float = 0.05
    residual: str = "momentum"
    threshold_factor: float = 1.25
    detector: tuple[tuple[str, Any], ...] = ()
    quick: bool = False

    def validate(self) -> SweepSpec:
        """Checks every field; raises `phri.PhriError` naming the first bad one. Returns self."""
        from phri.collisions import BODY_PARTS, REACTIONS

        if not isinstance(self.n, int) or self.n < 1:
            raise PhriError(f"n: must be an integer ≥ 1, got {self.n!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise PhriError(f"seed: must be an integer ≥ 0, got {self.seed!r}")
        names = [k for k, _ in self.kinds]
        for k, p in self.kinds:
            if k not in ("collision", "press", "free"):
                raise PhriError(f"kinds: unknown kind {k!r}; expected collision, press or free")
            if not (math.isfinite(p) and p >= 0.0):
                raise PhriError(f"kinds: probability of {k} must be ≥ 0, got {p}")
        if len(set(names)) != len(names) or sum(p for _, p in self.kinds) <= 0.0:
            raise PhriError(f"kinds: need distinct kinds with a positive total, got {self.kinds}")
        for r in self.reactions:
            if r not in REACTIONS:
                raise PhriError(f"reactions: unknown reaction {r!r}; expected {list(REACTIONS)}")
        for p in self.parts:
            if p not in BODY_PARTS:
                raise PhriError(f"parts: unknown body part {p!r}; expected {list(BODY_PARTS)}")
        if not self.reactions or not self.parts or not self.sensors or not self.friction:
            raise PhriError("reactions, parts, sensors, friction: each needs at least one entry")
        for name in ("speed_m_s", "depth_m", "press_force_n"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
                raise PhriError(f"{name}: need 0 < low ≤ high, got {(lo, hi)}")
        if not 0.0 <= self.clamp_probability <= 1.0:
            raise PhriError(f"clamp_probability: must be in [0, 1], got {self.clamp_probability}")
        for s in self.sensors:
            if s not in ("ideal", "x4", "x1", "paper"):
                raise PhriError(f"sensors: unknown preset {s!r}; expected ideal, x4, x1, paper")
        for f in self.friction:
            if f not in ("none", "lugre", "viscous_coulomb"):
                raise PhriError(f"friction: unknown preset {f!r}")
        if not (math.isfinite(self.mismatch) and 0.0 <= self.mismatch < 0.5):
            raise PhriError(f"mismatch: must be in [0, 0.5), got {self.mismatch}")
        if self.residual not in ("momentum", "error"):
            raise PhriError(f"residual: must be 'momentum' or 'error', got {self.residual!r}")
        if not (math.isfinite(self.threshold_factor) and self.threshold_factor > 0.0):
            raise PhriError(f"threshold_factor: must be > 0, got {self.threshold_factor}")
        for pair in self.detector:
            if len(pair) != 2 or not isinstance(pair[0], str):
                raise PhriError(f"detector: expected (name, value) pairs, got {pair!r}")
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples as lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSpec:
        """The spec of `to_dict` (lists back to tuples); unknown keys raise PhriError."""
        names = {f.name for f in dataclasses.fields(cls)}
        extra = sorted(set(data) - names)
        if extra:
            raise PhriError(f"sweep settings: unknown field(s) {extra}")

        def tup(v: Any) -> Any:
            return tuple(tup(x) for x in v) if isinstance(v, list) else v

        return cls(**{k: tup(v) for k, v in data.items()}).validate()


# ================================================================================== sampling
#: Columns of the results table, in order.
ROW_FIELDS = (
    "index",
    "status",
    "error",
    "kind",
    "reaction",
    "part",
    "region",
    "clamped",
    "link",
    "distance_m",
    "elbow_rad",
    "speed_m_s",
    "depth_m",
    "press_force_n",
    "sensors",
    "friction",
    "mismatch_mass_0",
    "mismatch_mass_1",
    "mismatch_inertia_0",
    "mismatch_inertia_1",
    "mismatch_com_0",
    "mismatch_com_1",
    "threshold_0",
    "threshold_1",
    "run_seed",
    "duration_s",
    "contact",
    "true_link",
    "first_contact_s",
    "detected",
    "detection_delay_ms",
    "isolated_link",
    "isolation_correct",
    "false_alarms",
    "free_time_s",
    "impact_speed_m_s",
    "peak_force_n",
    "peak_force_after_n",
    "mean_force_n",
    "final_force_n",
    "hold_force_n",
    "impulse_ns",
    "contact_duration_s",
    "max_penetration_m",
    "time_to_separation_s",
    "iso_passed",
    "iso_margin",
    "iso_peak_transient_n",
    "iso_peak_quasi_static_n",
    "iso_transient_limit_n",
    "iso_quasi_static_limit_n",
    "force_error_pct",
    "point_error_cm",
    "peak_ratio_free",
    "peak_ratio_contact",
)

_INT = {
    "index",
    "link",
    "run_seed",
    "true_link",
    "isolated_link",
    "false_alarms",
}
_BOOL = {
    "clamped",
    "contact",
    "detected",
    "isolation_correct",
    "iso_passed",
}
_STR = {"status", "error", "kind", "reaction", "part", "region", "sensors", "friction"}


def sample(spec: SweepSpec, index: int) -> dict[str, Any]:
    """The scenario parameters of run `index` (a dict of `ROW_FIELDS` inputs), drawn from
    SeedSequence((spec.seed, index)): the same (spec, index) always gives the same draw."""
    from phri.collisions import BODY_PARTS

    rng = np.random.default_rng(np.random.SeedSequence((spec.seed, index)))
    kinds = [k for k, _ in spec.kinds]
    probs = np.array([p for _, p in spec.kinds], dtype=np.float64)
    kind = kinds[int(rng.choice(len(kinds), p=probs / probs.sum()))]
    m = spec.mismatch
    mm = rng.uniform(1.0 - m, 1.0 + m, size=6) if m > 0 else np.ones(6)
    s: dict[str, Any] = {
        "index": int(index),
        "kind": kind,
        "reaction": spec.reactions[int(rng.integers(len(spec.reactions)))],
        "sensors": spec.sensors[int(rng.integers(len(spec.sensors)))],
        "friction": spec.friction[int(rng.integers(len(spec.friction)))],
        "mismatch_mass_0": float(mm[0]),
        "mismatch_mass_1": float(mm[1]),
        "mismatch_inertia_0": float(mm[2]),
        "mismatch_inertia_1": float(mm[3]),
        "mismatch_com_0": float(mm[4]),
        "mismatch_com_1": float(mm[5]),
        "run_seed": int(rng.integers(0, 2**31 - 1)),
        "part": "",
        "region": "",
        "clamped": False,
        "link": -1,
        "distance_m": math.nan,
        "elbow_rad": math.nan,
        "speed_m_s": math.nan,
        "depth_m": math.nan,
        "press_force_n": math.nan,
    }
    # Every kind draws the same number of values below, so adding a kind's field never
    # shifts another kind's draws.
    u = rng.uniform(size=6)
    if kind == "collision":
        part = spec.parts[int(u[0] * len(spec.parts)) % len(spec.parts)]
        link = int(u[1] < 0.5)
        length = (0.5, 0.4)[link]
        s.update(
            part=part,
            region=BODY_PARTS[part].region,
            clamped=bool(u[2] < spec.clamp_probability),
            link=link,
            distance_m=float(length * (0.3 + 0.6 * u[3])),
            # link 1: elbow bent forwards (it leads the motion); link 0: folded back, so that
            # the second link trails and the part meets link 0 first.
            elbow_rad=float(0.4 + 0.6 * u[4]) if link == 1 else float(-0.6 - 0.6 * u[4]),
            speed_m_s=float(spec.speed_m_s[0] + (spec.speed_m_s[1] - spec.speed_m_s[0]) * u[5]),
            depth_m=float(spec.depth_m[0] + (spec.depth_m[1] - spec.depth_m[0]) * rng.uniform()),
        )
    elif kind == "press":
        lo, hi = spec.press_force_n
        s.update(
            reaction="none",  # the paper's experiment 1: estimation, no reaction
            part="hand",
            region="hand",
            link=1,
            distance_m=float(0.4 * (0.3 + 0.6 * u[3])),
            elbow_rad=0.6,
            press_force_n=float(lo + (hi - lo) * u[5]),
        )
        rng.uniform()
    else:
        rng.uniform()
    return s


# ================================================================================ calibration
def _config_key(sensors: str, friction: str) -> str:
    return f"{sensors}/{friction}"


#: Elbow angles (rad) of the calibration holds: the range the sweep's runs start and rest at.
CALIBRATION_HOLDS = (-1.2, -0.9, -0.6, 0.4, 0.7, 1.0)


def calibrate(spec: SweepSpec, *, progress: bool = False) -> dict[str, list[float]]:
    """The detection thresholds (N·m, per joint) for every sensors/friction pair of `spec`:
    `spec.threshold_factor` × the peak |residual| of a 5 s free-motion run on the SPEC
    calibration trajectory and of 2 s static holds at the elbow angles `CALIBRATION_HOLDS`
    (a quantized encoder makes the computed-torque loop dither at rest: a noise the moving
    trajectory does not show), the maximum over the simulated arm at 1 − mismatch and at
    1 + mismatch (SPEC §7). Keys "sensors/friction"."""
    from phri import sim

    out: dict[str, list[float]] = {}
    pairs = [(s, f) for s in spec.sensors for f in spec.friction]
    scales = sorted({1.0 - spec.mismatch, 1.0 + spec.mismatch})
    bar = _bar(len(pairs) * len(scales), "calibrating", progress)
    for sensors, friction in pairs:
        peaks = []
        free = sim.free_motion(
            5.0,
            sensors=sensors,
            friction=friction,
            residual=spec.residual,
            seed=spec.seed + 7919,  # other noise than any run's
        )
        runs = [free] + [
            free.replace(
                duration=2.0,
                trajectory=sim.TrajectoryConfig(kind="hold", position=(0.0, elbow)),
            )
            for elbow in CALIBRATION_HOLDS
        ]
        for scale in scales:
            for sc in runs:
                sc = sc.replace(
                    world=replace(
                        sc.world, mismatch_mass=scale, mismatch_inertia=scale, mismatch_com=scale
                    )
                )
                peaks.append(sim.calibrate_thresholds(sc, factor=spec.threshold_factor))
            if bar is not None:
                bar.update(1)
        out[_config_key(sensors, friction)] = [float(v) for v in np.max(peaks, axis=0)]
    if bar is not None:
        bar.close()
    return out


# ===================================================================================== a run
def _durations(quick: bool) -> dict[str, float]:
    return (
        {"dwell": 0.3, "settle": 0.2, "hold": 0.5, "free": 1.5}
        if quick
        else {"dwell": 0.8, "settle": 0.4, "hold": 1.0, "free": 3.0}
    )


def run_index(
    index: int,
    spec_data: dict[str, Any],
    thresholds: dict[str, list[float]],
    log_dir: str | None = None,
) -> dict[str, Any]:
    """Runs sweep run `index` and returns its row (`ROW_FIELDS`). Never raises for a bad run:
    a run that fails (e.g. the physics diverges) gives a row with status "error" and the
    message. `spec_data` is `SweepSpec.to_dict()` (plain data, cheap to send to a worker);
    `log_dir`: save the run's phri.sim log there as run<index>.npz."""
    spec = SweepSpec.from_dict(spec_data)
    s = sample(spec, index)
    thr = thresholds[_config_key(s["sensors"], s["friction"])]
    row: dict[str, Any] = {k: "" for k in ROW_FIELDS}
    row.update({k: math.nan for k in ROW_FIELDS if k not in _STR | _INT | _BOOL})
    row.update(s)
    row.update(
        status="ok",
        threshold_0=float(thr[0]),
        threshold_1=float(thr[1]),
        contact=False,
        detected=False,
        isolation_correct=False,
        iso_passed=False,
        true_link=-1,
        isolated_link=-1,
        false_alarms=0,
    )
    try:
        metrics, log = _simulate(spec, s, thr)
        row.update({k: v for k, v in metrics.items() if k in ROW_FIELDS})
        if log_dir is not None:
            log.save(Path(log_dir) / f"run{index:06d}.npz")
    except Exception as exc:
        row.update(status="error", error=f"{type(exc).__name__}: {exc}".replace("\n", " "))
    return {k: row.get(k, "") for k in ROW_FIELDS}


def _mismatch(s: dict[str, Any], name: str) -> tuple[float, float]:
    return (float(s[f"mismatch_{name}_0"]), float(s[f"mismatch_{name}_1"]))


def _simulate(spec: SweepSpec, s: dict[str, Any], thr: Sequence[float]) -> tuple[dict, Any]:
    from phri import collisions as col
    from phri import sim
    from phri.safety import default_limits

    d = _durations(spec.quick)
    thr_t = (float(thr[0]), float(thr[1]))
    if s["kind"] == "collision":
        case = col.CollisionCase(
            part=s["part"],
            link=s["link"],
            distance_m=s["distance_m"],
            speed_m_s=s["speed_m_s"],
            elbow_rad=s["elbow_rad"],
            depth_m=s["depth_m"],
            clamped=s["clamped"],
            dwell_s=d["dwell"],
            reaction=s["reaction"],
            residual=spec.residual,
            threshold=thr_t,
            sensors=s["sensors"],
            friction=s["friction"],
            mismatch_mass=_mismatch(s, "mass"),
            mismatch_inertia=_mismatch(s, "inertia"),
            mismatch_com=_mismatch(s, "com"),
            detector=tuple(spec.detector),
            seed=s["run_seed"],
        )
        res = col.run_case(case, keep_log=True)
        log, metrics = res.log, dict(res.metrics)
        metrics["duration_s"] = res.built.scenario.duration
        k0 = _first_contact(log)
        metrics.update(_ratios(log, spec.residual, thr_t, k0))
        return metrics, log
    world = {
        "mismatch_mass": _mismatch(s, "mass"),
        "mismatch_inertia": _mismatch(s, "inertia"),
        "mismatch_com": _mismatch(s, "com"),
    }
    if s["kind"] == "press":
        sc = sim.held_contact(
            force=s["press_force_n"],
            distance=s["distance_m"],
            link=1,
            sensors=s["sensors"],
            friction=s["friction"],
            residual=spec.residual,
            reaction=s["reaction"],
            threshold=thr_t,
            hold_time=d["hold"],
            settle=d["settle"],
            seed=s["run_seed"],
        )
    else:
        sc = sim.free_motion(
            d["free"],
            sensors=s["sensors"],
            friction=s["friction"],
            residual=spec.residual,
            trajectory="validation",
            seed=s["run_seed"],
            threshold=thr_t,
        )
        sc = sc.replace(controller=replace(sc.controller, reaction=s["reaction"]))
    sc = sc.replace(world=replace(sc.world, **world)).validate()
    ctl = None
    if spec.detector:
        import phri

        ctl = phri.Controller(
            sc.robot.build(), dt=sc.dt, **sc.controller.kwargs(), **dict(spec.detector)
        )
    log = sim.Simulation(sc, controller=ctl).run(progress=False)
    metrics = col.collision_metrics(log, region="hand", clamped=False, limits=default_limits())
    metrics.pop("_k0", None)
    metrics["duration_s"] = sc.duration
    k0 = _first_contact(log)
    metrics.update(_ratios(log, spec.residual, thr_t, k0))
    if s["kind"] == "press":
        metrics.update(_estimation_errors(log))
    return metrics, log


def _first_contact(log: Any) -> int:
    from phri.collisions import CONTACT_FORCE_N

    c = (np.asarray(log.contact_link) >= 0) & (
        np.asarray(log.contact_normal_force) > CONTACT_FORCE_N
    )
    return int(np.argmax(c)) if c.any() else -1


def _ratios(
    log: Any, residual: str, thr: Sequence[float], k0: int, window_s: float = 0.05
) -> dict[str, float]:
    """For the ROC: the largest max_i |r_i| / threshold_i in the free part of the run (before
    the first contact, less 5 ms) and in the first `window_s` (s) of the contact. A detector
    with thresholds scaled by s alarms in the free part iff ratio_free > s and detects the
    contact within `window_s` iff ratio_contact > s (the reaction of the actual run may shape
    the residual after its own detection)."""
    r = np.asarray(log.r_momentum if residual == "momentum" else log.r_error, dtype=np.float64)
    ratio = np.max(np.abs(r) / np.asarray(thr, dtype=np.float64)[None, :], axis=1)
    dt = float(log.meta["dt"])
    guard = round(0.005 / dt)
    if k0 < 0:
        return {"peak_ratio_free": float(ratio.max()), "peak_ratio_contact": math.nan}
    free = ratio[: max(k0 - guard, 0)]
    win = ratio[k0 : k0 + round(window_s / dt) + 1]
    return {
        "peak_ratio_free": float(free.max()) if free.size else math.nan,
        "peak_ratio_contact": float(win.max()) if win.size else math.nan,
    }


def _estimation_errors(log: Any, settle_s: float = 0.3) -> dict[str, float]:
    """Force error (%) and contact-point error (cm) of the estimator during a press: the
    error of the mean estimate against the mean measured value over the hold phase from
    `settle_s` (s) after the detection (the adaptive point converges at k_a = 10 1/s), on
    the ticks where the estimate is valid."""
    phase = np.asarray(log.hand_phase)
    det = np.asarray(log.detected, dtype=bool)
    out = {"force_error_pct": math.nan, "point_error_cm": math.nan}
    if not det.any():
        return out
    start = int(np.argmax(det)) + round(settle_s / float(log.meta["dt"]))
    ticks = np.flatnonzero(phase == 2)
    ticks = ticks[ticks >= start]
    if ticks.size < 10:
        return out
    valid = np.asarray(log.est_valid, dtype=bool)[ticks] & (
        np.asarray(log.contact_link)[ticks] >= 0
    )
    ticks = ticks[valid]
    if ticks.size == 0:
        return out
    mean_true = float(np.mean(np.asarray(log.contact_normal_force)[ticks]))
    # The mean of the signed estimate: averaging |F̂| would turn noise into a bias.
    mean_est = abs(float(np.mean(np.asarray(log.est_normal_force)[ticks])))
    if mean_true > 0:
        out["force_error_pct"] = float(100.0 * abs(mean_est - mean_true) / mean_true)
    d_true = float(np.mean(np.asarray(log.contact_distance)[ticks]))
    d_est = float(np.mean(np.asarray(log.est_distance)[ticks]))
    out["point_error_cm"] = float(100.0 * abs(d_est - d_true))
    return out


# ================================================================================ rows on disk
def _format(key: str, v: Any) -> str:
    if key in _BOOL:
        return "1" if v else "0"
    if key in _INT:
        return str(int(v))
    if key in _STR:
        return str(v)
    return repr(float(v))


def _parse(key: str, text: str) -> Any:
    if key in _BOOL:
        return text == "1"
    if key in _INT:
        return int(text)
    if key in _STR:
        return text
    return float(text)


def _meta_path(path: Path) -> Path:
    return path.with_name(path.name + ".meta.json")


def _repair(path: Path) -> None:
    """Drops a partial last line (a sweep killed while writing it)."""
    with path.open("rb+") as fh:
        data = fh.read()
        if data and not data.endswith(b"\n"):
            fh.truncate(data.rfind(b"\n") + 1)


def read_rows(path: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """The rows of a results file, parsed (floats, ints, bools, strings), one at a time.
    Malformed lines (e.g. a partial last line) are skipped."""
    p = Path(path)
    try:
        fh = p.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise PhriError(f"{p}: cannot read the results ({exc.strerror or exc})") from exc
    with fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return
        if tuple(header) != ROW_FIELDS:
            raise PhriError(f"{p}: not a phri sweep results file (unexpected columns)")
        for rec in reader:
            if len(rec) != len(ROW_FIELDS):
                continue
            try:
                yield {k: _parse(k, v) for k, v in zip(ROW_FIELDS, rec, strict=True)}
            except ValueError:
                continue


def _done_indices(path: Path) -> set[int]:
    done: set[int] = set()
    for row in read_rows(path):
        done.add(int(row["index"]))
    return done


# ================================================================================ execution
@dataclass
class SweepResult:
    """What `run_sweep` did.

    Attributes:
        path: the results file.
        total: runs in the sweep; done: rows in the file now; ran: rows written by this call;
        skipped: rows already there (resume).
        errors: rows with status "error" written by this call.
        interrupted: whether the call was interrupted (Ctrl-C) before the end.
        wall_s: wall time of the runs (s).
        thresholds: the detection thresholds used, per "sensors/friction".
    """

    path: Path
    total: int
    done: int
    ran: int
    skipped: int
    errors: int
    interrupted: bool
    wall_s: float
    thresholds: dict[str, list[float]] = field(default_factory=dict)


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the parent handles it and keeps every finished
    # row; workers finish or drop their current run quietly.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _bar(total: int, desc: str, show: bool, initial: int = 0) -> Any:
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="run", file=sys.stderr)


def _local_rows(
    indices: list[int],
    args: tuple,
    workers: int,
    max_restarts: int = 3,
) -> Iterator[dict[str, Any]]:
    """Rows of `indices` from a local process pool, in completion order. A dead worker (the
    pool breaks) is replaced and the unfinished runs retried, up to `max_restarts` times."""
    remaining = list(indices)
    restarts = 0
    ctx = multiprocessing.get_context("spawn")
    while remaining:
        todo = iter(list(remaining))
        finished: set[int] = set()
        inflight: dict[cf.Future, int] = {}
        ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
        try:
            for i in todo:
                inflight[ex.submit(run_index, i, *args)] = i
                if len(inflight) >= 3 * workers:
                    break
            while inflight:
                done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    i = inflight.pop(fut)
                    row = fut.result()  # BrokenProcessPool if a worker died
                    finished.add(i)
                    yield row
                    nxt = next(todo, None)
                    if nxt is not None:
                        inflight[ex.submit(run_index, nxt, *args)] = nxt
            remaining = []
        except cf.process.BrokenProcessPool:
            remaining = [i for i in remaining if i not in finished]
            restarts += 1
            if restarts > max_restarts:
                raise PhriError(
                    f"sweep: worker processes died {restarts} times; the finished rows are "
                    f"kept, {len(remaining)} runs are missing (run again with --resume; a "
                    f"script calling run_sweep needs an `if __name__ == '__main__':` guard)"
                ) from None
        finally:
            ex.shutdown(wait=False, cancel_futures=True)


def _connect(scheduler: Any) -> tuple[Any, bool]:
    """A `distributed.Client` for `scheduler` (an address or a client) and whether we own it."""
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise PhriError(
            "scheduler: Dask is not installed; pip install 'phri[sweep]' (dask[distributed])"
        ) from exc
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        return distributed.Client(scheduler, timeout=10), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise PhriError(f"scheduler: cannot connect to {scheduler!r} ({exc})") from exc


def _dask_rows(indices: list[int], args: tuple, client: Any) -> Iterator[dict[str, Any]]:
    """Rows of `indices` from a Dask distributed cluster, in completion order. Dask reruns a
    run whose worker died (up to 3 times)."""
    import distributed

    slots = max(sum(client.nthreads().values()), 1)
    todo = iter(indices)
    token = f"{os.getpid()}-{time.monotonic_ns()}"

    def submit(i: int) -> Any:
        return client.submit(
            run_index, i, *args, key=f"phri-sweep-{token}-{i}", pure=False, retries=3
        )

    queue = distributed.as_completed(
        [submit(i) for _, i in zip(range(3 * slots), todo, strict=False)]
    )
    for fut in queue:
        row = fut.result()
        fut.release()
        yield row
        nxt = next(todo, None)
        if nxt is not None:
            queue.add(submit(nxt))


def run_sweep(
    spec: SweepSpec,
    path: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    overwrite: bool = False,
    log_dir: str | os.PathLike | None = None,
    progress: bool = False,
    thresholds: dict[str, list[float]] | None = None,
) -> SweepResult:
    """Runs the sweep `spec` and streams its rows into the CSV file `path`.

    Args:
        spec: what to draw (`SweepSpec`).
        path: the results table (CSV, one row per run, `ROW_FIELDS`); its settings go to
            ``<path>.meta.json``.
        workers: local processes (default: every core); ignored with `scheduler`.
        scheduler: a Dask scheduler address ("tcp://host:8786") or a `distributed.Client`.
        resume: keep the rows already in `path` and run only the missing indices; the sweep's
            settings are read from the meta file (`spec` may only raise n).
        overwrite: start over when `path` exists.
        log_dir: also save every run's phri.sim log there (run<index>.npz).
        progress: a tqdm bar on stderr.
        thresholds: detection thresholds per "sensors/friction" (default: `calibrate`).

    Ctrl-C stops the sweep after writing every finished row; the result says `interrupted`
    and the file can be resumed.
    """
    spec = spec.validate()
    p = Path(path)
    meta_p = _meta_path(p)
    done: set[int] = set()
    if resume:
        if not p.exists() or not meta_p.exists():
            raise PhriError(f"{p}: nothing to resume (the results or {meta_p.name} is missing)")
        meta = _read_meta(meta_p)
        stored = SweepSpec.from_dict(meta["spec"])
        if replace(stored, n=spec.n) != spec:
            diff = [
                f.name
                for f in dataclasses.fields(SweepSpec)
                if f.name != "n" and getattr(stored, f.name) != getattr(spec, f.name)
            ]
            raise PhriError(
                f"{p}: was started with other settings ({', '.join(diff)}); resume with the "
                f"same settings, or write to another file"
            )
        spec = replace(stored, n=max(spec.n, stored.n))
        thresholds = meta["thresholds"]
        _repair(p)
        done = _done_indices(p)
    elif p.exists() and not overwrite:
        raise PhriError(f"{p}: exists; use --resume to continue it or --overwrite to start over")
    client, own_client = _connect(scheduler) if scheduler is not None else (None, False)
    try:
        return _run(spec, p, meta_p, done, resume, thresholds, workers, client, log_dir, progress)
    finally:
        if own_client:
            client.close()


def _run(
    spec: SweepSpec,
    p: Path,
    meta_p: Path,
    done: set[int],
    resume: bool,
    thresholds: dict[str, list[float]] | None,
    workers: int | None,
    client: Any,
    log_dir: str | os.PathLike | None,
    progress: bool,
) -> SweepResult:
    if thresholds is None:
        thresholds = calibrate(spec, progress=progress)
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
    p.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "format": _META_FORMAT,
        "format_version": _META_VERSION,
        "spec": spec.to_dict(),
        "thresholds": thresholds,
        "columns": list(ROW_FIELDS),
    }
    meta_p.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    todo = [i for i in range(spec.n) if i not in done]
    args = (spec.to_dict(), thresholds, None if log_dir is None else str(log_dir))
    mode = "a" if resume else "w"
    ran = errors = 0
    interrupted = False
    t0 = time.perf_counter()
    bar = _bar(spec.n, "sweep", progress, initial=len(done))
    with p.open(mode, newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        if mode == "w" or fh.tell() == 0:
            writer.writerow(ROW_FIELDS)
            fh.flush()
        if client is not None:
            rows = _dask_rows(todo, args, client)
        else:
            rows = _local_rows(todo, args, workers or os.cpu_count() or 1)
        try:
            for row in rows:
                writer.writerow([_format(k, row[k]) for k in ROW_FIELDS])
                fh.flush()
                ran += 1
                errors += row["status"] != "ok"
                if bar is not None:
                    bar.update(1)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            with contextlib.suppress(Exception):
                rows.close()  # type: ignore[attr-defined]
            if bar is not None:
                bar.close()
    return SweepResult(
        path=p,
        total=spec.n,
        done=len(done) + ran,
        ran=ran,
        skipped=len(done),
        errors=errors,
        interrupted=interrupted,
        wall_s=time.perf_counter() - t0,
        thresholds=thresholds,
    )


def stored_spec(path: str | os.PathLike) -> SweepSpec:
    """The settings a results file was made with (from ``<path>.meta.json``)."""
    return SweepSpec.from_dict(_read_meta(_meta_path(Path(path)))["spec"])


def _read_meta(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise PhriError(f"{path}: cannot read the sweep settings ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != _META_FORMAT:
        raise PhriError(f"{path}: not a phri sweep settings file")
    return meta


# =================================================================================== summary
def _stats(x: np.ndarray) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0}
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "p50": float(np.percentile(x, 50)),
        "p90": float(np.percentile(x, 90)),
        "p99": float(np.percentile(x, 99)),
        "max": float(x.max()),
    }


def summarize(path: str | os.PathLike, *, roc_scales: Iterable[float] | None = None) -> dict:
    """The report of a results file (JSON-ready dict):

    - ``runs``: rows per kind and status;
    - ``detection_delay_ms``: distribution (n, mean, p50, p90, p99, max) for collisions and
      presses, with the number of contacts never detected and a histogram;
    - ``false_alarms``: count, hours of free motion (free runs plus the time before contact
      of the others), per hour;
    - ``isolation_accuracy``: detected contacts whose isolated link (at the detection tick)
      is the touched one, overall and per touched link;
    - ``force_error_pct``, ``point_error_cm``: estimation errors of the presses (also per
      sensor preset: the momentum residual's noise grows with the velocity noise, SPEC §3);
    - ``iso_pass_rate``: per reaction, over collisions with contact (and free/clamped);
    - ``roc``: threshold scale s (× the calibrated thresholds), detection rate within 50 ms of
      contact and false-alarm rate (runs whose free part would alarm), per s.
    """
    keys = (
        "kind",
        "status",
        "reaction",
        "clamped",
        "contact",
        "detected",
        "detection_delay_ms",
        "isolation_correct",
        "true_link",
        "false_alarms",
        "free_time_s",
        "force_error_pct",
        "point_error_cm",
        "iso_passed",
        "peak_ratio_free",
        "peak_ratio_contact",
        "peak_force_n",
        "sensors",
    )
    cols: dict[str, list] = {k: [] for k in keys}
    for row in read_rows(path):
        for k in keys:
            cols[k].append(row[k])
    a = {k: np.asarray(v) for k, v in cols.items()}
    n = a["kind"].size
    if n == 0:
        raise PhriError(f"{path}: no rows to summarize")
    ok = a["status"] == "ok"
    kinds = {str(k): int(np.sum(a["kind"] == k)) for k in ("collision", "press", "free")}
    out: dict[str, Any] = {
        "path": str(path),
        "runs": {"total": int(n), "errors": int(np.sum(~ok)), **kinds},
    }
    delays: dict[str, Any] = {}
    for kind in ("collision", "press"):
        sel = ok & (a["kind"] == kind) & a["contact"].astype(bool)
        det = sel & a["detected"].astype(bool)
        d = a["detection_delay_ms"][det].astype(float)
        st = _stats(d)
        st["by_sensors"] = {
            str(v): _stats(a["detection_delay_ms"][det & (a["sensors"] == v)].astype(float))
            for v in sorted(set(a["sensors"][det].tolist()))
        }
        st["contacts"] = int(sel.sum())
        st["missed"] = int((sel & ~a["detected"].astype(bool)).sum())
        if d.size:
            edges = np.array([0, 1, 2, 3, 5, 10, 20, 50, 100, 200, 500, 1000, 5000], float)
            hist, _ = np.histogram(np.clip(d, 0, edges[-1]), bins=edges)
            st["histogram"] = {"edges_ms": edges.tolist(), "counts": hist.tolist()}
        delays[kind] = st
    out["detection_delay_ms"] = delays
    fa = int(a["false_alarms"][ok].astype(int).sum())
    hours = float(np.nansum(a["free_time_s"][ok].astype(float)) / 3600.0)
    out["false_alarms"] = {
        "count": fa,
        "free_hours": hours,
        "per_hour": fa / hours if hours > 0 else math.nan,
        "runs_with_false_alarm": int(np.sum(a["false_alarms"][ok].astype(int) > 0)),
    }
    det = ok & a["contact"].astype(bool) & a["detected"].astype(bool)
    correct = int(np.sum(a["isolation_correct"][det].astype(bool)))
    per_link = {}
    for link in sorted(set(a["true_link"][det].astype(int).tolist())):
        sel = det & (a["true_link"].astype(int) == link)
        k = int(np.sum(a["isolation_correct"][sel].astype(bool)))
        per_link[str(link)] = {"detected": int(sel.sum()), "correct": k, "rate": k / int(sel.sum())}
    out["isolation_accuracy"] = {
        "detected": int(det.sum()),
        "correct": correct,
        "rate": correct / int(det.sum()) if det.any() else math.nan,
        "per_link": per_link,
    }
    press = ok & (a["kind"] == "press")
    for key in ("force_error_pct", "point_error_cm"):
        st = _stats(a[key][press].astype(float))
        st["by_sensors"] = {
            str(v): _stats(a[key][press & (a["sensors"] == v)].astype(float))
            for v in sorted(set(a["sensors"][press].tolist()))
        }
        out[key] = st
    iso: dict[str, Any] = {}
    coll = ok & (a["kind"] == "collision") & a["contact"].astype(bool)
    for r in sorted(set(a["reaction"][coll].tolist())):
        entry = {}
        for label, sel in (
            ("all", coll & (a["reaction"] == r)),
            ("free", coll & (a["reaction"] == r) & ~a["clamped"].astype(bool)),
            ("clamped", coll & (a["reaction"] == r) & a["clamped"].astype(bool)),
        ):
            k = int(sel.sum())
            passed = int(np.sum(a["iso_passed"][sel].astype(bool)))
            entry[label] = {"runs": k, "passed": passed, "rate": passed / k if k else math.nan}
        entry["peak_force_n"] = _stats(a["peak_force_n"][coll & (a["reaction"] == r)].astype(float))
        iso[r] = entry
    out["iso_pass_rate"] = iso
    scales = np.asarray(
        list(roc_scales) if roc_scales is not None else np.geomspace(0.1, 10.0, 41), float
    )
    rc = a["peak_ratio_contact"][ok & a["contact"].astype(bool)].astype(float)
    rc = rc[np.isfinite(rc)]
    rf = a["peak_ratio_free"][ok].astype(float)
    rf = rf[np.isfinite(rf)]
    out["roc"] = {
        "scale": scales.tolist(),
        "detection_rate": [float(np.mean(rc > s)) if rc.size else math.nan for s in scales],
        "false_alarm_rate": [float(np.mean(rf > s)) if rf.size else math.nan for s in scales],
        "contacts": int(rc.size),
        "free_parts": int(rf.size),
    }
    return out


def format_summary(summary: dict) -> str:
    """The summary as plain text."""
    s = summary
    lines = [f"phri sweep summary: {s['path']}"]
    r = s["runs"]
    lines.append(
        f"runs: {r['total']} ({r['collision']} collisions, {r['press']} presses, "
        f"{r['free']} free motion; {r['errors']} failed)"
    )
    for kind, st in s["detection_delay_ms"].items():
        if st.get("n", 0):
            lines.append(
                f"detection delay, {kind} (ms): median {st['p50']:.1f}, p90 {st['p90']:.1f}, "
                f"p99 {st['p99']:.1f}, max {st['max']:.1f}  ({st['n']} of {st['contacts']} "
                f"contacts detected, {st['missed']} missed)"
            )
            lines.append(
                "    by sensors: "
                + ", ".join(
                    f"{k} median {v['p50']:.1f} / p90 {v['p90']:.1f}"
                    for k, v in st["by_sensors"].items()
                    if v.get("n", 0)
                )
            )
        else:
            lines.append(f"detection delay, {kind}: no detected contacts")
    fa = s["false_alarms"]
    lines.append(
        f"false alarms in free motion: {fa['count']} in {fa['free_hours'] * 60:.1f} min "
        f"({fa['per_hour']:.2f} per hour; {fa['runs_with_false_alarm']} runs)"
    )
    ia = s["isolation_accuracy"]
    if ia["detected"]:
        links = ", ".join(
            f"link {k}: {100 * v['rate']:.1f} % of {v['detected']}"
            for k, v in ia["per_link"].items()
        )
        lines.append(
            f"isolation accuracy at the detection tick: {100 * ia['rate']:.2f} % "
            f"({ia['correct']} of {ia['detected']}; {links})"
        )
    else:
        lines.append("isolation accuracy: no detected contacts")
    for key, unit in (("force_error_pct", "%"), ("point_error_cm", "cm")):
        st = s[key]
        name = key.split("_error")[0]
        if st.get("n", 0):
            lines.append(
                f"{name} estimation error (presses): median {st['p50']:.2f} {unit}, "
                f"p90 {st['p90']:.2f} {unit}, max {st['max']:.2f} {unit} ({st['n']} runs)"
            )
            lines.append(
                "    by sensors: "
                + ", ".join(
                    f"{k} median {v['p50']:.2f} / p90 {v['p90']:.2f}"
                    for k, v in st.get("by_sensors", {}).items()
                    if v.get("n", 0)
                )
            )
    lines.append("ISO/TS 15066 pass rate per reaction (collisions with contact):")
    for reaction, e in s["iso_pass_rate"].items():
        parts = []
        for label in ("all", "free", "clamped"):
            x = e[label]
            parts.append(
                f"{label} {100 * x['rate']:.0f} % of {x['runs']}" if x["runs"] else f"{label} -"
            )
        lines.append(f"  {reaction:>9}: " + ", ".join(parts))
    roc = s["roc"]
    i1 = int(np.argmin(np.abs(np.log(np.asarray(roc["scale"])))))
    lines.append(
        f"ROC at the calibrated thresholds (scale {roc['scale'][i1]:.2f}): detection within "
        f"50 ms {100 * roc['detection_rate'][i1]:.1f} %, runs with a false alarm "
        f"{100 * roc['false_alarm_rate'][i1]:.2f} %"
    )
    return "\n".join(lines)


def plot_summary(summary: dict, out_dir: str | os.PathLike) -> list[Path]:
    """Draws the ROC (detection within 50 ms vs false alarms over the threshold scale) and the
    detection-delay histogram into `out_dir` (roc.png, detection_delay.png); returns the
    paths. Imports matplotlib (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    roc = summary["roc"]
    fig, ax = plt.subplots(figsize=(5, 4.5))
    ax.plot(roc["false_alarm_rate"], roc["detection_rate"], ".-")
    scale = np.asarray(roc["scale"])
    for s_mark in (0.5, 1.0, 2.0):
        i = int(np.argmin(np.abs(scale - s_mark)))
        ax.annotate(
            f"×{scale[i]:.1f}", (roc["false_alarm_rate"][i], roc["detection_rate"][i]), fontsize=8
        )
    ax.set_xlabel("runs with a false alarm in free motion")
    ax.set_ylabel("contacts detected within 50 ms")
    ax.set_title("Detection over threshold scale (× calibrated)")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(True, alpha=0.3)
    p = out / "roc.png"
    fig.tight_layout()
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for kind, st in summary["detection_delay_ms"].items():
        h = st.get("histogram")
        if h:
            edges = np.asarray(h["edges_ms"])
            labels = [f"{edges[i]:g}–{edges[i + 1]:g}" for i in range(len(edges) - 1)]
            ax.bar(
                np.arange(len(labels)) + (0.2 if kind == "press" else -0.2),
                h["counts"],
                width=0.4,
                label={"collision": "collisions", "press": "presses"}.get(kind, kind),
            )
            ax.set_xticks(np.arange(len(labels)), labels, rotation=45, fontsize=7)
    ax.set_xlabel("detection delay after first contact (ms; bins [a, b))")
    ax.set_ylabel("runs")
    ax.legend()
    fig.tight_layout()
    p = out / "detection_delay.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    return paths


def write_report(summary: dict, out_dir: str | os.PathLike, *, plots: bool = True) -> list[Path]:
    """Writes summary.json and summary.txt (and the plots) into `out_dir`; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "summary.json", out / "summary.txt"]
    paths[0].write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    paths[1].write_text(format_summary(summary) + "\n", encoding="utf-8")
    if plots:
        paths += plot_summary(summary, out)
    return paths
